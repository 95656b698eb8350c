"""Reward and auxiliary-task labels from sensor arrays (paper §II-A, §II-C).

Everything here works on plain arrays (depth image, lidar ranges, pose), so the embedded environment
and the ROS environment compute identical rewards and labels from what they sense.

- Depth label (tasks D1, D2): the z-depth image is cut into 4 rows × 16 columns of cells (as even as
  the image size allows), each cell's mean depth is quantised into 8 classes by ``DEPTH_BIN_EDGES``:
  ``< 0.3 m, 0.3–0.5, 0.5–0.75, 0.75–1.0, 1.0–1.5, 1.5–2.25, 2.25–3.5, ≥ 3.5 m``. The bins are finer near
  the robot, as NavA3C's were, and sized for 1.2 m corridors: a wall the robot is about to hit is class 0
  or 1, the far end of a corridor and empty sky are class 7.
- Position label (task P): the map's bounding box cut into a 16 × 16 grid, row-major, row 0 at the
  north (+y) edge like the map file and the top-down view: ``label = row * 16 + col``.
- Reward: the paper computes it from the lidar "to estimate the distance from the wall", and its goal
  is a robot that "can move as far as possible". Ours has three terms:

  * **progress** (``kind``): ``novelty`` (the default) pays ``progress_weight`` per full step driven,
    but only while the robot is in new ground: a cell of a ``novelty_cell`` metre grid that it entered
    for the first time (this episode, or again after ``novelty_memory`` steps away; 0: never) at most
    ``novelty_fresh`` steps ago. Driving into new ground is paid at every step (a cell is crossed in
    fewer steps than it stays fresh), weaving pays no more than driving straight (the pay is per metre
    driven), and circling, dithering or oscillating in one place earns nothing once its few cells are
    stale. ``path`` pays every full step driven wherever it goes (the earlier reward, kept for
    comparison: it pays a spinning robot as much as one that drives the corridors);
  * **proximity**: up to ``proximity_weight`` taken off when the nearest lidar range is under
    ``safe_distance``;
  * **collision**: hitting a wall ends the episode with ``-collision_penalty``.

  With the defaults a step of driving into new ground earns 0.1, as a step of the path reward does;
  docs/training.md shows what the baselines earn under each.
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

DEPTH_ROWS, DEPTH_COLS, DEPTH_CLASSES = 4, 16, 8
DEPTH_BIN_EDGES = np.array([0.3, 0.5, 0.75, 1.0, 1.5, 2.25, 3.5])
POSITION_GRID = 16


class RewardConfig(BaseModel):
    """Terms and weights of the reward (see the module docstring)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    kind: Literal["novelty", "path"] = Field(
        "novelty", description="progress term: novelty pays new ground only; path pays every metre (circling too)"
    )
    novelty_cell: float = Field(0.4, gt=0, description="novelty: side of the grid cells in metres")
    novelty_fresh: int = Field(30, ge=1, description="novelty: steps a cell pays after the robot first enters it")
    novelty_memory: int = Field(0, ge=0, description="novelty: steps away after which a cell is new again (0: never)")
    progress_weight: float = Field(0.1, ge=0, description="reward for a full step of driving (novelty: in new ground)")
    proximity_weight: float = Field(0.1, ge=0, description="most taken off when the nearest wall is at the base")
    safe_distance: float = Field(0.45, gt=0, description="lidar range (m) below which the proximity cost starts")
    collision_penalty: float = Field(2.0, ge=0, description="reward of the step that hits a wall is minus this")


@lru_cache(maxsize=16)
def _cell_edges(size: int, cells: int) -> np.ndarray:
    edges = np.linspace(0, size, cells + 1).astype(int)
    if np.any(np.diff(edges) == 0):
        raise ValueError(f"an image side of {size} pixels cannot be cut into {cells} cells")
    return edges


