"""The task measures navigation: what scripted baselines earn, the metrics, and their recomputation from the
trajectories an evaluation writes."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import room_yaml

from navga3c.envs.metrics import EpisodeTrack, is_success, poisson_interval, summarize, track_of, wilson_interval
from navga3c.envs.mujoco_env import MujocoNavEnv
from navga3c.envs.signals import CoverageMemory, NoveltyMemory, RewardConfig
from navga3c.evaluation.evaluate import evaluate_baseline
from navga3c.evaluation.trajectories import read_trajectories, trajectories_path
from navga3c.experiments.exploits import exploit_rows
from navga3c.experiments.runs import compress_logs

STEPS = 600  # 12 m of driving: enough for the wall-follower to pass corners, short enough for a test


@pytest.fixture(scope="module")
def baselines(tmp_path_factory: pytest.TempPathFactory) -> dict[tuple[str, str], dict]:
    """Every baseline's metrics under both rewards, from the default start pose (the first, written out)."""
    root = tmp_path_factory.mktemp("baselines")
    return {
        (name, kind): evaluate_baseline(
            name, root / f"{name}-{kind}", episodes=2, max_steps=STEPS, reward=RewardConfig(kind=kind)
        )
        for name in ("random", "spin", "straight", "wall-follower")
        for kind in ("coverage", "path")
    }


def test_circling_pays_under_the_path_reward_but_not_under_coverage(baselines):
    spin, follower = baselines["spin", "coverage"], baselines["wall-follower", "coverage"]
    assert spin["collision_rate"] == 0 and follower["collision_rate"] == 0, "both drive the whole episode"
    assert spin["mean_reward"] <= 0.1 * follower["mean_reward"]
    old_spin, old_follower = baselines["spin", "path"], baselines["wall-follower", "path"]
    assert old_spin["mean_reward"] > 0.9 * old_follower["mean_reward"], "the path reward cannot tell them apart"
    assert spin["mean_path_m"] == pytest.approx(follower["mean_path_m"], rel=0.02), "the same path length"
    assert spin["mean_max_displacement_m"] < 0.5 < 5 < follower["mean_max_displacement_m"]
    assert spin["mean_coverage_cells"] <= 4 < 15 <= follower["mean_coverage_cells"]


def test_random_and_straight_crash_and_reach_little(baselines):
    for name in ("random", "straight"):
        metrics = baselines[name, "coverage"]
        assert metrics["collision_rate"] == 1 and metrics["success_rate"] == 0
        assert metrics["collisions_per_km"] > 100
    assert baselines["random", "coverage"]["mean_reward"] < 0.5 * baselines["wall-follower", "coverage"]["mean_reward"]


def test_the_coverage_reward_pays_no_lane_change_no_weaving_and_no_drifting_loops():
    """The scripted exploits on the corridor's west leg, against the cell rule they beat."""
    coverage, cells = exploit_rows(RewardConfig(), 150.0), exploit_rows(RewardConfig(kind="novelty"), 150.0)
    assert coverage["shuttle pass 2 / pass 1"] <= 0.25 < 0.9 <= cells["shuttle pass 2 / pass 1"], "a lane 0.3 m over"
    assert coverage["shuttle pass 3 / pass 1"] <= 0.05, "a third lane adds no floor"
    assert coverage["zig-zag / stretch"] <= 1.15 < 1.3 <= cells["zig-zag / stretch"], "weaving: no more than its floor"
    assert coverage["loop-drift / reference"] <= 0.05


def test_metrics_recomputed_from_the_trajectories_equal_the_written_ones(tmp_path: Path):
    out = tmp_path / "follower"
    written = evaluate_baseline("wall-follower", out, episodes=3, random_start=True, max_steps=300, robots=2)
    on_disk = json.loads((out / "eval.json").read_text())
    assert on_disk["per_episode"] == written["per_episode"] and on_disk["mean_reward"] == written["mean_reward"]
    poses = read_trajectories(trajectories_path(out / "eval.json"))
    assert len(poses) == 3
    recomputed = []
    for episode, trajectory in zip(on_disk["per_episode"], poses, strict=True):
        assert len(trajectory) == episode["steps"] + 1, "one pose per step and the start"
        xy = [(x, y) for x, y, _ in trajectory]
        track = track_of(xy, episode["collided"])
        assert track.metrics() == {k: episode[k] for k in track.metrics()}
        recomputed.append(track.metrics())
    again = summarize(recomputed, on_disk["max_steps"])
    assert again == {k: on_disk[k] for k in again}
    assert compress_logs(out) == [out / "eval-trajectories.csv.xz"], "as a run kept in git holds them"
    assert (
        read_trajectories(out / "eval-trajectories.csv.xz") == poses
        and not trajectories_path(out / "eval.json").exists()
    )


