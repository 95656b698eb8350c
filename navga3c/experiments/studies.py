"""Studies of how runs do on maps they never trained on: presets × seeds trained on procedural maps, each
chosen on validation maps and judged once on held-out ones, summarised with the spread over seeds.

A :class:`Study` says what is trained (settings, presets), where it is judged (:class:`HeldOut` sets:
the validation maps for choices, the held-out maps for the table), by which metrics, and against which
baselines. :func:`train_study` trains its unfinished runs (resumable, one sitting at a time, on a Ray
cluster with the same executor as Table I) and evaluates each finished run on both sets, once;
:func:`summarize_study` puts the finished runs into ``runs.csv`` (under the study's name), a table of
mean ± s.d. over seeds per preset and map family with the baselines as reference rows, each preset
compared with NavGA3C and with the preset before it by the statement checks' two-standard-error rule
(:func:`navga3c.experiments.claims.compared`), and a figure. The studies:
:data:`navga3c.experiments.generalization.GENERALIZATION` (the wander task) and
:data:`navga3c.experiments.pointnav.POINTNAV`.
"""

from __future__ import annotations

import json
import multiprocessing as mp
import os
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field, replace
from functools import partial
from itertools import pairwise
from pathlib import Path
from typing import Any

import numpy as np
from rich.console import Console

from navga3c.envs.shield import ShieldSettings
from navga3c.evaluation.episodes import PROCEDURAL, VALIDATION, generated_set
from navga3c.evaluation.evaluate import evaluate, evaluate_baseline
from navga3c.experiments.claims import compared
from navga3c.experiments.report import embed_generated
from navga3c.experiments.runs import read_episodes, read_trained, write_study_rows, write_trained
from navga3c.experiments.sweep import RunExecutor, record_finished, run_folder, runs_at_budget, train_and_evaluate
from navga3c.ga3c.checkpoint import load_checkpoint
from navga3c.ga3c.config import merged
from navga3c.lifetime import die_with_parent
from navga3c.model.presets import model_name
from navga3c.sim.map_sources import procedural_families

SEED = 30_000  # of the first held-out episode's start (and goal)


@dataclass(frozen=True)
class HeldOut:
    """Maps to judge on (map → episodes; ``procedural`` and ``validation``: one episode per generated map), the
    step limit, whether runs take their most likely action instead of sampling one, whether they drive
    behind the lidar safety shield (:mod:`navga3c.envs.shield`), and the file each run's results go to."""

    families: dict[str, int] = field(default_factory=lambda: {"maze": 10, "office": 10, PROCEDURAL: 20})
    max_steps: int = 1000
    greedy: bool = False
    file: str | None = None
    shield: ShieldSettings | None = None

    @property
    def result_file(self) -> str:
        return self.file or ("generalization-greedy.json" if self.greedy else "generalization.json")


def _summary(metrics: dict[str, Any]) -> dict[str, Any]:
    return {key: value for key, value in metrics.items() if key != "per_episode"}


def _run_family(run_dir: Path, held_out: HeldOut, family: str, checkpoint: Path | None = None) -> dict[str, Any]:
    episodes = held_out.families[family]
    return _summary(evaluate(run_dir, episodes, greedy=held_out.greedy, random_start=True, seed=SEED, map=family,
                             max_steps=held_out.max_steps, write=False, checkpoint=checkpoint,
                             shield=held_out.shield))  # fmt: skip


def _baseline_family(name: str, task: str, spin_in_place: bool, held_out: HeldOut, family: str) -> dict[str, Any]:
    episodes = held_out.families[family]
    return _summary(evaluate_baseline(name, None, family, episodes, random_start=True, seed=SEED,
                                      max_steps=held_out.max_steps, task=task, spin_in_place=spin_in_place,
                                      shield=held_out.shield))  # fmt: skip


EVAL_PROCESSES = "NAVGA3C_EVAL_PROCESSES"  # environment variable: most processes an evaluation spreads over


def eval_processes() -> int:
    """How many processes an evaluation spreads its jobs over: ``$NAVGA3C_EVAL_PROCESSES``, else one per core."""
    value = os.environ.get(EVAL_PROCESSES)
    if value is None:
        return os.cpu_count() or 1
    if not value.isdigit() or int(value) < 1:
        raise ValueError(f"{EVAL_PROCESSES}={value!r}: give a whole number of processes, at least 1")
    return int(value)


