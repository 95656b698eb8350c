"""``navga3c experiment table1``: every Table I preset × K seeds on the default corridor, one frame budget,
all other settings equal. Runs are resumable and finished ones are skipped, so the table can be completed
across sittings; the summary goes to ``docs/runs.csv`` and a Markdown table. Each finished run is
evaluated from the training start pose (``eval.json``) and from random start poses
(``eval-random-start.json``). The scripted baselines (:mod:`navga3c.envs.baselines`) are evaluated the
same way into ``<root>/baselines/<name>/`` and shown as reference rows.
"""

from __future__ import annotations

import math
import time
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from navga3c.envs.baselines import WANDER_BASELINES
from navga3c.envs.metrics import SUCCESS_CELLS
from navga3c.evaluation.evaluate import evaluate, evaluate_baseline
from navga3c.experiments.claims import write_claims
from navga3c.experiments.runs import (
    read_episodes,
    read_eval,
    read_trained,
    trained_frames,
    write_study_rows,
)
from navga3c.experiments.sweep import RunExecutor, record_finished, run_folder, train_and_evaluate
from navga3c.ga3c.config import TrainConfig
from navga3c.ga3c.run_folder import EVAL_FILE, RANDOM_START_EVAL_FILE
from navga3c.model.aux_tasks import AUX_TASKS, AuxTask
from navga3c.model.presets import PRESETS, model_name

STUDY = "table1"  # this experiment's rows in runs.csv
FINAL_FRACTION = 0.1  # "final" = mean over the episodes of the last 10% of the budget
EARLY_FRACTION = 1 / 3  # "early AUC" = mean over the first third (the paper: "faster at first")
EVAL_SEEDS = {EVAL_FILE: 10_000, RANDOM_START_EVAL_FILE: 20_000}  # first episode seed of each evaluation
NAVIGATION_FIELDS = ("mean_distance", "collision_rate", "mean_max_displacement_m", "mean_coverage_cells",
                     "collisions_per_km", "success_rate")  # fmt: skip


def _position_tasks() -> list[AuxTask]:
    return [task for task in AUX_TASKS.values() if task.view == "position"]


def eval_fields() -> tuple[str, ...]:
    """The ``eval.json`` keys of a run's row: navigation, then each auxiliary task's accuracy, then each
    position task's distance in grid cells."""
    distances = (str(task.distance_metric) for task in _position_tasks())
    return (*NAVIGATION_FIELDS, *(task.metric for task in AUX_TASKS.values()), *distances)


def random_start_fields() -> tuple[str, ...]:
    """The keys of a run's row from its random-start evaluation: how it drives, and where it thinks it is."""
    return ("mean_distance", "collision_rate", "success_rate", *(task.metric for task in _position_tasks()))


def table_columns() -> dict[str, str]:
    """docs/runs.csv column → its title in the Markdown table (one accuracy column per auxiliary task)."""
    return {
        "final_reward": "final R", "final_distance": "final m", "final_coverage": "final cells",
        "auc_reward": "AUC R", "auc_distance": "AUC m",
        "early_auc_reward": "early AUC R", "early_auc_distance": "early AUC m",
        "eval_mean_distance": "eval m", "eval_collision_rate": "eval crash",
        "eval_mean_max_displacement_m": "eval disp m", "eval_mean_coverage_cells": "eval cells",
        "eval_collisions_per_km": "eval crash/km", "eval_success_rate": "eval success",
        **{f"eval_{task.metric}": task.column for task in AUX_TASKS.values()},
        **{f"eval_{task.distance_metric}": f"{task.title} cells" for task in _position_tasks()},
        "random_start_mean_distance": "elsewhere m", "random_start_collision_rate": "elsewhere crash",
        "random_start_success_rate": "elsewhere success",
        **{f"random_start_{task.metric}": f"elsewhere {task.column}" for task in _position_tasks()},
    }  # fmt: skip


