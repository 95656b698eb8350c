"""``navga3c bench train``: how close training runs to this machine's limit.

In one run it measures (a) the environment alone, one process per core, each driving a fleet of
``robots_per_agent`` robots as a training agent does; (b) the network alone:
prediction ms per frame at the batch sizes the predictors see and training ms per frame at the
trainers' batch; (c) the bound ``frames/s ≤ cores / (env ms + prediction ms + training ms)``; (d) full
NavGA3C training for a fixed time at the given counts and at each extra set of counts to try, with the
CPU time per frame of its agents, predictor threads and trainer threads in the run, to set beside what
(a) and (b) measured alone.

``compare`` benchmarks another commit of the project first, in the same sitting: a git worktree of it,
its own ``navga3c bench train`` at its default counts run with this interpreter, so that a speed-up is a
ratio of two numbers measured minutes apart on the same machine.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any, cast

import numpy as np
import torch

from navga3c.bench.env_bench import parallel_fleet_steps_per_second
from navga3c.ga3c.config import TrainConfig
from navga3c.ga3c.launch import make_transport
from navga3c.ga3c.link import Rollout, State
from navga3c.ga3c.pipes import PipeServerTransport
from navga3c.ga3c.server import GA3C
from navga3c.ga3c.stats import Stats
from navga3c.ga3c.workers import SharedModel, Trainer, collate
from navga3c.model import LSTM1_SIZE, LSTM2_SIZE
from navga3c.model.aux_tasks import AUX_TASKS
from navga3c.model.network import NavGA3CNet

CLOCK_TICKS = os.sysconf("SC_CLK_TCK")
COUNT_FIELDS = ("agents", "predictors", "trainers", "robots_per_agent")


def prediction_ms_per_frame(net: NavGA3CNet, size: int, batch: int, repeats: int = 200) -> float:
    x = [
        torch.randint(0, 256, (1, batch, size, size, 3), dtype=torch.uint8),
        torch.zeros(1, batch, 1),
        torch.zeros(1, batch, 2),
        torch.zeros(1, batch, net.num_actions),
        torch.zeros(1, batch, 0),  # the wander task's goal input: none
    ]
    state = net.initial_state(batch)
    with torch.inference_mode():
        for _ in range(10):
            net(*x, state, with_aux=False)
        start = time.perf_counter()
        for _ in range(repeats):
            net(*x, state, with_aux=False)
    return (time.perf_counter() - start) / repeats / batch * 1e3


def synthetic_rollout(size: int, t: int, rng: np.random.Generator) -> Rollout:
    """A rollout of ``t`` steps of random images, actions and labels, for timing and tests."""
    return Rollout(
        rgb=rng.integers(0, 256, (t, size, size, 3), dtype=np.uint8),
        prev_reward=np.zeros((t, 1), np.float32),
        velocity=np.zeros((t, 2), np.float32),
        prev_action=np.eye(21, dtype=np.float32)[rng.integers(0, 21, t)],
        goal=np.zeros((t, 0), np.float32),
        actions=rng.integers(0, 21, t),
        rewards=rng.random(t).astype(np.float32),
        labels={task.name: rng.integers(0, task.classes, (t, task.cells)) for task in AUX_TASKS.values()},
        versions=np.zeros(t, np.int64),
        behaviour_probs=np.full(t, 1 / 21, np.float32),
        initial_state=cast(
            State, tuple(np.zeros(n, np.float32) for n in (LSTM1_SIZE, LSTM1_SIZE, LSTM2_SIZE, LSTM2_SIZE))
        ),
        bootstrap=0.0,
    )


def training_ms_per_frame(config: TrainConfig, repeats: int = 20) -> tuple[float, int]:
    """Collate + forward + backward + step over full rollouts at the trainers' batch; (ms/frame, frames)."""
    shared = SharedModel(config, torch.device(config.device))
    trainer = Trainer("bench", shared, PipeServerTransport(), config, Stats(), lambda *a: None)
    rng = np.random.default_rng(0)
    count = math.ceil(config.train_batch / config.unroll)
    rollouts = [synthetic_rollout(config.image_size, config.unroll, rng) for _ in range(count)]
    frames = sum(len(r) for r in rollouts)
    for _ in range(3):
        trainer.train(collate(rollouts, shared.device))
    start = time.perf_counter()
    for _ in range(repeats):
        trainer.train(collate(rollouts, shared.device))
    return (time.perf_counter() - start) / repeats / frames * 1e3, frames


