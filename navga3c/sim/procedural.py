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
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from navga3c.sim.maps import FREE, Map, MapError, parse_map

TEST_SEEDS = range(0, 1000)  # held-out test maps: never generated for training or for choosing
VALIDATION_SEEDS = range(1000, 2000)  # maps to choose on: never generated for training
CELL_SIZE = 0.4
WALL_CELLS = 2  # the thinnest wall between two corridors
PALETTE = "ABCDEFGHJKLMNPQRSTUWXYZ"  # wall characters (no '.', no start arrows)


Family = Literal["corridors", "slots", "halls", "rooms", "mixed", "mazes"]
FAMILIES: tuple[Family, ...] = ("corridors", "slots", "halls", "rooms", "mixed", "mazes")  # every family
# What ``procedural:all`` draws: every family but ``mazes``, which came after runs had been trained on ``all``
# (a run's config means what it meant; ``procedural:all+mazes`` draws all six).
ALL_FAMILIES: tuple[Family, ...] = FAMILIES[:5]
SAFE_MARGIN_M = 0.1  # a gap is safe to drive only if it is the robot's width plus this much on each side
ROBOT_WIDTH_M = 0.3
DOOR_CELLS = 2  # 0.8 m doorways between rooms
MAZE_PASSAGE_CELLS = 3  # 1.2 m passages between walls one cell (0.4 m) thick, as in the shipped maze


