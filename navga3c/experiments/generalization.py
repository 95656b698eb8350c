"""``navga3c experiment generalization``: how runs drive maps they never trained on.

The held-out set :data:`BUILDINGS` (a :class:`~navga3c.experiments.studies.HeldOut`): the shipped ``maze``
and ``office`` and the test maps (seeds 0, 1, ...; no training ever draws them) of every procedural family
(corridors, slots, halls, rooms, mixed: docs/maps.md; not the later mazes: the set is as it was defined),
50 episodes each, every episode from a random start pose and at most 1,000 steps. Each run (and, as
reference rows, the dynamic-window planner, the wall-follower and random) is evaluated on each map family,
the families in parallel over the cores; the table gives success rate, the collision-free rate with its 95%
interval, coverage, collisions per km with its interval and the largest displacement per family. Each run's
results are written to its folder as ``buildings.json``, the baselines' to
``<out folder>/baselines/<name>-buildings.json``; what is there already is not driven again.

The studies (run by :mod:`navga3c.experiments.studies`), presets × seeds on procedural training maps with
domain randomization and random starts, one frame budget for all:

- :data:`GENERALIZATION`: trained on corridor maps into ``experiments/generalization-study/``, chosen on
  the 20 corridor validation maps, judged on maze, office and 20 corridor test maps (the first set,
  :data:`CORRIDORS`, its results ``generalization.json``);
- :data:`SAFE_DRIVING`: trained on every family (``procedural:all``) into ``experiments/generalization/``,
  chosen on 20 validation maps of each family (:data:`BUILDINGS_VALIDATION`), judged on :data:`BUILDINGS` by
  the share of episodes without a collision, collisions per km and coverage;
- :data:`SAFE_DRIVING_SPIN`: the same with the robot's spins in place (``spin_in_place``), its runs kept
  into ``experiments/safe-driving-spin/`` and its baselines (the dynamic-window planner among them) given
  the spins too.
- :data:`SAFE_DRIVING_SHIELD`: runs of that recipe trained behind the lidar safety shield
  (``shield.enabled``), kept into ``experiments/safe-driving-shield/``, each checkpoint chosen and judged
  behind the shield (as the robot is deployed), against the spin study's baselines on their own;
- :data:`SAFE_DRIVING_MAZES`: the same recipe trained on the mazes too (``procedural:all+mazes``), kept into
  ``experiments/safe-driving-mazes/``, chosen on the validation maps of all six families and judged on
  :data:`BUILDINGS_AND_MAZES` (the held-out buildings and 50 test mazes), beside baselines of its own.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from navga3c.envs.metrics import success_rule
from navga3c.evaluation.episodes import PROCEDURAL, VALIDATION, generated_set
from navga3c.experiments.keeping import acting_mark, episode_pictures, kept_curve, kept_held_out, kept_runs
from navga3c.experiments.plots import Panel
from navga3c.experiments.report import embed_generated
from navga3c.experiments.studies import HeldOut, Study, baseline_results, run_results
from navga3c.ga3c.config import TrainConfig
from navga3c.ga3c.run_folder import RunFolder
from navga3c.ga3c.trained import has_weights
from navga3c.sim.map_sources import procedural_families
from navga3c.sim.procedural import ALL_FAMILIES

STUDY = "generalization"  # the study's rows in runs.csv
RESULT_FILE = "generalization.json"
VALIDATION_FILE = "validation.json"
REFERENCE_BASELINES = ("dwa", "wall-follower", "random")
STUDY_SETTINGS: dict[str, Any] = {"map": PROCEDURAL, "random_start": True, "sim": {"randomize": {"enabled": True}}}
# NavGA3C alone, with depth from the LSTM, with both depths, and with both depths and position.
STUDY_PRESETS = ("none", "d2", "d1d2", "d1d2p")
COLUMNS = {  # title → (metrics key, format)
    "success": ("success_rate", "{:.0%}"),
    "no collision": ("collision_free_rate", "{:.0%}"),
    "cells": ("mean_coverage_cells", "{:.1f}"),
    "collisions/km": ("collisions_per_km", "{:.1f}"),
    "max displacement m": ("mean_max_displacement_m", "{:.1f}"),
}
INTERVALS = {"no collision": "collision_free_rate_ci95", "collisions/km": "collisions_per_km_ci95"}
EPISODES_PER_FAMILY = 50
# The held-out set of the safe-driving bar and of the table of given runs, and the maps its choices are made on.
BUILDINGS = HeldOut(
    {"maze": EPISODES_PER_FAMILY, "office": EPISODES_PER_FAMILY,
     **{generated_set(PROCEDURAL, family): EPISODES_PER_FAMILY for family in ALL_FAMILIES}},
    file="buildings.json",
)  # fmt: skip
BUILDINGS_VALIDATION = HeldOut(
    {generated_set(VALIDATION, family): 20 for family in ALL_FAMILIES}, file="buildings-validation.json"
)
CORRIDORS = HeldOut()  # the first held-out set: maze and office 10 episodes each, 20 corridor test maps


def _grid(results: list[dict[str, Any]]) -> float | None:
    """The coverage grid the results were scored on (None: the map's own grid, before the fixed one)."""
    cells = {r.get("coverage_cell_m") for r in results}
    if len(cells) > 1:
        raise ValueError(f"results scored on different coverage grids ({cells}) cannot share a table")
    return cells.pop() if cells else None


# The maps choices are made on: 20 procedural validation maps (seeds 1000, 1001, ...), never trained on and
# never in the held-out test set.
VALIDATION_SET = HeldOut(families={VALIDATION: 20}, file=VALIDATION_FILE)


def _success_note(rows: list[dict[str, Any]]) -> str:
    return f"success: {success_rule(_grid(rows))}."


GENERALIZATION = Study(
    name=STUDY,
    settings=STUDY_SETTINGS,
    presets=STUDY_PRESETS,
    held_out=CORRIDORS,
    validation=VALIDATION_SET,
    metrics={
        "success_rate": ("success", True, 2),
        "collisions_per_km": ("collisions/km", False, 1),
        "mean_coverage_cells": ("cells", True, 1),
    },  # fmt: skip
    baselines=("wall-follower", "random"),
    footnote=_success_note,
)
SAFE_DRIVING = Study(
    name="safe-driving",
    settings={**STUDY_SETTINGS, "map": f"{PROCEDURAL}:all", "spin_in_place": False},
    presets=("d1d2n",),
    held_out=BUILDINGS,
    validation=BUILDINGS_VALIDATION,
    metrics={
        "collision_free_rate": ("no collision", True, 2),
        "collisions_per_km": ("collisions/km", False, 1),
        "mean_coverage_cells": ("cells", True, 1),
    },  # fmt: skip
    baselines=REFERENCE_BASELINES,
    footnote=lambda rows: "coverage: cells of the 0.5 m grid visited.",
)
SAFE_DRIVING_SPIN = replace(
    SAFE_DRIVING, name="safe-driving-spin", settings={**SAFE_DRIVING.settings, "spin_in_place": True}
)
SAFE_DRIVING_SHIELD = replace(
    SAFE_DRIVING_SPIN, name="safe-driving-shield", shield=True, baselines_root=Path("experiments/safe-driving-spin")
)
BUILDINGS_AND_MAZES = replace(
    BUILDINGS, families={**BUILDINGS.families, generated_set(PROCEDURAL, "mazes"): EPISODES_PER_FAMILY},
    file="buildings-mazes.json",
)  # fmt: skip
SAFE_DRIVING_MAZES = replace(
    SAFE_DRIVING_SHIELD, name="safe-driving-mazes", held_out=BUILDINGS_AND_MAZES, baselines_root=None,
    settings={**SAFE_DRIVING_SHIELD.settings, "map": "procedural:all+mazes"},
)  # fmt: skip


def markdown(rows: dict[str, dict[str, dict[str, Any]]], held_out: HeldOut, acting: str | None = None) -> str:
    """One line per run or baseline and map family; ``acting`` says how the runs chose their actions (default:
    as ``held_out`` says)."""
    lines = ["| policy | maps | " + " | ".join(COLUMNS) + " |", "|---|---|" + "---:|" * len(COLUMNS)]
    for name, families in rows.items():
        for family, metrics in families.items():
            cells = []
            for title, (key, fmt) in COLUMNS.items():
                value = metrics[key] if key in metrics else 1 - metrics["collision_rate"]  # results before the rate
                interval = metrics.get(INTERVALS.get(title, ""))
                spread = f" ({fmt.format(interval[0])}–{fmt.format(interval[1])})" if interval else ""
                if f"{key}_sd" in metrics:  # a mean over seeds
                    spread = f" ± {fmt.format(metrics[f'{key}_sd'])}"
                cells.append(fmt.format(value) + spread)
            label = f"{family} ({metrics['episodes']} test maps)" if family.startswith(PROCEDURAL) else family
            lines.append(f"| {name} | {label} | " + " | ".join(cells) + " |")
    lines.append("")
    lines.append(
        f"Episodes of at most {held_out.max_steps} steps from random start poses, "
        f"{acting or ('the most likely action' if held_out.greedy else 'actions sampled from the policy')} "
        f"(`navga3c experiment generalization`); in brackets the 95% intervals, after ± the s.d. over seeds; "
        f"success: "
        f"{success_rule(_grid([m for families in rows.values() for m in families.values()]))}."
    )
    return "\n".join(lines) + "\n"


def generalization(run_dirs: list[Path], out: Path, held_out: HeldOut | None = None) -> str:
    """Evaluate ``run_dirs`` and the reference baselines on the held-out set (default :data:`BUILDINGS`); write
    and return the table."""
    held_out = held_out or BUILDINGS
    suffix = " (greedy)" if held_out.greedy else ""
    rows = {run.name + suffix: run_results(run, held_out) for run in run_dirs}
    rows |= {f"baseline: {name}": baseline_results(name, out.parent, held_out) for name in REFERENCE_BASELINES}
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(markdown(rows, held_out))
    return out.read_text()


SAFE_PANELS: tuple[Panel, ...] = (
    ("collision_free_rate", None, "validation episodes without a collision", True),
    ("collisions_per_km", None, "collisions per km on validation maps", False),
    ("mean_coverage_cells", "coverage_cells", "cells covered", False),
)
BAR_FREE_RATE, BAR_PER_KM = 0.95, 2.0  # the safe-driving bar, on the mean over seeds of every held-out family


def over_seeds(results: list[dict[str, dict[str, Any]]]) -> dict[str, dict[str, Any]]:
    """Per map family (the same episodes, scored on the same coverage grid, for every run) the mean over runs of
    every metric in the table, with its s.d. (``<key>_sd``) where there are several."""
    out = {}
    for family in results[0]:
        values = {key: np.array([r[family][key] for r in results], dtype=float) for key, _ in COLUMNS.values()}
        out[family] = {"episodes": results[0][family]["episodes"],
                       "coverage_cell_m": results[0][family].get("coverage_cell_m"),
                       **{key: float(v.mean()) for key, v in values.items()},
                       **{f"{key}_sd": float(v.std(ddof=1)) for key, v in values.items() if len(v) > 1}}  # fmt: skip
    return out


def bar_lines(mean: dict[str, dict[str, Any]], dwa: dict[str, dict[str, Any]], runs: int) -> list[str]:
    """Which held-out families meet the safe-driving bar: on the mean over the kept runs, at least 95% of
    episodes without a collision, at most 2 collisions per km, coverage at least the DWA planner's."""
    lines = []
    for family, m in mean.items():
        planner = dwa[family]["mean_coverage_cells"]
        checks = [
            (m["collision_free_rate"] >= BAR_FREE_RATE, f"{m['collision_free_rate']:.0%} without a collision"),
            (m["collisions_per_km"] <= BAR_PER_KM, f"{m['collisions_per_km']:.1f} collisions/km"),
            (m["mean_coverage_cells"] >= planner, f"{m['mean_coverage_cells']:.1f} cells, the planner {planner:.1f}"),
        ]
        misses = [text for ok, text in checks if not ok]
        lines.append(f"- {family}: " + ("met" if not misses else "not met (" + "; ".join(misses) + ")"))
    met = sum(line.endswith(": met") for line in lines)
    head = (f"The bar (mean over {runs} kept run{'s' if runs > 1 else ''}: ≥ {BAR_FREE_RATE:.0%} of episodes "
            f"without a collision, ≤ {BAR_PER_KM:g} collisions per km, coverage at least the dynamic-window "
            f"planner's) is met on {met} of {len(lines)} held-out families:")  # fmt: skip
    return [head, "", *lines]


def _caption(episode: dict[str, Any]) -> str:
    outcome = "collision" if episode["collided"] else "no collision"
    return f"{episode['map']}: {outcome}, {episode['path_m']:.1f} m, {episode['coverage_cells']} cells"


def safe_driving_summary(root: Path, docs: Path, study: Study = SAFE_DRIVING) -> str:
    """The runs kept under ``root`` on the held-out buildings, each acting as chosen on the validation maps,
    their mean over seeds and the reference baselines (``docs/NAME.md``, NAME the study's, put into
    ``results.md`` where it has the section), with which families meet the bar; the figures: collision-free
    rate, collisions per km and coverage per family (``figures/NAME.png``), the runs' checkpoints on the
    validation maps against minutes (``figures/NAME-curve.png``) and the first eight episodes of the first
    kept run whose weights are in its folder, on the family it collides most on (``figures/NAME-episodes.png``,
    left as it was where no kept run has its weights). The table."""
    from navga3c.experiments.plots import plot_checkpoint_curves, plot_study

    kept = kept_runs(root)
    if not kept:
        raise FileNotFoundError(f"no kept runs under {root} (navga3c experiment generalization --keep RUN)")
    held_outs = {folder: kept_held_out(folder, study) for folder in kept}
    results = {folder: run_results(folder, held_out) for folder, held_out in held_outs.items()}
    rows = {folder.name + acting_mark(held_outs[folder]): families
            for folder, families in results.items()}  # fmt: skip
    mean = over_seeds(list(results.values()))
    if len(kept) > 1:
        rows[f"mean of {len(kept)} runs"] = mean
    baselines = {name: baseline_results(name, study.baselines_root or root, study.held_out,
                                        spin_in_place=study.spin_in_place)
                 for name in study.baselines}  # fmt: skip
    rows |= {f"baseline: {name}": families for name, families in baselines.items()}
    table = markdown(rows, study.held_out, acting="each run acting as chosen on the validation maps (greedy: "
                     "its most likely action, else sampled)")  # fmt: skip
    table += "\n" + "\n".join(bar_lines(mean, baselines["dwa"], len(kept))) + "\n"
    docs.mkdir(parents=True, exist_ok=True)
    (docs / f"{study.name}.md").write_text(table)
    embed_generated(docs / "results.md", {study.name: docs / f"{study.name}.md"})
    figures = docs / "figures"
    study_rows = [{"preset": TrainConfig.load(RunFolder(folder).config).model,
                   **{f"{family}_{key}": m[key] for family, m in families.items() for key in study.metrics}}
                  for folder, families in results.items()]  # fmt: skip
    presets = tuple(dict.fromkeys(row["preset"] for row in study_rows))
    panels = {key: title for key, (title, _, _) in study.metrics.items()}
    plot_study(study_rows, presets, list(study.held_out.families), baselines, figures / f"{study.name}.png", panels)
    spins = " with the spins in place" if study.spin_in_place else ""
    shield = ", trained and judged behind the lidar safety shield" if study.shield else ""
    families = ", ".join(procedural_families(study.settings["map"]) or ())
    plot_checkpoint_curves([(folder, *kept_curve(folder)) for folder in kept], SAFE_PANELS,
                           f"safe driving{spins}{shield}: runs on the {families} maps, checkpoints judged on "
                           "validation maps", figures / f"{study.name}-curve.png")  # fmt: skip
    # the first kept run with weights here to drive; else the first, whose pictures then stay as they were
    pictured = next((folder for folder in kept if has_weights(folder)), kept[0] if kept else None)
    if pictured is not None:
        worst = min(results[pictured], key=lambda family: results[pictured][family]["collision_free_rate"])
        episode_pictures(pictured, held_outs[pictured], worst, 8, figures / f"{study.name}-episodes.png", _caption)
    return table
