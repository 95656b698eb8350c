"""An experiment's runs: which are still to train (presets × seeds in one root folder, one frame budget and,
where the experiment sets one, a cap on the hours of training that ends a run short of it),
training them one after another here (or through another executor, such as
:func:`navga3c.cluster.sweep.cluster_executor`), and recording each finished run once. Runs are resumable
and finished ones are skipped, so an experiment can be completed across sittings.
"""

from __future__ import annotations

import shutil
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from navga3c.experiments.runs import compress_logs, read_trained, trained_progress, write_trained
from navga3c.ga3c.checkpoint import load_checkpoint
from navga3c.ga3c.config import TrainConfig, merged
from navga3c.ga3c.run_folder import RunFolder
from navga3c.ga3c.server import GA3C

Evaluation = Callable[[Path, int], None]  # evaluates a finished run (its folder, its seed)


@dataclass
class PlannedRun:
    """One run of an experiment still to be trained (or resumed at ``done`` frames), then evaluated; its
    ``config`` has the frame budget and, under a cap of ``hours``, the time limit of this sitting."""

    folder: Path
    config: TrainConfig
    done: int
    evaluation: Evaluation
    hours: float | None = None

    @property
    def name(self) -> str:
        return f"{self.config.model} seed {self.config.seed}"


RunExecutor = Callable[[list[PlannedRun]], int]  # trains and evaluates the runs; returns how many it finished


def run_folder(root: Path, preset: str, seed: int) -> Path:
    return root / f"{preset}-s{seed}"


def budget_reached(folder: Path, frames: int, hours: float | None = None) -> bool:
    """Whether the run in ``folder`` has trained ``frames``, or ``hours`` of training over all its sittings."""
    return _reached(trained_progress(folder), frames, hours)


def _reached(progress: tuple[int, float], frames: int, hours: float | None) -> bool:
    done, seconds = progress
    return done >= frames or (hours is not None and seconds >= hours * 3600)


def plan_runs(
    root: Path, seeds: int, frames: int, overrides: dict[str, Any], presets: tuple[str, ...], evaluation: Evaluation,
    hours: float | None = None,
) -> list[PlannedRun]:  # fmt: skip
    """The runs of ``presets`` × ``seeds`` under ``root`` that have not reached their budget yet (``frames``, or
    ``hours`` of training where given), seed by seed. A folder that holds a run kept short of the budget without
    its checkpoints (another experiment's, or this one's under a smaller budget) is refused before anything
    trains: it cannot be resumed."""
    planned = []
    for seed in range(seeds):
        for preset in presets:
            folder = run_folder(root, preset, seed)
            progress = trained_progress(folder)
            if _reached(progress, frames, hours):
                continue
            done, seconds = progress
            if done and not RunFolder(folder).checkpoints().paths():
                raise ValueError(
                    f"{folder}: holds a run of {done:,} frames without checkpoints, short of the budget of "
                    f"{frames:,}, which cannot be resumed; train into another --root"
                )
            settings: dict[str, Any] = {"model": preset, "seed": seed, "frames": frames}
            if hours is not None:
                settings["time_limit"] = hours * 3600 - seconds  # this sitting's share of the cap
            planned.append(PlannedRun(folder, TrainConfig(**merged(overrides, settings)), done, evaluation, hours))
    return planned


def runs_at_budget(
    root: Path, seeds: int, frames: int, presets: tuple[str, ...], hours: float | None = None
) -> list[tuple[Path, int]]:
    """(folder, seed) of every run under ``root`` that has reached its budget (``frames``, or ``hours``), seed
    by seed."""
    return [
        (run_folder(root, preset, seed), seed)
        for seed in range(seeds)
        for preset in presets
        if budget_reached(run_folder(root, preset, seed), frames, hours)
    ]


def train_and_evaluate(
    root: Path,
    seeds: int,
    frames: int,
    overrides: dict[str, Any],
    presets: tuple[str, ...],
    evaluation: Evaluation,
    max_runs: int | None = None,
    executor: RunExecutor | None = None,
    hours: float | None = None,
) -> tuple[int, bool]:
    """Train (or resume) at most ``max_runs`` of the unfinished runs (a sitting) with ``executor`` (default:
    :func:`run_here`), each to ``frames`` or, where given, ``hours`` of training, then evaluate every finished
    run (each evaluation skips what it has written before). Returns the number trained and whether all of
    them finished (False: a signal stopped one, and nothing was evaluated)."""
    planned = plan_runs(root, seeds, frames, overrides, presets, evaluation, hours)[:max_runs]
    finished = (executor or run_here)(planned)
    if finished < len(planned):
        return finished, False
    for folder, seed in runs_at_budget(root, seeds, frames, presets, hours):
        evaluation(folder, seed)
        compress_logs(folder)
    return finished, True


def run_here(planned: list[PlannedRun]) -> int:
    """Train and evaluate the runs one after another on this machine; a signal stops the experiment too."""
    for finished, run in enumerate(planned):
        if not train_run(run):
            return finished
        run.evaluation(run.folder, run.config.seed)
    return len(planned)


def train_run(run: PlannedRun) -> bool:
    """Train ``run`` to its frame budget (or its cap of hours); False if a signal stopped it first (it can be
    resumed)."""
    if not run.done:
        _clear_unfinished(run.folder)
    print(f"{run.name}: {'resuming at ' + str(run.done) if run.done else 'starting'} → {run.config.frames} frames")
    assert run.config.frames is not None, "an experiment's run has a frame budget (plan_runs sets it)"
    ga3c = GA3C(run.config, run.folder, resume=run.done > 0)
    reason = ga3c.run()
    if not budget_reached(run.folder, run.config.frames, run.hours):
        print(f"{run.name}: {reason} at {ga3c.stats.frames} frames; run again to resume")
        return False
    if ga3c.stats.frames < run.config.frames:
        print(f"{run.name}: stopped at {ga3c.stats.frames} frames by its cap of {run.hours:g} hours of training")
    return True


def record_finished(folder: Path) -> None:
    """Write a finished run's ``trained.json`` and ``model.pt`` once (trained here, or continued by
    ``navga3c train --resume``)."""
    if not read_trained(folder):
        write_trained(folder, load_checkpoint(RunFolder(folder).checkpoints().latest()))


def _clear_unfinished(folder: Path) -> None:
    """Remove the logs of a run that has no checkpoint to resume from (one cut short on another machine),
    so its fresh start does not append to them."""
    run = RunFolder(folder)
    logs = [log for log in (run.episodes, run.packed_episodes) if log.is_file()]
    if logs:
        print(f"{folder}: no checkpoint to resume from; starting again from frame 0")
    for log in logs:
        log.unlink()
    if run.tensorboard.is_dir():
        shutil.rmtree(run.tensorboard)
