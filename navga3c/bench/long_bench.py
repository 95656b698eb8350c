"""``navga3c bench train --minutes N``: one long training run at the given settings, measured minute by
minute, to see whether (and where) the cost of a frame changes as the policy learns.

Each minute: frames, predictions and updates per second; CPU milliseconds per trained frame of the agent
processes, the predictor threads, the trainer threads and the rest of the server; episodes that ended and
their mean length; the server's and agents' memory; the CPU time the hypervisor gave to others (steal).
The trainer's work per frame is fixed by construction (one network, one batch size), so its CPU time per
frame moving with frames/s says the machine's speed moved, not the run's work. At the minutes given,
``py-spy`` samples the server (thread by thread) and the first agent for a while, and the functions that
hold most samples are listed.
The summary sets the first quarter of the run beside the last.
"""

from __future__ import annotations

import csv
import os
import shutil
import subprocess
import sys
import threading
import time
from collections import Counter
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from navga3c.bench.train_bench import (
    CLOCK_TICKS,
    cpu_seconds,
    peak_rss_mb,
    process_stat_files,
    rss_mb,
    thread_stat_files,
)
from navga3c.ga3c.config import TrainConfig
from navga3c.ga3c.server import GA3C

PROFILE_RATE = 50  # py-spy samples per second


def _steal_seconds() -> float:
    """CPU time this machine's hypervisor gave to others, all cores (``steal`` of ``/proc/stat``)."""
    fields = Path("/proc/stat").read_text().splitlines()[0].split()
    return int(fields[8]) / CLOCK_TICKS if len(fields) > 8 else float("nan")


def _snapshot(ga3c: GA3C) -> dict[str, Any]:
    agents = [a.pid for a in ga3c.agents]  # type: ignore[attr-defined]
    stats = ga3c.stats
    return {
        "t": time.monotonic(),
        "frames": stats.frames,
        "predictions": stats.predictions,
        "updates": stats.updates,
        "agents": agents,
        "agent_cpu": cpu_seconds(process_stat_files(agents)),
        "server_cpu": cpu_seconds(process_stat_files([os.getpid()])),
        "predictor_cpu": cpu_seconds(thread_stat_files(ga3c.predictors)),
        "trainer_cpu": cpu_seconds(thread_stat_files(ga3c.trainers)),
        "lag": stats.summary().get("policy_lag", float("nan")),
        "steal": _steal_seconds(),
    }


def _minute_row(minute: int, before: dict[str, Any], after: dict[str, Any]) -> dict[str, Any]:
    seconds = after["t"] - before["t"]
    frames = max(after["frames"] - before["frames"], 1)
    per_frame = 1e3 / frames
    same_agents = before["agents"] == after["agents"]  # a replaced agent's CPU time is not comparable
    agent_cpu = after["agent_cpu"] - before["agent_cpu"] if same_agents else float("nan")
    predictors, trainers = (
        after["predictor_cpu"] - before["predictor_cpu"],
        after["trainer_cpu"] - before["trainer_cpu"],
    )
    return {
        "minute": minute,
        "fps": (after["frames"] - before["frames"]) / seconds,
        "pred_per_s": (after["predictions"] - before["predictions"]) / seconds,
        "train_per_s": (after["updates"] - before["updates"]) / seconds,
        "agent_ms": agent_cpu * per_frame,
        "predictor_ms": predictors * per_frame,
        "trainer_ms": trainers * per_frame,
        "server_other_ms": (after["server_cpu"] - before["server_cpu"] - predictors - trainers) * per_frame,
        "lag": after["lag"],
        "steal_s": after["steal"] - before["steal"],
        "server_rss_mb": rss_mb(os.getpid()),
        "agent_rss_mb": float(sum(rss_mb(pid) for pid in after["agents"])),
    }


def _profile(pid: int, seconds: float, out: Path, threads: bool) -> subprocess.Popen[bytes] | None:
    """Start ``py-spy record`` on ``pid`` into ``out`` (collapsed stacks); None where py-spy is missing."""
    beside = Path(sys.executable).parent / "py-spy"  # installed with the dev extras, beside this interpreter
    spy = str(beside) if beside.is_file() else shutil.which("py-spy")
    if spy is None:
        return None
    command = [spy, "record", "--pid", str(pid), "--duration", str(int(seconds)), "--rate", str(PROFILE_RATE),
               "--format", "raw", "--nonblocking", "--output", str(out)]  # fmt: skip
    if threads:
        command.append("--threads")
    return subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def top_functions(raw: Path, count: int = 8) -> list[tuple[str, float]]:
    """The innermost functions of a py-spy collapsed-stack file and their share of its samples."""
    leaves: Counter[str] = Counter()
    for line in raw.read_text().splitlines():
        stack, _, samples = line.rpartition(" ")
        if stack:
            leaves[stack.split(";")[-1]] += int(samples)
    total = sum(leaves.values()) or 1
    return [(name, n / total) for name, n in leaves.most_common(count)]


