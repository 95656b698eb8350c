"""The lidar safety shield (navga3c/envs/shield.py) on the safe-driving held-out buildings: runs and scripted
baselines driven with and without it over the same episodes (50 per family, the same starts, 1,000 steps),
side by side: collision-free rate and collisions per km with their 95% intervals, coverage, and how often the
shield overrode the policy, for each shield horizon given (``--horizon``, seconds; default the shield's).
``--validation`` drives the validation maps instead (20 per family), where any choice is made, the horizon
among them. ``--task pointnav`` drives the PointNav study's held-out (or validation) episodes instead, to a
goal, success and SPL beside the rest.

    .venv/bin/python benchmarks/shield_heldout.py [RUN_DIR...] [--baseline random --baseline dwa]
        [--spin-in-place] [--validation] [--horizon 1 --horizon 3] [--task pointnav] [--out benchmarks/results/shield]
        [--json benchmarks/results/shield-heldout.json]

A run's results go into its folder (``buildings.json`` and ``buildings-shield-<horizon>s.json``, as the
study's), a baseline's into ``OUT/baselines/``; each is evaluated once and read back after.
"""

from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path
from typing import Any

from navga3c.bench.report import report
from navga3c.envs.shield import HORIZON, ShieldSettings
from navga3c.experiments.generalization import BUILDINGS, BUILDINGS_VALIDATION
from navga3c.experiments.pointnav import POINTNAV
from navga3c.experiments.studies import HeldOut, baseline_results, run_results


def _rows(policy: str, plain: dict[str, Any], shielded: dict[float, dict[str, Any]]) -> list[dict[str, Any]]:
    rows = []
    for family in plain:
        driven = [("no", plain[family])] + [(f"{horizon:g} s", result[family]) for horizon, result in shielded.items()]
        for shield, metrics in driven:
            low, high = metrics["collision_free_rate_ci95"]
            km_low, km_high = metrics["collisions_per_km_ci95"]
            rows.append({"policy": policy, "maps": family, "shield": shield,
                         "no collision": metrics["collision_free_rate"], "low": low, "high": high,
                         "per km": metrics["collisions_per_km"], "km low": km_low, "km high": km_high,
                         "cells": metrics["mean_coverage_cells"],
                         "success": metrics["success_rate"], **({"SPL": metrics["spl"]} if "spl" in metrics else {}),
                         "overridden": metrics.get("shield_override_rate", 0.0)})  # fmt: skip
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("runs", type=Path, nargs="*")
    parser.add_argument("--baseline", action="append", default=[])
    parser.add_argument("--spin-in-place", action="store_true", help="the baselines with the spins in place")
    parser.add_argument("--validation", action="store_true", help="the validation maps instead")
    parser.add_argument("--task", choices=("wander", "pointnav"), default="wander")
    parser.add_argument("--horizon", type=float, action="append", help=f"shield horizon, seconds (default {HORIZON})")
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results/shield"))
    parser.add_argument("--json", type=Path, default=Path("benchmarks/results/shield-heldout.json"))
    args = parser.parse_args()
    if not args.runs and not args.baseline:
        parser.error("give run folders or --baseline NAME")
    if args.task == "pointnav":
        plain: HeldOut = POINTNAV.validation if args.validation else POINTNAV.held_out
    else:
        plain = BUILDINGS_VALIDATION if args.validation else BUILDINGS
    stem = Path(plain.result_file).stem
    shielded = {horizon: replace(plain, shield=ShieldSettings(horizon), file=f"{stem}-shield-{horizon:g}s.json")
                for horizon in args.horizon or [HORIZON]}  # fmt: skip
    results: dict[str, tuple[dict[str, Any], dict[float, dict[str, Any]]]] = {}
    for run in args.runs:
        results[str(run)] = run_results(run, plain), {h: run_results(run, held) for h, held in shielded.items()}
    for name in args.baseline:
        label = f"baseline: {name}" + " (spins)" * args.spin_in_place
        results[label] = (baseline_results(name, args.out, plain, args.task, args.spin_in_place),
                          {h: baseline_results(name, args.out, held, args.task, args.spin_in_place)
                           for h, held in shielded.items()})  # fmt: skip
    rows = [row for policy, (alone, behind) in results.items() for row in _rows(policy, alone, behind)]
    summary = {"task": args.task, "maps": "validation" if args.validation else "held-out", "episodes": plain.families,
               "max_steps": plain.max_steps, "horizons_s": list(shielded)}  # fmt: skip
    report("the lidar safety shield: without and with it, the same episodes", rows, summary, args.json)


if __name__ == "__main__":
    main()
