"""``navga3c bench ros``: steps/s over ROS, one master per env, against the embedded env.

Both runs use the same number of environment processes, random actions and image size, one after the
other in one invocation. Over ROS each process is an agent's :class:`~navga3c.ros.fleet.ManagedRosEnv`
with its own ``rosmaster`` and simulator node; the step time is the agent's (command out, sensors in).
The bar: ROS steps/s at least half the embedded ones.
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

BAR = 0.5


def make_ros_env(image_size: int, base_port: int) -> gym.Env:
    """An agent's env over ROS, with its own master and simulator (made in the worker process)."""
    import navga3c  # noqa: F401  (rendering defaults before MuJoCo is imported)
    from navga3c.ros.fleet import ManagedRosEnv

    return ManagedRosEnv("corridor", image_size=image_size, base_port=base_port)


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
    image_size: int = 84, processes: int = 3, seconds: float = 10.0, base_port: int = DEFAULT_BASE_PORT
) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """Rows for the embedded env and the env over ROS, and the ratio of their steps/s.

    Also the ratio of CPU time per step (each env process with its simulator node and master): what the
    steps/s ratio is on a machine the benchmark has to itself. The load average before the run says
    whether it had.
    """
    load = os.getloadavg()[0]
    embedded_envs: list[Callable[[], Any]] = [partial(make_registered_env, DEFAULT_ENV_ID, image_size)] * processes
    embedded = parallel_step_times(embedded_envs, seconds)
    over_ros: list[Callable[[], Any]] = [
        partial(make_ros_env, image_size, robot_base_port(i, base_port)) for i in range(processes)
    ]
    ros = parallel_step_times(over_ros, seconds)
    ratio = ros.steps_per_s / embedded.steps_per_s
    summary = {
        "image": f"{image_size}x{image_size}",
        "ros_masters": processes,
        "ros_over_embedded": ratio,
        "bar": BAR,
        "passes": ratio >= BAR,
        "ros_over_embedded_by_cpu": embedded.cpu_per_step / ros.cpu_per_step,
        "load_average_before": load,
    }
    return [_row("embedded", processes, embedded), _row("ros", processes, ros)], summary


def main(json_path: Path | None = None, **kwargs: Any) -> None:
    from navga3c.bench.report import report

    rows, summary = bench_ros(**kwargs)
    report("navga3c bench ros", rows, summary, json_path)