TABLE_LEGEND = (
    "R: reward, m: metres, cells: grid cells covered, each per episode; final: last 10% of the budget; AUC: mean "
    "over the budget, early: over its first third. eval: new episodes from the start pose; crash: share ending "
    "in a wall; disp: largest distance from the start; crash/km: collisions per km of path; success: the step limit "
    f"without a collision and at least {SUCCESS_CELLS} cells; D1/D2 acc: depth cells right; P top-1: position "
    "cell right; P cells: mean grid distance of the guess; elsewhere: episodes from random start poses. "
    "Baselines: scripted policies evaluated the same way (navga3c eval --baseline)."
)


def train_all(
    root: Path,
    seeds: int,
    frames: int,
    eval_episodes: int,
    overrides: dict[str, Any],
    presets: tuple[str, ...] = tuple(PRESETS),
    max_runs: int | None = None,
    executor: RunExecutor | None = None,
) -> int:
    """Train (or resume) every preset for every seed, seed by seed, then evaluate each finished run once;
    at most ``max_runs`` runs are trained in this call (a sitting). ``executor`` runs them (default: one
    after another here; :func:`navga3c.cluster.sweep.cluster_executor`: in parallel on a Ray cluster).
    Returns the number trained; when a signal stopped one, nothing else is trained or evaluated."""
    evaluation = partial(evaluate_finished, episodes=eval_episodes)
    trained, complete = train_and_evaluate(root, seeds, frames, overrides, presets, evaluation, max_runs, executor)
    if complete:
        evaluate_baselines(root, eval_episodes, TrainConfig(**overrides))
    return trained


def evaluate_finished(folder: Path, seed: int, episodes: int) -> None:
    """Record what a finished run trained on and evaluate it (:func:`evaluate_run`), once."""
    record_finished(folder)
    evaluate_run(folder, episodes, seed)


def evaluate_run(folder: Path, episodes: int, seed: int) -> None:
    """Evaluate a finished run once from the training start pose (the paper's task) and once from random
    clear poses it never started from (how far the skill carries); skip what is already there."""
    for name, first_seed in EVAL_SEEDS.items():
        random_start = name == RANDOM_START_EVAL_FILE
        if read_eval(folder, name) is None:
            began = time.monotonic()
            metrics = evaluate(folder, episodes, random_start=random_start, seed=first_seed + seed, out_name=name)
            print(
                f"{folder.name}: {name} in {time.monotonic() - began:.0f} s: {metrics['mean_distance']:.1f} m, "
                f"collisions {metrics['collision_rate']:.0%}"
            )


def evaluate_baselines(root: Path, episodes: int, config: TrainConfig) -> None:
    """Evaluate every scripted baseline as the runs of ``config`` are (same map, step limit, episodes, seeds
    and start poses), once."""
    for baseline in WANDER_BASELINES:
        folder = root / "baselines" / baseline
        for name, first_seed in EVAL_SEEDS.items():
            if read_eval(folder, name) is None:
                random_start = name == RANDOM_START_EVAL_FILE
                evaluate_baseline(
                    baseline, folder, config.map, episodes, random_start, first_seed, config.max_steps,
                    reward=config.reward, out_name=name,
                )  # fmt: skip


def eval_columns(folder: Path) -> dict[str, Any]:
    """The evaluation columns of a run's or a baseline's folder (NaN where an evaluation has no such key)."""
    row: dict[str, Any] = {}
    for prefix, name, fields in (("eval", EVAL_FILE, eval_fields()), ("random_start", RANDOM_START_EVAL_FILE,
                                                                    random_start_fields())):  # fmt: skip
        evaluation = read_eval(folder, name) or {}
        for key in fields:
            row[f"{prefix}_{key}"] = evaluation.get(key, float("nan"))
    return row


def baseline_row(folder: Path) -> dict[str, Any]:
    """A baseline's row: its evaluation columns, the training columns NaN."""
    return {column: float("nan") for column in table_columns()} | eval_columns(folder)


def _auc(episodes_frames: np.ndarray, values: np.ndarray, until: float) -> float:
    """Mean of a per-episode value over frames 0..``until`` (the area under its curve divided by ``until``)."""
    if len(values) == 0:
        return float("nan")
    grid = np.linspace(0, until, 201)
    index = np.searchsorted(episodes_frames, grid, side="right") - 1
    curve = np.where(index >= 0, values[np.clip(index, 0, None)], values[0])
    return float(np.trapezoid(curve, grid) / until)


