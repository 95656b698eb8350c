"""Reading run folders: episode logs, finished budgets and eval results; compressing a kept run's trajectories."""

from __future__ import annotations

import csv
import json
import lzma
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from navga3c.ga3c.checkpoint import CheckpointError, load_checkpoint, save_atomically
from navga3c.ga3c.run_folder import EPISODES_FILE, EVAL_FILE, RunFolder


@dataclass
class Episodes:
    """A run's ``episodes.csv`` as arrays, one entry per episode in the order they ended. ``distance`` is the
    path in metres; runs logged before the navigation metrics have NaN displacement and coverage."""

    frames: np.ndarray
    reward: np.ndarray
    distance: np.ndarray
    collision: np.ndarray
    max_displacement: np.ndarray
    coverage: np.ndarray

    def __len__(self) -> int:
        return len(self.frames)


# episodes.csv column of each field, as written now and as written before the navigation metrics.
_COLUMNS = {
    "frames": ("frames", "frames"),
    "reward": ("reward", "reward"),
    "distance": ("path_m", "distance"),
    "collision": ("collided", "collision"),
    "max_displacement": ("max_displacement_m", None),
    "coverage": ("coverage_cells", None),
}


def read_episodes(run_dir: Path) -> Episodes:
    rows = RunFolder(run_dir).episode_rows()
    new = not rows or "path_m" in rows[0]

    def column(names: tuple[str, str | None]) -> np.ndarray:
        name = names[0] if new else names[1]
        return np.array([float(r[name]) if name else math.nan for r in rows])

    return Episodes(**{field: column(names) for field, names in _COLUMNS.items()})


def read_column(run_dir: Path, name: str) -> np.ndarray:
    """One column of ``episodes.csv`` as floats (an empty cell, as the wander task's ``spl``, is NaN)."""
    return np.array([float(r[name]) if r[name] else math.nan for r in RunFolder(run_dir).episode_rows()])


def read_seconds(run_dir: Path) -> np.ndarray:
    """Wall-clock seconds of training at the end of each episode."""
    return read_column(run_dir, "seconds")


def trained_progress(run_dir: Path) -> tuple[int, float]:
    """Frames and wall-clock seconds of training (over all sittings) in the run's latest checkpoint, else in
    its ``trained.json`` (a finished run kept without checkpoints); (0, 0.0) if it has neither."""
    try:
        payload = load_checkpoint(RunFolder(run_dir).checkpoints().latest())
    except CheckpointError:
        payload = read_trained(run_dir)
    return int(payload.get("frames", 0)), float(payload.get("seconds", 0.0))


def trained_frames(run_dir: Path) -> int:
    """Frames of training in the run's latest checkpoint, else in its ``trained.json``; 0 if it has neither."""
    return trained_progress(run_dir)[0]


def read_trained(run_dir: Path) -> dict[str, Any]:
    """A finished run's ``trained.json`` (frames, updates, episodes, seconds); empty if it is not finished."""
    path = RunFolder(run_dir).trained
    return json.loads(path.read_text()) if path.is_file() else {}


def write_trained(run_dir: Path, payload: dict[str, Any]) -> None:
    """Record a finished run: ``trained.json`` (frames, updates, seconds) and its final weights, ``model.pt``,
    so the run can be summarised, evaluated and plotted without its checkpoints. The weights are written
    first: ``trained.json`` marks the run finished only once they are there."""
    folder = RunFolder(run_dir)
    save_atomically({"model": payload["model"]}, folder.final_weights)
    folder.trained.write_text(
        json.dumps({k: payload[k] for k in ("frames", "updates", "episodes", "seconds")}, indent=2)
    )


def write_study_rows(csv_path: Path, study: str, rows: list[dict[str, Any]], empty_fields: tuple[str, ...]) -> None:
    """Put ``rows`` (one per finished run) into ``csv_path`` as the rows of ``study``, keeping the other studies'
    rows; the columns are the union of all rows' (``study`` first), blank where a study has no such column.
    ``empty_fields`` are this study's columns when it has no finished run yet. Rows of a file written before
    the ``study`` column were Table I's."""
    kept: list[dict[str, Any]] = []
    if csv_path.is_file():
        with csv_path.open(newline="") as f:
            kept = [{"study": row.pop("study", None) or "table1", **row} for row in csv.DictReader(f)]
        kept = [row for row in kept if row["study"] != study]
    rows = [{"study": study, **row} for row in rows]
    fields = ["study"]
    for row in [*kept, *rows] or [dict.fromkeys(("study", *empty_fields))]:
        fields += [key for key in row if key not in fields]
    csv_path.parent.mkdir(parents=True, exist_ok=True)
    with csv_path.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=fields, restval="")
        writer.writeheader()
        writer.writerows(sorted([*kept, *rows], key=lambda row: row["study"] != "table1"))  # Table I first


def read_eval(run_dir: Path, name: str = EVAL_FILE) -> dict[str, Any] | None:
    path = run_dir / name
    return json.loads(path.read_text()) if path.is_file() else None


def compress_logs(folder: Path) -> list[Path]:
    """Replace each per-step trajectories CSV of a run folder and its ``episodes.csv`` by an xz-compressed copy
    (``.csv.xz``, a third to a fifth of the size; the readers take both): the episode log as a run kept in git
    holds it, the trajectories to stay small in the folder, out of git (docs/architecture.md, "What the
    repository keeps"). Returns the compressed files."""
    written = []
    for plain in sorted([*folder.glob("*-trajectories.csv"), *folder.glob(EPISODES_FILE)]):
        packed = plain.with_name(plain.name + ".xz")
        with lzma.open(packed.with_name(packed.name + ".part"), "wb", preset=6) as out:
            out.write(plain.read_bytes())
        packed.with_name(packed.name + ".part").replace(packed)
        plain.unlink()
        written.append(packed)
    return written
