"""More learning per minute: training settings compared by learning curves of several seeds.

Trains each variant of a study for ``--minutes`` with every seed, one run after another on this machine,
seeds in the outer loop so that a change in the machine's load falls on every variant alike; everything
else at the defaults (d1d2n, coverage reward, corridor). Studies:

- ``corrections``: the advantage estimators for GA3C's policy lag: A3C's n-step returns (the paper's),
  GAE with λ = 0.95, and V-trace's clipped importance weights (ρ̄ = c̄ = 1);
- ``lr``: RMSProp's learning rate, the paper's 0.0005 against larger ones;
- ``entropy``: the weight of the entropy bonus, the default 0.001 against smaller ones;
- ``discount``: the discount γ, the default 0.99 against 0.995 (a crash costs more of the future);
- ``unroll``: the rollout length t_max, the default 20 against 10 (updates twice as often, less lag);
- ``nearness``: d2p (the paper's best model, the default until this study) against d1d2n (the default
  since), whose nearness head (the lidar's nearest range per sector, a collision-risk task) was built for
  safe driving: the runs that missed 150 were those that crashed;
- ``default``: the defaults alone (the learning bar of this build: 150 within 6 minutes, every seed).

The table gives, per variant, mean ± s.d. over seeds of the trailing reward (50 episodes) at some minutes
and at the end, the minutes until it first reaches 100 and 150, and the frames trained; the plot the
curves against frames and minutes.

    .venv/bin/python benchmarks/learning_curves.py --study corrections|lr|entropy|discount|unroll|nearness|default
        [--minutes 6] [--seeds 3] [--train] [--runs runs/learning-STUDY] [--out benchmarks/results/learning-STUDY]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np

from navga3c.bench.report import report
from navga3c.experiments.plots import plot_groups, smooth
from navga3c.experiments.runs import read_episodes, read_seconds

# study -> variant -> (run folder name, the ``--set KEY=VALUE`` fields of ``navga3c train``)
STUDIES: dict[str, dict[str, tuple[str, list[str]]]] = {
    "corrections": {
        "n-step (A3C)": ("nstep", []),
        "GAE λ=0.95": ("gae", ["loss.gae_lambda=0.95"]),
        "V-trace": ("vtrace", ["loss.correction=vtrace"]),
    },
    "lr": {
        "lr 0.0005 (paper)": ("lr5e-4", ["lr=0.0005"]),
        "lr 0.001": ("lr1e-3", ["lr=0.001"]),
    },
    "entropy": {
        "entropy 0.001 (default)": ("ent1e-3", ["loss.entropy_beta=0.001"]),
        "entropy 0.0003": ("ent3e-4", ["loss.entropy_beta=0.0003"]),
        "entropy 0.0001": ("ent1e-4", ["loss.entropy_beta=0.0001"]),
    },
    "discount": {
        "γ 0.99 (default)": ("gamma0.99", ["loss.gamma=0.99"]),
        "γ 0.995": ("gamma0.995", ["loss.gamma=0.995"]),
    },
    "unroll": {
        "unroll 20 (default)": ("unroll20", ["unroll=20"]),
        "unroll 10": ("unroll10", ["unroll=10"]),
    },
    "nearness": {
        "d2p (paper's best)": ("d2p", ["model=d2p"]),
        "d1d2n (default)": ("d1d2n", ["model=d1d2n"]),
    },
    "default": {"defaults": ("default", [])},
}
WINDOW = 50
AT_MINUTES = (2, 4, 6)
THRESHOLDS = (100, 150)


def folder(runs: Path, slug: str, seed: int) -> Path:
    return runs / f"{slug}-s{seed}"


def finished(run_dir: Path, minutes: float) -> bool:
    """Whether the run trained (nearly) its minutes: its last episode ended in the last minute."""
    return (run_dir / "episodes.csv").is_file() and read_seconds(run_dir)[-1] >= (minutes - 1) * 60


def trailing_at(run_dir: Path, minute: float) -> float:
    """The trailing reward at ``minute`` of training (NaN before the first window of episodes)."""
    episodes, minutes = read_episodes(run_dir), read_seconds(run_dir) / 60
    trailing = smooth(episodes.reward, WINDOW)
    index = np.searchsorted(minutes, minute, side="right") - 1
    return float(trailing[index]) if index >= WINDOW - 1 else float("nan")


def minutes_to(run_dir: Path, threshold: float) -> float:
    episodes, minutes = read_episodes(run_dir), read_seconds(run_dir) / 60
    trailing = smooth(episodes.reward, WINDOW)
    reached = np.flatnonzero((trailing >= threshold) & (np.arange(len(trailing)) >= WINDOW - 1))
    return float(minutes[reached[0]]) if len(reached) else float("nan")


def spread(values: list[float]) -> str:
    known = [v for v in values if not np.isnan(v)]
    if not known:
        return "–"
    text = f"{np.mean(known):.1f} ± {np.std(known, ddof=1):.1f}" if len(known) > 1 else f"{known[0]:.1f}"
    return text if len(known) == len(values) else f"{text} ({len(known)} of {len(values)})"


def row(variant: str, dirs: list[Path], minutes: float) -> dict[str, Any]:
    out: dict[str, Any] = {"variant": variant, "runs": len(dirs)}
    for at in (*AT_MINUTES, minutes):
        out[f"reward_at_{at:g}_min"] = spread([trailing_at(d, at) for d in dirs])
    for threshold in THRESHOLDS:
        out[f"minutes_to_{threshold}"] = spread([minutes_to(d, threshold) for d in dirs])
    out["frames"] = spread([float(read_episodes(d).frames[-1]) for d in dirs])
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--study", choices=sorted(STUDIES), required=True)
    parser.add_argument("--minutes", type=float, default=6.0)
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--train", action="store_true", help="train the runs that are missing first")
    parser.add_argument("--runs", type=Path, help="run folders (default: runs/learning-STUDY)")
    parser.add_argument("--out", type=Path, help="results (default: benchmarks/results/learning-STUDY)")
    args = parser.parse_args()
    variants = STUDIES[args.study]
    runs = args.runs or Path(f"runs/learning-{args.study}")
    out = args.out or Path(f"benchmarks/results/learning-{args.study}")
    for seed in range(args.seeds):
        for slug, fields in variants.values():
            run_dir = folder(runs, slug, seed)
            if args.train and not finished(run_dir, args.minutes):
                command = [sys.executable, "-m", "navga3c", "train", "--minutes", str(args.minutes), "--frames",
                           str(10**9), "--seed", str(seed), "--run-dir", str(run_dir)]  # fmt: skip
                command += [arg for field in fields for arg in ("--set", field)]
                subprocess.run(command, check=True)
    groups = {v: [folder(runs, slug, s) for s in range(args.seeds)] for v, (slug, _) in variants.items()}
    groups = {v: [d for d in dirs if (d / "episodes.csv").is_file()] for v, dirs in groups.items()}
    groups = {v: dirs for v, dirs in groups.items() if dirs}
    rows = [row(v, dirs, args.minutes) for v, dirs in groups.items()]
    plot = plot_groups(groups, out / "curves.png", WINDOW)
    summary = {"study": args.study, "minutes": args.minutes, "seeds": args.seeds, "window": WINDOW, "plot": str(plot)}
    report(f"learning curves: {args.study}", rows, summary, out / f"learning-{args.study}.json")


if __name__ == "__main__":
    main()
