"""The lidar safety shield (navga3c/envs/shield.py) on the safe-driving held-out buildings: runs and scripted
baselines driven with and without it over the same episodes (50 per family, the same starts, 1,000 steps),
side by side: collision-free rate and collisions per km with their 95% intervals, coverage, and how often the
shield overrode the policy, for each shield horizon given (``--horizon``, seconds; default the shield's).
``--validation`` drives the validation maps instead (20 per family), where any choice is made, the horizon
among them. ``--task pointnav`` drives the PointNav study's held-out (or validation) episodes instead, to a
goal, success and SPL beside the rest. ``--figure`` draws the table: per family the runs' mean (each run a dot)
and each baseline, on their own and behind the shield, and in greys the ``--reference`` results files (another
policy's results on the same families, on its own: the planner's row of a study, say). ``--bar PLANNER.json``
judges the runs' mean by the safe-driving bar (≥ 95% of episodes without a collision, ≤ 2 collisions per km,
coverage at least the planner's of that file, per family), on their own and behind each horizon.

    .venv/bin/python benchmarks/shield_heldout.py [RUN_DIR...] [--baseline random --baseline dwa]
        [--spin-in-place] [--validation] [--horizon 1 --horizon 3] [--task pointnav] [--out benchmarks/results/shield]
        [--json benchmarks/results/shield-heldout.json] [--figure FIG.png] [--reference NAME=RESULTS.json]
        [--bar experiments/safe-driving-spin/baselines/dwa-buildings-spin.json]

A run's results go into its folder (``buildings.json`` and ``buildings-shield-<horizon>s.json``, as the
study's), a baseline's into ``OUT/baselines/``; each is evaluated once and read back after.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from navga3c.bench.report import report
from navga3c.envs.shield import HORIZON
from navga3c.experiments.generalization import BUILDINGS, BUILDINGS_VALIDATION, bar_lines, over_seeds
from navga3c.experiments.keeping import shielded_set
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


PANELS = {"no collision": "episodes without a collision", "per km": "collisions per km (log)",
          "cells": "cells visited (0.5 m grid)"}  # fmt: skip


def figure(rows: list[dict[str, Any]], references: dict[str, dict[str, Any]], out: Path) -> None:
    """Per family and panel a bar for the runs' mean (their spread as an error bar, each run a dot) and for
    each baseline, on their own and behind each horizon, and the reference results in greys (one shade each)."""
    families = list(dict.fromkeys(row["maps"] for row in rows))
    groups: dict[str, dict[str, list[dict[str, Any]]]] = {}  # bar → family → rows (a run each)
    runs = {row["policy"] for row in rows if not row["policy"].startswith("baseline:")}
    for row in rows:
        who = f"runs (n={len(runs)})" if row["policy"] in runs else row["policy"].removeprefix("baseline: ")
        label = f"{who}, on its own" if row["shield"] == "no" else f"{who}, shield {row['shield']}"
        groups.setdefault(label, {}).setdefault(row["maps"], []).append(row)
    bars = [*groups, *references]
    shades = np.linspace(0.35, 0.8, len(references)) if len(references) > 1 else [0.6] * len(references)
    greys = dict(zip(references, shades, strict=True))
    width = 0.8 / len(bars)
    fig = Figure(figsize=(17, 4.8))
    axes = fig.subplots(1, len(PANELS))
    for ax, (key, title) in zip(axes, PANELS.items(), strict=True):
        for i, bar in enumerate(bars):
            x = np.arange(len(families)) + (i - (len(bars) - 1) / 2) * width
            if bar in references:
                heights = [references[bar][family][RESULT_KEYS[key]] for family in families]
                ax.bar(x, heights, width, color=str(greys[bar]), label=bar)
                continue
            values = [np.array([row[key] for row in groups[bar][family]], float) for family in families]
            spread = [v.std(ddof=1) if len(v) > 1 else 0.0 for v in values]
            ax.bar(x, [v.mean() for v in values], width, yerr=spread, capsize=2, label=bar)
            for xi, dots in zip(x, values, strict=True):
                if len(dots) > 1:
                    ax.plot(np.full(len(dots), xi), dots, "k.", ms=3, alpha=0.7)
        ax.set_xticks(np.arange(len(families)), families, rotation=20, ha="right")
        ax.grid(alpha=0.3, axis="y")
        if key == "per km":
            ax.set_yscale("symlog", linthresh=1.0)
            ax.set_ylim(bottom=0)
        elif key == "no collision":
            ax.set_ylim(0, 1.05)
        ax.set_ylabel(title)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=min(len(labels), 4), fontsize=8, frameon=False)
    fig.suptitle("the lidar safety shield: the same episodes on their own and behind it")
    fig.tight_layout(rect=(0, 0.1, 1, 1))
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)


def bar(
    results: dict[str, tuple[dict[str, Any], dict[float, dict[str, Any]]]], runs: list[Path], planner: dict[str, Any]
) -> dict[str, list[str]]:
    """The safe-driving bar (:func:`navga3c.experiments.generalization.bar_lines`) on the mean over ``runs``, on
    their own and behind each horizon, against the ``planner``'s coverage: printed, and returned per shield
    setting (``no``, ``0.3 s``, ...)."""
    mine = [results[str(run)] for run in runs]
    sets = {"no": [alone for alone, _ in mine]}
    sets |= {f"{h:g} s": [behind[h] for _, behind in mine] for h in mine[0][1]}
    lines = {shield: bar_lines(over_seeds(each), planner, len(runs)) for shield, each in sets.items()}
    for shield, text in lines.items():
        print(f"shield {shield}: " + "\n".join(text))
    return lines


RESULT_KEYS = {"no collision": "collision_free_rate", "per km": "collisions_per_km", "cells": "mean_coverage_cells"}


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
    parser.add_argument("--figure", type=Path, help="draw the results into this PNG")
    parser.add_argument("--bar", type=Path, metavar="PLANNER.json",
                        help="judge the runs' mean by the safe-driving bar against this planner's results")  # fmt: skip
    parser.add_argument("--reference", action="append", default=[], metavar="NAME=RESULTS.json",
                        help="another policy's results on the same families, drawn in a grey of its own")  # fmt: skip
    args = parser.parse_args()
    if not args.runs and not args.baseline:
        parser.error("give run folders or --baseline NAME")
    if args.bar is not None and (args.task != "wander" or not args.runs or not args.bar.is_file()):
        parser.error("--bar judges runs on the wander task: give run folders and the planner's results file")
    if args.task == "pointnav":
        plain: HeldOut = POINTNAV.validation if args.validation else POINTNAV.held_out
    else:
        plain = BUILDINGS_VALIDATION if args.validation else BUILDINGS
    references = {}
    for given in args.reference:
        name, _, path = given.partition("=")
        if not path or not Path(path).is_file():
            parser.error(f"--reference {given!r}: give NAME=RESULTS.json, an existing results file")
        references[name] = json.loads(Path(path).read_text())
        if missing := set(plain.families) - set(references[name]):
            parser.error(f"--reference {given!r} has no results on {', '.join(sorted(missing))}")
    shielded = {horizon: shielded_set(plain, horizon) for horizon in args.horizon or [HORIZON]}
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
    if args.bar is not None:
        summary["bar"] = bar(results, args.runs, json.loads(args.bar.read_text()))
    report("the lidar safety shield: without and with it, the same episodes", rows, summary, args.json)
    if args.figure:
        figure(rows, references, args.figure)
        print(f"wrote {args.figure}")


if __name__ == "__main__":
    main()
