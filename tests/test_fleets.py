"""Fleets and their backends: a RobotFleet behaves as separate robots with one render pass, robots over a
map distribution get maps of their own, and a backend registered with one call trains and evaluates."""

import os
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from navga3c.envs import env_id
from navga3c.envs.fleets import BACKENDS, Fleet, RobotFleet, SeparateRobots, make_fleet, register_backend
from navga3c.envs.mujoco_env import MujocoNavEnv
from navga3c.evaluation.evaluate import evaluate_baseline
from navga3c.ga3c.config import TrainConfig
from navga3c.ga3c.server import GA3C


def test_a_fleet_drives_like_separate_robots_with_one_render_pass():
    """Robots of a RobotFleet share one model and camera; each behaves as an environment of its own."""
    robots, steps = 5, 40  # five tiles: a 3 × 2 grid with one tile unused
    fleet = RobotFleet(robots, "corridor", image_size=32, random_start=True)
    alone = [MujocoNavEnv("corridor", image_size=32, random_start=True) for _ in range(robots)]
    for i in range(robots):
        a, b = fleet.envs[i].reset(seed=i)[0], alone[i].reset(seed=i)[0]
        np.testing.assert_array_equal(a["rgb"], b["rgb"])  # a single robot renders into the first tile
    rng = np.random.default_rng(0)
    for _ in range(steps):
        actions = rng.integers(0, 21, robots).tolist()
        separately = [env.step(action) for env, action in zip(alone, actions, strict=True)]
        for i, (mine, theirs) in enumerate(zip(fleet.step(actions), separately, strict=True)):
            np.testing.assert_array_equal(mine[4]["pose"], theirs[4]["pose"])  # physics is not shared
            assert mine[1:4] == theirs[1:4]
            # Another tile's pixels can round differently, by one level on a few pixels at most.
            difference = np.abs(mine[0]["rgb"].astype(int) - theirs[0]["rgb"].astype(int))
            assert difference.max() <= 2 and (difference > 0).mean() < 0.02, f"robot {i}"
            assert (mine[4]["depth_label"] == theirs[4]["depth_label"]).mean() > 0.95
            if mine[2] or mine[3]:
                fleet.envs[i].reset(seed=100 + i)
                alone[i].reset(seed=100 + i)
    assert len({tuple(e.sim.pose) for e in fleet.envs}) == robots, "every robot is somewhere else"
    with pytest.raises(ValueError, match="expected 5 actions"):
        fleet.step([10])
    fleet.close()
    for env in alone:
        env.close()
    with pytest.raises(ValueError, match="same map"):
        MujocoNavEnv("maze", image_size=32, share=MujocoNavEnv("corridor", image_size=32))


def test_robots_of_a_fleet_move_to_maps_of_their_own_every_k_episodes():
    """Over procedural maps each robot draws its own map every ``map_every`` episodes and sees it as a robot
    alone on that map, started at the same pose and given the same actions, does."""
    fleet = RobotFleet(3, "procedural", image_size=32, random_start=True, map_every=2, max_steps=5)
    maps: list[list[str]] = [[] for _ in fleet.envs]
    for episode in range(4):
        alone = []
        for i, env in enumerate(fleet.envs):
            _, info = env.reset(seed=10 * i if episode == 0 else None)
            maps[i].append(env.world.name)
            alone.append(MujocoNavEnv(env.world, image_size=32))
            alone[i].reset(options={"pose": tuple(info["pose"])})
        for step in range(5):
            actions = [step * 4, 10, 20 - step * 4]
            stepped = [env.step(action) for env, action in zip(alone, actions, strict=True)]
            for i, (mine, theirs) in enumerate(zip(fleet.step(actions), stepped, strict=True)):
                np.testing.assert_array_equal(mine[0]["rgb"], theirs[0]["rgb"], f"robot {i} on {maps[i][-1]}")
                assert 0 <= mine[4]["position_label"] < 256 and mine[4]["position_label"] == theirs[4]["position_label"]
        for env in alone:
            env.close()
    for names in maps:
        assert names[0] == names[1] and names[2] == names[3] and names[1] != names[2], names
        assert all(int(name.split("-")[1]) >= 1000 for name in names), "training never draws a test map"
    assert len({names[0] for names in maps}) == 3, "each robot its own map"
    fleet.close()


def gymnasium_fleet(robots: int, first: int, map: str, **env_options) -> Fleet:
    """A toy backend: each robot the Gymnasium env of a shipped map made by ``gym.make``, stepped one after
    another; each call is noted in the file that ``TOY_BACKEND_LOG`` names (agents are other processes)."""
    with open(os.environ["TOY_BACKEND_LOG"], "a") as log:
        log.write(f"{os.getpid()} robots {first}..{first + robots - 1} on {map}\n")
    return SeparateRobots([gym.make(env_id(map), **env_options) for _ in range(robots)])


@pytest.fixture
def toy_backend(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    log = tmp_path / "backend.log"
    monkeypatch.setenv("TOY_BACKEND_LOG", str(log))
    register_backend("gymnasium", gymnasium_fleet)  # the one call
    yield log
    BACKENDS.unregister("gymnasium")


def test_a_backend_registered_with_one_call_trains_and_evaluates(toy_backend: Path, tmp_path: Path):
    config = TrainConfig(model="none", backend="gymnasium", frames=300, agents=2, robots_per_agent=2,
                         image_size=32, unroll=10, max_steps=40)  # fmt: skip
    assert "frame budget" in GA3C(config, tmp_path / "run").run()
    calls = toy_backend.read_text().splitlines()
    assert sorted(line.split(" ", 1)[1] for line in calls) == ["robots 0..1 on corridor", "robots 2..3 on corridor"]
    assert len({line.split()[0] for line in calls}) == 2 and str(os.getpid()) not in toy_backend.read_text()
    options = {"map": "corridor", "episodes": 3, "random_start": True, "max_steps": 40, "seed": 3}
    toy = evaluate_baseline("wall-follower", None, backend="gymnasium", **options)
    embedded = evaluate_baseline("wall-follower", None, **options)
    assert toy["per_episode"] == embedded["per_episode"], "the same episodes on either backend"
    with pytest.raises(
        ValueError, match="unknown simulator backend 'gazebo': choose one of embedded, ros, ros2, gymnasium"
    ):
        make_fleet("gazebo", 1, 0, "corridor")
    with pytest.raises(ValueError, match="unknown simulator backend 'gazebo'"):
        TrainConfig(backend="gazebo")
