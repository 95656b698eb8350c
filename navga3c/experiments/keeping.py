"""Keeping a run trained by the clock (``navga3c train --minutes``) for a study, every choice made on the
study's validation maps (and those of the other families the run trained on): which checkpoint becomes its
``model.pt`` and whether it acts by sampling or by its most likely action. The kept copy is then judged
once on the study's held-out set, as chosen. A run may be kept behind the lidar safety shield
(:mod:`navga3c.envs.shield`), as it would be deployed: then every choice and the judgement are made with
the shield between the policy and the motors.
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image
from rich.console import Console

from navga3c.envs.shield import ShieldSettings
from navga3c.evaluation.evaluate import evaluate
from navga3c.evaluation.pictures import LastViews, tiled
from navga3c.experiments.runs import compress_logs
from navga3c.experiments.studies import (
    CHECKPOINT_CURVE,
    SEED,
    HeldOut,
    Study,
    checkpoint_curve,
    keep_checkpoint,
    run_results,
    validation_for,
)
from navga3c.ga3c.checkpoint import FINAL_WEIGHTS, CheckpointError, load_checkpoint
from navga3c.ga3c.config import TrainConfig
from navga3c.ga3c.run_folder import RunFolder
from navga3c.ga3c.trained import has_weights

KEPT_FILE = "kept.json"  # what keep_run chose, on the validation maps


def greedy_set(held_out: HeldOut) -> HeldOut:
    """The same maps, the policy taking its most likely action, results in their own file."""
    return replace(held_out, greedy=True, file=f"{Path(held_out.result_file).stem}-greedy.json")


def shielded_set(held_out: HeldOut, horizon: float | None = None) -> HeldOut:
    """The same maps, the policy driving behind the lidar safety shield (looking ``horizon`` seconds ahead;
    None: its default), results in their own file (``…-shield.json``, ``…-shield-<horizon>s.json``)."""
    seconds = "" if horizon is None else f"-{horizon:g}s"
    stem = Path(held_out.result_file).stem
    return replace(held_out, shield=ShieldSettings(horizon), file=f"{stem}-shield{seconds}.json")


def acting_mark(held_out: HeldOut, greedy: str = "greedy") -> str:
    """What a table row's run name gets for how it acts on ``held_out``: `` (greedy, shield)`` and the like,
    ``greedy`` naming the most likely action."""
    marks = [greedy] * held_out.greedy + ["shield"] * (held_out.shield is not None)
    return f" ({', '.join(marks)})" if marks else ""


def written_from(checkpoints: list[Path], minute: float) -> list[Path]:
    """Those of ``checkpoints`` written from minute ``minute`` of training on, by the training time each holds
    (say, a run's second half, as the safe-driving runs are kept)."""
    chosen = []
    for path in checkpoints:
        seconds = load_checkpoint(path).get("seconds")
        if seconds is None:
            raise CheckpointError(f"{path}: holds no training time; give the checkpoints to choose from instead")
        if seconds >= 60 * minute:
            chosen.append(path)
    return chosen


def keep_run(
    run_dir: Path, checkpoints: list[Path], root: Path, study: Study, name: str | None = None,
    validation_episodes: int | None = None, shield: bool = False,
) -> Path:  # fmt: skip
    """Keep ``run_dir`` for ``study``: each of ``checkpoints`` judged on the validation maps
    (:func:`~navga3c.experiments.studies.validation_for` the run's training maps, ``validation_episodes``
    per family where given; behind the shield where ``shield`` or the study says so), the best by
    :meth:`~navga3c.experiments.studies.Study.rank` made its ``model.pt``; then sampled against most likely
    actions, the better by the same rank. The run is copied without checkpoints into ``root/name`` (default
    ``<preset>-s<seed>``; its ``episodes.csv`` compressed) and judged there once on the held-out set in the
    chosen way; ``KEPT_FILE`` records the choices. The kept folder."""
    config = TrainConfig.load(RunFolder(run_dir).config)
    if config.task != study.task:
        raise ValueError(f"{run_dir}: a {config.task} run, not one of the {study.name} study ({study.task})")
    if "spin_in_place" in study.settings and config.spin_in_place != study.spin_in_place:  # kept apart
        has = "has" if config.spin_in_place else "has no"
        raise ValueError(f"{run_dir}: a run that {has} spins in place, not one of the {study.name} study")
    if study.shield and not config.shield.enabled:
        raise ValueError(f"{run_dir}: trained without the lidar safety shield, not one of the {study.name} study "
                         "(--set shield.enabled=true)")  # fmt: skip
    if not checkpoints:
        raise ValueError(f"{run_dir}: no checkpoints to choose from")
    validation_set = validation_for(study, config.map, validation_episodes)
    shield = shield or study.shield
    if shield:
        validation_set = shielded_set(validation_set)
    curve = checkpoint_curve(run_dir, study, checkpoints, validation_set)
    chosen = keep_checkpoint(run_dir, study, curve, {c.name: c for c in checkpoints})
    kept = root / (name or f"{config.model}-s{config.seed}")
    kept.mkdir(parents=True, exist_ok=True)
    for name in ("config.yaml", "episodes.csv", "trained.json", FINAL_WEIGHTS, CHECKPOINT_CURVE):
        shutil.copy2(run_dir / name, kept / name)
    sittings = RunFolder(run_dir).sittings
    if sittings.is_file():  # runs from before sittings were recorded have none
        shutil.copy2(sittings, kept / sittings.name)
    compress_logs(kept)
    means = {}
    for mode, held_out in (("sampled", validation_set), ("greedy", greedy_set(validation_set))):
        families = run_results(kept, held_out).values()
        means[mode] = {key: float(np.mean([m[key] for m in families])) for key in study.metrics}
    greedy = study.rank(means["greedy"]) > study.rank(means["sampled"])
    key = next(iter(study.metrics))
    validation = {mode: values[key] for mode, values in means.items()}
    choice = {"checkpoint": chosen, "greedy": greedy, "shield": shield, f"validation_{key}": validation,
              "validation": validation_set.families}  # fmt: skip
    (kept / KEPT_FILE).write_text(json.dumps(choice, indent=2))
    run_results(kept, kept_held_out(kept, study))
    return kept


def kept_runs(root: Path) -> list[Path]:
    """The runs kept under ``root`` (by :func:`keep_run`)."""
    return sorted(path.parent for path in root.glob(f"*/{KEPT_FILE}"))


def kept_curve(kept: Path) -> tuple[list[dict[str, Any]], str]:
    """A kept run's checkpoints on the validation maps and the name of the one kept."""
    return json.loads((kept / CHECKPOINT_CURVE).read_text()), json.loads((kept / KEPT_FILE).read_text())["checkpoint"]


def kept_held_out(kept: Path, study: Study) -> HeldOut:
    """The study's held-out set as the kept run acts on it (greedy where chosen so on validation, behind the
    shield where kept so)."""
    choice = json.loads((kept / KEPT_FILE).read_text())
    held_out = shielded_set(study.held_out) if choice.get("shield", False) else study.held_out
    return greedy_set(held_out) if choice["greedy"] else held_out


def episode_pictures(
    run: Path, held_out: HeldOut, family: str, episodes: int, out: Path, caption: Callable[[dict[str, Any]], str]
) -> Path | None:
    """Top-down pictures of a run's first ``episodes`` episodes of ``held_out`` on ``family`` (the same starts
    it was judged on, acting as ``held_out`` says: for a kept run, :func:`kept_held_out`): its path, a
    collision ringed, a PointNav goal and its shortest path; ``caption`` writes each episode's line from its
    metrics. None, and ``out`` left as it was, where the run has no weights here to drive (said on stderr)."""
    if not has_weights(run):
        Console(stderr=True, highlight=False).print(
            f"{run} has no weights here to drive (its {FINAL_WEIGHTS} or a checkpoint): {out} left as it was",
            soft_wrap=True,
        )
        return None
    recorder = LastViews()
    metrics = evaluate(run, episodes, greedy=held_out.greedy, random_start=True, seed=SEED, map=family,
                       max_steps=held_out.max_steps, write=False, recorder=recorder,
                       shield=held_out.shield)  # fmt: skip
    views = [(caption(episode), recorder.views[index]) for index, episode in enumerate(metrics["per_episode"])]
    out.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(tiled(views)).save(out)
    return out