def _in_parallel(job: Callable[[Any], dict[str, Any]], items: list[Any]) -> list[dict[str, Any]]:
    """``job`` for every item, in up to :func:`eval_processes` processes (spawned: each with its own GL
    context); in this process where there is one item or one process. Each episode's result is its own
    however the items are spread (:func:`navga3c.evaluation.episodes.run_episodes`). A line on standard
    error as each item is done, in order (an experiment's evaluations take minutes to hours). Ctrl-C stops
    it at once: the pool's processes are terminated, none is left to finish the items still queued; they die
    with this process if it is killed outright."""
    workers = min(len(items), eval_processes())
    if workers <= 1:
        return _reported(items, map(job, items))
    with mp.get_context("spawn").Pool(workers, die_with_parent, (os.getpid(),)) as pool:  # leaving it terminates them
        return _reported(items, pool.imap(job, items))


def _reported(items: list[Any], results: Iterator[dict[str, Any]]) -> list[dict[str, Any]]:
    """``results`` (those of ``items``, in order) gathered, a progress line printed as each comes."""
    started, console, gathered = time.monotonic(), Console(stderr=True, highlight=False), []
    for item, result in zip(items, results, strict=True):
        gathered.append(result)
        if len(items) > 1:
            minutes = (time.monotonic() - started) / 60
            console.print(f"evaluated {len(gathered)} of {len(items)}: {_label(item)} ({minutes:.1f} min)")
    return gathered


def _label(item: Any) -> str:
    """A map family, a checkpoint or a (checkpoint, family) job, as the progress lines name it."""
    if isinstance(item, tuple):
        return " ".join(_label(part) for part in item)
    return item.name if isinstance(item, Path) else str(item)


def _each_family(job: Callable[[str], dict[str, Any]], families: list[str]) -> dict[str, dict[str, Any]]:
    """``job`` for every family, the families in parallel (:func:`_in_parallel`)."""
    return dict(zip(families, _in_parallel(job, families), strict=True))


def run_results(run_dir: Path, held_out: HeldOut) -> dict[str, dict[str, Any]]:
    """A run's metrics on each map of ``held_out``, evaluated once (then read from its file), the families in
    parallel over the cores."""
    path = run_dir / held_out.result_file
    if not path.is_file():
        results = _each_family(partial(_run_family, run_dir, held_out), list(held_out.families))
        path.write_text(json.dumps(results, indent=2))
    return json.loads(path.read_text())


CHECKPOINT_CURVE = "checkpoint-validation.json"


def validation_for(study: Study, training_map: str, episodes: int | None = None) -> HeldOut:
    """The maps a run of ``study`` trained on ``training_map`` is chosen on: the study's validation maps and
    those of every other procedural family the run trained on (a curriculum that moved on to
    ``procedural:all`` is chosen on every family's validation maps, as many episodes each as the study's
    first), ``episodes`` per family where given (a choice that must see rare collisions needs hundreds),
    results in a file of their own where that changes the study's set."""
    validation = study.validation
    per_family = episodes or next(iter(validation.families.values()))
    families = {family: episodes or n for family, n in validation.families.items()}
    for family in procedural_families(training_map) or ():
        families.setdefault(generated_set(VALIDATION, family), per_family)
    if families == validation.families:
        return validation
    stem = Path(validation.result_file).stem
    wider = "-families" if set(families) != set(validation.families) else ""
    counted = f"-{episodes}" if episodes is not None else ""
    return replace(validation, families=families, file=f"{stem}{wider}{counted}.json")


