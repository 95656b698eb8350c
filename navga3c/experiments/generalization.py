"""``navga3c experiment generalization``: how runs drive maps they never trained on.

The held-out set (:class:`HeldOut`): the shipped ``maze`` and ``office`` and the first 20 procedural
test maps (seeds 0, 1, ...; no training ever draws them), every episode from a random start pose and at
most 1,000 steps. Each run (and, as reference rows, the wall-follower and random baselines) is
evaluated on each map family; the table gives success rate, coverage, collisions per km and the largest
displacement per family. Each run's results are written to its folder as ``generalization.json``, the
baselines' to ``<out folder>/baselines/<name>.json``; what is there already is not driven again.

The study (:func:`train_study`) trains presets × seeds on the procedural training maps with domain
randomization and random starts (:data:`STUDY_SETTINGS`), one frame budget for all, into
``experiments/generalization-study/<preset>-s<seed>/``, resumable like Table I and on a Ray cluster with the
same executor, and evaluates each finished run on the held-out set. :func:`summarize_study` puts the study's
finished runs into ``runs.csv`` (study ``generalization``), a table of mean ± s.d. over seeds per preset and
map family, each preset compared with NavGA3C and with the preset before it by the statement checks'
two-standard-error rule (:func:`navga3c.experiments.claims.compared`), and a figure.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from functools import partial
from itertools import pairwise
from pathlib import Path
from typing import Any

import numpy as np

from navga3c.envs.metrics import success_rule
from navga3c.evaluation.episodes import PROCEDURAL, VALIDATION
from navga3c.evaluation.evaluate import evaluate, evaluate_baseline
from navga3c.experiments.claims import compared
from navga3c.experiments.report import embed_generated
from navga3c.experiments.runs import read_episodes, read_trained, write_study_rows
from navga3c.experiments.sweep import RunExecutor, record_finished, run_folder, runs_at_budget, train_and_evaluate
from navga3c.ga3c.config import merged
from navga3c.model.presets import model_name

STUDY = "generalization"  # the study's rows in runs.csv
SEED = 30_000
RESULT_FILE = "generalization.json"
GREEDY_RESULT_FILE = "generalization-greedy.json"
VALIDATION_FILE = "validation.json"
REFERENCE_BASELINES = ("wall-follower", "random")
STUDY_SETTINGS: dict[str, Any] = {"map": PROCEDURAL, "random_start": True, "sim": {"randomize": {"enabled": True}}}
# NavGA3C alone, with depth from the LSTM, with both depths, and with both depths and position.
STUDY_PRESETS = ("none", "d2", "d1d2", "d1d2p")
COLUMNS = {  # title → (metrics key, format)
    "success": ("success_rate", "{:.0%}"),
    "no collision": ("collision_rate", "{:.0%}"),
    "cells": ("mean_coverage_cells", "{:.1f}"),
    "collisions/km": ("collisions_per_km", "{:.1f}"),
    "max displacement m": ("mean_max_displacement_m", "{:.1f}"),
}


def _summary(metrics: dict[str, Any]) -> dict[str, Any]:
    kept = ("episodes", "coverage_cell_m")
    return {key: metrics[key] for key, _ in COLUMNS.values()} | {key: metrics[key] for key in kept}


def _grid(results: list[dict[str, Any]]) -> float | None:
    """The coverage grid the results were scored on (None: the map's own grid, before the fixed one)."""
    cells = {r.get("coverage_cell_m") for r in results}
    if len(cells) > 1:
        raise ValueError(f"results scored on different coverage grids ({cells}) cannot share a table")
    return cells.pop() if cells else None


@dataclass(frozen=True)
class HeldOut:
    """The held-out maps (map → episodes; ``procedural``: one episode per test map), the step limit, and
    whether runs take their most likely action instead of sampling one (results kept apart)."""

    families: dict[str, int] = field(default_factory=lambda: {"maze": 10, "office": 10, PROCEDURAL: 20})
    max_steps: int = 1000
    greedy: bool = False
    file: str | None = None  # where a run's results go (default: by ``greedy``)

    @property
    def result_file(self) -> str:
        return self.file or (GREEDY_RESULT_FILE if self.greedy else RESULT_FILE)


# The maps choices are made on: 20 procedural validation maps (seeds 1000, 1001, ...), never trained on and
# never in the held-out test set.
VALIDATION_SET = HeldOut(families={VALIDATION: 20}, file=VALIDATION_FILE)


def run_results(run_dir: Path, held_out: HeldOut) -> dict[str, dict[str, Any]]:
    path = run_dir / held_out.result_file
    if not path.is_file():
        results = {
            family: _summary(evaluate(run_dir, episodes, greedy=held_out.greedy, random_start=True, seed=SEED,
                                      map=family, max_steps=held_out.max_steps, write=False))
            for family, episodes in held_out.families.items()
        }  # fmt: skip
        path.write_text(json.dumps(results, indent=2))
    return json.loads(path.read_text())


def baseline_results(name: str, folder: Path, held_out: HeldOut) -> dict[str, dict[str, Any]]:
    path = folder / "baselines" / f"{name}.json"
    if not path.is_file():
        results = {
            family: _summary(evaluate_baseline(name, None, family, episodes, random_start=True, seed=SEED,
                                               max_steps=held_out.max_steps))
            for family, episodes in held_out.families.items()
        }  # fmt: skip
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(results, indent=2))
    return json.loads(path.read_text())


