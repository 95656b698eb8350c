"""``navga3c bench ros`` and ``navga3c bench ros2``: steps/s over ROS (one master per env) or over ROS 2 (one
DDS domain per env) against the embedded env.

Both runs use the same number of environment processes, random actions and image size, one after the
other in one invocation. Over ROS each process is an agent's :class:`~navga3c.ros.fleet.ManagedRosEnv`
with its own ``rosmaster`` and simulator node; over ROS 2 an agent's
:class:`~navga3c.ros2.fleet.ManagedRos2Env` with its own simulator on its own ``ROS_DOMAIN_ID``. The step
time is the agent's (command out, sensors in). The bar: steps/s at least half the embedded ones.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from navga3c.bench.env_bench import ParallelRun, make_registered_env, parallel_step_times
from navga3c.envs import DEFAULT_ENV_ID
from navga3c.ros import DEFAULT_BASE_PORT, robot_base_port
from navga3c.ros2 import DEFAULT_BASE_DOMAIN

BAR = 0.5


def make_ros_env(image_size: int, base_port: int) -> gym.Env:
    """An agent's env over ROS, with its own master and simulator (made in the worker process)."""
    import navga3c  # noqa: F401  (rendering defaults before MuJoCo is imported)
    from navga3c.ros.fleet import ManagedRosEnv

    return ManagedRosEnv("corridor", image_size=image_size, base_port=base_port)


def make_ros2_env(image_size: int, domain: int) -> gym.Env:
    """An agent's env over ROS 2, with its own simulator on its own domain (made in the worker process)."""
    import navga3c  # noqa: F401  (rendering defaults before MuJoCo is imported)
    from navga3c.ros2.fleet import ManagedRos2Env

    return ManagedRos2Env("corridor", image_size=image_size, domain=domain)


def _row(backend: str, processes: int, run: ParallelRun) -> dict[str, Any]:
    return {
        "backend": backend,
        "processes": processes,
        "steps_per_s": run.steps_per_s,
        "median_ms": float(np.median(run.times) * 1e3),
        "p99_ms": float(np.percentile(run.times, 99) * 1e3),
        "cpu_ms_per_step": run.cpu_per_step * 1e3,
        "steps": int(run.times.size),
    }


def bench_ros(
    image_size: int = 84,
    processes: int = 3,
    seconds: float = 10.0,
    base_port: int = DEFAULT_BASE_PORT,
    backend: str = "ros",
    base_domain: int = DEFAULT_BASE_DOMAIN,
) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """Rows for the embedded env and the env over ``backend`` (``ros`` or ``ros2``), and the ratio of their
    steps/s.

    Also the ratio of CPU time per step (each env process with its simulator and, over ROS, its master):
    what the steps/s ratio is on a machine the benchmark has to itself. The load average before the run
    says whether it had.
    """
    if backend not in ("ros", "ros2"):
        raise ValueError(f"backend must be ros or ros2, got {backend!r}")
    load = os.getloadavg()[0]
    embedded_envs: list[Callable[[], Any]] = [partial(make_registered_env, DEFAULT_ENV_ID, image_size)] * processes
    embedded = parallel_step_times(embedded_envs, seconds)
    over: list[Callable[[], Any]] = [
        partial(make_ros_env, image_size, robot_base_port(i, base_port))
        if backend == "ros"
        else partial(make_ros2_env, image_size, base_domain + i)
        for i in range(processes)
    ]
    middleware = parallel_step_times(over, seconds)
    ratio = middleware.steps_per_s / embedded.steps_per_s
    summary = {
        "image": f"{image_size}x{image_size}",
        "simulators": processes,
        f"{backend}_over_embedded": ratio,
        "bar": BAR,
        "passes": ratio >= BAR,
        f"{backend}_over_embedded_by_cpu": embedded.cpu_per_step / middleware.cpu_per_step,
        "load_average_before": load,
    }
    return [_row("embedded", processes, embedded), _row(backend, processes, middleware)], summary


def main(json_path: Path | None = None, **kwargs: Any) -> None:
    from navga3c.bench.report import report

    rows, summary = bench_ros(**kwargs)
    report(f"navga3c bench {kwargs.get('backend', 'ros')}", rows, summary, json_path)
