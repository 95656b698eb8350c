"""Reading run folders: episode logs, finished budgets and eval results."""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from navga3c.ga3c.checkpoint import FINAL_WEIGHTS, CheckpointError, Checkpoints, load_checkpoint, save_atomically

TRAINED_FILE = "trained.json"


@dataclass
class Episodes:
    """A run's ``episodes.csv`` as arrays, one entry per episode in the order they ended."""

    frames: np.ndarray
    reward: np.ndarray
    distance: np.ndarray
    collision: np.ndarray

    def __len__(self) -> int:
        return len(self.frames)


def read_episodes(run_dir: Path) -> Episodes:
    path = run_dir / "episodes.csv"
    if not path.is_file():
        return Episodes(*(np.zeros(0) for _ in range(4)))
    with path.open() as f:
        rows = list(csv.DictReader(f))
    return Episodes(
        frames=np.array([float(r["frames"]) for r in rows]),
        reward=np.array([float(r["reward"]) for r in rows]),
        distance=np.array([float(r["distance"]) for r in rows]),
        collision=np.array([float(r["collision"]) for r in rows]),
    )


def read_seconds(run_dir: Path) -> np.ndarray:
    """Wall-clock seconds of training at the end of each episode."""
    with (run_dir / "episodes.csv").open() as f:
        return np.array([float(r["seconds"]) for r in csv.DictReader(f)])


def trained_frames(run_dir: Path) -> int:
    """Frames in the run's latest checkpoint, else in its ``trained.json`` (a finished run kept without
    checkpoints); 0 if it has neither."""
    try:
        return int(load_checkpoint(Checkpoints(run_dir / "checkpoints", 1).latest())["frames"])
    except CheckpointError:
        return int(read_trained(run_dir).get("frames", 0))


def read_trained(run_dir: Path) -> dict:
    """A finished run's ``trained.json`` (frames, updates, episodes, seconds); empty if it is not finished."""
    path = run_dir / TRAINED_FILE
    return json.loads(path.read_text()) if path.is_file() else {}


def write_trained(run_dir: Path, payload: dict) -> None:
    """Record a finished run: ``trained.json`` (frames, updates, seconds) and its final weights, ``model.pt``,
    so the run can be summarised, evaluated and plotted without its checkpoints. The weights are written
    first: ``trained.json`` marks the run finished only once they are there."""
    save_atomically({"model": payload["model"]}, run_dir / FINAL_WEIGHTS)
    (run_dir / TRAINED_FILE).write_text(
        json.dumps({k: payload[k] for k in ("frames", "updates", "episodes", "seconds")}, indent=2)
    )


EVAL_FILE, RANDOM_START_EVAL_FILE = "eval.json", "eval-random-start.json"


def read_eval(run_dir: Path, name: str = EVAL_FILE) -> dict | None:
    path = run_dir / name
    return json.loads(path.read_text()) if path.is_file() else None