def markdown(rows: dict[str, dict[str, dict[str, Any]]], held_out: HeldOut) -> str:
    """One line per run or baseline and map family."""
    lines = ["| policy | maps | " + " | ".join(COLUMNS) + " |", "|---|---|" + "---:|" * len(COLUMNS)]
    for name, families in rows.items():
        for family, metrics in families.items():
            cells = []
            for title, (key, fmt) in COLUMNS.items():
                value = 1 - metrics[key] if title == "no collision" else metrics[key]
                cells.append(fmt.format(value))
            label = f"{family} ({metrics['episodes']} test maps)" if family == PROCEDURAL else family
            lines.append(f"| {name} | {label} | " + " | ".join(cells) + " |")
    lines.append("")
    lines.append(
        f"Episodes of at most {held_out.max_steps} steps from random start poses, "
        f"{'the most likely action' if held_out.greedy else 'actions sampled from the policy'} "
        f"(`navga3c experiment generalization`); success: "
        f"{success_rule(_grid([m for families in rows.values() for m in families.values()]))}."
    )
    return "\n".join(lines) + "\n"


def generalization(run_dirs: list[Path], out: Path, held_out: HeldOut | None = None) -> str:
    """Evaluate ``run_dirs`` and the reference baselines on the held-out set; write and return the table."""
    held_out = held_out or HeldOut()
    suffix = " (greedy)" if held_out.greedy else ""
    rows = {run.name + suffix: run_results(run, held_out) for run in run_dirs}
    rows |= {f"baseline: {name}": baseline_results(name, out.parent, held_out) for name in REFERENCE_BASELINES}
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(markdown(rows, held_out))
    return out.read_text()


def held_out_evaluation(folder: Path, seed: int, held_out: HeldOut) -> None:
    """Record a finished study run and evaluate it on the validation maps and on the held-out set, once."""
    record_finished(folder)
    run_results(folder, VALIDATION_SET)
    run_results(folder, held_out)


def chosen_runs(rows: list[dict[str, Any]], presets: tuple[str, ...]) -> dict[str, str]:
    """The run of each preset whose weights the study keeps, chosen on the validation maps alone: the highest
    validation success, then the fewest collisions per km there. Runs without validation results are not
    candidates."""
    chosen = {}
    for preset in presets:
        candidates = [row for row in rows if row["preset"] == preset and row.get("validation_success_rate") is not None]
        if candidates:
            best = max(candidates, key=lambda r: (r["validation_success_rate"], -r["validation_collisions_per_km"]))
            chosen[preset] = f"{preset}-s{best['seed']}"
    return chosen


