"""The GA3C system for real: agent processes, predictor and trainer threads, checkpoints, faults."""

import contextlib
import multiprocessing as mp
import os
import re
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from multiprocessing.context import SpawnContext
from pathlib import Path

import numpy as np
import pytest
import torch
from procs import alive, descendants, own_descendants, wait_for

from navga3c.bench.train_bench import synthetic_rollout, training_run
from navga3c.ga3c.checkpoint import Checkpoints, load_checkpoint
from navga3c.ga3c.config import TrainConfig
from navga3c.ga3c.launch import AgentRuntime, SharedStopFlag
from navga3c.ga3c.pipes import PipeServerTransport
from navga3c.ga3c.server import GA3C, CountAdjuster, Counts, TrainingError
from navga3c.ga3c.stats import Stats
from navga3c.ga3c.workers import NonFiniteLoss, SharedModel, Trainer, collate

SMALL = {
    "image_size": 32,
    "agents": 2,
    "robots_per_agent": 2,
    "predictors": 1,
    "trainers": 1,
    "log_every": 1.0,
    "unroll": 10,
}


def test_trains_checkpoints_resumes_and_leaves_no_process(tmp_path: Path):
    run = tmp_path / "run"
    config = TrainConfig(model="d1d2p", frames=600, spin_in_place=True, **SMALL)
    before = own_descendants()
    reason = GA3C(config, run).run()
    assert "frame budget" in reason
    assert (run / "config.yaml").is_file() and TrainConfig.load(run / "config.yaml") == config
    rows = (run / "episodes.csv").read_text().splitlines()
    header = "episode,frames,seconds,robot,reward,path_m,max_displacement_m,coverage_cells,collided,steps,success,spl"
    assert rows[0] == header
    assert len(rows) > 1
    assert any((run / "tensorboard").iterdir())
    first = load_checkpoint(Checkpoints(run / "checkpoints", 3).latest())
    assert first["frames"] >= 600 and first["updates"] > 0
    assert first["model"]["policy.weight"].shape[0] == 23, "the 21 turns and the two spins in place"
    assert own_descendants() <= before, "agents are gone"

    resumed = GA3C(TrainConfig(**{**config.model_dump(), "frames": 1200}), run, resume=True)
    assert resumed.stats.frames == first["frames"] and resumed.shared.version == first["updates"]
    torch.testing.assert_close(resumed.shared.net.state_dict()["policy.weight"], first["model"]["policy.weight"])
    resumed.run()
    second = load_checkpoint(Checkpoints(run / "checkpoints", 3).latest())
    assert second["frames"] >= 1200 and second["updates"] > first["updates"]
    assert second["next_agent_key"] >= first["next_agent_key"] + 2, "resumed agents get fresh seeds"
    assert own_descendants() <= before


@contextlib.contextmanager
def training_in_background(run_dir: Path) -> Iterator[GA3C]:
    """A GA3C run of up to a minute in a thread, stopped when the block ends."""
    ga3c = GA3C(TrainConfig(model="none", frames=10**9, time_limit=60, **SMALL), run_dir)
    thread = threading.Thread(target=ga3c.run)
    thread.start()
    try:
        assert wait_for(lambda: ga3c.stats.updates >= 1, 40), "training started"
        yield ga3c
    finally:
        ga3c.request_stop()
        thread.join(timeout=30)
    assert not thread.is_alive()


def _read_until_stopped(stop: SharedStopFlag, ready: SharedStopFlag) -> None:
    ready.set()
    while not stop.is_set():
        pass


def _stop_of_a_reader_killed_while_reading(ctx: SpawnContext) -> SharedStopFlag:
    stop, ready = SharedStopFlag(ctx), SharedStopFlag(ctx)
    reader = ctx.Process(target=_read_until_stopped, args=(stop, ready), daemon=True)
    reader.start()
    assert wait_for(ready.is_set, 30), "the reader started"
    time.sleep(0.05)
    os.kill(reader.pid, signal.SIGKILL)
    reader.join()
    return stop


def _look_then_set(stop: SharedStopFlag) -> None:
    if not stop.is_set():
        stop.set()