def checkpoint_curve(run_dir: Path, study: Study, checkpoints: list[Path], validation: HeldOut) -> list[dict[str, Any]]:
    """Each of a run's ``checkpoints`` on ``validation`` (the study's validation maps or more, see
    :func:`validation_for`): its frames, minutes of training and the study's metrics (mean over the
    validation families), in ``CHECKPOINT_CURVE``; checkpoints measured before on the same maps are read
    from there (rows that name no maps were measured on the study's; rows that do not say were driven
    without the shield), the others are judged in parallel over the cores, and the file then holds this
    curve alone (rows of other maps, or driven otherwise, are measured anew when asked for)."""
    path = run_dir / CHECKPOINT_CURVE
    rows = json.loads(path.read_text()) if path.is_file() else []
    shield = validation.shield is not None
    same = [r for r in rows if r.get("validation", study.validation.families) == validation.families
            and r.get("shield", False) == shield]  # fmt: skip
    curve = {row["checkpoint"]: row for row in same}
    jobs = [(c, family) for c in checkpoints if c.name not in curve for family in validation.families]
    results = _in_parallel(partial(_checkpoint_family, run_dir, validation), jobs)
    for checkpoint in {c for c, _ in jobs}:
        mine = [r for (c, _), r in zip(jobs, results, strict=True) if c == checkpoint]
        payload = load_checkpoint(checkpoint)
        curve[checkpoint.name] = {
            "checkpoint": checkpoint.name, "frames": int(payload["frames"]), "minutes": payload["seconds"] / 60,
            **{key: float(np.mean([r[key] for r in mine])) for key in study.metrics},
            "validation": validation.families, "shield": shield,
        }  # fmt: skip
    path.write_text(json.dumps(sorted(curve.values(), key=lambda row: row["frames"]), indent=2))
    return sorted(curve.values(), key=lambda row: row["frames"])


def _checkpoint_family(run_dir: Path, held_out: HeldOut, job: tuple[Path, str]) -> dict[str, Any]:
    checkpoint, family = job
    return _run_family(run_dir, held_out, family, checkpoint)


def keep_checkpoint(run_dir: Path, study: Study, curve: list[dict[str, Any]], checkpoints: dict[str, Path]) -> str:
    """Make the best checkpoint of ``curve`` on the validation maps (:meth:`Study.rank`) the run's ``model.pt``
    and ``trained.json`` (its frames and seconds); the checkpoint's name."""
    best = max(curve, key=study.rank)
    write_trained(run_dir, load_checkpoint(checkpoints[best["checkpoint"]]))
    return str(best["checkpoint"])


def baseline_results(
    name: str, folder: Path, held_out: HeldOut, task: str = "wander", spin_in_place: bool = False
) -> dict[str, dict[str, Any]]:
    """A baseline's metrics on each map of ``held_out``, evaluated once into ``folder/baselines/NAME-SET.json``
    (SET: the stem of the held-out set's result file; ``NAME-SET-spin.json`` with the spins in place)."""
    spins = "-spin" if spin_in_place else ""
    path = folder / "baselines" / f"{name}-{Path(held_out.result_file).stem}{spins}.json"
    if not path.is_file():
        job = partial(_baseline_family, name, task, spin_in_place, held_out)
        results = _each_family(job, list(held_out.families))
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(results, indent=2))
    return json.loads(path.read_text())


Metric = tuple[str, bool, int]  # title, better when higher, decimals


@dataclass(frozen=True)
class Study:
    """What a study trains, where it judges, by what, against what (see the module docstring)."""

    name: str  # its rows in runs.csv, its table ``<name>-study.md`` and figure ``figures/<name>.png``
    settings: dict[str, Any]  # config fields of every run
    presets: tuple[str, ...]
    held_out: HeldOut
    validation: HeldOut  # the maps every choice is made on
    metrics: dict[str, Metric]  # metrics key → how the table shows it (in order, they choose the kept runs)
    baselines: tuple[str, ...]
    task: str = "wander"
    footnote: Callable[[list[dict[str, Any]]], str] = lambda rows: ""  # what success means, for the table
    shield: bool = False  # its runs are kept (chosen and judged) behind the lidar safety shield, as deployed
    baselines_root: Path | None = None  # another study's folder whose baselines it shares (same maps and robot)
    hours: float | None = None  # a run that has not trained its frames after this many hours is finished there

    def rank(self, metrics: dict[str, Any]) -> tuple[float, ...]:
        """How good a checkpoint or run is by its ``metrics`` (key → value): the study's metrics in order, each the
        larger the better, a tie on one decided by the next (behind the shield, where every checkpoint is
        collision-free, coverage decides)."""
        return tuple(metrics[key] if higher else -metrics[key] for key, (_, higher, _) in self.metrics.items())

    @property
    def spin_in_place(self) -> bool:
        """Whether its runs (and its baselines) turn on the spot; a study that names ``spin_in_place`` in its
        settings keeps only runs that match it."""
        return bool(self.settings.get("spin_in_place", False))


