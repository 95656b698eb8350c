"""Evaluation of a run's network, driven as a fleet: each episode's result is its own, however many run at once."""

import contextlib
import json
import os
import signal
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch
from procs import alive, descendants, wait_for

from navga3c.evaluation.evaluate import evaluate
from navga3c.evaluation.pictures import BACKGROUND, prediction_frame, tiled
from navga3c.evaluation.policies import StepView
from navga3c.experiments.generalization import generalization
from navga3c.experiments.studies import EVAL_PROCESSES, HeldOut, eval_processes, run_results
from navga3c.ga3c.checkpoint import FINAL_WEIGHTS, save_atomically
from navga3c.ga3c.config import TrainConfig
from navga3c.model.network import NavGA3CNet


@pytest.fixture
def run_dir(tmp_path: Path) -> Path:
    """A finished run as git keeps it: its config and final weights (an untrained d2p network)."""
    config = TrainConfig(model="d2p", image_size=32, max_steps=40)
    config.save(tmp_path / "config.yaml")
    torch.manual_seed(0)
    net = NavGA3CNet(config.image_size, config.image_size, aux=config.aux)
    save_atomically({"model": net.state_dict()}, tmp_path / FINAL_WEIGHTS)
    return tmp_path


def test_episodes_do_not_depend_on_how_many_are_driven_at_once(run_dir: Path):
    one = evaluate(run_dir, episodes=3, random_policy=True, random_start=True, seed=5, write=False, robots=1)
    two = evaluate(run_dir, episodes=3, random_policy=True, random_start=True, seed=5, write=False, robots=2)
    assert one["per_episode"] == two["per_episode"]
    assert len({(e["steps"], round(e["path_m"], 6)) for e in one["per_episode"]}) == 3, "three different episodes"
    alone = evaluate(run_dir, episodes=1, random_policy=True, random_start=True, seed=6, write=False)
    assert alone["per_episode"][0] == one["per_episode"][1], "episode i is the episode of seed + i"


def test_a_generated_set_is_driven_as_one_fleet_each_episode_on_its_own_map(run_dir: Path):
    from navga3c.sim.procedural import VALIDATION_SEEDS, GeneratorConfig, generate

    kwargs: dict = {"random_start": True, "seed": 5, "write": False, "map": "validation:rooms"}
    one = evaluate(run_dir, episodes=3, robots=1, **kwargs)["per_episode"]
    three = evaluate(run_dir, episodes=3, robots=3, **kwargs)["per_episode"]
    assert one == three and [e["map"] for e in one] == [f"procedural-rooms-{s}" for s in VALIDATION_SEEDS[:3]]
    third = generate(VALIDATION_SEEDS[2], GeneratorConfig(family="rooms"))
    alone = evaluate(run_dir, episodes=1, **{**kwargs, "map": third, "seed": 7})["per_episode"]
    assert alone == one[2:], "the third episode as if its map were the only one"


def test_network_evaluation_measures_heads_and_shows_the_first_episode(run_dir: Path):
    pictures: list[tuple[int, np.ndarray]] = []

    def show(view: StepView) -> None:
        pictures.append((view.step, prediction_frame(view, "d2p")))

    metrics = evaluate(run_dir, episodes=3, seed=1, robots=2, on_step=show)
    assert metrics == {**metrics, "episodes": 3, "model": "d2p", "policy": "sampled"}
    assert 0 <= metrics["d2_depth_accuracy"] <= 1 and 0 <= metrics["position_accuracy"] <= 1
    assert metrics["position_grid_distance"] >= 0 and "d1_depth_accuracy" not in metrics
    first = metrics["per_episode"][0]
    assert [s for s, _ in pictures] == list(range(first["steps"])), "one picture per step of episode 0"
    assert pictures[0][1].ndim == 3 and pictures[0][1].shape[2] == 3
    assert (run_dir / "eval.json").is_file()
    with pytest.raises(ValueError, match="episodes and robots must be at least 1"):
        evaluate(run_dir, episodes=0)


def test_generalization_table_over_held_out_maps_with_baselines(run_dir: Path, tmp_path: Path):
    held_out = HeldOut({"maze": 2, "procedural": 2}, max_steps=30)
    table = generalization([run_dir], tmp_path / "docs" / "generalization.md", held_out)
    results = json.loads((run_dir / "generalization.json").read_text())
    assert set(results) == {"maze", "procedural"} and results["procedural"]["episodes"] == 2
    assert f"| {run_dir.name} | procedural (2 test maps) |" in table
    assert "| baseline: wall-follower | maze |" in table and "| baseline: random | maze |" in table
    stamp = (run_dir / "generalization.json").stat().st_mtime_ns
    generalization([run_dir], tmp_path / "docs" / "generalization.md", held_out)
    assert (run_dir / "generalization.json").stat().st_mtime_ns == stamp, "evaluated once"
    greedy = generalization([run_dir], tmp_path / "docs" / "greedy.md", HeldOut(held_out.families, 30, greedy=True))
    assert (run_dir / "generalization-greedy.json").is_file() and f"| {run_dir.name} (greedy) | maze |" in greedy
    assert "the most likely action" in greedy and (run_dir / "generalization.json").stat().st_mtime_ns == stamp