def run_row(folder: Path, preset: str, seed: int, budget: int) -> dict[str, Any]:
    episodes = read_episodes(folder)
    final = episodes.frames >= (1 - FINAL_FRACTION) * budget
    row: dict[str, Any] = {"preset": preset, "seed": seed, "frames": trained_frames(folder), "episodes": len(episodes)}
    row["final_reward"] = float(np.mean(episodes.reward[final])) if final.any() else float("nan")
    row["final_distance"] = float(np.mean(episodes.distance[final])) if final.any() else float("nan")
    row["final_coverage"] = float(np.mean(episodes.coverage[final])) if final.any() else float("nan")
    row["auc_reward"] = _auc(episodes.frames, episodes.reward, budget)
    row["early_auc_reward"] = _auc(episodes.frames, episodes.reward, EARLY_FRACTION * budget)
    row["auc_distance"] = _auc(episodes.frames, episodes.distance, budget)
    row["early_auc_distance"] = _auc(episodes.frames, episodes.distance, EARLY_FRACTION * budget)
    row["hours"] = read_trained(folder).get("seconds", float("nan")) / 3600
    return row | eval_columns(folder)


def _decimals(value: float, figures: int) -> int:
    """Decimal places that show ``value`` to ``figures`` significant figures."""
    return max(0, figures - 1 - math.floor(math.log10(abs(value)))) if value else figures


def _mean_and_spread(values: np.ndarray) -> str:
    """The mean and, over two or more seeds, the sample s.d., both to the place of the s.d.'s second figure
    (at most the mean's third)."""
    mean = float(values.mean())
    decimals = _decimals(mean, 3)
    if len(values) < 2:
        return f"{mean:.{decimals}f}"
    spread = float(values.std(ddof=1))
    decimals = min(decimals, _decimals(spread, 2)) if spread else decimals
    return f"{mean:.{decimals}f} ± {spread:.{decimals}f}"


def summarize(
    root: Path, seeds: int, budget: int, csv_path: Path, markdown_path: Path, claims_path: Path | None = None
) -> list[dict[str, Any]]:
    """One CSV row per finished run, a Markdown table of mean ± sample standard deviation over seeds per
    preset with the hours of training they took, and (to ``claims_path``) the paper's statements checked."""
    rows = [
        run_row(run_folder(root, preset, seed), preset, seed, budget)
        for preset in PRESETS
        for seed in range(seeds)
        if trained_frames(run_folder(root, preset, seed)) >= budget
    ]
    columns = table_columns()
    write_study_rows(csv_path, STUDY, rows, ("preset", "seed", "frames", "episodes", "hours", *columns))
    lines = [
        "| model | runs | " + " | ".join(columns.values()) + " |",
        "|---|---|" + "---|" * len(columns),
    ]
    groups = [(model_name(preset), [r for r in rows if r["preset"] == preset], True) for preset in PRESETS]
    groups += [
        (f"baseline: {name}", [baseline_row(root / "baselines" / name)], False)
        for name in WANDER_BASELINES
        if read_eval(root / "baselines" / name) is not None
    ]
    for title, mine, trained in groups:
        if not mine:
            continue
        cells = []
        for column in columns:
            values = np.array([r[column] for r in mine], dtype=float)
            values = values[~np.isnan(values)]
            cells.append(_mean_and_spread(values) if len(values) else "–")
        runs = len(mine) if trained else "–"
        lines.append(f"| {title} | {runs} | " + " | ".join(cells) + " |")
    hours = sum(r["hours"] for r in rows)
    lines.append(f"\n{len(rows)} finished runs of {budget:,} frames; {hours:.1f} hours of training in all.")
    lines.append(f"\n{TABLE_LEGEND}")
    markdown_path.write_text("\n".join(lines) + "\n")
    if claims_path is not None:
        write_claims(rows, claims_path)
    return rows
