"""``navga3c bench ray``: training with its agents as Ray actors against the same counts without Ray, back to
back, on a local cluster of three nodes (a head without CPUs for the driver, two workers for the agents)
sharing this machine's cores; and, with ``--minutes``, one long run on that cluster that loses a worker
node halfway: frames around the loss, the object store and the memory of every Ray process at its start
and end, and the run's final evaluation.
"""

from __future__ import annotations

import os
import re
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import psutil
import ray
from ray.cluster_utils import Cluster

from navga3c.bench.report import processes_rss_mb
from navga3c.bench.train_bench import training_run
from navga3c.cluster.connect import LOOPBACK, SYSTEM_CONFIG, pin_node_address_to_loopback
from navga3c.evaluation.evaluate import evaluate
from navga3c.ga3c.config import TrainConfig
from navga3c.ga3c.launch import make_transport
from navga3c.ga3c.run_folder import RunFolder
from navga3c.ga3c.server import GA3C

NODE_OBJECT_STORE = 200 * 2**20
SAMPLE_SECONDS = 1.0


def local_cluster(cpus_per_worker: int) -> Cluster:
    node: dict[str, Any] = {"object_store_memory": NODE_OBJECT_STORE, "node_ip_address": LOOPBACK}
    head = {**node, "num_cpus": 0, "include_dashboard": False, "_system_config": SYSTEM_CONFIG}
    cluster = Cluster(initialize_head=True, head_node_args=head)
    for _ in range(2):
        cluster.add_node(**node, num_cpus=cpus_per_worker)
    pin_node_address_to_loopback()
    ray.init(address=cluster.address)
    return cluster


def object_store_mib() -> float:
    """Bytes in the cluster's object stores, from Ray's memory summary."""
    from ray._private.internal_api import memory_summary

    found = re.search(r"Plasma memory usage (\d+) MiB", memory_summary(stats_only=True))
    return float(found.group(1)) if found else 0.0


def ray_rss_mb() -> float:
    """Resident memory of this process's descendants (the cluster's processes and the agent actors)."""
    return processes_rss_mb(psutil.Process().children(recursive=True))


def compare(config: TrainConfig, seconds: float, warmup: float, rounds: int) -> list[dict[str, Any]]:
    """Alternating runs without and with Ray, ``rounds`` of each."""
    rows = []
    for index in range(rounds):
        for mode in ("pipes", "ray"):
            result = training_run(config, seconds, warmup, "ray" if mode == "ray" else "processes")
            rows.append({"round": index, "agents": mode, **{k: float(v) for k, v in result.items()}})
            print(f"round {index} {mode}: {result['train_fps']:.0f} frames/s")
    return rows


def memory() -> dict[str, float]:
    return {"object_store_mib": object_store_mib(), "ray_rss_mb": ray_rss_mb(),
            "driver_rss_mb": psutil.Process().memory_info().rss / 2**20}  # fmt: skip


def long_run(config: TrainConfig, cluster: Cluster, minutes: float, out: Path) -> dict[str, Any]:
    """``minutes`` of training on the cluster, a worker node removed halfway (and added back once training
    goes on), then an evaluation of the run."""
    agents = make_transport("ray", config)
    run = config.model_copy(update={"time_limit": minutes * 60, "frames": 10**12})
    ga3c = GA3C(run, out, agents=agents)
    thread = threading.Thread(target=ga3c.run)
    began = time.monotonic()
    thread.start()

    def at(seconds: float) -> None:
        time.sleep(max(0.0, began + seconds - time.monotonic()))

    at(60)
    start = {"at_s": time.monotonic() - began, **memory()}
    at(minutes * 30)
    frames_at_loss, lost_at = ga3c.stats.frames, time.monotonic()
    cluster.remove_node(next(iter(cluster.worker_nodes)))
    rising_after = None
    while rising_after is None and time.monotonic() - lost_at < 120:
        time.sleep(SAMPLE_SECONDS)
        if ga3c.stats.frames > frames_at_loss and ga3c.agent_restarts >= 1:
            rising_after = time.monotonic() - lost_at
    cluster.add_node(object_store_memory=NODE_OBJECT_STORE, num_cpus=os.cpu_count() or 1)  # the node comes back
    at(minutes * 60 - 15)
    end = {"at_s": time.monotonic() - began, **memory()}
    thread.join()
    metrics = evaluate(out, episodes=5)
    return {
        "minutes": minutes,
        "frames": ga3c.stats.frames,
        "agent_restarts": ga3c.agent_restarts,
        "frames_rising_again_after_s": rising_after,
        "memory_start": start,
        "memory_end": end,
        "checkpoint": str(RunFolder(out).checkpoints().latest()),
        "episodes_logged": ga3c.stats.episodes,
        "eval_success_rate": metrics["success_rate"],
        "eval_mean_coverage_cells": metrics["mean_coverage_cells"],
    }


def bench_ray(
    config: TrainConfig, seconds: float, warmup: float, rounds: int, minutes: float | None, out: Path | None
) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    cores = os.cpu_count() or 1
    cluster = local_cluster(cpus_per_worker=cores)
    try:
        rows = compare(config, seconds, warmup, rounds)
        mean = {mode: sum(r["train_fps"] for r in rows if r["agents"] == mode) / rounds for mode in ("pipes", "ray")}
        summary: dict[str, Any] = {"cluster": "3 nodes on this machine (head: driver; 2 workers: agents)",
                                   "cores": cores, "pipes_fps": mean["pipes"], "ray_fps": mean["ray"],
                                   "ray_to_pipes": mean["ray"] / mean["pipes"]}  # fmt: skip
        if minutes is not None:
            with tempfile.TemporaryDirectory() as scratch:
                summary["long_run"] = long_run(config, cluster, minutes, out or Path(scratch) / "run")
    finally:
        ray.shutdown()
        cluster.shutdown()
    return rows, summary


def main(json_path: Path | None, config: TrainConfig, **kwargs: Any) -> None:
    from navga3c.bench.report import report

    rows, summary = bench_ray(config, **kwargs)
    report("navga3c bench ray", rows, summary, json_path)