def test_an_agent_killed_while_it_reads_its_stop_flag_leaves_nothing_for_the_server_to_wait_on():
    """A multiprocessing Event read in this loop and SIGKILLed left its lock held 4 times in 5: set() hung."""
    ctx = mp.get_context("spawn")
    for _ in range(3):
        stop = _stop_of_a_reader_killed_while_reading(ctx)
        server = threading.Thread(target=_look_then_set, args=(stop,), daemon=True)
        server.start()
        server.join(timeout=2.0)
        assert not server.is_alive() and stop.is_set()


@pytest.mark.alone
def test_a_killed_agent_is_replaced_and_training_goes_on(tmp_path: Path):
    with training_in_background(tmp_path / "run") as ga3c:
        victim = ga3c.agents[0].process.pid
        os.kill(victim, signal.SIGKILL)
        assert wait_for(lambda: ga3c.agent_restarts == 1, 10)
        assert victim not in {a.process.pid for a in ga3c.agents} and len(ga3c.agents) == 2
        frames = ga3c.stats.frames
        assert wait_for(lambda: ga3c.stats.frames > frames + 100, 30), "training goes on"
    assert not alive({victim})


@pytest.mark.alone
def test_sigterm_stops_within_seconds_with_a_final_checkpoint_and_no_orphans(tmp_path: Path):
    run = tmp_path / "run"
    command = [sys.executable, "-m", "navga3c", "train", "--model", "d2", "--frames", "100000000",
               "--image-size", "32", "--agents", "2", "--run-dir", str(run), "--set", "log_every=1"]  # fmt: skip
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        assert wait_for(lambda: (run / "episodes.csv").is_file() and len(descendants(process.pid)) >= 2, 60)
        assert wait_for(lambda: len((run / "episodes.csv").read_text().splitlines()) > 2, 60)
        family = descendants(process.pid)
        started = time.monotonic()
        process.send_signal(signal.SIGTERM)
        output, _ = process.communicate(timeout=20)
        assert time.monotonic() - started < 10
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 0, output
    assert "stopped by SIGTERM" in output
    progress = [line for line in output.splitlines() if line.startswith("frames ")]
    assert progress and re.search(r"\| \d+% ETA (\d\d:\d\d:\d\d|\?) \| \d+ fps", progress[-1]), progress[-1:]
    assert "cells" in progress[-1] and "disp" in progress[-1], "the navigation metrics are on the progress line"
    assert load_checkpoint(Checkpoints(run / "checkpoints", 3).latest())["frames"] > 0
    assert wait_for(lambda: not alive(family), 5), "no process outlives the run"


def test_nan_loss_stops_with_a_clear_message_and_keeps_the_weights(tmp_path: Path):
    config = TrainConfig(model="d2p", **SMALL)
    shared = SharedModel(config, torch.device("cpu"))
    trainer = Trainer("trainer-0", shared, PipeServerTransport(), config, Stats(), on_error=lambda *a: None)
    rollout = _rollout(config, length=5)
    rollout.rewards[2] = np.nan
    before = {k: v.clone() for k, v in shared.net.state_dict().items()}
    with pytest.raises(NonFiniteLoss, match="loss is nan"):
        trainer.train(collate([rollout], shared.device))
    for key, value in shared.net.state_dict().items():
        torch.testing.assert_close(value, before[key])
    assert shared.version == 0

    # In a whole run: an absurd learning rate makes the loss non-finite; the run stops with the reason.
    run = tmp_path / "run"
    bad = TrainConfig(model="d2p", frames=10**9, time_limit=120, lr=1e12, rmsprop_eps=1e-30, **SMALL)
    with pytest.raises(TrainingError, match=r"(trainer|predictor)-0 failed: NonFiniteLoss"):
        GA3C(bad, run).run()
    assert not Checkpoints(run / "checkpoints", 3).paths(), "no checkpoint of broken weights"