def test_procedural_evaluation_drives_each_episode_on_its_own_held_out_map():
    metrics = evaluate_baseline("wall-follower", None, map="procedural", episodes=3, random_start=True, max_steps=50)
    assert metrics["map"] == "procedural"
    assert [e["map"] for e in metrics["per_episode"]] == ["procedural-0", "procedural-1", "procedural-2"]
    with pytest.raises(ValueError, match="1000 test maps"):
        evaluate_baseline("spin", None, map="procedural", episodes=1001)


def test_episode_track_measures_displacement_coverage_and_success():
    track = EpisodeTrack(1.0, 1.0)
    for x in np.linspace(1.1, 5.0, 40):
        track.advance(float(x), 1.0)
    track.advance(1.0, 1.0)  # straight back to the start: the path grows, the largest displacement does not
    assert track.path_m == pytest.approx(8.0) and track.max_displacement_m == pytest.approx(4.0)
    assert track.coverage_cells == 9, "x from 1 to 5 m crosses columns 2..10 of 0.5 m"
    episode = track.metrics()
    assert not is_success(episode, max_steps=41) and is_success(episode, max_steps=41, min_cells=8)
    assert not is_success({**episode, "collided": True}, max_steps=41, min_cells=8)
    assert not is_success(episode, max_steps=100, min_cells=8), "ended before the step limit"
    summary = summarize([episode, {**episode, "collided": True}], max_steps=41, min_cells=8)
    assert summary["collisions_per_km"] == pytest.approx(1 / 0.016) and summary["success_rate"] == 0.5


def test_a_cell_is_new_ground_for_a_while_after_its_first_entry_or_again_after_its_memory():
    once = NoveltyMemory(cell=0.5, fresh=2, memory=0)
    once.reset(0.1, 0.1)  # the start cell is new ground for its first steps too
    visits = [once.visit(x, 0.1) for x in (0.2, 0.3, 0.6, 0.7, 0.8, 0.2, 0.7)]
    assert visits == [1, 0, 1, 1, 0, 0, 0]
    forgetting = NoveltyMemory(cell=0.5, fresh=1, memory=2)
    forgetting.reset(0.1, 0.1)
    assert [forgetting.visit(x, 0.1) for x in (0.6, 0.6, 0.6, 0.1, 0.6)] == [1, 0, 0, 1, 0]


def test_coverage_pays_new_floor_in_full_in_the_open_and_by_its_width_in_a_corridor():
    open_floor = np.ones((50, 50), bool)
    memory = CoverageMemory(radius=0.75, resolution=0.025)
    memory.reset(5.0, 5.0, open_floor, 0.4)
    shares = [memory.visit(5.0 + 0.02 * k, 5.0) for k in range(1, 101)]
    assert np.allclose(shares, 1.0), "every step into the open is all new ground"
    assert sum(memory.visit(5.0 + 0.02 * k, 5.0) for k in range(99, -1, -1)) == 0, "driving back pays nothing"
    corridor = np.zeros((50, 50), bool)
    corridor[20:23, :] = True  # rows 20-22: a 1.2 m corridor along x, y from 10.8 to 12.0 m
    memory.reset(2.0, 11.4, corridor, 0.4)
    shares = [memory.visit(2.0 + 0.02 * k, 11.4) for k in range(1, 101)]
    assert np.mean(shares) == pytest.approx(1.2 / 1.5, rel=0.02), "the corridor's width over the disc's"
    memory.visit(3.0, 11.4)
    assert [memory.visit(3.0, 11.4 + d) for d in (0.1, 0.2, 0.0)] == [0, 0, 0], "another lane, into the wall: nothing"


