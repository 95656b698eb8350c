"""Procedural maps: corridor worlds in the map format (docs/maps.md), different for every seed.

A map is carved out of solid wall along a random graph on a coarse lattice:

- the lattice points are ``spacing`` cells apart, a corridor's width plus at least two wall cells;
- a random spanning tree joins them (every corridor is reachable from every other; its leaves are the
  dead ends, its branch points the junctions), and each edge outside the tree is added with
  ``loop_chance`` (loops);
- each lattice point becomes a room with ``room_chance``;
- corridors are ``corridor_m`` wide (one width per map, each corridor that or one cell more, within the
  range), the map ``size_m`` on each side;
- the walls of each region of the map have their own colour, so that places can be told apart.

The start is a random free cell whose eight neighbours are free, facing the longest free run. Every free
cell is reachable from it (:func:`reachable`, checked for each map generated). The same seed and
settings give the same map. Seeds 0–999 are the held-out test maps (:data:`TEST_SEEDS`, used once, for
the tables), 1000–1999 the validation maps (:data:`VALIDATION_SEEDS`, for every choice: best run,
checkpoint, settings); training draws its maps from seeds of 2000 on, so the three sets are disjoint.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from navga3c.sim.maps import FREE, Map, MapError, parse_map

TEST_SEEDS = range(0, 1000)  # held-out test maps: never generated for training or for choosing
VALIDATION_SEEDS = range(1000, 2000)  # maps to choose on: never generated for training
CELL_SIZE = 0.4
WALL_CELLS = 2  # the thinnest wall between two corridors
PALETTE = "ABCDEFGHJKLMNPQRSTUWXYZ"  # wall characters (no '.', no start arrows)


class GeneratorConfig(BaseModel):
    """Settings of the map generator (metres unless said otherwise)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    min_size_m: float = Field(8.0, ge=4.0, le=40.0, description="smallest side of a map")
    max_size_m: float = Field(20.0, ge=4.0, le=40.0, description="largest side of a map")
    min_corridor_m: float = Field(0.8, ge=0.8, le=4.0, description="narrowest corridor (the robot is 0.3 m wide)")
    max_corridor_m: float = Field(2.0, ge=0.8, le=4.0, description="widest corridor")
    loop_chance: float = Field(0.3, ge=0, le=1, description="chance that a lattice edge outside the tree is added")
    room_chance: float = Field(0.2, ge=0, le=1, description="chance that a lattice point becomes a room")
    regions: int = Field(3, ge=1, le=8, description="wall colour regions along each side")

    @model_validator(mode="after")
    def _ranges(self) -> GeneratorConfig:
        if self.min_size_m > self.max_size_m:
            raise ValueError(f"min_size_m {self.min_size_m} is above max_size_m {self.max_size_m}")
        if self.min_corridor_m > self.max_corridor_m:
            raise ValueError(f"min_corridor_m {self.min_corridor_m} is above max_corridor_m {self.max_corridor_m}")
        widest = round(self.max_corridor_m / CELL_SIZE) + 1
        if 2 * (widest + WALL_CELLS) + 2 > self.min_size_m / CELL_SIZE:
            raise ValueError(
                f"a {self.min_size_m} m map cannot hold two {self.max_corridor_m} m corridors side by side: "
                "raise min_size_m or lower max_corridor_m"
            )
        return self


