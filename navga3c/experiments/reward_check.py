"""``navga3c experiment reward-check``: what every scripted baseline, the scripted exploits and a trained run
earn on the default map under each reward, beside the navigation metrics, so that anyone can see that the
default reward cannot be gamed by circling, re-driving a corridor in another lane or weaving (and that
the earlier rewards could).

Each policy is driven once per reward over the same episodes (the same start poses and random numbers);
the metrics are those of the drive under the default (coverage) reward. A trained network sees its
previous reward as an input, so its drives can differ; a baseline's are the same. The exploits
(:mod:`navga3c.experiments.exploits`) are measured as ratios that a navigation reward keeps small.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from navga3c.envs.baselines import WANDER_BASELINES
from navga3c.envs.metrics import COVERAGE_CELL
from navga3c.envs.signals import RewardConfig
from navga3c.evaluation.evaluate import evaluate, evaluate_baseline
from navga3c.experiments.exploits import exploit_rows

KINDS = ("coverage", "novelty", "path")  # the default first
COLUMNS = {  # title → (metrics key, format)
    **{f"{kind} return": (f"{kind}_return", "{:.1f}") for kind in KINDS},
    "path m": ("mean_path_m", "{:.1f}"),
    "max displacement m": ("mean_max_displacement_m", "{:.2f}"),
    "coverage cells": ("mean_coverage_cells", "{:.1f}"),
    "collisions/km": ("collisions_per_km", "{:.1f}"),
    "success": ("success_rate", "{:.0%}"),
}
REFERENCE = "wall-follower"  # the drifting loops are compared with what it earns


def reward_check(
    run_dirs: list[Path], episodes: int, map: str = "corridor", random_start: bool = False, seed: int = 12345
) -> tuple[list[dict[str, Any]], dict[str, dict[str, float]]]:
    """One row per baseline and per run (the metrics under the default reward, the return under each), and
    the exploits' ratios per reward."""
    rows = []
    for name in WANDER_BASELINES:
        drives = {
            kind: evaluate_baseline(name, None, map, episodes, random_start, seed, reward=RewardConfig(kind=kind))
            for kind in KINDS
        }
        rows.append({"policy": name, **_row(drives)})
    for run_dir in run_dirs:
        drives = {
            kind: evaluate(run_dir, episodes, random_start=random_start, seed=seed, write=False, map=map,
                           reward=RewardConfig(kind=kind))
            for kind in KINDS
        }  # fmt: skip
        rows.append({**_row(drives), "policy": f"trained {drives[KINDS[0]]['model']} ({run_dir.name})"})
    reference = next(row for row in rows if row["policy"] == REFERENCE)
    exploits = {kind: exploit_rows(RewardConfig(kind=kind), reference[f"{kind}_return"]) for kind in KINDS}
    return rows, exploits


def _row(drives: dict[str, dict[str, Any]]) -> dict[str, Any]:
    return {**drives[KINDS[0]], **{f"{kind}_return": metrics["mean_reward"] for kind, metrics in drives.items()}}


def markdown(rows: list[dict[str, Any]], exploits: dict[str, dict[str, float]], episodes: int, map: str) -> str:
    lines = ["| policy | " + " | ".join(COLUMNS) + " |", "|---|" + "---:|" * len(COLUMNS)]
    for row in rows:
        cells = [fmt.format(row[key]) for key, fmt in COLUMNS.values()]
        lines.append(f"| {row['policy']} | " + " | ".join(cells) + " |")
    steps = rows[0]["max_steps"]
    lines += [
        "",
        f"{episodes} episodes of at most {steps} steps each on `{map}` from its start pose "
        f"(`navga3c experiment reward-check`); success: the step limit without a collision and at least "
        f"{rows[0]['success_cells']} cells of the {COVERAGE_CELL} m coverage grid.",
        "",
        "| exploit | " + " | ".join(KINDS) + " |",
        "|---|" + "---:|" * len(KINDS),
    ]
    for measure in exploits[KINDS[0]]:
        lines.append(f"| {measure} | " + " | ".join(f"{exploits[k][measure]:.2f}" for k in KINDS) + " |")
    lines += [
        "",
        "Scripted drives on the corridor's west leg (`navga3c/experiments/exploits.py`): the lane shuttle's "
        "reward on the same 3.5 m of corridor in each pass, each lane 0.3 m beside the last; the zig-zag "
        "(6 m weaving up and back) against that stretch driven once down the middle; 20 drifting loops "
        f"(37 m of path) against the {REFERENCE}'s return.",
    ]
    return "\n".join(lines) + "\n"
