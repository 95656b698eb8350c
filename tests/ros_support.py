"""Shared by the ROS tests: ROS must be there in CI, work in child processes, and leave no process behind.

rospy allows one node per process on one master, so every test that needs a node runs its body in a fresh
process (:func:`in_process`); the pids of every ROS process a test started are recorded and must be gone
by the end of the module (:func:`no_ros_process_survives`).
"""

from __future__ import annotations

import importlib.util
import multiprocessing as mp
import os
import shutil
import time
import traceback
from collections.abc import Callable, Iterator
from typing import Any

import pytest
from procs import alive


def require_ros() -> None:
    """Skip the module without ROS on a developer's machine; fail it in CI (``CI`` set), where a skip would hide it."""
    missing = [
        name
        for name, ok in (("rospy", importlib.util.find_spec("rospy")), ("rosmaster", shutil.which("rosmaster")))
        if not ok
    ]
    if not missing:
        return
    message = f"ROS 1 is not installed ({', '.join(missing)} missing): run `bash scripts/setup.sh`"
    if os.environ.get("CI", "").lower() not in ("", "0", "false"):
        pytest.fail(message, pytrace=False)
    pytest.skip(message, allow_module_level=True)


STARTED: set[int] = set()  # pids of the ROS processes the tests of this session started


def wait_gone(pids: set[int] | list[int], seconds: float = 10.0) -> set[int]:
    """The pids still running after waiting up to ``seconds`` for all to end."""
    deadline = time.monotonic() + seconds
    while (left := alive(set(pids))) and time.monotonic() < deadline:
        time.sleep(0.05)
    return left


@pytest.fixture(scope="module", autouse=True)
def no_ros_process_survives() -> Iterator[None]:
    yield
    survivors = wait_gone(STARTED)
    STARTED.clear()
    assert not survivors, f"ROS processes outlived their tests: {sorted(survivors)}"


def _call(out: Any, fn: Callable[..., Any], args: tuple[Any, ...]) -> None:
    try:
        out.put((True, fn(*args)))
    except BaseException:
        out.put((False, traceback.format_exc()))


def in_process(fn: Callable[..., Any], *args: Any, timeout: float = 90.0) -> Any:
    """``fn(*args)`` in a fresh (spawned) process; its result, or its traceback as a test failure."""
    ctx = mp.get_context("spawn")
    out = ctx.Queue()
    child = ctx.Process(target=_call, args=(out, fn, args))
    child.start()
    try:
        ok, value = out.get(timeout=timeout)
    finally:
        child.join(10)
        if child.is_alive():
            child.kill()
            child.join()
    if not ok:
        pytest.fail(f"in the child process:\n{value}", pytrace=False)
    return value


def started(pids: list[int]) -> list[int]:
    """Record ROS processes reported by a test (checked at the end of the module) and return them."""
    STARTED.update(pids)
    return pids
