"""The dynamic-window planner's settings, chosen on the validation maps only (seeds 1000 and up of every
procedural family): each setting of a small grid drives the same episodes from random starts; the best
has the most successful episodes (the step limit without a collision, at least 20 cells covered), then
the fewest collisions per km, then the most ground covered. (Ranked first by episodes without a
collision, a planner that may turn on the spot wins by covering almost nothing.) The test maps are not
touched. ``--spin-in-place`` gives the planner the task's two spins in place
(it turns on the spot where no arc ahead is admissible): the same grid, for the robot that can.

    .venv/bin/python benchmarks/tune_dwa.py [--episodes 4] [--max-steps 1000] [--spin-in-place]
        [--json benchmarks/results/tune-dwa.json]

Each setting's row is printed (and the rows so far written to the JSON) as soon as it is measured.
"""

from __future__ import annotations

import argparse
import itertools
import json
from pathlib import Path
from typing import Any

import numpy as np

from navga3c.bench.report import report
from navga3c.envs.dwa import DynamicWindow
from navga3c.envs.signals import RewardConfig
from navga3c.evaluation.episodes import measure
from navga3c.evaluation.evaluate import BASELINE_IMAGE_SIZE, EVAL_ROBOTS
from navga3c.evaluation.policies import ScriptedPolicy
from navga3c.sim.procedural import ALL_FAMILIES

GRID = {"horizon": (1.5, 3.0), "margin": (0.03, 0.1), "w_clearance": (0.5, 1.5)}


def drive(planner: DynamicWindow, episodes: int, max_steps: int, spin_in_place: bool = False) -> dict[str, Any]:
    """The planner on the first ``episodes`` validation maps of every family, from random starts."""
    per_family = {}
    for family in ALL_FAMILIES:
        metrics, _ = measure(ScriptedPolicy(planner), episodes, EVAL_ROBOTS, 12345, {"policy": "dwa"},
                             map=f"validation:{family}", image_size=BASELINE_IMAGE_SIZE, max_steps=max_steps,
                             random_start=True, reward=RewardConfig(), spin_in_place=spin_in_place)  # fmt: skip
        per_family[family] = metrics
    return {
        "success_rate": float(np.mean([m["success_rate"] for m in per_family.values()])),
        "collision_free_rate": float(np.mean([m["collision_free_rate"] for m in per_family.values()])),
        "collisions_per_km": float(np.mean([m["collisions_per_km"] for m in per_family.values()])),
        "mean_coverage_cells": float(np.mean([m["mean_coverage_cells"] for m in per_family.values()])),
        **{f"{family}_collision_free": m["collision_free_rate"] for family, m in per_family.items()},
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=4, help="episodes per family and setting")
    parser.add_argument("--max-steps", type=int, default=1000)
    parser.add_argument("--spin-in-place", action="store_true", help="the task with the two spins in place")
    parser.add_argument("--json", type=Path, default=Path("benchmarks/results/tune-dwa.json"))
    args = parser.parse_args()
    rows = []
    for values in itertools.product(*GRID.values()):
        setting = dict(zip(GRID, values, strict=True))
        rows.append({**setting, **drive(DynamicWindow(**setting), args.episodes, args.max_steps, args.spin_in_place)})
        print(json.dumps(rows[-1]), flush=True)
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"rows": rows, "partial": True}, indent=2))
    best = max(rows, key=lambda r: (r["success_rate"], -r["collisions_per_km"], r["mean_coverage_cells"]))
    summary = {"episodes_per_family": args.episodes, "max_steps": args.max_steps, "families": list(ALL_FAMILIES),
               "spin_in_place": args.spin_in_place, "chosen": {k: best[k] for k in GRID}}  # fmt: skip
    report("dynamic-window settings on the validation maps", rows, summary, args.json)


if __name__ == "__main__":
    main()
