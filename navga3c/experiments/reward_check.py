"""``navga3c experiment reward-check``: what every scripted baseline and a trained run earn on the default
map under both rewards, beside the navigation metrics, so that anyone can see that the default reward
cannot be gamed by circling (and that the path reward could).

Each policy is driven twice over the same episodes (the same start poses and random numbers), once under
each reward; the metrics are those of the drive under the default (novelty) reward. A trained network sees
its previous reward as an input, so its two drives can differ; a baseline's are the same.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from navga3c.envs.baselines import BASELINES
from navga3c.envs.signals import RewardConfig
from navga3c.ga3c.evaluate import evaluate, evaluate_baseline

COLUMNS = {  # title → (metrics key, format)
    "novelty return": ("mean_reward", "{:.1f}"),
    "path-reward return": ("path_reward", "{:.1f}"),
    "path m": ("mean_path_m", "{:.1f}"),
    "max displacement m": ("mean_max_displacement_m", "{:.2f}"),
    "coverage cells": ("mean_coverage_cells", "{:.1f}"),
    "collisions/km": ("collisions_per_km", "{:.1f}"),
    "success": ("success_rate", "{:.0%}"),
}


def reward_check(
    run_dirs: list[Path], episodes: int, map: str = "corridor", random_start: bool = False, seed: int = 12345
) -> list[dict[str, Any]]:
    """One row per baseline and per run: the metrics under the novelty reward and the return under the path reward."""
    novelty, path = RewardConfig(kind="novelty"), RewardConfig(kind="path")
    rows = []
    for name in BASELINES:
        options = {"map": map, "episodes": episodes, "random_start": random_start, "seed": seed}
        row = evaluate_baseline(name, None, reward=novelty, **options)
        row["path_reward"] = evaluate_baseline(name, None, reward=path, **options)["mean_reward"]
        rows.append({"policy": name, **row})
    for run_dir in run_dirs:
        options = {"map": map, "random_start": random_start, "seed": seed, "write": False}
        row = evaluate(run_dir, episodes, reward=novelty, **options)
        row["path_reward"] = evaluate(run_dir, episodes, reward=path, **options)["mean_reward"]
        rows.append({**row, "policy": f"trained {row['model']} ({run_dir.name})"})
    return rows


def markdown(rows: list[dict[str, Any]], episodes: int, map: str) -> str:
    lines = [
        "| policy | " + " | ".join(COLUMNS) + " |",
        "|---|" + "---:|" * len(COLUMNS),
    ]
    for row in rows:
        cells = [fmt.format(row[key]) for key, fmt in COLUMNS.values()]
        lines.append(f"| {row['policy']} | " + " | ".join(cells) + " |")
    steps = rows[0]["max_steps"]
    lines.append("")
    lines.append(
        f"{episodes} episodes of at most {steps} steps each on `{map}` from its start pose "
        f"(`navga3c experiment reward-check`); success: the step limit without a collision and at least "
        f"{rows[0]['success_cells']} cells of the 16 × 16 grid."
    )
    return "\n".join(lines) + "\n"
