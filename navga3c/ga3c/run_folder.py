"""A training run's folder: the names of everything in it, and what a checkpoint holds.

config.yaml          the resolved TrainConfig (task, reward, model, counts, loss, optimiser)
episodes.csv         one row per finished episode (reward and navigation metrics); a kept run holds it
                     xz-compressed (episodes.csv.xz); a resumed run unpacks it and drops the episodes
                     logged after the checkpoint it resumes from (training does them again)
tensorboard/         scalars every ``log_every`` seconds
checkpoints/         ckpt-<frames>.pt, written atomically, the last ``keep_checkpoints`` kept
model.pt             a finished run's weights alone (kept in git where checkpoints are not)
trained.json         frames, updates, episodes and seconds of a finished run
sittings.json        each sitting of the run: its start, the frames and seconds it started at, and the config
                     fields it changed (a resume with --map procedural:all records the curriculum's switch)
eval.json            ``navga3c eval``; eval-random.json the random policy on the run's task;
                     eval-random-start.json from random start poses; each with <name>-trajectories.csv
eval.mp4             the first evaluation episode, the paper's Fig. 4 moving
"""

from __future__ import annotations

import csv
import functools
import io
import json
import lzma
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from navga3c.ga3c.checkpoint import FINAL_WEIGHTS, Checkpoints

CONFIG_FILE, EPISODES_FILE, TRAINED_FILE, SITTINGS_FILE = "config.yaml", "episodes.csv", "trained.json", "sittings.json"
TENSORBOARD_DIR, CHECKPOINTS_DIR, VIDEO_FILE = "tensorboard", "checkpoints", "eval.mp4"
EVAL_FILE, RANDOM_POLICY_EVAL_FILE, RANDOM_START_EVAL_FILE = "eval.json", "eval-random.json", "eval-random-start.json"
# What a checkpoint holds besides the weights ("model") and the optimiser's state ("optimizer").
CHECKPOINT_COUNTERS = ("updates", "frames", "episodes", "seconds", "next_agent_key")


@dataclass(frozen=True)
class RunFolder:
    path: Path

    @property
    def config(self) -> Path:
        return self.path / CONFIG_FILE

    @property
    def episodes(self) -> Path:
        return self.path / EPISODES_FILE

    @property
    def packed_episodes(self) -> Path:
        """``episodes.csv`` xz-compressed, as a run kept in git holds it."""
        return self.path / f"{EPISODES_FILE}.xz"

    def episode_rows(self) -> list[dict[str, str]]:
        """The rows of ``episodes.csv``, plain or packed; none if the run has logged no episode. The file is
        read again only when it changes (a plot reads several columns); the rows are shared: do not change them."""
        for path in (self.episodes, self.packed_episodes):
            if path.is_file():
                stat = path.stat()
                return _rows_as_of(path, stat.st_mtime_ns, stat.st_size)
        return []

    def rewind_log(self, frames: int) -> int:
        """Make ``episodes.csv`` (unpacked first if packed) end where a checkpoint at ``frames`` stands, for a run
        that resumes from it: the episodes logged after it are dropped, as training does them again; how many."""
        if not self.episodes.exists() and self.packed_episodes.is_file():
            unpack(self.packed_episodes, self.episodes)
        if not self.episodes.is_file():
            return 0
        with self.episodes.open(newline="") as f:
            header, *rows = list(csv.reader(f))
        kept = [row for row in rows if int(row[header.index("frames")]) <= frames]
        if len(kept) < len(rows):
            text = io.StringIO(newline="")
            csv.writer(text).writerows([header, *kept])
            _replace_text(self.episodes, text.getvalue())
        return len(rows) - len(kept)

    @property
    def sittings(self) -> Path:
        return self.path / SITTINGS_FILE

    def record_sitting(self, config: dict[str, Any], frames: int, seconds: float) -> dict[str, Any]:
        """Append a sitting that starts at ``frames`` and ``seconds`` of training with ``config`` to
        ``sittings.json`` (before ``config.yaml`` is rewritten): the fields that differ from the last sitting's
        ``config.yaml``, as ``[before, now]`` by dotted name. The entry."""
        before = _flat(yaml.safe_load(self.config.read_text())) if self.config.is_file() else {}
        now = _flat(yaml.safe_load(yaml.safe_dump(config)))  # as config.yaml will hold it
        changed = {k: [before.get(k), v] for k, v in now.items() if before and before.get(k) != v}
        sittings = json.loads(self.sittings.read_text()) if self.sittings.is_file() else []
        entry = {"sitting": len(sittings) + 1, "started": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
                 "frames": frames, "seconds": round(seconds, 2), "changed": changed}  # fmt: skip
        _replace_text(self.sittings, json.dumps([*sittings, entry], indent=2))
        return entry

    @property
    def tensorboard(self) -> Path:
        return self.path / TENSORBOARD_DIR

    @property
    def final_weights(self) -> Path:
        return self.path / FINAL_WEIGHTS

    @property
    def trained(self) -> Path:
        return self.path / TRAINED_FILE

    @property
    def video(self) -> Path:
        return self.path / VIDEO_FILE

    def checkpoints(self, keep: int = 1) -> Checkpoints:
        return Checkpoints(self.path / CHECKPOINTS_DIR, keep)

    def trained_in(self) -> list[Path]:
        """What shows that a run has trained here (its episode log, checkpoints, final weights): a new run
        must not write into such a folder, whose logs and checkpoints it would mix with its own."""
        found = [path for path in (self.episodes, self.packed_episodes, self.final_weights) if path.is_file()]
        return found + self.checkpoints().paths()


def _replace_text(path: Path, text: str) -> None:
    """Write ``path`` whole beside it first, then rename it into place: a reader never sees half a file."""
    part = path.with_name(path.name + ".part")
    part.write_text(text, newline="")
    part.replace(path)


def _flat(fields: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested config fields by dotted name (``sim.randomize.enabled``)."""
    out: dict[str, Any] = {}
    for key, value in fields.items():
        if isinstance(value, dict):
            out |= _flat(value, f"{prefix}{key}.")
        else:
            out[f"{prefix}{key}"] = value
    return out


def read_rows(path: Path) -> list[dict[str, str]]:
    """The rows of a CSV file of a run folder, plain or xz-compressed (``NAME.csv.xz``)."""
    with lzma.open(path, "rt", newline="") if path.suffix == ".xz" else path.open(newline="") as f:
        return list(csv.DictReader(f))


@functools.lru_cache(maxsize=2)  # a log of 27k episodes is some 26 MB of rows
def _rows_as_of(path: Path, mtime_ns: int, size: int) -> list[dict[str, str]]:
    return read_rows(path)


def unpack(packed: Path, plain: Path) -> None:
    """Replace the xz-compressed ``packed`` by its plain ``plain``, written whole before ``packed`` goes."""
    part = plain.with_name(plain.name + ".part")
    with lzma.open(packed, "rb") as f:
        part.write_bytes(f.read())
    part.replace(plain)
    packed.unlink()


def checkpoint_payload(
    weights: dict[str, Any], optimizer: dict[str, Any], config: dict[str, Any], torch_rng: Any, **counters: Any
) -> dict[str, Any]:
    """Everything a run resumes from: weights, optimiser state, ``CHECKPOINT_COUNTERS``, random state, config."""
    missing = set(CHECKPOINT_COUNTERS) - set(counters)
    if missing:
        raise ValueError(f"a checkpoint needs {', '.join(sorted(missing))}")
    return {"model": weights, "optimizer": optimizer, "config": config, "torch_rng": torch_rng, **counters}
