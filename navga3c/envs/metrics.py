"""Navigation metrics: what tells a robot that gets somewhere from one that circles in place.

The paper measures "accumulative distance ... that mobile robot moves from the start position in each
episode"; a path length alone pays a robot that spins on the spot as much as one that drives the
corridors. So every episode is described by:

- ``path_m``: metres driven (the sum of the straight-line steps between consecutive poses);
- ``max_displacement_m``: the largest straight-line distance from the start pose reached;
- ``coverage_cells``: distinct cells of a fixed ``COVERAGE_CELL`` = 0.5 m grid visited, start included:
  the same ground on every map, whatever its size (the 16 × 16 grid is the P task's alone);
- ``collided``: whether the episode ended on a wall; ``steps``: steps taken.

Over several episodes: ``collisions_per_km`` (collisions per km of path) and ``success_rate``, the share
of episodes that reach the step limit without a collision **and** visit at least ``SUCCESS_CELLS`` = 20
cells, about 10 m of corridor driven into new ground on any map (a 1,000-step episode drives 20 m); a
robot spinning in place visits 1–4.

:class:`EpisodeTrack` computes them step by step; fed a recorded trajectory (``eval-trajectories.csv``)
it gives the same numbers, which is how anyone can recompute them.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Any

COVERAGE_CELL = 0.5
SUCCESS_CELLS = 20
EPISODE_METRICS = ("path_m", "max_displacement_m", "coverage_cells", "collided", "steps")


def coverage_cell(x: float, y: float) -> tuple[int, int]:
    """The cell of the coverage grid (``COVERAGE_CELL`` metres, from the map's origin) that (x, y) lies in."""
    return math.floor(x / COVERAGE_CELL), math.floor(y / COVERAGE_CELL)


class EpisodeTrack:
    """The trajectory of one episode starting at (x, y) and its navigation metrics."""

    def __init__(self, x: float, y: float) -> None:
        self.start = (x, y)
        self.points = [(x, y)]  # every position of the episode, the start first
        self.path_m = 0.0
        self.max_displacement_m = 0.0
        self.steps = 0
        self.collided = False
        self.cells = {coverage_cell(x, y)}

    def advance(self, x: float, y: float, collided: bool = False) -> float:
        """Record the pose after a step; returns the metres moved in it."""
        last = self.points[-1]
        moved = math.hypot(x - last[0], y - last[1])
        self.points.append((x, y))
        self.path_m += moved
        self.steps += 1
        self.collided = self.collided or collided
        displacement = math.hypot(x - self.start[0], y - self.start[1])
        self.max_displacement_m = max(self.max_displacement_m, displacement)
        self.cells.add(coverage_cell(x, y))
        return moved

    @property
    def coverage_cells(self) -> int:
        return len(self.cells)

    def metrics(self) -> dict[str, Any]:
        return {
            "path_m": self.path_m,
            "max_displacement_m": self.max_displacement_m,
            "coverage_cells": self.coverage_cells,
            "collided": self.collided,
            "steps": self.steps,
        }


def track_of(poses: Sequence[tuple[float, float]], collided: bool) -> EpisodeTrack:
    """The track of a recorded trajectory (start pose first), as the environment computed it."""
    track = EpisodeTrack(*poses[0])
    for i, (x, y) in enumerate(poses[1:], start=1):
        track.advance(x, y, collided and i == len(poses) - 1)
    return track


def is_success(episode: dict[str, Any], max_steps: int, min_cells: int = SUCCESS_CELLS) -> bool:
    """Reached the step limit without a collision and visited at least ``min_cells`` grid cells."""
    return not episode["collided"] and episode["steps"] >= max_steps and episode["coverage_cells"] >= min_cells


def success_rule(coverage_cell_m: float | None, min_cells: int = SUCCESS_CELLS) -> str:
    """The success rule in words, for results scored with cells of ``coverage_cell_m`` metres (None: results
    scored before the fixed grid, on the map's own 16 × 16 grid)."""
    grid = "the map's 16 × 16 grid (the earlier rule)" if coverage_cell_m is None else f"the {coverage_cell_m} m grid"
    return f"the step limit without a collision and at least {min_cells} cells of {grid}"


def summarize(episodes: Iterable[dict[str, Any]], max_steps: int, min_cells: int = SUCCESS_CELLS) -> dict[str, float]:
    """Means of the per-episode metrics, ``collisions_per_km`` and ``success_rate`` over ``episodes``."""
    episodes = list(episodes)
    if not episodes:
        raise ValueError("no episodes to summarise")
    n = len(episodes)
    path = sum(e["path_m"] for e in episodes)
    collisions = sum(bool(e["collided"]) for e in episodes)
    return {
        "mean_path_m": path / n,
        "mean_max_displacement_m": sum(e["max_displacement_m"] for e in episodes) / n,
        "mean_coverage_cells": sum(e["coverage_cells"] for e in episodes) / n,
        "mean_steps": sum(e["steps"] for e in episodes) / n,
        "collision_rate": collisions / n,
        "collisions_per_km": collisions / max(path / 1000.0, 1e-9),
        "success_rate": sum(is_success(e, max_steps, min_cells) for e in episodes) / n,
        "success_cells": min_cells,
        "coverage_cell_m": COVERAGE_CELL,
    }
