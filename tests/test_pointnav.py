"""The PointNav task: geodesic distances, goals, the stop action, reward, SPL, baselines, and training."""

import json
import math
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from pydantic import ValidationError

from navga3c.envs import POINTNAV_ENV_ID, register_envs
from navga3c.envs.baselines import ShortestPathOracle
from navga3c.envs.geodesic import FreeSpace
from navga3c.envs.mujoco_env import MujocoNavEnv
from navga3c.envs.pointnav import STOP, PointNavConfig, check_goal_range, recomputed, soft_spl, spl
from navga3c.evaluation.evaluate import evaluate, evaluate_baseline
from navga3c.evaluation.trajectories import read_goals, read_trajectories, trajectories_path
from navga3c.ga3c.config import TrainConfig
from navga3c.ga3c.server import GA3C
from navga3c.sim.maps import MapError, load_map, parse_map

HALL_TEXT = """name: hall
cell_size: 0.5
wall_height: 1.0
legend:
  A: [1, 0, 0]
grid: |
  AAAAAAAAAAAA
  A..........A
  A..........A
  A..........A
  A..........A
  A..........A
  A>.........A
  AAAAAAAAAAAA
"""
HALL = parse_map(HALL_TEXT)
# A wall down from the north edge, 2 cells long: from one side to the other goes round its southern end.
WALLED_TEXT = HALL_TEXT.replace("  A..........A\n" * 3, "  A....A.....A\n" * 3 + "  A..........A\n" * 0, 1)
WALLED = parse_map(WALLED_TEXT)


def test_geodesic_distance_is_the_straight_line_in_the_open_and_goes_round_walls():
    space = FreeSpace(HALL, 0.15)
    field = space.field(1.05, 1.05)
    for x, y in ((4.95, 1.05), (4.95, 2.85), (2.35, 2.95), (1.05, 2.95)):
        straight = math.hypot(x - 1.05, y - 1.05)
        assert straight <= field.at(x, y) <= straight * 1.03 + 0.02, "16-neighbour paths: at most 2.7% longer"
    assert field.at(1.05, 1.05) == pytest.approx(0.0, abs=1e-9)
    assert not space.free[space.cell(0.55, 2.0)], "a centre 0.05 m from the wall is not a place for the robot"
    assert space.free[space.cell(0.75, 2.0)]
    walled = FreeSpace(WALLED, 0.15)
    assert WALLED.grid[1].startswith("A....A") and WALLED.grid[4] == "A..........A"
    around = walled.field(2.0, 3.3).at(3.2, 3.3)  # either side of the wall (x 2.5–3.0) near its north end
    # tangents to the wall's corners (inflated by the radius) and the 0.5 m along its end: about 3.5 m
    assert 3.4 < around < 3.5 * 1.1, "the way round the wall's south end (1.2 m through it)"
    path = walled.field(2.0, 3.3).path_from(3.2, 3.3, 100.0)
    assert math.dist(path[-1], (2.0, 3.3)) < 0.08 and min(y for _, y in path) < 1.9


def pointnav_env(world="procedural", **kwargs) -> MujocoNavEnv:
    return MujocoNavEnv(world, task="pointnav", random_start=True, image_size=20, max_steps=400, **kwargs)


def test_each_episode_has_a_reachable_goal_in_range_and_a_goal_sensor():
    env = pointnav_env()
    assert env.action_space.n == 22 and env.observation_space["goal"].shape == (3,)
    config = PointNavConfig()
    for seed in range(4):
        obs, info = env.reset(seed=seed)
        assert env.observation_space.contains(obs)
        assert config.goal_min_m - 0.1 <= info["shortest_m"] <= config.goal_max_m + 0.1
        (x, y, yaw), (gx, gy) = info["pose"], info["goal"]
        distance, cos_bearing, sin_bearing = obs["goal"]
        assert distance == pytest.approx(math.hypot(gx - x, gy - y), rel=1e-5)
        assert math.atan2(sin_bearing, cos_bearing) == pytest.approx(
            (math.atan2(gy - y, gx - x) - yaw + math.pi) % (2 * math.pi) - math.pi, abs=1e-5
        )
        assert info["shortest_m"] >= distance - 0.1, "no path is shorter than the straight line"
    env.close()


def test_the_reward_is_the_geodesic_progress_less_the_slack_and_stop_ends_the_episode():
    env = pointnav_env(HALL)
    config = PointNavConfig()
    _, info = env.reset(seed=3)
    start, total = info["goal_distance_m"], 0.0
    for _ in range(20):
        _, reward, terminated, truncated, info = env.step(10)
        total += reward
        assert not (terminated or truncated)
    _, reward, terminated, _, info = env.step(STOP)
    total += reward
    assert terminated and not info["success"] and not info["collision"], "stopped far from the goal"
    expected = config.distance_weight * (start - info["goal_distance_m"]) - 21 * config.slack
    expected -= config.failed_stop_penalty
    assert total == pytest.approx(expected, abs=1e-6)
    assert info["spl"] == 0 and info["soft_spl"] == pytest.approx(
        soft_spl(info["goal_distance_m"], info["shortest_m"], info["path_m"])
    )
    assert spl(True, 4.0, 5.0) == 0.8 and spl(True, 4.0, 3.0) == 1.0 and spl(False, 4.0, 4.0) == 0.0
    env.close()