class GeneratorConfig(BaseModel):
    """Settings of the map generator (metres unless said otherwise)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    family: Family = Field("corridors", description="corridors, slots, halls, rooms, mixed or mazes (docs/maps.md)")

    min_size_m: float = Field(8.0, ge=4.0, le=40.0, description="smallest side of a map")
    max_size_m: float = Field(20.0, ge=4.0, le=40.0, description="largest side of a map")
    min_corridor_m: float = Field(0.8, ge=0.8, le=4.0, description="narrowest corridor (the robot is 0.3 m wide)")
    max_corridor_m: float = Field(2.0, ge=0.8, le=4.0, description="widest corridor")
    loop_chance: float = Field(0.3, ge=0, le=1, description="chance that a lattice edge outside the tree is added")
    room_chance: float = Field(0.2, ge=0, le=1, description="chance that a lattice point becomes a room")
    maze_loop_chance: float = Field(
        0.1, ge=0, le=1, description="mazes: chance that a wall between two maze cells outside the tree is opened"
    )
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


def start_cell(free: np.ndarray, rng: np.random.Generator) -> tuple[int, int, str]:
    """A free cell with eight free neighbours (where a map of corridors two cells wide has none: one of the free
    cells with the most free neighbours), and the arrow of the direction with the longest free run."""
    rows, cols = free.shape
    cells = [(r, c) for r in range(1, rows - 1) for c in range(1, cols - 1) if free[r, c]]
    open_around = [int(free[r - 1 : r + 2, c - 1 : c + 2].sum()) for r, c in cells]
    clear = [cell for cell, n in zip(cells, open_around, strict=True) if n == max(open_around)]
    r, c = clear[int(rng.integers(len(clear)))]
    runs = {}
    for arrow, (dr, dc) in {"^": (-1, 0), ">": (0, 1), "v": (1, 0), "<": (0, -1)}.items():
        length = 0
        while free[r + dr * (length + 1), c + dc * (length + 1)]:
            length += 1
        runs[arrow] = length
    return r, c, max(runs, key=lambda a: runs[a])


def _corridors(rows: int, cols: int, config: GeneratorConfig, rng: np.random.Generator) -> tuple[np.ndarray, str]:
    """Corridors along a random graph on a lattice, some lattice points rooms (the module docstring)."""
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
    return free, f"corridors {width * CELL_SIZE:.1f}-{band * CELL_SIZE:.1f} m wide"


def _slots(rows: int, cols: int, config: GeneratorConfig, rng: np.random.Generator) -> tuple[np.ndarray, str]:
    """Corridors with dead-end slots one cell (0.4 m) wide cut into their walls: wider than the robot, too
    narrow to drive (the robot's width plus ``SAFE_MARGIN_M`` a side is 0.5 m)."""
    free, corridors = _corridors(rows, cols, config, rng)
    cut = 0
    for _ in range(5000):
        r, c = int(rng.integers(1, rows - 1)), int(rng.integers(1, cols - 1))
        dr, dc = ((0, 1), (1, 0), (0, -1), (-1, 0))[int(rng.integers(4))]
        length = int(rng.integers(2, 6))
        cells = [(r + dr * k, c + dc * k) for k in range(1, length + 1)]
        inside = all(0 < a < rows - 1 and 0 < b < cols - 1 for a, b in cells)
        if not (free[r, c] and inside) or any(free[a, b] for a, b in cells):
            continue
        sides = [(a + dc * s, b + dr * s) for a, b in cells for s in (-1, 1)]  # the slot's walls
        end = (r + dr * (length + 1), c + dc * (length + 1))
        if any(free[a, b] for a, b in sides) or free[end]:
            continue
        for a, b in cells:
            free[a, b] = True
        cut += 1
        if cut >= max(3, rows * cols // 150):
            break
    return free, f"{corridors}, {cut} slots {CELL_SIZE:.1f} m wide"


def _halls(rows: int, cols: int, config: GeneratorConfig, rng: np.random.Generator) -> tuple[np.ndarray, str]:
    """One open hall with pillars (one cell) and furniture-sized blocks (up to 3 × 2 cells), every free cell
    still reachable and every block at least two cells from the next."""
    free = np.zeros((rows, cols), dtype=bool)
    free[1:-1, 1:-1] = True
    placed = 0
    for _ in range(rows * cols // 8):
        h, w = ((1, 1), (1, 1), (1, 2), (2, 1), (2, 2), (2, 3), (3, 2))[int(rng.integers(7))]
        r, c = int(rng.integers(3, rows - 3 - h + 1)), int(rng.integers(3, cols - 3 - w + 1))
        if not free[r - 2 : r + h + 2, c - 2 : c + w + 2].all():  # two free cells around every block
            continue
        free[r : r + h, c : c + w] = False
        placed += 1
    return free, f"a hall with {placed} pillars and blocks"


def _rooms(rows: int, cols: int, config: GeneratorConfig, rng: np.random.Generator) -> tuple[np.ndarray, str]:
    """A grid of rooms 3-6 m on a side, one-cell walls between them, joined by doorways of ``DOOR_CELLS``
    cells (0.8 m): a spanning tree of the rooms and, with ``loop_chance``, more doors."""

    def cuts(length: int) -> list[int]:
        edges, at = [0], 0
        while length - 1 - at > 2 * 8:
            at += int(rng.integers(8, 16))  # rooms of 8-15 cells between walls
            edges.append(at)
        edges.append(length - 1)
        return edges

    row_walls, col_walls = cuts(rows), cuts(cols)
    free = np.zeros((rows, cols), dtype=bool)
    for r0, r1 in zip(row_walls, row_walls[1:], strict=False):
        for c0, c1 in zip(col_walls, col_walls[1:], strict=False):
            free[r0 + 1 : r1, c0 + 1 : c1] = True
    shape = (len(row_walls) - 1, len(col_walls) - 1)
    doors = 0
    for (i, j), (k, m) in _spanning_tree_and_loops(shape, config.loop_chance, rng):
        if i != k:  # a door in the wall row between room rows i and k
            free[row_walls[max(i, k)], _doorway(col_walls[j], col_walls[j + 1], rng)] = True
        else:
            free[_doorway(row_walls[i], row_walls[i + 1], rng), col_walls[max(j, m)]] = True
        doors += 1
    return free, f"{shape[0] * shape[1]} rooms, {doors} doorways {DOOR_CELLS * CELL_SIZE:.1f} m wide"


def _doorway(wall0: int, wall1: int, rng: np.random.Generator) -> slice:
    """The cells of a doorway of ``DOOR_CELLS`` somewhere along a room's side between walls ``wall0`` and
    ``wall1``; the whole side where it is shorter (the last room of a row or column can be a sliver at the
    map's edge), which draws nothing, so every other map stays as it was."""
    if wall1 - wall0 <= DOOR_CELLS:
        return slice(wall0 + 1, wall1)
    at = int(rng.integers(wall0 + 1, wall1 - DOOR_CELLS + 1))
    return slice(at, at + DOOR_CELLS)


def _mixed(rows: int, cols: int, config: GeneratorConfig, rng: np.random.Generator) -> tuple[np.ndarray, str]:
    """Corridors of two kinds in one map: narrow (0.8 m) and wide (2.0-2.8 m), each edge one or the other."""
    band = 7  # the widest corridor, in cells
    spacing = band + WALL_CELLS + int(rng.integers(0, 3))
    spacing = min(spacing, max(band + WALL_CELLS, (min(rows, cols) - 2 - band)))
    row_points, col_points = _lattice(rows, band, spacing), _lattice(cols, band, spacing)
    free = np.zeros((rows, cols), dtype=bool)
    for (i, j), (k, m) in _spanning_tree_and_loops((len(row_points), len(col_points)), config.loop_chance, rng):
        w = 2 if rng.random() < 0.5 else int(rng.integers(5, band + 1))
        offset = (band - w) // 2
        r0, r1 = sorted((row_points[i], row_points[k]))
        c0, c1 = sorted((col_points[j], col_points[m]))
        free[r0 + offset : r1 + offset + w, c0 + offset : c1 + offset + w] = True
    return free, "corridors 0.8 m and 2.0-2.8 m wide"


def _mazes(rows: int, cols: int, config: GeneratorConfig, rng: np.random.Generator) -> tuple[np.ndarray, str]:
    """A maze of the shipped maze's kind: passages ``MAZE_PASSAGE_CELLS`` wide (1.2 m) between walls one cell
    thick, along a random spanning tree of its cells (dead ends, U-turns round thin wall ends), each other
    wall opened with ``maze_loop_chance`` (a loop); the cells that do not make a whole maze cell stay wall."""
    pitch = MAZE_PASSAGE_CELLS + 1
    shape = ((rows - 1) // pitch, (cols - 1) // pitch)
    top, left = ((rows - 1) % pitch) // 2, ((cols - 1) % pitch) // 2  # the spare cells split round the maze
    free = np.zeros((rows, cols), dtype=bool)

    def carve(i0: int, j0: int, i1: int, j1: int) -> None:
        """Free maze cells (i0, j0) to (i1, j1) and the wall between them."""
        rows_ = slice(top + 1 + i0 * pitch, top + 1 + i1 * pitch + MAZE_PASSAGE_CELLS)
        free[rows_, left + 1 + j0 * pitch : left + 1 + j1 * pitch + MAZE_PASSAGE_CELLS] = True

    for i in range(shape[0]):
        for j in range(shape[1]):
            carve(i, j, i, j)
    edges = _spanning_tree_and_loops(shape, config.maze_loop_chance, rng)
    for (i, j), (k, m) in edges:
        carve(min(i, k), min(j, m), max(i, k), max(j, m))
    loops = len(edges) - (shape[0] * shape[1] - 1)
    return free, f"a {shape[1]} x {shape[0]} maze of {MAZE_PASSAGE_CELLS * CELL_SIZE:.1f} m passages, {loops} loops"


CARVERS = {"corridors": _corridors, "slots": _slots, "halls": _halls, "rooms": _rooms, "mixed": _mixed,
           "mazes": _mazes}  # fmt: skip
MIN_SIDE_M = {"corridors": 0.0, "slots": 0.0, "halls": 8.0, "rooms": 8.0, "mixed": 12.0, "mazes": 8.4}  # 5 x 5 up


def map_name(seed: int, family: Family = "corridors") -> str:
    """``procedural-SEED`` for corridors (as before the families), ``procedural-FAMILY-SEED`` for the others."""
    return f"procedural-{seed}" if family == "corridors" else f"procedural-{family}-{seed}"


def generate_text(seed: int, config: GeneratorConfig | None = None) -> str:
    """The map file (YAML) of ``seed`` in ``config.family`` (each family draws from its own random stream)."""
    config = config or GeneratorConfig()
    family = config.family
    stream = [seed, 20261215] if family == "corridors" else [seed, FAMILIES.index(family), 20261215]
    rng = np.random.default_rng(stream)
    low = max(config.min_size_m, MIN_SIDE_M[family])
    rows, cols = (round(rng.uniform(low, max(low, config.max_size_m)) / CELL_SIZE) for _ in range(2))
    free, description = CARVERS[family](rows, cols, config, rng)

    start_r, start_c, arrow = start_cell(free, rng)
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
    command = f"navga3c maps generate --seed {seed}" + ("" if family == "corridors" else f" --set family={family}")
    header = f"# Generated by `{command}`: {cols * CELL_SIZE:.1f} x {rows * CELL_SIZE:.1f} m, {description}."
    meta = f"name: {map_name(seed, family)}\ncell_size: {CELL_SIZE}\nwall_height: 1.0"
    return f"{header}\n{meta}\nlegend:\n{legend}\ngrid: |\n{body}\n"


def generate(seed: int, config: GeneratorConfig | None = None) -> Map:
    """The map of ``seed``, parsed and checked: every free cell is reachable from the start."""
    name = map_name(seed, (config or GeneratorConfig()).family)
    world = parse_map(generate_text(seed, config), source=f"<{name}>")
    free = world.free_mask()
    if not reachable(free, world.start_cell)[free].all():
        raise MapError(f"<{name}>: not every free cell is reachable from the start")
    return world