def _lattice(length: int, width: int, spacing: int) -> list[int]:
    """First cells of the lattice points along one side of ``length`` cells (border walls excluded)."""
    inner = length - 2
    count = max(2, (inner - width) // spacing + 1)
    first = 1 + (inner - width - (count - 1) * spacing) // 2
    return [first + i * spacing for i in range(count)]


def _spanning_tree_and_loops(
    shape: tuple[int, int], loop_chance: float, rng: np.random.Generator
) -> list[tuple[tuple[int, int], tuple[int, int]]]:
    """Edges of a random spanning tree of the lattice (randomised depth-first search) and random extra edges."""
    rows, cols = shape
    start = (int(rng.integers(rows)), int(rng.integers(cols)))
    seen, stack, edges = {start}, [start], []
    while stack:
        i, j = stack[-1]
        options = [(i + di, j + dj) for di, dj in ((0, 1), (1, 0), (0, -1), (-1, 0))]
        options = [(a, b) for a, b in options if 0 <= a < rows and 0 <= b < cols and (a, b) not in seen]
        if not options:
            stack.pop()
            continue
        nxt = options[int(rng.integers(len(options)))]
        seen.add(nxt)
        edges.append(((i, j), nxt))
        stack.append(nxt)
    tree = {frozenset(e) for e in edges}
    for i in range(rows):
        for j in range(cols):
            for nxt in ((i, j + 1), (i + 1, j)):
                inside = nxt[0] < rows and nxt[1] < cols
                if inside and frozenset(((i, j), nxt)) not in tree and rng.random() < loop_chance:
                    edges.append(((i, j), nxt))
    return edges


def reachable(free: np.ndarray, start: tuple[int, int]) -> np.ndarray:
    """Free cells reachable from ``start`` by steps between edge-sharing free cells (flood fill)."""
    seen = np.zeros_like(free, dtype=bool)
    seen[start] = True
    queue = deque([start])
    while queue:
        r, c = queue.popleft()
        for nr, nc in ((r + 1, c), (r - 1, c), (r, c + 1), (r, c - 1)):
            if free[nr, nc] and not seen[nr, nc]:
                seen[nr, nc] = True
                queue.append((nr, nc))
    return seen


def _start(free: np.ndarray, rng: np.random.Generator) -> tuple[int, int, str]:
    """A free cell with eight free neighbours, and the arrow of the direction with the longest free run."""
    rows, cols = free.shape
    clear = [(r, c) for r in range(1, rows - 1) for c in range(1, cols - 1) if free[r - 1 : r + 2, c - 1 : c + 2].all()]
    r, c = clear[int(rng.integers(len(clear)))]
    runs = {}
    for arrow, (dr, dc) in {"^": (-1, 0), ">": (0, 1), "v": (1, 0), "<": (0, -1)}.items():
        length = 0
        while free[r + dr * (length + 1), c + dc * (length + 1)]:
            length += 1
        runs[arrow] = length
    return r, c, max(runs, key=lambda a: runs[a])


def generate_text(seed: int, config: GeneratorConfig | None = None) -> str:
    """The map file (YAML) of ``seed``."""
    config = config or GeneratorConfig()
    rng = np.random.default_rng([seed, 20261215])
    rows, cols = (round(rng.uniform(config.min_size_m, config.max_size_m) / CELL_SIZE) for _ in range(2))
    narrow, wide = math.ceil(config.min_corridor_m / CELL_SIZE - 1e-9), round(config.max_corridor_m / CELL_SIZE)
    width = int(rng.integers(narrow, wide + 1))
    band = min(width + 1, wide)  # corridors are `width` or one cell wider
    spacing = band + WALL_CELLS + int(rng.integers(0, 4))
    spacing = min(spacing, max(band + WALL_CELLS, (min(rows, cols) - 2 - band)))  # at least two points a side
    row_points, col_points = _lattice(rows, band, spacing), _lattice(cols, band, spacing)

    free = np.zeros((rows, cols), dtype=bool)
    for (i, j), (k, m) in _spanning_tree_and_loops((len(row_points), len(col_points)), config.loop_chance, rng):
        w = int(rng.integers(width, band + 1))
        offset = (band - w) // 2
        r0, r1 = sorted((row_points[i], row_points[k]))
        c0, c1 = sorted((col_points[j], col_points[m]))
        free[r0 + offset : r1 + offset + w, c0 + offset : c1 + offset + w] = True
    room_margin = max(1, (spacing - band - WALL_CELLS) // 2 + 1)
    for r in row_points:
        for c in col_points:
            if rng.random() < config.room_chance:
                grow = int(rng.integers(1, room_margin + 1))
                room_rows = slice(max(1, r - grow), min(rows - 1, r + band + grow))
                free[room_rows, max(1, c - grow) : min(cols - 1, c + band + grow)] = True

    start_r, start_c, arrow = _start(free, rng)
    regions = config.regions
    chars = rng.permutation(list(PALETTE))[: regions * regions]
    colours = {str(ch): [round(float(v), 2) for v in rng.uniform(0.1, 0.95, 3)] for ch in chars}
    grid = []
    for r in range(rows):
        line = []
        for c in range(cols):
            if (r, c) == (start_r, start_c):
                line.append(arrow)
            elif free[r, c]:
                line.append(FREE)
            else:
                line.append(str(chars[(r * regions // rows) * regions + c * regions // cols]))
        grid.append("".join(line))
    legend = "\n".join(f"  {ch}: [{', '.join(f'{v:.2f}' for v in colour)}]" for ch, colour in colours.items())
    body = "\n".join(f"  {line}" for line in grid)
    header = (
        f"# Generated by `navga3c maps generate --seed {seed}`: {cols * CELL_SIZE:.1f} x {rows * CELL_SIZE:.1f} m, "
        f"corridors {width * CELL_SIZE:.1f}-{band * CELL_SIZE:.1f} m wide."
    )
    meta = f"name: procedural-{seed}\ncell_size: {CELL_SIZE}\nwall_height: 1.0"
    return f"{header}\n{meta}\nlegend:\n{legend}\ngrid: |\n{body}\n"


def generate(seed: int, config: GeneratorConfig | None = None) -> Map:
    """The map of ``seed``, parsed and checked: every free cell is reachable from the start."""
    world = parse_map(generate_text(seed, config), source=f"<procedural map {seed}>")
    free = world.free_mask()
    if not reachable(free, world.start_cell)[free].all():
        raise MapError(f"<procedural map {seed}>: not every free cell is reachable from the start")
    return world
