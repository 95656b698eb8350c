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
robot spinning in place visits 1–4. Each rate comes with its 95% interval (Wilson's score interval),
and collisions per km with the exact interval of a Poisson count (Garwood's), so
that two evaluations can be told apart only where their intervals say so.

:class:`EpisodeTrack` computes them step by step; fed a recorded trajectory (``eval-trajectories.csv``)
it gives the same numbers, which is how anyone can recompute them.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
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


Z95 = 1.959964  # the standard normal's 97.5% quantile


def wilson_interval(successes: int, trials: int, z: float = Z95) -> tuple[float, float]:
    """The 95% score interval of a rate of ``successes`` in ``trials`` (Wilson 1927)."""
    if trials <= 0:
        return 0.0, 1.0
    rate = successes / trials
    centre = (rate + z * z / (2 * trials)) / (1 + z * z / trials)
    half = z * math.sqrt(rate * (1 - rate) / trials + z * z / (4 * trials * trials)) / (1 + z * z / trials)
    return max(0.0, centre - half), min(1.0, centre + half)


def _poisson_cdf(count: int, mean: float) -> float:
    """P(X ≤ count) for X Poisson with ``mean``."""
    if mean <= 0:
        return 1.0
    logs = [k * math.log(mean) - mean - math.lgamma(k + 1) for k in range(count + 1)]  # in logs: no underflow
    top = max(logs)
    return min(1.0, math.exp(top) * sum(math.exp(v - top) for v in logs))


def _solve(increasing: bool, goal: float, f: Callable[[float], float], high: float) -> float:
    """The ``x`` in [0, high] where the monotone ``f`` meets ``goal``, by bisection."""
    low = 0.0
    for _ in range(100):
        middle = (low + high) / 2
        if (f(middle) < goal) == increasing:
            low = middle
        else:
            high = middle
    return (low + high) / 2


def poisson_interval(count: int, confidence: float = 0.95) -> tuple[float, float]:
    """The exact (Garwood) interval of the mean of a Poisson count observed as ``count``."""
    tail = (1 - confidence) / 2
    top = count + 20 * math.sqrt(count + 1) + 20
    upper = _solve(False, tail, lambda mean: _poisson_cdf(count, mean), top)
    lower = 0.0 if count == 0 else _solve(True, tail, lambda mean: 1 - _poisson_cdf(count - 1, mean), top)
    return lower, upper


def summarize(episodes: Iterable[dict[str, Any]], max_steps: int, min_cells: int = SUCCESS_CELLS) -> dict[str, Any]:
    """Means of the per-episode metrics, ``collisions_per_km``, ``success_rate`` and ``collision_free_rate``
    over ``episodes``, each of the last three with its 95% interval (``..._ci95``: [low, high])."""
    episodes = list(episodes)
    if not episodes:
        raise ValueError("no episodes to summarise")
    n = len(episodes)
    path = sum(e["path_m"] for e in episodes)
    collisions = sum(bool(e["collided"]) for e in episodes)
    successes = sum(is_success(e, max_steps, min_cells) for e in episodes)
    km = max(path / 1000.0, 1e-9)
    return {
        "mean_path_m": path / n,
        "mean_max_displacement_m": sum(e["max_displacement_m"] for e in episodes) / n,
        "mean_coverage_cells": sum(e["coverage_cells"] for e in episodes) / n,
        "mean_steps": sum(e["steps"] for e in episodes) / n,
        "collision_rate": collisions / n,
        "collisions_per_km": collisions / km,
        "collisions_per_km_ci95": [bound / km for bound in poisson_interval(collisions)],
        "success_rate": successes / n,
        "success_rate_ci95": list(wilson_interval(successes, n)),
        "collision_free_rate": 1 - collisions / n,
        "collision_free_rate_ci95": list(wilson_interval(n - collisions, n)),
        "success_cells": min_cells,
        "coverage_cell_m": COVERAGE_CELL,
    }