def train_study(
    root: Path,
    seeds: int,
    frames: int,
    overrides: dict[str, Any],
    presets: tuple[str, ...] = STUDY_PRESETS,
    max_runs: int | None = None,
    executor: RunExecutor | None = None,
    held_out: HeldOut | None = None,
) -> tuple[int, list[Path]]:
    """Train the study's unfinished runs (at most ``max_runs`` now), evaluate the finished ones on the held-out
    set; the number trained and the finished run folders."""
    settings = merged(STUDY_SETTINGS, overrides)
    evaluation = partial(held_out_evaluation, held_out=held_out or HeldOut())
    trained, _ = train_and_evaluate(root, seeds, frames, settings, presets, evaluation, max_runs, executor)
    folders = [run_folder(root, preset, seed) for seed in range(seeds) for preset in presets]
    return trained, [folder for folder in folders if (folder / RESULT_FILE).is_file()]


# The study's table: metrics key → (title, better when higher, decimals).
STUDY_METRICS = {
    "success_rate": ("success", True, 2),
    "collisions_per_km": ("collisions/km", False, 1),
    "mean_coverage_cells": ("cells", True, 1),
}


def study_rows(root: Path, seeds: int, frames: int, presets: tuple[str, ...]) -> list[dict[str, Any]]:
    """One row per study run that has trained ``frames`` and been evaluated on the held-out set: its
    training counts and, per map family, the held-out metrics (``<family>_<metric>``)."""
    rows = []
    for folder, seed in runs_at_budget(root, seeds, frames, presets):
        path = folder / RESULT_FILE
        if not path.is_file():
            continue
        trained = read_trained(folder)
        row: dict[str, Any] = {"preset": folder.name.rsplit("-s", 1)[0], "seed": seed,
                               "frames": trained.get("frames"), "episodes": len(read_episodes(folder)),
                               "hours": trained.get("seconds", float("nan")) / 3600}  # fmt: skip
        for family, metrics in json.loads(path.read_text()).items():
            row |= {f"{family}_{key}": metrics[key] for key in STUDY_METRICS}
            row["coverage_cell_m"] = metrics.get("coverage_cell_m")
        validation = folder / VALIDATION_FILE
        for key in STUDY_METRICS:
            row[f"validation_{key}"] = (
                json.loads(validation.read_text())[VALIDATION][key] if validation.is_file() else None
            )
        rows.append(row)
    return rows


def _values(rows: list[dict[str, Any]], preset: str, column: str) -> np.ndarray:
    return np.array([row[column] for row in rows if row["preset"] == preset], dtype=float)


def comparison_pairs(presets: tuple[str, ...]) -> list[tuple[str, str]]:
    """Each preset against NavGA3C, then each against the preset listed before it (what one more
    auxiliary task adds: D1D2 against D2, D1D2P against D1D2)."""
    pairs = [(preset, "none") for preset in presets if preset != "none"]
    return pairs + [(later, earlier) for earlier, later in pairwise(presets) if earlier != "none"]


