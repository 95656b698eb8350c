"""Shared fixtures: small open maps written as files, as a user would write them. Evaluations of the tests'
tiny runs stay in the test's process (spawning evaluation processes costs more than they save there); the
test of the parallel path sets its own count. And the session's guard: no process the tests started
outlives them."""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path

import psutil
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


LEFTOVER_GRACE_S = 15.0


@pytest.fixture(scope="session", autouse=True)
def no_process_left_behind() -> Iterator[None]:
    """Fail the session if a process the tests started (an agent, simulator, master, benchmark worker) is
    still alive 15 s after the last test; it is killed first, as it is ours. multiprocessing's resource
    tracker is left alone: it ends with this process."""
    yield
    children = [p for p in psutil.Process().children(recursive=True) if not _is_resource_tracker(p)]
    _, alive = psutil.wait_procs(children, timeout=LEFTOVER_GRACE_S)
    if alive:
        named = [f"{p.pid} {' '.join(_cmdline(p))[:160]}" for p in alive]
        for p in alive:
            p.kill()
        pytest.fail("processes left behind by the tests (killed now):\n" + "\n".join(named), pytrace=False)


def _cmdline(process: psutil.Process) -> list[str]:
    try:
        return process.cmdline()
    except psutil.Error:
        return ["?"]


def _is_resource_tracker(process: psutil.Process) -> bool:
    return any("multiprocessing.resource_tracker" in part for part in _cmdline(process))
