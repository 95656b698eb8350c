"""Checkpoints: written atomically (temporary file, fsync, rename), the last K kept, loaded weights-only."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import torch

PREFIX, SUFFIX = "ckpt-", ".pt"
FINAL_WEIGHTS = "model.pt"  # a finished run's weights alone, kept where its checkpoints are not


class CheckpointError(RuntimeError):
    """A checkpoint that is missing or cannot be read."""


def save_atomically(payload: dict[str, Any], path: Path) -> None:
    """``torch.save`` to a temporary file, fsync, rename: ``path`` is the old file or the whole new one."""
    temporary = path.with_suffix(".tmp")
    with temporary.open("wb") as f:
        torch.save(payload, f)
        f.flush()
        os.fsync(f.fileno())
    os.replace(temporary, path)


class Checkpoints:
    def __init__(self, folder: Path, keep: int) -> None:
        self.folder, self.keep = folder, keep

    def paths(self) -> list[Path]:
        """Existing checkpoints, oldest first."""
        if not self.folder.is_dir():
            return []
        return sorted(p for p in self.folder.iterdir() if p.name.startswith(PREFIX) and p.suffix == SUFFIX)

    def save(self, payload: dict[str, Any], frames: int) -> Path:
        self.folder.mkdir(parents=True, exist_ok=True)
        path = self.folder / f"{PREFIX}{frames:012d}{SUFFIX}"
        save_atomically(payload, path)
        for old in self.paths()[: -self.keep]:
            old.unlink()
        return path

    def latest(self) -> Path:
        paths = self.paths()
        if not paths:
            raise CheckpointError(f"no checkpoint in {self.folder}")
        return paths[-1]

    def load_newest(self, device: torch.device | str = "cpu") -> tuple[Path, dict[str, Any], list[str]]:
        """The newest checkpoint that loads: its path, its payload, and why each newer one was skipped."""
        skipped: list[str] = []
        for path in reversed(self.paths()):
            try:
                return path, load_checkpoint(path, device), skipped
            except CheckpointError as err:
                skipped.append(str(err))
        if not skipped:
            raise CheckpointError(f"no checkpoint in {self.folder}")
        raise CheckpointError("no checkpoint loads: " + "; ".join(skipped))


def load_checkpoint(path: Path, device: torch.device | str = "cpu") -> dict[str, Any]:
    """Read a checkpoint (tensors and plain values only) with a clear error if it is missing or damaged."""
    if not path.is_file():
        raise CheckpointError(f"{path}: no such checkpoint")
    try:
        return torch.load(path, map_location=device, weights_only=True)
    except Exception as err:
        raise CheckpointError(f"{path}: cannot be read as a checkpoint ({type(err).__name__}: {err})") from err


def load_into(net: torch.nn.Module, path: Path, device: torch.device | str = "cpu") -> dict[str, Any]:
    """Load a checkpoint and its weights into ``net``; a checkpoint of another network is a clear error."""
    payload = load_checkpoint(path, device)
    load_weights(net, payload, path)
    return payload


def load_weights(net: torch.nn.Module, payload: dict[str, Any], path: Path) -> None:
    """Put a loaded checkpoint's weights into ``net``; weights of another network are a clear error."""
    try:
        net.load_state_dict(payload["model"])
    except (KeyError, RuntimeError) as err:
        first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        raise CheckpointError(f"{path}: its weights do not fit this network ({first})") from err