def _episodes_per_minute(episodes_csv: Path, minutes: int) -> list[tuple[int, float]]:
    """Episodes that ended in each minute of the run and their mean length in steps."""
    buckets: list[list[int]] = [[] for _ in range(minutes)]
    with episodes_csv.open() as f:
        for row in csv.DictReader(f):
            minute = int(float(row["seconds"]) // 60)
            if minute < minutes:
                buckets[minute].append(int(row["steps"]))
    return [(len(b), float(np.mean(b)) if b else float("nan")) for b in buckets]


def long_run(
    config: TrainConfig, minutes: int, run_dir: Path, profile_at: Sequence[float] = (), profile_seconds: float = 20.0
) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """Train ``config`` for ``minutes`` in ``run_dir`` (kept: its episodes.csv and TensorBoard log) and
    measure every minute; profile at the minutes of ``profile_at``."""
    run = config.model_copy(update={"time_limit": minutes * 60.0 + 120, "frames": 10**12})  # stopped here
    ga3c = GA3C(run, run_dir)
    thread = threading.Thread(target=ga3c.run, name="training")
    thread.start()
    while thread.is_alive() and (len(ga3c.agents) < run.agents or not ga3c.trainers):
        time.sleep(0.2)
    began, before = time.monotonic(), _snapshot(ga3c)
    rows: list[dict[str, Any]] = []
    pending = sorted(profile_at)
    profiles: dict[str, Any] = {}
    spies: list[tuple[str, Path, subprocess.Popen[bytes]]] = []
    for minute in range(1, minutes + 1):
        while thread.is_alive() and time.monotonic() < began + 60 * minute:
            if pending and time.monotonic() >= began + 60 * pending[0]:
                at = pending.pop(0)
                for role, pid, threads in (("server", os.getpid(), True), ("agent", before["agents"][0], False)):
                    out = run_dir / f"profile-{role}-minute{at:g}.txt"
                    spy = _profile(pid, profile_seconds, out, threads)
                    if spy is not None:
                        spies.append((f"{role} at minute {at:g}", out, spy))
            time.sleep(0.5)
        if not thread.is_alive():
            break
        after = _snapshot(ga3c)
        rows.append(_minute_row(minute, before, after))
        before = after
    agent_peak = max((peak_rss_mb(pid) for pid in before["agents"]), default=float("nan"))
    ga3c.request_stop()
    thread.join(timeout=120)
    for name, out, spy in spies:
        spy.wait(timeout=profile_seconds + 30)
        if out.is_file():
            profiles[name] = [f"{share:.0%} {function}" for function, share in top_functions(out)]
    for row, (ended, steps) in zip(rows, _episodes_per_minute(ga3c.folder.episodes, len(rows)), strict=True):
        row.update(episodes=ended, episode_steps=steps)
    quarter = max(1, len(rows) // 4)
    first, last = rows[:quarter], rows[-quarter:]
    mean = {k: (float(np.mean([r[k] for r in first])), float(np.mean([r[k] for r in last])))
            for k in ("fps", "agent_ms", "predictor_ms", "trainer_ms", "server_other_ms", "episode_steps")}  # fmt: skip
    summary: dict[str, Any] = {
        "model": config.model,
        "minutes": len(rows),
        "frames": ga3c.stats.frames,
        "quarter_minutes": quarter,
        **{f"first_quarter_{k}": v[0] for k, v in mean.items()},
        **{f"last_quarter_{k}": v[1] for k, v in mean.items()},
        "last_over_first_fps": mean["fps"][1] / mean["fps"][0],
        "agent_peak_rss_mb": agent_peak,
        "profiles": profiles,
        "run_dir": str(run_dir),
    }
    return rows, summary


def main(json_path: Path | None, config: TrainConfig, minutes: int, run_dir: Path, profile_at: Sequence[float]) -> None:
    from navga3c.bench.report import report

    rows, summary = long_run(config, minutes, run_dir, profile_at)
    report(f"navga3c bench train --minutes {minutes}", rows, summary, json_path)
