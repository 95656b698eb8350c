"""Maps as editable text files: the corridor world of the paper's Fig. 3 and others.

A map is a YAML file with a character grid (format in ``docs/maps.md``). Every problem in a file is
reported with the file, the line and what is wrong, as a :class:`MapError`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import yaml

FREE = "."
START_HEADINGS = {">": 0.0, "^": math.pi / 2, "<": math.pi, "v": -math.pi / 2}
REQUIRED_KEYS = ("name", "cell_size", "wall_height", "legend", "grid")


class MapError(ValueError):
    """A map file that cannot be used; the message names the file, the line and the problem."""


@dataclass(frozen=True)
class WallBox:
    """An axis-aligned wall block in metres (x0 < x1, y0 < y1) with the legend character it came from."""

    x0: float
    y0: float
    x1: float
    y1: float
    char: str


@dataclass(frozen=True)
class Map:
    """A parsed map. Grid row 0 is the north (+y) edge; cell (r, c) spans x ∈ [c, c+1)·cell_size."""

    name: str
    source: str
    cell_size: float
    wall_height: float
    legend: dict[str, tuple[float, float, float]]
    grid: tuple[str, ...]
    start_cell: tuple[int, int]
    start_yaw: float

    @property
    def rows(self) -> int:
        return len(self.grid)

    @property
    def cols(self) -> int:
        return len(self.grid[0])

    @property
    def width(self) -> float:
        """Extent along x in metres."""
        return self.cols * self.cell_size

    @property
    def height(self) -> float:
        """Extent along y in metres."""
        return self.rows * self.cell_size

    def cell_center(self, row: int, col: int) -> tuple[float, float]:
        return ((col + 0.5) * self.cell_size, (self.rows - row - 0.5) * self.cell_size)

    @property
    def start_pose(self) -> tuple[float, float, float]:
        x, y = self.cell_center(*self.start_cell)
        return x, y, self.start_yaw

    def is_free(self, row: int, col: int) -> bool:
        return self.grid[row][col] == FREE or self.grid[row][col] in START_HEADINGS

    def free_mask(self) -> np.ndarray:
        """Boolean (rows, cols) array, True where the robot may drive."""
        return np.array([[self.is_free(r, c) for c in range(self.cols)] for r in range(self.rows)])

    def wall_boxes(self) -> list[WallBox]:
        """Wall cells merged into as few boxes as possible (runs along rows, then equal runs down columns)."""
        runs: dict[tuple[int, int, str], int] = {}  # (c0, c1, char) -> first row of an open vertical merge
        boxes: list[WallBox] = []
        s = self.cell_size

        def close(c0: int, c1: int, char: str, r0: int, r1: int) -> None:
            boxes.append(WallBox(c0 * s, (self.rows - r1) * s, c1 * s, (self.rows - r0) * s, char))

        for r, line in enumerate(self.grid):
            row_runs: set[tuple[int, int, str]] = set()
            c = 0
            while c < self.cols:
                if self.is_free(r, c):
                    c += 1
                    continue
                c0, char = c, line[c]
                while c < self.cols and line[c] == char:
                    c += 1
                row_runs.add((c0, c, char))
            for key in list(runs):
                if key not in row_runs:
                    close(*key, runs.pop(key), r)
            for key in row_runs:
                runs.setdefault(key, r)
        for key, r0 in runs.items():
            close(*key, r0, self.rows)
        return boxes


def shipped_maps() -> list[str]:
    """Names of the maps that come with the package."""
    folder = resources.files("navga3c.sim") / "maps"
    return sorted(p.name.removesuffix(".yaml") for p in folder.iterdir() if p.name.endswith(".yaml"))


def load_map(name_or_path: str | Path) -> Map:
    """Load a shipped map by name (``corridor``, ...) or any map file by path."""
    text_name = str(name_or_path)
    if text_name in shipped_maps():
        resource = resources.files("navga3c.sim") / "maps" / f"{text_name}.yaml"
        return parse_map(resource.read_text(), source=f"<shipped map {text_name}>")
    path = Path(name_or_path)
    if path.suffix in (".yaml", ".yml") or path.exists():
        if not path.is_file():
            raise MapError(f"{path}: no such map file")
        return parse_map(path.read_text(), source=str(path))
    raise MapError(
        f"unknown map {text_name!r}: shipped maps are {', '.join(shipped_maps())}; or give the path of a .yaml map file"
    )


class _Source:
    """A map file's name, for errors that point at a line of it."""

    def __init__(self, name: str) -> None:
        self.name = name

    def fail(self, node: yaml.Node, problem: str, line_offset: int = 0) -> MapError:
        return MapError(f"{self.name}: line {node.start_mark.line + 1 + line_offset}: {problem}")


