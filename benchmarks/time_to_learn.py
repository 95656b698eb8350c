"""Time to learn: minutes of training until the trailing reward (50 episodes) first reaches a threshold, for
another commit of the project and for this one, trained back to back on this machine with their default
settings under the path reward (the only reward of commits before the novelty reward; ``reward.kind=path``
here). Both curves against minutes go into one plot. The memory of each run's processes (the trainer and
its agents, summed resident set) is sampled every 30 s into the run's ``memory.json``: its value after the
first minute, at the end and its peak are reported, to show whether a long run grows.

The steps (``--train``, all by default): ``compare`` trains the other commit for ``--minutes``; ``extend``
resumes that run for up to ``--extend`` more minutes if it has not reached the threshold (its clock goes on
from where it stopped; the episodes running at the stop are lost); ``this`` trains this commit for
``--this-minutes``. The table and plot are made from the run folders, so a step can be run again alone.

    .venv/bin/python benchmarks/time_to_learn.py --compare 4c7e3b6 --minutes 20 [--extend 10] \
        [--this-minutes 30] [--train compare,extend,this] [--threshold 180] [--out benchmarks/results/time-to-learn]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import psutil

from navga3c.bench.report import processes_rss_mb, report
from navga3c.experiments.plots import plot_runs, smooth
from navga3c.experiments.runs import read_episodes, read_seconds

WINDOW = 50
MEMORY_PERIOD = 30.0
REPO = Path(__file__).resolve().parents[1]


def train(cwd: Path, run_dir: Path, minutes: float, extra: list[str], resume: bool = False) -> None:
    """Train (or resume) for ``minutes``, adding the (minute, MB) samples of the run's memory to its
    ``memory.json`` (minutes counted from the run's first start)."""
    target = ["--resume", str(run_dir)] if resume else ["--run-dir", str(run_dir), "--frames", str(10**9), *extra]
    command = [sys.executable, "-m", "navga3c", "train", "--minutes", str(minutes), *target]
    memory_file = run_dir / "memory.json"
    samples = json.loads(memory_file.read_text()) if resume and memory_file.is_file() else []
    offset = read_seconds(run_dir)[-1] / 60 if resume else 0.0
    child = subprocess.Popen(command, cwd=cwd, env={**os.environ, "PYTHONPATH": str(cwd)})
    process, start = psutil.Process(child.pid), time.monotonic()
    while True:
        try:
            child.wait(timeout=MEMORY_PERIOD)
            break
        except subprocess.TimeoutExpired:
            samples.append(
                (
                    offset + (time.monotonic() - start) / 60,
                    processes_rss_mb([process, *process.children(recursive=True)]),
                )
            )
            memory_file.write_text(json.dumps(samples))
    if child.returncode:
        raise subprocess.CalledProcessError(child.returncode, command)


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


def in_worktree(commit: str, step: Callable[[Path], None]) -> None:
    """Run ``step`` with a git worktree of ``commit`` (removed afterwards)."""
    with tempfile.TemporaryDirectory(prefix="navga3c-compare-") as folder:
        tree = Path(folder) / "tree"
        subprocess.run(["git", "-C", str(REPO), "worktree", "add", "--detach", str(tree), commit],
                       check=True, capture_output=True)  # fmt: skip
        try:
            step(tree)
        finally:
            subprocess.run(["git", "-C", str(REPO), "worktree", "remove", "--force", str(tree)], capture_output=True)


def row(name: str, run_dir: Path, threshold: float) -> dict[str, Any]:
    episodes = read_episodes(run_dir)
    trailing = smooth(episodes.reward, WINDOW)
    memory_file = run_dir / "memory.json"
    memory = json.loads(memory_file.read_text()) if memory_file.is_file() else []
    return {"run": name, "minutes_to_threshold": minutes_to(run_dir, threshold),
            "minutes": float(read_seconds(run_dir)[-1] / 60) if len(episodes) else 0.0,
            "frames": int(episodes.frames[-1]) if len(episodes) else 0,
            "final_trailing_reward": float(trailing[-1]) if len(trailing) else None,
            **memory_row(memory)}  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--compare", required=True, help="the other commit, trained first")
    parser.add_argument("--minutes", type=float, default=20.0, help="minutes of the other commit's run")
    parser.add_argument("--extend", type=float, default=10.0, help="most minutes added if it has not reached it")
    parser.add_argument("--this-minutes", type=float, help="minutes of this commit's run (default: --minutes)")
    parser.add_argument("--train", default="compare,extend,this", help="steps to run now (none: only the table)")
    parser.add_argument("--threshold", type=float, default=180.0)
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results/time-to-learn"))
    args = parser.parse_args()
    steps = set(args.train.split(",")) - {"none"}
    if steps - {"compare", "extend", "this"}:
        parser.error(f"--train: unknown steps {', '.join(sorted(steps - {'compare', 'extend', 'this'}))}")
    args.out.mkdir(parents=True, exist_ok=True)
    commit = subprocess.run(["git", "-C", str(REPO), "rev-parse", "--short", args.compare], check=True,
                            capture_output=True, text=True).stdout.strip()  # fmt: skip
    runs = {f"commit-{commit}": (args.out / f"commit-{commit}").resolve(), "this": (args.out / "this").resolve()}
    other = runs[f"commit-{commit}"]
    if "compare" in steps:
        in_worktree(commit, lambda tree: train(tree, other, args.minutes, []))
    if "extend" in steps and minutes_to(other, args.threshold) is None:
        in_worktree(commit, lambda tree: train(tree, other, args.extend, [], resume=True))
    this_minutes = args.this_minutes or args.minutes
    if "this" in steps:
        train(REPO, runs["this"], this_minutes, ["--set", "reward.kind=path"])
    rows = [row(name, run_dir, args.threshold) for name, run_dir in runs.items()]
    old, new = (r["minutes_to_threshold"] for r in rows)
    summary = {"threshold": args.threshold, "window": WINDOW, "ratio": new / old if old and new else None,
               "plot": str(plot_runs(list(runs.values()), args.out / "curves.png"))}  # fmt: skip
    report("time to learn", rows, summary, args.out / "time-to-learn.json")
    if "this" in steps:  # both runs done: keep the logs, configs and memory samples, not the checkpoints
        for run_dir in runs.values():
            for checkpoint in (run_dir / "checkpoints").glob("*.pt"):
                checkpoint.unlink()
    print(json.dumps(summary))


if __name__ == "__main__":
    main()
