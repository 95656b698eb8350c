"""Geodesic distance on a map: the length of the shortest path the robot's centre can drive to a point, for
the PointNav task's goals, reward and SPL (:mod:`navga3c.envs.pointnav`) and the shortest-path oracle.

The robot's centre may be anywhere at least its radius from every wall: :class:`FreeSpace` is that set on
a raster of ``RESOLUTION`` metres (a raster point is free if the nearest wall is, by the Euclidean distance
transform, at least the radius away, counting half a raster step against it). Shortest paths run over the
raster's 16-neighbourhood (the 8 neighbours and the 8 knight's moves, each move allowed if the raster
points it passes beside are free), so a straight line in any direction is at most 2.7% longer on the
raster than in the plane (8 neighbours alone: 8.2%). :class:`DistanceField` holds the geodesic distance of
every raster point to one goal (Dijkstra from the goal, scipy) and reads it anywhere by interpolation.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.ndimage import distance_transform_edt
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from navga3c.sim.maps import Map

RESOLUTION = 0.1  # metres between raster points
MOVES = ((0, 1), (1, 0), (1, 1), (1, -1), (1, 2), (2, 1), (1, -2), (2, -1))  # half the 16-neighbourhood


class FreeSpace:
    """Where the robot's centre may be on ``world`` (``free``: rows from the north edge, as the map file),
    and the raster graph of its moves."""

    def __init__(self, world: Map, radius: float, resolution: float = RESOLUTION) -> None:
        self.world, self.radius, self.resolution = world, radius, resolution
        rows, cols = math.ceil(world.height / resolution), math.ceil(world.width / resolution)
        self.shape = (rows, cols)
        ys = world.height - (np.arange(rows) + 0.5) * resolution  # raster row 0 at the north edge
        xs = (np.arange(cols) + 0.5) * resolution
        grid_rows = np.clip(np.floor((world.height - ys) / world.cell_size).astype(int), 0, world.rows - 1)
        grid_cols = np.clip(np.floor(xs / world.cell_size).astype(int), 0, world.cols - 1)
        floor = world.free_mask()[grid_rows][:, grid_cols]
        clearance = distance_transform_edt(np.pad(floor, 1))[1:-1, 1:-1] * resolution  # outside is wall
        self.free = clearance - resolution / 2 >= radius
        self._graph = self._moves()

    def _moves(self) -> csr_matrix:
        rows, cols = self.shape
        index = np.arange(rows * cols).reshape(rows, cols)
        free = self.free
        sources, targets, lengths = [], [], []
        for dr, dc in MOVES:
            r0, r1 = 0, rows - dr
            c0, c1 = max(0, -dc), cols - max(0, dc)
            ok = free[r0:r1, c0:c1] & free[r0 + dr : r1 + dr, c0 + dc : c1 + dc]
            for br, bc in _beside(dr, dc):  # the raster points a move passes between must be free too
                ok &= free[r0 + br : r1 + br, c0 + bc : c1 + bc]
            sources.append(index[r0:r1, c0:c1][ok])
            targets.append(index[r0 + dr : r1 + dr, c0 + dc : c1 + dc][ok])
            lengths.append(np.full(int(ok.sum()), math.hypot(dr, dc) * self.resolution))
        size = rows * cols
        return csr_matrix((np.concatenate(lengths), (np.concatenate(sources), np.concatenate(targets))), (size, size))

    def point(self, row: int, col: int) -> tuple[float, float]:
        """The (x, y) of a raster point."""
        return (col + 0.5) * self.resolution, self.world.height - (row + 0.5) * self.resolution

    def cell(self, x: float, y: float) -> tuple[int, int]:
        """The raster point nearest (x, y), clipped to the raster."""
        rows, cols = self.shape
        row = min(max(round((self.world.height - y) / self.resolution - 0.5), 0), rows - 1)
        col = min(max(round(x / self.resolution - 0.5), 0), cols - 1)
        return row, col

    def nearest_free(self, x: float, y: float, reach: int = 3) -> tuple[int, int] | None:
        """The free raster point nearest (x, y) within ``reach`` raster steps, or None."""
        row, col = self.cell(x, y)
        rows, cols = self.shape
        best: tuple[float, tuple[int, int]] | None = None
        for r in range(max(row - reach, 0), min(row + reach + 1, rows)):
            for c in range(max(col - reach, 0), min(col + reach + 1, cols)):
                if self.free[r, c]:
                    px, py = self.point(r, c)
                    d = math.hypot(px - x, py - y)
                    if best is None or d < best[0]:
                        best = (d, (r, c))
        return None if best is None else best[1]

    def field(self, x: float, y: float) -> DistanceField:
        """The geodesic distance of every raster point to (x, y).

        :raises ValueError: (x, y) is not where the robot can be
        """
        cell = self.nearest_free(x, y)
        if cell is None:
            raise ValueError(f"({x:.2f}, {y:.2f}) on map {self.world.name!r} is within {self.radius} m of a wall")
        distances, towards = dijkstra(
            self._graph, directed=False, indices=cell[0] * self.shape[1] + cell[1], return_predecessors=True
        )
        return DistanceField(self, (x, y), distances.reshape(self.shape), towards)


def _beside(dr: int, dc: int) -> list[tuple[int, int]]:
    """The raster points a move of (dr, dc) passes between: none for a step to a 4-neighbour, the two
    corners of a diagonal step, the two points either side of a knight's move's midpoint."""
    if abs(dr) + abs(dc) == 1:
        return []
    if abs(dr) == 1 and abs(dc) == 1:
        return [(dr, 0), (0, dc)]
    middle_r, middle_c = dr / 2, dc / 2
    return [(math.floor(middle_r), math.floor(middle_c)), (math.ceil(middle_r), math.ceil(middle_c))]


class DistanceField:
    """Geodesic distances (metres) from every raster point of ``space`` to ``goal`` (inf: unreachable), and
    the next raster point (flat index) on each one's shortest path (``towards``; negative at the goal)."""

    def __init__(self, space: FreeSpace, goal: tuple[float, float], distances: np.ndarray, towards: np.ndarray) -> None:
        self.space, self.goal, self.distances, self.towards = space, goal, distances, towards

    def at(self, x: float, y: float) -> float:
        """The geodesic distance from (x, y) to the goal: interpolated between the four raster points around
        it that are reachable, or, off them, from the nearest reachable point plus the straight line to it."""
        space = self.space
        res = space.resolution
        fr, fc = (space.world.height - y) / res - 0.5, x / res - 0.5
        r0, c0 = math.floor(fr), math.floor(fc)
        total = weight = 0.0
        for r, c, w in ((r0, c0, (1 - fr + r0) * (1 - fc + c0)), (r0, c0 + 1, (1 - fr + r0) * (fc - c0)),
                        (r0 + 1, c0, (fr - r0) * (1 - fc + c0)), (r0 + 1, c0 + 1, (fr - r0) * (fc - c0))):  # fmt: skip
            if 0 <= r < space.shape[0] and 0 <= c < space.shape[1] and math.isfinite(self.distances[r, c]):
                total, weight = total + w * float(self.distances[r, c]), weight + w
        if weight > 0.5:
            return total / weight
        cell = space.nearest_free(x, y)
        if cell is None or not math.isfinite(self.distances[cell]):
            return math.inf
        px, py = space.point(*cell)
        return float(self.distances[cell]) + math.hypot(px - x, py - y)

    def cells_between(self, low: float, high: float) -> np.ndarray:
        """(n, 2) raster points (row, col) whose distance to the goal is in [low, high]."""
        return np.argwhere((self.distances >= low) & (self.distances <= high))

    def farthest(self) -> float:
        """The largest finite distance to the goal."""
        finite = self.distances[np.isfinite(self.distances)]
        return float(finite.max()) if finite.size else 0.0

    def path_from(self, x: float, y: float, length: float) -> list[tuple[float, float]]:
        """The first ``length`` metres (about) of the shortest path from (x, y) to the goal, as raster points
        from the nearest reachable one on; [] if the goal cannot be reached from there."""
        space = self.space
        cell = space.nearest_free(x, y)
        if cell is None or not math.isfinite(self.distances[cell]):
            return []
        cols = space.shape[1]
        index = cell[0] * cols + cell[1]
        start = float(self.distances[cell])
        path = [space.point(*cell)]
        while index >= 0 and start - float(self.distances.flat[index]) < length:
            index = int(self.towards[index])
            if index >= 0:
                path.append(space.point(*divmod(index, cols)))
        return path