def test_families_in_two_processes_give_what_one_process_gives(run_dir: Path, monkeypatch: pytest.MonkeyPatch):
    held_out = HeldOut({"maze": 1, "procedural:halls": 1}, max_steps=30)
    here = run_results(run_dir, replace(held_out, file="here.json"))
    monkeypatch.setenv(EVAL_PROCESSES, "2")  # the families in two spawned processes, as on a 2-core machine
    assert run_results(run_dir, replace(held_out, file="spread.json")) == here


EVALUATION_SCRIPT = """
import signal, sys
signal.signal(signal.SIGINT, signal.default_int_handler)  # as in a terminal (a background shell ignores it)
from pathlib import Path
from navga3c.envs.shield import ShieldSettings
from navga3c.experiments.studies import HeldOut, baseline_results
held_out = HeldOut(dict.fromkeys(["maze", "office", "procedural:halls", "procedural:rooms"], 10), 1000,
                   shield=ShieldSettings(3.0))  # minutes of work for each of two processes
baseline_results("random", Path(sys.argv[1]), held_out, spin_in_place=True)
"""


@pytest.mark.alone  # it promises to stop within seconds
@pytest.mark.parametrize("stop", [signal.SIGINT, signal.SIGKILL], ids=["ctrl-c", "killed"])
def test_a_stopped_evaluation_in_processes_stops_at_once_and_leaves_none_behind(tmp_path: Path, stop: int):
    env = {**os.environ, EVAL_PROCESSES: "2"}
    argv = [sys.executable, "-c", EVALUATION_SCRIPT, str(tmp_path)]
    driver = subprocess.Popen(argv, env=env, stderr=subprocess.PIPE, start_new_session=True)
    try:
        assert wait_for(lambda: len(alive(descendants(driver.pid))) >= 3, 90), "two processes (and the tracker)"
        time.sleep(5)  # both well into their episodes
        workers = alive(descendants(driver.pid))
        if stop == signal.SIGINT:
            os.killpg(driver.pid, stop)  # Ctrl-C in a terminal reaches the whole group
        else:
            driver.send_signal(stop)  # the evaluation alone, killed outright
        driver.wait(timeout=30)
        assert driver.returncode != 0
        assert stop != signal.SIGINT or b"KeyboardInterrupt" in driver.stderr.read(), "Ctrl-C is reported as such"
        assert wait_for(lambda: not alive(workers), 10), "no evaluation process is left to run the queued families"
        assert not (tmp_path / "baselines").exists(), "nothing written for an evaluation that did not finish"
    finally:  # whatever failed, nothing this test started keeps running
        with contextlib.suppress(ProcessLookupError):
            os.killpg(driver.pid, signal.SIGKILL)


def test_the_evaluation_process_count_is_checked(monkeypatch: pytest.MonkeyPatch):
    monkeypatch.setenv(EVAL_PROCESSES, "3")
    assert eval_processes() == 3
    for bad in ("0", "two", "-1"):
        monkeypatch.setenv(EVAL_PROCESSES, bad)
        with pytest.raises(ValueError, match=f"NAVGA3C_EVAL_PROCESSES='{bad}': give a whole number"):
            eval_processes()


def test_sampling_near_temperature_zero_is_greedy_and_zero_is_refused(run_dir: Path):
    kwargs: dict = {"episodes": 2, "seed": 3, "write": False, "random_start": True}
    greedy = evaluate(run_dir, greedy=True, **kwargs)
    cold = evaluate(run_dir, temperature=1e-6, **kwargs)
    assert cold["per_episode"] == greedy["per_episode"]
    assert cold["policy"] == "sampled at temperature 1e-06" and greedy["policy"] == "greedy"
    with pytest.raises(ValueError, match="temperature 0: must be above 0"):
        evaluate(run_dir, temperature=0.0, **kwargs)


def test_a_sheet_of_wide_maps_has_rows_as_tall_as_their_pictures():
    wide = np.full((80, 160, 3), 7, dtype=np.uint8)  # a 2:1 map, fitted to 320 x 160
    sheet = tiled([(f"episode {i}", wide) for i in range(5)], side=320, columns=4)
    assert sheet.shape[0] == 2 * (160 + 28) + 2 * 10 + 10, "two rows of 160-pixel pictures under their captions"
    second_row_top = 10 + 160 + 28 + 10 + 18
    assert (sheet[second_row_top, 10:330] == 7).all(), "the fifth picture starts right below the first row"
    assert (sheet[second_row_top, 340:660] == BACKGROUND).all(), "and nothing beside it"