def cpu_seconds(stat_files: list[Path]) -> float:
    """User + system CPU seconds of the processes or threads whose ``/proc`` stat files these are (0 when gone)."""
    total = 0.0
    for stat_file in stat_files:
        try:
            fields = stat_file.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        total += (int(fields[11]) + int(fields[12])) / CLOCK_TICKS  # utime + stime
    return total


def process_stat_files(pids: list[int]) -> list[Path]:
    return [Path(f"/proc/{pid}/stat") for pid in pids]


def thread_stat_files(workers: Sequence[threading.Thread]) -> list[Path]:
    """The stat files of threads of this process."""
    return [Path(f"/proc/{os.getpid()}/task/{worker.native_id}/stat") for worker in workers]


def training_run(config: TrainConfig, seconds: float, warmup: float, transport: str = "processes") -> dict[str, float]:
    """Train for ``warmup + seconds``; frames/s, CPU cores busy and policy lag over the last ``seconds``
    (the CPU time of agents on this machine only), and the server's CPU time per frame split into its
    predictor threads, its trainer threads and the rest (the link's reader, the run loop). ``transport``: the
    registered agent transport the agents run on."""
    with tempfile.TemporaryDirectory() as folder:
        budget = {"time_limit": warmup + seconds + 30, "frames": 10**12}
        run = config.model_copy(update=budget)
        ga3c = GA3C(run, Path(folder), agents=make_transport(transport, run))
        thread = threading.Thread(target=ga3c.run)
        thread.start()
        time.sleep(warmup)
        agents = [a.pid for a in ga3c.agents]  # type: ignore[attr-defined]
        measured = {
            "server": process_stat_files([os.getpid()]),
            "agents": process_stat_files(agents),
            "predictors": thread_stat_files(ga3c.predictors),
            "trainers": thread_stat_files(ga3c.trainers),
        }
        frames0, t0 = ga3c.stats.frames, time.monotonic()
        cpu0 = {part: cpu_seconds(files) for part, files in measured.items()}
        time.sleep(seconds)
        frames1, t1 = ga3c.stats.frames, time.monotonic()
        cpu = {part: cpu_seconds(files) - cpu0[part] for part, files in measured.items()}
        server_rss, agent_peaks = rss_mb(os.getpid()), [peak_rss_mb(pid) for pid in agents]
        lag = ga3c.stats.summary().get("policy_lag", float("nan"))
        ga3c.request_stop()
        thread.join(timeout=60)
    ms_per_frame = 1e3 / max(frames1 - frames0, 1)
    return {
        "train_fps": (frames1 - frames0) / (t1 - t0),
        "cpu_cores_busy": (cpu["server"] + cpu["agents"]) / (t1 - t0),
        "agent_cpu_ms_per_frame": cpu["agents"] * ms_per_frame,
        "server_cpu_ms_per_frame": cpu["server"] * ms_per_frame,
        "predictor_cpu_ms_per_frame": cpu["predictors"] * ms_per_frame,
        "trainer_cpu_ms_per_frame": cpu["trainers"] * ms_per_frame,
        "policy_lag": lag,
        "server_rss_mb": server_rss,
        "agent_peak_rss_mb": max(agent_peaks, default=float("nan")),
    }


def status_mb(pid: int, field: str) -> float:
    """A memory line of ``/proc/PID/status`` (``VmRSS``, ``VmHWM``: the peak) in MB; NaN if it is gone."""
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith(field + ":"):
                return int(line.split()[1]) / 1024
    except OSError:
        pass
    return float("nan")


def rss_mb(pid: int) -> float:
    return status_mb(pid, "VmRSS")


def peak_rss_mb(pid: int) -> float:
    return status_mb(pid, "VmHWM")