def held_out_evaluation(folder: Path, seed: int, study: Study, held_out: HeldOut) -> None:
    """Record a finished study run and evaluate it on the validation maps and on the held-out set, once."""
    record_finished(folder)
    run_results(folder, study.validation)
    run_results(folder, held_out)


def chosen_runs(study: Study, rows: list[dict[str, Any]], presets: tuple[str, ...]) -> dict[str, str]:
    """The run of each preset to use (the study's pick among its seeds), chosen on the validation maps alone: the
    best by :meth:`Study.rank` of its validation values. Runs without validation results are not candidates."""

    def rank(row: dict[str, Any]) -> tuple[float, ...]:
        return study.rank({key: row[f"validation_{key}"] for key in study.metrics})

    first, chosen = next(iter(study.metrics)), {}
    for preset in presets:
        candidates = [row for row in rows if row["preset"] == preset and row.get(f"validation_{first}") is not None]
        if candidates:
            chosen[preset] = f"{preset}-s{max(candidates, key=rank)['seed']}"
    return chosen


def train_study(
    study: Study,
    root: Path,
    seeds: int,
    frames: int,
    overrides: dict[str, Any],
    presets: tuple[str, ...] | None = None,
    max_runs: int | None = None,
    executor: RunExecutor | None = None,
    held_out: HeldOut | None = None,
) -> tuple[int, list[Path]]:
    """Train the study's unfinished runs (at most ``max_runs`` now), evaluate the finished ones on the validation
    and held-out sets; the number trained and the finished run folders."""
    presets = presets or study.presets
    held_out = held_out or study.held_out
    evaluation = partial(held_out_evaluation, study=study, held_out=held_out)
    trained, _ = train_and_evaluate(
        root, seeds, frames, merged(study.settings, overrides), presets, evaluation, max_runs, executor, study.hours
    )
    folders = [run_folder(root, preset, seed) for seed in range(seeds) for preset in presets]
    return trained, [folder for folder in folders if (folder / held_out.result_file).is_file()]