def depth_cells(depth: np.ndarray, rows: int = DEPTH_ROWS, cols: int = DEPTH_COLS) -> np.ndarray:
    """Mean depth of each of rows × cols cells of an H × W depth image (float64, shape (rows, cols))."""
    row_edges, col_edges = _cell_edges(depth.shape[0], rows), _cell_edges(depth.shape[1], cols)
    sums = np.add.reduceat(np.add.reduceat(depth.astype(np.float64), row_edges[:-1], axis=0), col_edges[:-1], axis=1)
    return sums / np.outer(np.diff(row_edges), np.diff(col_edges))


def quantise_depth(depth: np.ndarray | float) -> np.ndarray:
    """Depth in metres → class 0..7 by ``DEPTH_BIN_EDGES``."""
    return np.digitize(depth, DEPTH_BIN_EDGES)


def depth_label(depth: np.ndarray) -> np.ndarray:
    """The 4 × 16 depth label (int64, values 0..7) of an H × W z-depth image in metres."""
    return quantise_depth(depth_cells(depth))


def position_label(x: float, y: float, width: float, height: float) -> int:
    """The 16 × 16 grid cell (0..255) of a point in a map of width × height metres."""
    col = min(max(math.floor(x / width * POSITION_GRID), 0), POSITION_GRID - 1)
    row = min(max(math.floor((height - y) / height * POSITION_GRID), 0), POSITION_GRID - 1)
    return row * POSITION_GRID + col


def position_cell_center(label: int, width: float, height: float) -> tuple[float, float]:
    """The centre (x, y) of a position-grid cell, the inverse of :func:`position_label`."""
    row, col = divmod(int(label), POSITION_GRID)
    return (col + 0.5) * width / POSITION_GRID, height - (row + 0.5) * height / POSITION_GRID


class NoveltyMemory:
    """The cells of a ``cell`` metre grid an episode has visited: when the robot (last) entered each as new
    ground, and when it was last there."""

    def __init__(self, cell: float, fresh: int, memory: int) -> None:
        self.cell, self.fresh, self.memory = cell, fresh, memory
        self._cells: dict[tuple[int, int], tuple[int, int]] = {}  # cell → (step entered as new, last step there)
        self._step = 0

    @classmethod
    def of(cls, config: RewardConfig) -> NoveltyMemory:
        return cls(config.novelty_cell, config.novelty_fresh, config.novelty_memory)

    def reset(self, x: float, y: float) -> None:
        self._cells = {self._key(x, y): (0, 0)}
        self._step = 0

    def _key(self, x: float, y: float) -> tuple[int, int]:
        return math.floor(x / self.cell), math.floor(y / self.cell)

    def visit(self, x: float, y: float) -> bool:
        """Record the robot at (x, y) one step later; True while its cell is new ground (entered as new at
        most ``fresh`` steps ago)."""
        self._step += 1
        key = self._key(x, y)
        entered, last = self._cells.get(key, (None, None))
        if entered is None or last is None or (self.memory and self._step - last > self.memory):
            entered = self._step
        self._cells[key] = (entered, self._step)
        return self._step - entered < self.fresh


def step_reward(
    moved: float,
    nominal_step: float,
    new_ground: bool,
    ranges: np.ndarray,
    collided: bool,
    robot_radius: float,
    config: RewardConfig,
) -> float:
    """Reward of one step: ``moved`` metres driven of ``nominal_step`` commanded, whether the robot is in
    ``new_ground`` (see :class:`NoveltyMemory`), lidar ``ranges`` after it."""
    if collided:
        return -config.collision_penalty
    progress = config.progress_weight * (min(moved / nominal_step, 1.0) if nominal_step > 0 else 0.0)
    if config.kind == "novelty" and not new_ground:
        progress = 0.0
    clearance = float(np.min(ranges))
    span = max(config.safe_distance - robot_radius, 1e-6)
    closeness = float(np.clip((config.safe_distance - clearance) / span, 0.0, 1.0))
    return progress - config.proximity_weight * closeness


def reward_bounds(config: RewardConfig) -> tuple[float, float]:
    """Lowest and highest reward of one step."""
    return -(config.collision_penalty + config.proximity_weight), config.progress_weight