def test_a_bad_map_is_one_clear_error_before_anything_starts(tmp_path: Path):
    bad = tmp_path / "bad.yaml"
    grid = "grid: |\n  WWWW\n  W>QW\n  WWWW\n"
    bad.write_text("name: bad\ncell_size: 0.4\nwall_height: 1\nlegend:\n  W: [1, 1, 1]\n" + grid)
    command = [sys.executable, "-m", "navga3c", "train", "--map", str(bad), "--run-dir", str(tmp_path / "run")]
    before = own_descendants()
    result = subprocess.run(command, capture_output=True, text=True, timeout=60)
    assert result.returncode != 0 and own_descendants() <= before
    output = (result.stdout + result.stderr).strip().splitlines()
    assert len(output) <= 5 and f"{bad}: line 8: column 2: character 'Q' is not in the legend" in output[-1]
    assert not (tmp_path / "run").exists(), "nothing written"


def _rollout(config: TrainConfig, length: int):
    rollout = synthetic_rollout(config.image_size, length, np.random.default_rng(0))
    rollout.rewards[:] = 1.0
    return rollout


def test_dynamic_adjustment_keeps_changes_that_help_and_undoes_the_others():
    def steps(a: Counts, b: Counts) -> int:
        return sum(abs(x - y) for x, y in zip(vars(a).values(), vars(b).values(), strict=True))

    adjuster = CountAdjuster(seed=0)
    start = Counts(3, 2, 2)
    first = adjuster.next_counts(400.0, start)
    assert steps(first, start) == 1
    better = adjuster.next_counts(500.0, first)  # the change helped: keep it and try another from there
    assert steps(better, first) <= 1
    worse = adjuster.next_counts(100.0, better)  # this one hurt: go back to `first`, then try one step from it
    assert steps(worse, first) <= 1


def test_counts_change_while_training(tmp_path: Path):
    with training_in_background(tmp_path / "run") as ga3c:
        old = [a.process.pid for a in ga3c.agents]
        ga3c.set_counts(Counts(3, 2, 2))
        assert ga3c.counts == Counts(3, 2, 2) and all(t.is_alive() for t in ga3c.predictors + ga3c.trainers)
        ga3c.set_counts(Counts(1, 1, 1))
        assert ga3c.counts == Counts(1, 1, 1) and not alive(set(old[1:]))
        updates = ga3c.stats.updates
        assert wait_for(lambda: ga3c.stats.updates > updates, 30), "training goes on with one of each"


def test_the_training_benchmark_splits_the_servers_cpu_into_its_threads():
    result = training_run(TrainConfig(model="d2", **SMALL), seconds=4.0, warmup=4.0)
    assert result["train_fps"] > 0
    parts = result["predictor_cpu_ms_per_frame"], result["trainer_cpu_ms_per_frame"]
    assert all(part > 0 for part in parts), result
    assert sum(parts) <= result["server_cpu_ms_per_frame"], "the threads are part of the server process"


class _SilentLauncher:
    """Agents that are real processes but never send anything: a run that can only stall."""

    def __init__(self) -> None:
        import multiprocessing as mp

        from navga3c.ga3c.launch import ProcessHandle

        self.ctx, self.handle = mp.get_context("spawn"), ProcessHandle

    def start(self, spec, link):
        stop = self.ctx.Event()
        process = self.ctx.Process(target=time.sleep, args=(600,), daemon=True)
        process.start()
        return self.handle(spec.key, process, stop)


@pytest.mark.alone
def test_a_run_that_trains_nothing_ends_with_the_watchdog_message_and_a_checkpoint(tmp_path: Path):
    from navga3c.ga3c.server import Stalled

    config = TrainConfig(model="none", frames=10**9, stall_seconds=3, **SMALL)
    before = own_descendants()
    began = time.monotonic()
    with pytest.raises(Stalled, match=r"no frame trained for 3 s .*0 predictions and 0 rollouts.*2 of 2 agents alive"):
        GA3C(config, tmp_path / "run", agents=AgentRuntime(PipeServerTransport(), _SilentLauncher())).run()
    assert time.monotonic() - began < 3 + 10, "within the watchdog's time and the agents' stop"
    assert Checkpoints(tmp_path / "run" / "checkpoints", 3).latest() is not None, "the run ends with a checkpoint"
    assert wait_for(lambda: not alive(own_descendants() - before), 10), "its agents are gone"
