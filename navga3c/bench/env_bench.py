"""``navga3c bench env``: environment steps per second, one process and one process per core."""

from __future__ import annotations

import multiprocessing as mp
import os
import queue
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from navga3c.envs import DEFAULT_ENV_ID
from navga3c.envs.fleets import RobotFleet, SeparateRobots
from navga3c.envs.tasks import NUM_ACTIONS
from navga3c.lifetime import die_with_parent

JOIN_SECONDS = 30.0  # a worker's grace time to exit after its report


def _run_steps(robots: RobotFleet | SeparateRobots, ticks: int, rng: np.random.Generator) -> np.ndarray:
    """Step every robot ``ticks`` times with random actions, resetting each at its episode end; the time of
    each tick divided by the number of robots (seconds per step)."""
    count = len(robots.envs)
    times = np.empty(ticks)
    for i in range(ticks):
        actions = rng.integers(NUM_ACTIONS, size=count).tolist()
        start = time.perf_counter()
        results = robots.step(actions)
        times[i] = (time.perf_counter() - start) / count
        for env, (_, _, terminated, truncated, _) in zip(robots.envs, results, strict=True):
            if terminated or truncated:
                env.reset()
    return times


def make_registered_env(env_id: str, image_size: int) -> gym.Env:
    """A registered environment, made in a fresh process."""
    import navga3c  # noqa: F401  (registers the ids in the fresh process)

    return gym.make(env_id, image_size=image_size).unwrapped


def make_fleet(map_name: str, image_size: int, robots: int) -> RobotFleet:
    """``robots`` robots rendered together, as a training agent drives them, made in a fresh process."""
    return RobotFleet(robots, map_name, image_size=image_size)


def tree_cpu_seconds(pid: int) -> float:
    """CPU seconds (user + system) used so far by process ``pid`` and all its living descendants (Linux /proc)."""
    tick = os.sysconf("SC_CLK_TCK")
    stats: dict[int, tuple[int, float]] = {}  # pid -> (parent, cpu seconds)
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            stats[int(entry.name)] = int(fields[1]), (int(fields[11]) + int(fields[12])) / tick
    children: dict[int, list[int]] = {}
    for child, (parent, _) in stats.items():
        children.setdefault(parent, []).append(child)
    total, todo = 0.0, [pid]
    while todo:
        current = todo.pop()
        total += stats.get(current, (0, 0.0))[1]
        todo.extend(children.get(current, []))
    return total


@dataclass
class ParallelRun:
    """Environments run side by side: total steps/s, every step's duration (s), CPU seconds per step."""

    steps_per_s: float
    times: np.ndarray
    cpu_per_step: float


def _worker(make: Callable[[], Any], seconds: float, seed: int, barrier: Any, out: Any, parent: int) -> None:
    die_with_parent(parent)
    made = make()
    robots = made if isinstance(made, RobotFleet) else SeparateRobots([made])
    for i, env in enumerate(robots.envs):
        env.reset(seed=seed * 1000 + i)
    rng = np.random.default_rng(seed)
    _run_steps(robots, 50, rng)
    barrier.wait()
    cpu, start, times = tree_cpu_seconds(os.getpid()), time.perf_counter(), []
    while time.perf_counter() - start < seconds:
        times.append(_run_steps(robots, 50, rng))
    elapsed, cpu = time.perf_counter() - start, tree_cpu_seconds(os.getpid()) - cpu
    steps = 50 * len(times) * len(robots.envs)
    out.put((steps / elapsed, np.concatenate(times), cpu / len(robots.envs)))  # CPU per tick → per step
    robots.close()