def bench_train(
    config: TrainConfig, seconds: float = 60.0, warmup: float = 20.0, extra_configs: list[TrainConfig] | None = None
) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """The measurements (a)–(d) of the module docstring; ``extra_configs`` are further counts to run."""
    torch.set_num_threads(config.torch_threads)
    cores = os.cpu_count() or 1
    size = config.image_size
    # The environment as training runs it: one process per core, each with a fleet of robots_per_agent.
    env_fps = parallel_fleet_steps_per_second(config.map, size, config.robots_per_agent, cores, seconds=10)
    env_ms = cores / env_fps * 1e3  # per step of one core
    net = NavGA3CNet(size, size, aux=config.aux)
    robots = config.robots_per_agent
    batches = sorted({robots, robots * max(1, config.agents // 2), robots * config.agents})
    predict = {b: prediction_ms_per_frame(net, size, b) for b in batches}
    predict_ms = min(predict.values())
    train_ms, train_frames = training_ms_per_frame(config)
    bound_fps = cores / (env_ms + predict_ms + train_ms) * 1e3
    rows: list[dict[str, Any]] = []
    for run_config in [config, *(extra_configs or [])]:
        result = training_run(run_config, seconds, warmup)
        rows.append(
            {k: getattr(run_config, k) for k in COUNT_FIELDS}
            | {k: float(v) for k, v in result.items()}
            | {"ratio_to_bound": result["train_fps"] / bound_fps}
        )
    best = max(rows, key=lambda r: r["train_fps"])
    summary = {
        "model": config.model,
        "image_size": size,
        "cores": cores,
        "env_fps": env_fps,
        "env_ms_per_step": env_ms,
        "predict_ms_per_frame": {str(b): v for b, v in predict.items()},
        "train_ms_per_frame": train_ms,
        "train_batch_frames": train_frames,
        "bound_fps": bound_fps,
        "train_fps": rows[0]["train_fps"],
        "ratio_to_bound": rows[0]["ratio_to_bound"],
        "cpu_cores_busy": rows[0]["cpu_cores_busy"],
        "policy_lag_mean": rows[0]["policy_lag"],
        "server_rss_mb": rows[0]["server_rss_mb"],
        "agent_peak_rss_mb": rows[0]["agent_peak_rss_mb"],
        "best_counts": {k: best[k] for k in COUNT_FIELDS},
        "best_train_fps": best["train_fps"],
    }
    return rows, summary


def other_commit(rev: str, seconds: float, warmup: float) -> dict[str, Any]:
    """``navga3c bench train`` (default counts) of commit ``rev`` of this repository: its JSON summary."""
    repo = Path(__file__).resolve().parents[2]
    found = subprocess.run(["git", "-C", str(repo), "rev-parse", "--verify", f"{rev}^{{commit}}"],
                           capture_output=True, text=True)  # fmt: skip
    if found.returncode != 0:
        raise ValueError(f"--compare {rev}: not a commit of the repository at {repo}")
    commit = found.stdout.strip()
    with tempfile.TemporaryDirectory(prefix="navga3c-compare-") as folder:
        tree, out = Path(folder) / "tree", Path(folder) / "bench.json"
        subprocess.run(["git", "-C", str(repo), "worktree", "add", "--detach", str(tree), commit],
                       check=True, capture_output=True)  # fmt: skip
        try:
            command = [sys.executable, "-m", "navga3c", "bench", "train", "--seconds", str(seconds),
                       "--warmup", str(warmup), "--json", str(out)]  # fmt: skip
            subprocess.run(command, cwd=tree, env={**os.environ, "PYTHONPATH": str(tree)}, check=True)
            summary = json.loads(out.read_text())["summary"]
        finally:
            subprocess.run(["git", "-C", str(repo), "worktree", "remove", "--force", str(tree)], capture_output=True)
    return {"commit": commit, **summary}


def main(json_path: Path | None, config: TrainConfig, compare: str | None = None, **kwargs: Any) -> None:
    from navga3c.bench.report import report

    other = None if compare is None else other_commit(compare, kwargs["seconds"], kwargs["warmup"])
    rows, summary = bench_train(config, **kwargs)
    if other is not None:
        summary["compare"] = {k: other[k] for k in ("commit", "train_fps", "bound_fps", "ratio_to_bound")}
        summary["speedup"] = summary["train_fps"] / other["train_fps"]
    report("navga3c bench train", rows, summary, json_path)