def parse_map(text: str, source: str = "<string>") -> Map:
    """Parse and validate map text; ``source`` names the file in error messages."""
    where = _Source(source)
    nodes, data = _document(text, where)

    def positive(key: str) -> float:
        value = data[key]
        if isinstance(value, bool) or not isinstance(value, int | float) or not value > 0:
            raise where.fail(nodes[key], f"{key} must be a positive number of metres, got {value!r}")
        return float(value)

    cell_size, wall_height = positive("cell_size"), positive("wall_height")
    if not isinstance(data["name"], str) or not data["name"]:
        raise where.fail(nodes["name"], "name must be a non-empty string")
    legend = _legend(nodes["legend"], where)
    rows, start = _grid(nodes["grid"], data["grid"], legend, where)
    return Map(
        name=data["name"],
        source=source,
        cell_size=cell_size,
        wall_height=wall_height,
        legend=legend,
        grid=tuple(rows),
        start_cell=start,
        start_yaw=START_HEADINGS[rows[start[0]][start[1]]],
    )


def _document(text: str, where: _Source) -> tuple[dict[str, yaml.Node], dict[str, Any]]:
    """The map's top-level nodes (for line numbers) and values, with exactly the required keys."""
    try:
        root = yaml.compose(text)
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        line = f"line {mark.line + 1}: " if mark is not None else ""
        raise MapError(f"{where.name}: {line}not valid YAML ({getattr(err, 'problem', err)})") from None
    if not isinstance(root, yaml.MappingNode):
        raise MapError(f"{where.name}: line 1: expected a mapping with keys {', '.join(REQUIRED_KEYS)}")
    nodes = {key.value: value for key, value in root.value}
    for key in REQUIRED_KEYS:
        if key not in nodes:
            raise MapError(f"{where.name}: missing key {key!r} (a map needs {', '.join(REQUIRED_KEYS)})")
    for key in nodes:
        if key not in REQUIRED_KEYS:
            raise where.fail(nodes[key], f"unknown key {key!r} (allowed: {', '.join(REQUIRED_KEYS)})")
    return nodes, yaml.safe_load(text)


def _legend(node: yaml.Node, where: _Source) -> dict[str, tuple[float, float, float]]:
    """Wall characters → colours."""
    if not isinstance(node, yaml.MappingNode):
        raise where.fail(node, "legend must map wall characters to [r, g, b] colours")
    legend: dict[str, tuple[float, float, float]] = {}
    for key_node, value_node in node.value:
        char, colour = key_node.value, yaml.safe_load(yaml.serialize(value_node))
        if len(char) != 1 or char == FREE or char in START_HEADINGS or char.isspace():
            raise where.fail(key_node, f"legend key {char!r} must be one character other than '.', ' ' and ^ > v <")
        if (
            not isinstance(colour, list)
            or len(colour) != 3
            or not all(isinstance(v, int | float) and 0 <= v <= 1 for v in colour)
        ):
            raise where.fail(value_node, f"colour of {char!r} must be [r, g, b] with values in 0..1, got {colour!r}")
        legend[char] = (float(colour[0]), float(colour[1]), float(colour[2]))
    return legend


def _grid(node: yaml.Node, text: Any, legend: dict[str, Any], where: _Source) -> tuple[list[str], tuple[int, int]]:
    """The grid's rows and start cell: rectangular, walled at the border, one start, known characters."""
    if not isinstance(node, yaml.ScalarNode) or not isinstance(text, str):
        raise where.fail(node, "grid must be a block of text (grid: |, then one line per row)")
    first = 1 if node.style == "|" else 0  # in a block scalar ("grid: |") row 0 is on the next line
    rows = text.rstrip("\n").split("\n")
    if len(rows) < 3 or len(rows[0]) < 3:
        raise where.fail(node, "grid must have at least 3 rows and 3 columns")
    start: tuple[int, int] | None = None
    for r, row in enumerate(rows):
        if len(row) != len(rows[0]):
            raise where.fail(node, f"row {r} has {len(row)} cells, row 0 has {len(rows[0])}", first + r)
        for c, char in enumerate(row):
            if char in START_HEADINGS:
                if start is not None:
                    raise where.fail(node, f"second start cell at column {c} (first at row {start[0]})", first + r)
                start = (r, c)
            elif char != FREE and char not in legend:
                raise where.fail(node, f"column {c}: character {char!r} is not in the legend", first + r)
            edge = r in (0, len(rows) - 1) or c in (0, len(row) - 1)
            if edge and (char == FREE or char in START_HEADINGS):
                raise where.fail(node, f"column {c}: free cell on the map's edge; the border must be walls", first + r)
    if start is None:
        raise where.fail(node, "no start cell: put one of ^ > v < where the robot starts")
    return rows, start