def study_rows(
    study: Study, root: Path, seeds: int, frames: int, presets: tuple[str, ...], held_out: HeldOut
) -> list[dict[str, Any]]:
    """One row per study run that has reached its budget (``frames``, or the study's cap of hours) and been
    evaluated on the held-out set: its training counts and, per map family, the held-out metrics
    (``<family>_<metric>``), and the validation ones (``validation_<metric>``: the mean over the validation
    set's families)."""
    rows = []
    for folder, seed in runs_at_budget(root, seeds, frames, presets, study.hours):
        path = folder / held_out.result_file
        if not path.is_file():
            continue
        trained = read_trained(folder)
        row: dict[str, Any] = {"preset": folder.name.rsplit("-s", 1)[0], "seed": seed,
                               "frames": trained.get("frames"), "episodes": len(read_episodes(folder)),
                               "hours": trained.get("seconds", float("nan")) / 3600}  # fmt: skip
        for family, metrics in json.loads(path.read_text()).items():
            row |= {f"{family}_{key}": metrics[key] for key in study.metrics}
            row["coverage_cell_m"] = metrics.get("coverage_cell_m")
        validation = folder / study.validation.result_file
        families = list(json.loads(validation.read_text()).values()) if validation.is_file() else []
        row |= {f"validation_{key}": float(np.mean([f[key] for f in families])) if families else None
                for key in study.metrics}  # fmt: skip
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
    study: Study, rows: list[dict[str, Any]], presets: tuple[str, ...],
    baselines: dict[str, dict[str, dict[str, Any]]], held_out: HeldOut, frames: int,
) -> str:  # fmt: skip
    """The study's table (mean ± s.d. over seeds per preset and family, the baselines as reference rows)
    and the comparisons of :func:`comparison_pairs` per family and metric."""
    families = list(held_out.families)
    header = [f"{family} {title}" for family in families for title, _, _ in study.metrics.values()]
    lines = ["| model | runs | " + " | ".join(header) + " |", "|---|---|" + "---:|" * len(header)]
    for preset in presets:
        count = len(_values(rows, preset, "seed"))
        if not count:
            continue
        cells = []
        for family in families:
            for key, (_, _, decimals) in study.metrics.items():
                values = _values(rows, preset, f"{family}_{key}")
                spread = f" ± {values.std(ddof=1):.{decimals}f}" if len(values) > 1 else ""
                cells.append(f"{values.mean():.{decimals}f}{spread}")
        lines.append(f"| {model_name(preset)} | {count} | " + " | ".join(cells) + " |")
    for name, results in baselines.items():
        cells = [f"{results[f][key]:.{d}f}" for f in families for key, (_, _, d) in study.metrics.items()]
        lines.append(f"| baseline: {name} | – | " + " | ".join(cells) + " |")
    hours = sum(row["hours"] for row in rows)
    cap = f" (or {study.hours:g} hours of training, whichever came first)" if study.hours is not None else ""
    short = [f"{r['preset']}-s{r['seed']} ({r['frames']:,})" for r in rows if r.get("frames", frames) < frames]
    stopped = f"; stopped by the clock: {', '.join(short)}" if short else ""
    lines += ["", f"{len(rows)} finished runs of {frames:,} frames{cap}{stopped}; {hours:.1f} hours of training "
              "in all. "
              f"Held-out episodes of at most {held_out.max_steps} steps from random start poses, actions sampled; "
              f"{study.footnote(rows)}", ""]  # fmt: skip
    lines += ["| comparison | maps | first | second | difference ± s.e. | verdict |", "|---|---|---|---|---|---|"]
    compared_metrics = list(study.metrics.items())[:2]
    for preset, other in comparison_pairs(presets):
        if not len(_values(rows, preset, "seed")) or not len(_values(rows, other, "seed")):
            continue
        for family in families:
            for key, (title, higher, decimals) in compared_metrics:
                first, second = _values(rows, preset, f"{family}_{key}"), _values(rows, other, f"{family}_{key}")
                cells = compared(first, second, decimals=decimals, lower_is_better=not higher)
                name = f"{model_name(preset)} better than {model_name(other)}, {title}"
                lines.append(f"| {name} | {family} | " + " | ".join(cells) + " |")
    (_, (first_title, _, _)), (_, (second_title, _, _)) = compared_metrics
    lines += ["", "A comparison agrees when the difference of the means is more than two standard errors in the "
              "stated direction, contradicts when it is that far the other way; `within the spread` means the "
              "seeds cannot tell."]  # fmt: skip
    chosen = chosen_runs(study, rows, presets)
    kept = ", ".join(f"{model_name(p)}: `{run}`" for p, run in chosen.items()) or "none (no run has validation results)"
    lines += ["", f"Chosen on {sum(study.validation.families.values())} validation episodes "
              f"({first_title}, then {second_title} there), the run of each preset to use: "
              f"{kept}."]  # fmt: skip
    return "\n".join(lines) + "\n"


def summarize_study(
    study: Study, root: Path, seeds: int, frames: int, presets: tuple[str, ...], out: Path,
    held_out: HeldOut | None = None,
) -> list[dict[str, Any]]:  # fmt: skip
    """Write the study's rows into ``out/runs.csv``, its table and comparisons to ``out/<name>-study.md`` (and
    into ``out/results.md`` where it has the section) and its figure to ``out/figures/<name>.png``; the
    baselines are evaluated once into ``baselines/`` of the study's ``baselines_root``, else of ``root``.
    Returns the rows."""
    from navga3c.experiments.plots import plot_study

    held_out = held_out or study.held_out
    rows = study_rows(study, root, seeds, frames, presets, held_out)
    baselines_root = study.baselines_root or root
    baselines = {name: baseline_results(name, baselines_root, held_out, study.task) for name in study.baselines}
    families = (*held_out.families, "validation")
    columns = [f"{family}_{key}" for family in families for key in study.metrics]
    write_study_rows(out / "runs.csv", study.name, rows, ("preset", "seed", "frames", "episodes", "hours", *columns))
    table = out / f"{study.name}-study.md"
    table.write_text(study_markdown(study, rows, presets, baselines, held_out, frames))
    if rows:
        panels = {key: title for key, (title, _, _) in study.metrics.items()}
        plot_study(rows, presets, list(held_out.families), baselines, out / "figures" / f"{study.name}.png", panels)
    embed_generated(out / "results.md", {f"{study.name}-study": table})
    return rows