def test_floor_left_longer_than_the_memory_is_new_again():
    open_floor = np.ones((50, 50), bool)
    xs = [5.0 + 0.02 * k for k in range(1, 101)]
    back = {}
    for steps in (0, 150):
        memory = CoverageMemory(radius=0.75, resolution=0.025, memory=steps)
        memory.reset(5.0, 5.0, open_floor, 0.4)
        assert sum(memory.visit(x, 5.0) for x in xs) == pytest.approx(100)
        assert sum(memory.visit(xs[-1], 5.0) for _ in range(300)) == 0, "standing still sweeps nothing"
        back[steps] = [memory.visit(x, 5.0) for x in xs[-2::-1]]
    assert sum(back[0]) == 0, "without a memory, covered floor is never new again"
    assert np.allclose(back[150], 1.0), "floor left over 150 steps ago is all new again"


def test_coverage_reward_in_the_environment(room_map: Path):
    env = MujocoNavEnv(room_map, image_size=16, max_steps=400)
    env.reset(seed=0, options={"pose": (6.1, 6.1, 0.0)})
    straight = [env.step(10)[1] for _ in range(60)]  # 1.2 m east through an open room: new ground all along
    assert min(straight[5:]) > 0.09 and sum(straight) == pytest.approx(60 * RewardConfig().progress_weight, rel=0.05)
    spinning = [env.step(0)[1] for _ in range(200)]  # circling on the spot: the first loop's new ground, then nothing
    assert sum(spinning[-140:]) == 0 and sum(spinning[:60]) <= 0.5 * sum(straight)
    env.close()


def test_success_and_coverage_mean_the_same_ground_on_maps_of_any_size(tmp_path: Path):
    """The same 6 m drive covers the same cells and succeeds alike in a 12 m and a 24 m room."""
    results = []
    for cells in (30, 60):
        path = tmp_path / f"room-{cells}.yaml"
        path.write_text(room_yaml(cells, cells))
        env = MujocoNavEnv(path, image_size=16, max_steps=300)
        env.reset(seed=0, options={"pose": (2.0, 2.0, 0.0)})
        for _ in range(300):
            *_, info = env.step(10)
        env.close()
        episode = {k: info[k] for k in ("coverage_cells", "path_m")} | {"collided": False, "steps": 300}
        results.append((episode["coverage_cells"], is_success(episode, 300), is_success(episode, 300, min_cells=12)))
    assert results[0] == results[1] == (12, False, True), "about 6 m east from x = 2: columns 4..15 of 0.5 m"


def test_unknown_baseline_or_map_names_what_is_allowed(tmp_path: Path):
    def run(*args: str) -> subprocess.CompletedProcess:
        return subprocess.run([sys.executable, "-m", "navga3c", "eval", *args], capture_output=True, text=True)

    bad = run("--baseline", "circle", "--out", str(tmp_path))
    assert bad.returncode != 0 and "random, spin, straight, wall-follower" in bad.stderr
    bad = run("--baseline", "spin", "--map", "atlantis", "--out", str(tmp_path))
    assert bad.returncode != 0 and "corridor, maze, office" in bad.stderr
    neither = run()
    assert neither.returncode == 2 and "--baseline" in neither.stderr


def test_rates_and_collisions_per_km_come_with_their_95_percent_intervals():
    assert wilson_interval(5, 10) == pytest.approx((0.2366, 0.7634), abs=1e-4)
    assert wilson_interval(0, 10) == pytest.approx((0.0, 0.2775), abs=1e-4)
    assert wilson_interval(50, 50)[1] == pytest.approx(1.0) and wilson_interval(50, 50)[0] == pytest.approx(
        0.9287, abs=1e-4
    )
    known = [
        (0, (0.0, 3.689)),
        (1, (0.0253, 5.572)),
        (10, (4.795, 18.39)),
        (100, (81.36, 121.6)),
        (1000, (939.0, 1064.0)),
    ]
    for count, exact in known:
        low, high = poisson_interval(count)
        assert low == pytest.approx(exact[0], rel=1e-3, abs=1e-9) and high == pytest.approx(exact[1], rel=1e-3)
    episode = {"path_m": 250.0, "max_displacement_m": 9.0, "coverage_cells": 30, "collided": False, "steps": 100}
    summary = summarize([episode] * 3 + [{**episode, "collided": True}], max_steps=100)
    assert summary["collision_free_rate"] == 0.75 and summary["collisions_per_km"] == 1.0
    assert summary["collisions_per_km_ci95"] == pytest.approx([poisson_interval(1)[0], poisson_interval(1)[1]])
    assert summary["success_rate_ci95"] == pytest.approx(list(wilson_interval(3, 4)))
