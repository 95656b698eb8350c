"""The lidar safety shield (navga3c/envs/shield.py) on the safe-driving held-out buildings: runs and scripted
baselines driven with and without it over the same episodes (50 per family, the same starts, 1,000 steps),
side by side: collision-free rate and collisions per km with their 95% intervals, coverage, and how often the
shield overrode the policy. ``--validation`` drives the validation maps instead (20 per family), where any
choice is made.

    .venv/bin/python benchmarks/shield_heldout.py [RUN_DIR...] [--baseline random --baseline dwa]
        [--spin-in-place] [--validation] [--out benchmarks/results/shield]
        [--json benchmarks/results/shield-heldout.json]

A run's results go into its folder (``buildings.json`` and ``buildings-shield.json``, as the study's), a
baseline's into ``OUT/baselines/``; each is evaluated once and read back after.
"""

from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path
from typing import Any

from navga3c.bench.report import report
from navga3c.experiments.generalization import BUILDINGS, BUILDINGS_VALIDATION
from navga3c.experiments.studies import HeldOut, baseline_results, run_results


def _rows(policy: str, plain: dict[str, Any], shielded: dict[str, Any]) -> list[dict[str, Any]]:
    rows = []
    for family in plain:
        for shield, metrics in (("no", plain[family]), ("yes", shielded[family])):
            low, high = metrics["collision_free_rate_ci95"]
            km_low, km_high = metrics["collisions_per_km_ci95"]
            rows.append({"policy": policy, "maps": family, "shield": shield,
                         "no collision": metrics["collision_free_rate"], "low": low, "high": high,
                         "per km": metrics["collisions_per_km"], "km low": km_low, "km high": km_high,
                         "cells": metrics["mean_coverage_cells"],
                         "overridden": metrics.get("shield_override_rate", 0.0)})  # fmt: skip
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("runs", type=Path, nargs="*")
    parser.add_argument("--baseline", action="append", default=[])
    parser.add_argument("--spin-in-place", action="store_true", help="the baselines with the spins in place")
    parser.add_argument("--validation", action="store_true", help="the validation maps instead")
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results/shield"))
    parser.add_argument("--json", type=Path, default=Path("benchmarks/results/shield-heldout.json"))
    args = parser.parse_args()
    if not args.runs and not args.baseline:
        parser.error("give run folders or --baseline NAME")
    plain: HeldOut = BUILDINGS_VALIDATION if args.validation else BUILDINGS
    shielded = replace(plain, shield=True, file=f"{Path(plain.result_file).stem}-shield.json")
    results: dict[str, tuple[dict[str, Any], dict[str, Any]]] = {}
    for run in args.runs:
        results[str(run)] = run_results(run, plain), run_results(run, shielded)
    for name in args.baseline:
        label = f"baseline: {name}" + " (spins)" * args.spin_in_place
        pair = [baseline_results(name, args.out, held, spin_in_place=args.spin_in_place) for held in (plain, shielded)]
        results[label] = pair[0], pair[1]
    rows = [row for policy, pair in results.items() for row in _rows(policy, *pair)]
    summary = {"maps": "validation" if args.validation else "held-out", "episodes": plain.families,
               "max_steps": plain.max_steps}  # fmt: skip
    report("the lidar safety shield: without and with it, the same episodes", rows, summary, args.json)


if __name__ == "__main__":
    main()
