"""Time to learn: minutes of training until the trailing reward (50 episodes) first reaches a threshold, for
another commit of the project and for this one, trained back to back on this machine with their default
settings under the path reward (the only reward of commits before the novelty reward; ``reward.kind=path``
here). Both curves against minutes go into one plot. The memory of each run's processes (the trainer and
its agents, summed resident set) is sampled every 30 s: its value after the first minute, at the end and
its peak are reported, to show whether a long run grows.

    .venv/bin/python benchmarks/time_to_learn.py --compare 4c7e3b6 --minutes 20 [--this-minutes 30] \
        [--threshold 180] [--out benchmarks/results/time-to-learn]
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import psutil

from navga3c.bench.report import report
from navga3c.experiments.plots import plot_runs, smooth
from navga3c.experiments.runs import read_episodes, read_seconds

WINDOW = 50
MEMORY_PERIOD = 30.0
REPO = Path(__file__).resolve().parents[1]


def tree_rss_mb(process: psutil.Process) -> float:
    """Resident memory of ``process`` and all its descendants, in MB."""
    total = 0
    for member in [process, *process.children(recursive=True)]:
        with contextlib.suppress(psutil.NoSuchProcess):
            total += member.memory_info().rss
    return total / 2**20


def train(cwd: Path, run_dir: Path, minutes: float, extra: list[str]) -> list[tuple[float, float]]:
    """Train for ``minutes``; the (minute, MB) samples of the run's memory."""
    command = [sys.executable, "-m", "navga3c", "train", "--minutes", str(minutes), "--frames", str(10**9),
               "--run-dir", str(run_dir), *extra]  # fmt: skip
    child = subprocess.Popen(command, cwd=cwd, env={**os.environ, "PYTHONPATH": str(cwd)})
    process, start, samples = psutil.Process(child.pid), time.monotonic(), []
    while True:
        try:
            child.wait(timeout=MEMORY_PERIOD)
            break
        except subprocess.TimeoutExpired:
            samples.append(((time.monotonic() - start) / 60, tree_rss_mb(process)))
    if child.returncode:
        raise subprocess.CalledProcessError(child.returncode, command)
    return samples


def memory_row(samples: list[tuple[float, float]]) -> dict[str, float | None]:
    after_a_minute = [mb for minute, mb in samples if minute >= 1.0]
    if not after_a_minute:
        return {"rss_mb_at_1_min": None, "rss_mb_at_end": None, "rss_mb_peak": None}
    return {"rss_mb_at_1_min": after_a_minute[0], "rss_mb_at_end": after_a_minute[-1],
            "rss_mb_peak": max(mb for _, mb in samples)}  # fmt: skip


def minutes_to(run_dir: Path, threshold: float) -> float | None:
    """Minutes until the trailing mean of ``WINDOW`` episode rewards first reaches ``threshold``."""
    rewards, minutes = read_episodes(run_dir).reward, read_seconds(run_dir) / 60
    trailing = smooth(rewards, WINDOW)
    reached = np.flatnonzero((trailing >= threshold) & (np.arange(len(trailing)) >= WINDOW - 1))
    return float(minutes[reached[0]]) if len(reached) else None


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--compare", required=True, help="the other commit, trained first")
    parser.add_argument("--minutes", type=float, default=20.0)
    parser.add_argument("--this-minutes", type=float, help="minutes for this commit's run (default: --minutes)")
    parser.add_argument("--threshold", type=float, default=180.0)
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results/time-to-learn"))
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    commit = subprocess.run(["git", "-C", str(REPO), "rev-parse", "--short", args.compare], check=True,
                            capture_output=True, text=True).stdout.strip()  # fmt: skip
    runs = {f"commit-{commit}": args.out / f"commit-{commit}", "this": args.out / "this"}
    with tempfile.TemporaryDirectory(prefix="navga3c-compare-") as folder:
        tree = Path(folder) / "tree"
        subprocess.run(["git", "-C", str(REPO), "worktree", "add", "--detach", str(tree), commit],
                       check=True, capture_output=True)  # fmt: skip
        try:
            memory = {f"commit-{commit}": train(tree, runs[f"commit-{commit}"].resolve(), args.minutes, [])}
        finally:
            subprocess.run(["git", "-C", str(REPO), "worktree", "remove", "--force", str(tree)], capture_output=True)
    this_minutes = args.this_minutes or args.minutes
    memory["this"] = train(REPO, runs["this"].resolve(), this_minutes, ["--set", "reward.kind=path"])
    rows = []
    for name, run_dir in runs.items():
        episodes = read_episodes(run_dir)
        trailing = smooth(episodes.reward, WINDOW)
        rows.append({"run": name, "minutes_to_threshold": minutes_to(run_dir, args.threshold),
                     "frames": int(episodes.frames[-1]) if len(episodes) else 0,
                     "final_trailing_reward": float(trailing[-1]) if len(trailing) else None,
                     **memory_row(memory[name])})  # fmt: skip
    old, new = (row["minutes_to_threshold"] for row in rows)
    summary = {"threshold": args.threshold, "minutes": args.minutes, "this_minutes": this_minutes,
               "window": WINDOW, "memory_mb": {name: samples for name, samples in memory.items()},
               "ratio": new / old if old and new else None,
               "plot": str(plot_runs(list(runs.values()), args.out / "curves.png"))}  # fmt: skip
    report("time to learn", rows, summary, args.out / "time-to-learn.json")
    for run_dir in runs.values():  # keep the logs and configs, not the checkpoints
        for checkpoint in (run_dir / "checkpoints").glob("*.pt"):
            checkpoint.unlink()
    print(json.dumps(summary))


if __name__ == "__main__":
    main()