def study_markdown(
    rows: list[dict[str, Any]], presets: tuple[str, ...], baselines: dict[str, dict[str, dict[str, Any]]],
    held_out: HeldOut, frames: int,
) -> str:  # fmt: skip
    """The study's table (mean ± s.d. over seeds per preset and family, the baselines as reference rows)
    and the comparisons of :func:`comparison_pairs` per family and metric."""
    families = list(held_out.families)
    header = [f"{family} {title}" for family in families for title, _, _ in STUDY_METRICS.values()]
    lines = ["| model | runs | " + " | ".join(header) + " |", "|---|---|" + "---:|" * len(header)]
    for preset in presets:
        count = len(_values(rows, preset, "seed"))
        if not count:
            continue
        cells = []
        for family in families:
            for key, (_, _, decimals) in STUDY_METRICS.items():
                values = _values(rows, preset, f"{family}_{key}")
                spread = f" ± {values.std(ddof=1):.{decimals}f}" if len(values) > 1 else ""
                cells.append(f"{values.mean():.{decimals}f}{spread}")
        lines.append(f"| {model_name(preset)} | {count} | " + " | ".join(cells) + " |")
    for name, results in baselines.items():
        cells = [f"{results[f][key]:.{d}f}" for f in families for key, (_, _, d) in STUDY_METRICS.items()]
        lines.append(f"| baseline: {name} | – | " + " | ".join(cells) + " |")
    hours = sum(row["hours"] for row in rows)
    lines += ["", f"{len(rows)} finished runs of {frames:,} frames; {hours:.1f} hours of training in all. "
              f"Held-out episodes of at most {held_out.max_steps} steps from random start poses, actions sampled; "
              f"success: {success_rule(_grid(rows))}.", ""]  # fmt: skip
    lines += ["| comparison | maps | first | second | difference ± s.e. | verdict |", "|---|---|---|---|---|---|"]
    for preset, other in comparison_pairs(presets):
        if not len(_values(rows, preset, "seed")) or not len(_values(rows, other, "seed")):
            continue
        for family in families:
            for key, (title, higher, decimals) in STUDY_METRICS.items():
                if key == "mean_coverage_cells":
                    continue
                first, second = _values(rows, preset, f"{family}_{key}"), _values(rows, other, f"{family}_{key}")
                cells = compared(first, second, decimals=decimals, lower_is_better=not higher)
                name = f"{model_name(preset)} better than {model_name(other)}, {title}"
                lines.append(f"| {name} | {family} | " + " | ".join(cells) + " |")
    lines += ["", "Better: a higher success rate, fewer collisions per km. A comparison agrees when the difference "
              "of the means is more than two standard errors in the stated direction, contradicts when it is that "
              "far the other way; `within the spread` means the seeds cannot tell."]  # fmt: skip
    chosen = chosen_runs(rows, presets)
    kept = ", ".join(f"{model_name(p)}: `{run}`" for p, run in chosen.items()) or "none (no run has validation results)"
    lines += ["", f"Chosen on the {VALIDATION_SET.families[VALIDATION]} validation maps (success, then fewer "
              f"collisions per km there), the run of each preset whose weights are kept: {kept}."]  # fmt: skip
    return "\n".join(lines) + "\n"


def summarize_study(
    root: Path, seeds: int, frames: int, presets: tuple[str, ...], out: Path, held_out: HeldOut | None = None
) -> list[dict[str, Any]]:
    """Write the study's rows into ``out/runs.csv``, its table and comparisons to ``out/generalization-study.md``
    (and into ``out/results.md`` where it has the section) and its figure to ``out/figures/generalization.png``;
    the baselines are evaluated once into ``root/baselines/``. Returns the rows."""
    from navga3c.experiments.plots import plot_study

    held_out = held_out or HeldOut()
    rows = study_rows(root, seeds, frames, presets)
    baselines = {name: baseline_results(name, root, held_out) for name in REFERENCE_BASELINES}
    columns = [f"{family}_{key}" for family in (*held_out.families, "validation") for key in STUDY_METRICS]
    write_study_rows(out / "runs.csv", STUDY, rows, ("preset", "seed", "frames", "episodes", "hours", *columns))
    table = out / "generalization-study.md"
    table.write_text(study_markdown(rows, presets, baselines, held_out, frames))
    if rows:
        plot_study(rows, presets, list(held_out.families), baselines, out / "figures" / "generalization.png")
    embed_generated(out / "results.md", {"generalization-study": table})
    return rows
