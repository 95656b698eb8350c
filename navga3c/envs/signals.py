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

  * **progress** (``kind``): ``coverage`` (the default) pays ``progress_weight`` per full step driven,
    times the share of the ground the step swept that is new floor. The robot covers a disc of
    ``coverage_radius`` metres around every position of the episode; a step from p to q sweeps the part
    of the disc at q outside the disc at p, and is paid for the part of that which is floor (not wall)
    that no earlier position covered (:class:`CoverageMemory`): the pay is the new floor's area. Driving
    into new ground is paid in full in the open and the corridor's width / (2 × radius) of it in a
    corridor (0.08 a step in a 1.2 m one); a second pass along the same stretch in a lane 0.3 m (the
    robot's width) beside the first is paid only for the strip of floor the first left uncovered;
    weaving, circling, dithering or shuttling are paid only for the floor they add; a robot that spins on
    the spot earns nothing. Floor the disc left more than ``coverage_memory`` steps ago (1,000: 20 m of
    driving) is new again, so a robot that has covered its map earns again by driving on round it (a
    second lap of the default corridor), while going back and forth pays again only over a stretch
    longer than half that, 10 m. ``novelty`` is the earlier cell rule (a cell of a ``novelty_cell`` metre grid
    pays for ``novelty_fresh`` steps from the step the robot enters it; it pays again for each lane of a
    corridor several cells wide), kept for the runs trained with it. ``path`` pays every full step driven
    wherever it goes (the first reward: it pays a spinning robot as much as one that drives the
    corridors);
  * **proximity**: up to ``proximity_weight`` taken off when the nearest lidar range is under
    ``safe_distance``;
  * **collision**: hitting a wall ends the episode with ``-collision_penalty``.

  With the defaults a step of driving into new open ground earns 0.1, as a step of the path reward does;
  docs/training.md shows what the baselines and scripted exploits earn under each.
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import Literal, Protocol

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

DEPTH_ROWS, DEPTH_COLS, DEPTH_CLASSES = 4, 16, 8
DEPTH_BIN_EDGES = np.array([0.3, 0.5, 0.75, 1.0, 1.5, 2.25, 3.5])
POSITION_GRID = 16


class RewardConfig(BaseModel):
    """Terms and weights of the reward (see the module docstring)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    kind: Literal["coverage", "novelty", "path"] = Field(
        "coverage",
        description="progress term: coverage pays the new share of the ground swept; novelty the earlier cell "
        "rule; path every metre (circling too)",
    )
    coverage_radius: float = Field(0.75, gt=0, description="coverage: radius (m) of the disc a position covers")
    coverage_resolution: float = Field(0.025, gt=0, description="coverage: side (m) of the raster the discs are on")
    coverage_memory: int = Field(
        1000, ge=0, description="coverage: steps after which floor the robot's disc left is new again (0: never)"
    )
    novelty_cell: float = Field(0.4, gt=0, description="novelty: side of the grid cells in metres")
    novelty_fresh: int = Field(30, ge=1, description="novelty: steps a cell pays from the step the robot enters it")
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


class ProgressMemory(Protocol):
    """What an episode remembers of where it has been, for the progress term: :meth:`visit` says which share
    (0..1) of a step is paid."""

    def reset(self, x: float, y: float, free: np.ndarray, cell_size: float) -> None:
        """Start an episode at (x, y) in a map whose grid cells of ``cell_size`` metres are ``free`` (bool,
        row 0 at the north edge, as :meth:`navga3c.sim.maps.Map.free_mask`)."""

    def visit(self, x: float, y: float) -> float:
        """Record the robot at (x, y) one step later; the share of this step that is paid."""


class EveryStep:
    """The path reward's memory: every step is paid."""

    def reset(self, x: float, y: float, free: np.ndarray, cell_size: float) -> None:
        pass

    def visit(self, x: float, y: float) -> float:
        return 1.0


class CoverageMemory:
    """The floor an episode has covered: the free part of the union of discs of ``radius`` around its
    positions, on a raster of ``resolution`` metres over the map, with the step each raster cell was last
    covered. Walls are never floor, so ground in or behind a wall is never new; floor last covered more
    than ``memory`` steps ago is new again (0: never)."""

    NEVER, WALL = -(2**30), 2**30  # the last-covered step of floor not covered yet, and of walls

    def __init__(self, radius: float, resolution: float, memory: int = 0) -> None:
        self.radius, self.resolution, self.memory = radius, resolution, memory
        self._reach = math.ceil(radius / resolution) + 1  # raster cells from the centre to past the disc's edge
        self._offsets = np.arange(-self._reach, self._reach + 1)
        self._floor = np.zeros((0, 0), bool)  # the map's free floor on the raster, a wall margin around it
        self._floor_key: tuple[bytes, tuple[int, ...], float] | None = None
        self._covered = np.zeros((0, 0), np.int32)  # the step each raster cell was last covered
        self._last = (0.0, 0.0)
        self._step = 0

    def _rasterise(self, free: np.ndarray, cell_size: float) -> None:
        key = (np.packbits(free).tobytes(), free.shape, cell_size)
        if key == self._floor_key:
            return
        res, reach = self.resolution, self._reach
        rows, cols = free.shape
        ys = (np.arange(math.ceil(rows * cell_size / res) + 2 * reach) - reach + 0.5) * res  # raster row centres
        xs = (np.arange(math.ceil(cols * cell_size / res) + 2 * reach) - reach + 0.5) * res
        grid_rows = np.floor((rows * cell_size - ys) / cell_size).astype(int)  # grid row 0 is the north edge
        grid_cols = np.floor(xs / cell_size).astype(int)
        inside = ((grid_rows >= 0) & (grid_rows < rows))[:, None] & ((grid_cols >= 0) & (grid_cols < cols))[None, :]
        self._floor = inside & free[np.clip(grid_rows, 0, rows - 1)][:, np.clip(grid_cols, 0, cols - 1)]
        self._floor_key = key

    def reset(self, x: float, y: float, free: np.ndarray, cell_size: float) -> None:
        self._rasterise(free, cell_size)
        self._covered = np.where(self._floor, self.NEVER, self.WALL).astype(np.int32)
        self._step = 0
        window, disc, _ = self._discs(x, y, x, y)
        window[disc & (window != self.WALL)] = 0
        self._last = (x, y)

    def _discs(self, x: float, y: float, px: float, py: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The covered raster's window around (x, y), and on it the discs at (x, y) and at (px, py)."""
        res, reach = self.resolution, self._reach
        rows, cols = self._covered.shape
        row = min(max(math.floor(y / res) + reach, reach), rows - reach - 1)  # a pose off the map: its edge
        col = min(max(math.floor(x / res) + reach, reach), cols - reach - 1)
        ys = (row + self._offsets - reach + 0.5) * res  # centres of the window's raster cells
        xs = (col + self._offsets - reach + 0.5) * res
        r2 = self.radius**2
        disc = (ys[:, None] - y) ** 2 + (xs[None, :] - x) ** 2 <= r2
        before = (ys[:, None] - py) ** 2 + (xs[None, :] - px) ** 2 <= r2
        return self._covered[row - reach : row + reach + 1, col - reach : col + reach + 1], disc, before

    def visit(self, x: float, y: float) -> float:
        """Cover the disc at (x, y); the share of the ground the disc swept since the last position that is
        new floor (1 in the open, the corridor's width / (2 × radius) in a corridor)."""
        self._step += 1
        window, disc, before = self._discs(x, y, *self._last)
        self._last = (x, y)
        swept = disc & ~before
        total = int(swept.sum())
        floor = window != self.WALL
        new = window == self.NEVER if not self.memory else (self._step - window > self.memory) & floor
        paid = int((swept & new).sum())
        window[disc & floor] = self._step
        return paid / total if total else 0.0


class NoveltyMemory:
    """The earlier cell rule: the cells of a ``cell`` metre grid an episode has visited, when the robot (last)
    entered each as new ground, and when it was last there."""

    def __init__(self, cell: float, fresh: int, memory: int) -> None:
        self.cell, self.fresh, self.memory = cell, fresh, memory
        self._cells: dict[tuple[int, int], tuple[int, int]] = {}  # cell → (step entered as new, last step there)
        self._step = 0

    def reset(self, x: float, y: float, free: np.ndarray | None = None, cell_size: float = 0.0) -> None:
        self._cells = {self._key(x, y): (0, 0)}
        self._step = 0

    def _key(self, x: float, y: float) -> tuple[int, int]:
        return math.floor(x / self.cell), math.floor(y / self.cell)

    def visit(self, x: float, y: float) -> float:
        """Record the robot at (x, y) one step later; 1 while its cell is new ground (entered as new fewer than
        ``fresh`` steps ago, counting the step of entry), else 0."""
        self._step += 1
        key = self._key(x, y)
        entered, last = self._cells.get(key, (None, None))
        if entered is None or last is None or (self.memory and self._step - last > self.memory):
            entered = self._step
        self._cells[key] = (entered, self._step)
        return float(self._step - entered < self.fresh)


def progress_memory(config: RewardConfig) -> ProgressMemory:
    """The memory the progress term of ``config`` needs."""
    if config.kind == "coverage":
        return CoverageMemory(config.coverage_radius, config.coverage_resolution, config.coverage_memory)
    if config.kind == "novelty":
        return NoveltyMemory(config.novelty_cell, config.novelty_fresh, config.novelty_memory)
    return EveryStep()


def step_reward(
    moved: float,
    nominal_step: float,
    paid_share: float,
    ranges: np.ndarray,
    collided: bool,
    robot_radius: float,
    config: RewardConfig,
) -> float:
    """Reward of one step: ``moved`` metres driven of ``nominal_step`` commanded, of which ``paid_share`` is
    paid (see :func:`progress_memory`), lidar ``ranges`` after it."""
    if collided:
        return -config.collision_penalty
    progress = config.progress_weight * paid_share * (min(moved / nominal_step, 1.0) if nominal_step > 0 else 0.0)
    clearance = float(np.min(ranges))
    span = max(config.safe_distance - robot_radius, 1e-6)
    closeness = float(np.clip((config.safe_distance - clearance) / span, 0.0, 1.0))
    return progress - config.proximity_weight * closeness


def reward_bounds(config: RewardConfig) -> tuple[float, float]:
    """Lowest and highest reward of one step."""
    return -(config.collision_penalty + config.proximity_weight), config.progress_weight
