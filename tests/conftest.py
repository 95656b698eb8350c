"""Shared fixtures: small open maps written as files, as a user would write them. Evaluations of the tests'
tiny runs stay in the test's process (spawning evaluation processes costs more than they save there); the
test of the parallel path sets its own count."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

import navga3c  # noqa: F401  (rendering defaults before MuJoCo is imported)
from navga3c.experiments.studies import EVAL_PROCESSES

os.environ.setdefault(EVAL_PROCESSES, "1")


def room_yaml(rows: int = 30, cols: int = 30) -> str:
    """A walled empty room of rows × cols cells of 0.4 m, start in the middle facing east."""
    grid = ["W" * cols] + ["W" + "." * (cols - 2) + "W" for _ in range(rows - 2)] + ["W" * cols]
    middle = list(grid[rows // 2])
    middle[cols // 2] = ">"
    grid[rows // 2] = "".join(middle)
    body = "\n".join("  " + row for row in grid)
    return f"name: room\ncell_size: 0.4\nwall_height: 1.0\nlegend:\n  W: [0.6, 0.6, 0.6]\ngrid: |\n{body}\n"


@pytest.fixture
def room_map(tmp_path: Path) -> Path:
    path = tmp_path / "room.yaml"
    path.write_text(room_yaml())
    return path