def parallel_step_times(makers: list[Callable[[], Any]], seconds: float) -> ParallelRun:
    """Run what each maker (picklable) makes, an environment or a :class:`RobotFleet`, each in its own
    process, all at the same time. CPU time counts each worker's whole process tree (an env over ROS: its
    simulator node and master too)."""
    ctx = mp.get_context("spawn")
    barrier, out = ctx.Barrier(len(makers)), ctx.Queue()
    args = [(m, seconds, seed, barrier, out, os.getpid()) for seed, m in enumerate(makers)]
    workers = [ctx.Process(target=_worker, args=a, name=f"bench-worker-{a[2]}") for a in args]
    for w in workers:
        w.start()
    try:
        results = _results(out, workers, time.monotonic() + 120 + 2 * seconds)
    finally:
        _end(workers)
    times = np.concatenate([t for _, t, _ in results])
    return ParallelRun(float(sum(r for r, _, _ in results)), times, sum(c for _, _, c in results) / times.size)


def _results(out: Any, workers: list[Any], deadline: float) -> list[Any]:
    """Every worker's report; a worker that dies first, or a run past ``deadline``, is a clear error."""
    results: list[Any] = []
    while len(results) < len(workers):
        try:
            results.append(out.get(timeout=1.0))
            continue
        except queue.Empty:
            pass
        dead = [f"{w.name} (exit code {w.exitcode})" for w in workers if w.exitcode not in (None, 0)]
        if dead:
            raise RuntimeError(f"benchmark worker died before reporting: {', '.join(dead)}; its error is above")
        if time.monotonic() > deadline:
            raise TimeoutError(f"{len(workers) - len(results)} benchmark workers did not report in time")
    return results


def _end(workers: list[Any]) -> None:
    """Wait for the workers to exit, then kill (they are ours) and name any that has not within the
    grace time: a DDS participant's deletion at interpreter exit has been seen to hang."""
    deadline = time.monotonic() + JOIN_SECONDS
    for w in workers:
        w.join(timeout=max(0.1, deadline - time.monotonic()))
    for w in workers:
        if w.is_alive():
            print(f"{w.name} (pid {w.pid}) had not exited {JOIN_SECONDS:g} s after its run: killed", file=sys.stderr)
            w.kill()
            w.join()


def parallel_steps_per_second(env_id: str, image_size: int, processes: int, seconds: float) -> float:
    """Total steps/s of ``processes`` environments, each in its own process, run at the same time."""
    return parallel_step_times([partial(make_registered_env, env_id, image_size)] * processes, seconds).steps_per_s


def parallel_fleet_steps_per_second(
    map_name: str, image_size: int, robots: int, processes: int, seconds: float
) -> float:
    """Total steps/s of ``processes`` fleets of ``robots`` robots, each in its own process, at the same time."""
    return parallel_step_times([partial(make_fleet, map_name, image_size, robots)] * processes, seconds).steps_per_s


def bench_env(
    env_id: str = DEFAULT_ENV_ID,
    sizes: tuple[int, ...] = (64, 84),
    steps: int = 2000,
    seconds: float = 10.0,
    processes: int | None = None,
) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """Rows per image size: median and p99 step time and steps/s in one process, steps/s with one per core."""
    processes = processes or os.cpu_count() or 1
    rows = []
    for size in sizes:
        robots = SeparateRobots([gym.make(env_id, image_size=size).unwrapped])
        robots.envs[0].reset(seed=0)
        rng = np.random.default_rng(0)
        _run_steps(robots, 100, rng)
        times = _run_steps(robots, steps, rng)
        robots.close()
        one = steps / times.sum()
        many = parallel_steps_per_second(env_id, size, processes, seconds)
        rows.append(
            {
                "image": f"{size}x{size}",
                "median_ms": float(np.median(times) * 1e3),
                "p99_ms": float(np.percentile(times, 99) * 1e3),
                "steps_per_s_1proc": float(one),
                f"steps_per_s_{processes}proc": many,
                "speedup": many / one,
            }
        )
    return rows, {"env_id": env_id, "processes": processes}


def main(json_path: Path | None = None, **kwargs: Any) -> None:
    from navga3c.bench.report import report

    rows, summary = bench_env(**kwargs)
    report("navga3c bench env", rows, summary, json_path)