def test_with_spins_in_place_stop_keeps_its_index_and_the_spins_come_after_it():
    env = pointnav_env(HALL, spin_in_place=True)
    assert env.action_space.n == 24 and env.observation_space["prev_action"].shape == (24,)
    _, info = env.reset(seed=3)
    before = info["pose"]
    _, _, terminated, _, info = env.step(STOP + 2)  # spin left
    assert not terminated and math.dist(info["pose"][:2], before[:2]) < 0.005
    assert (info["pose"][2] - before[2]) % (2 * math.pi) == pytest.approx(0.105, abs=0.03)
    _, _, terminated, _, _ = env.step(STOP)
    assert terminated, "stop still ends the episode"
    env.close()


def test_a_goal_range_no_map_can_hold_is_a_clear_error():
    with pytest.raises(MapError, match="longest path is .* shorter than the PointNav goal range"):
        check_goal_range(load_map("corridor"), PointNavConfig(goal_min_m=40, goal_max_m=50), 0.15)
    check_goal_range(load_map("corridor"), PointNavConfig(), 0.15)
    env = pointnav_env(HALL, pointnav={"goal_min_m": 20.0, "goal_max_m": 30.0})
    with pytest.raises(MapError, match="no goal 20–30 m"):
        env.reset(seed=0)
    env.close()
    with pytest.raises(ValidationError, match="goal_max_m"):
        PointNavConfig(goal_min_m=5, goal_max_m=2)
    with pytest.raises(ValidationError, match="task"):
        TrainConfig(task="fetch")


def test_the_oracle_reaches_every_goal_by_a_near_shortest_path_and_the_naive_baselines_do_not(tmp_path: Path):
    oracle = evaluate_baseline("oracle", tmp_path, "procedural", 4, True, 7, 1000, task="pointnav")
    assert oracle["success_rate"] == 1.0 and oracle["spl"] >= 0.9, oracle
    naive = evaluate_baseline("straight-to-goal", None, "procedural", 4, True, 7, 1000, task="pointnav")
    random = evaluate_baseline("random", None, "procedural", 4, True, 7, 1000, task="pointnav")
    assert naive["spl"] < oracle["spl"] - 0.3 and random["spl"] < 0.1
    with pytest.raises(ValueError, match="drives to a goal"):
        evaluate_baseline("oracle", None, "corridor", 1)

    written = json.loads((tmp_path / "eval.json").read_text())
    assert written["task"] == "pointnav" and written["spl"] == pytest.approx(oracle["spl"])
    path = trajectories_path(tmp_path / "eval.json")
    poses, goals = read_trajectories(path), read_goals(path)
    maps = [load_map_of(e) for e in written["per_episode"]]
    for episode, world, track, goal in zip(written["per_episode"], maps, poses, goals, strict=True):
        again = recomputed(world, [(x, y) for x, y, _ in track], goal, episode["stopped"], episode["collided"],
                           PointNavConfig(), 0.15)  # fmt: skip
        for key, value in again.items():
            assert value == pytest.approx(episode[key], abs=1e-6), key


def load_map_of(episode: dict) -> object:
    """The procedural test map an episode was driven on (``procedural-N``)."""
    from navga3c.sim.procedural import generate

    return generate(int(episode["map"].rsplit("-", 1)[1]))


def test_the_oracle_keeps_off_the_walls_where_the_map_allows():
    env = pointnav_env(WALLED)
    oracle, rng = ShortestPathOracle(), np.random.default_rng(0)
    obs, info = env.reset(seed=0, options={"pose": (2.0, 3.3, -math.pi / 2)})
    for _ in range(600):
        obs, _, terminated, truncated, info = env.step(oracle(obs, info, rng))
        if terminated or truncated:
            break
    assert info["success"] and not info["collision"]
    env.close()


def test_the_gymnasium_id_and_a_short_pointnav_training_run(tmp_path: Path):
    register_envs()
    env = gym.make(POINTNAV_ENV_ID, image_size=20)
    obs, _ = env.reset(seed=0)
    assert obs["goal"].shape == (3,) and env.action_space.n == 22
    env.close()

    # Trained behind the lidar safety shield, with the spins in place: the stop and the spins pass through it.
    config = TrainConfig(model="d2", task="pointnav", map="procedural", random_start=True, max_steps=200,
                         frames=400, image_size=20, agents=1, robots_per_agent=3, spin_in_place=True,
                         shield={"enabled": True})  # fmt: skip
    GA3C(config, tmp_path / "run").run()
    assert TrainConfig.load(tmp_path / "run" / "config.yaml").shield.enabled
    rows = (tmp_path / "run" / "episodes.csv").read_text().splitlines()
    assert rows[0].endswith(",success,spl") and len(rows) > 1 and rows[1].split(",")[-1] != ""
    (tmp_path / "hall.yaml").write_text(HALL_TEXT)
    metrics = evaluate(tmp_path / "run", episodes=2, map=str(tmp_path / "hall.yaml"), write=False)
    assert metrics["task"] == "pointnav" and 0 <= metrics["spl"] <= 1 and len(metrics["per_episode"]) == 2
