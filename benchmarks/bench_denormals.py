"""What denormal floats cost a trainer's update: the update of ``navga3c train`` (collate, forward, backward,
gradient clip, optimiser step over 3 rollouts of 20 frames) timed on fresh weights and on the weights and
optimiser state of a run's checkpoint, each with denormals computed as such and flushed to zero (as the
predictor and trainer threads run), in one process. The checkpoint's count of denormal numbers in its
optimiser state is reported too: RMSProp's mean squares of weights whose gradients have stopped decay
through the denormal range (below 1.2e-38) over thousands of updates.

    .venv/bin/python benchmarks/bench_denormals.py CHECKPOINT [--repeats 20] \
        [--json benchmarks/results/denormals.json]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch

from navga3c.bench.report import report
from navga3c.bench.train_bench import synthetic_rollout
from navga3c.ga3c.checkpoint import load_checkpoint
from navga3c.ga3c.config import TrainConfig, upgraded
from navga3c.ga3c.pipes import PipeServerTransport
from navga3c.ga3c.stats import Stats
from navga3c.ga3c.workers import SharedModel, Trainer, collate

SMALLEST_NORMAL = torch.finfo(torch.float32).tiny


def denormals(tensors: list[torch.Tensor]) -> int:
    return sum(int(((t != 0) & (t.abs() < SMALLEST_NORMAL)).sum()) for t in tensors if t.is_floating_point())


def update_ms(config: TrainConfig, payload: dict[str, Any] | None, flush: bool, repeats: int) -> float:
    """Mean ms of one trainer update, from ``payload``'s weights and optimiser state (None: fresh)."""
    torch.set_flush_denormal(flush)
    shared = SharedModel(config, torch.device("cpu"))
    if payload is not None:
        shared.net.load_state_dict(payload["model"])
        shared.optimizer.load_state_dict(payload["optimizer"])
    trainer = Trainer("bench", shared, PipeServerTransport(), config, Stats(), lambda *a: None)
    rng = np.random.default_rng(0)
    rollouts = [synthetic_rollout(config.image_size, config.unroll, rng) for _ in range(3)]
    for _ in range(3):
        trainer.train(collate(rollouts, shared.device))
    start = time.perf_counter()
    for _ in range(repeats):
        trainer.train(collate(rollouts, shared.device))
    return (time.perf_counter() - start) / repeats * 1e3


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checkpoint", type=Path, help="a checkpoint of a training run (checkpoints/ckpt-*.pt)")
    parser.add_argument("--repeats", type=int, default=20)
    parser.add_argument("--json", type=Path, default=Path("benchmarks/results/denormals.json"))
    args = parser.parse_args()
    torch.set_num_threads(1)
    payload = load_checkpoint(args.checkpoint)
    config = TrainConfig(**upgraded(payload["config"]))  # a checkpoint of an earlier version too
    states = [s for state in payload["optimizer"]["state"].values() for s in state.values() if torch.is_tensor(s)]
    # counted before any flushing: with denormals flushed, comparisons read them as zero
    counts = {
        "optimizer_state_denormals": denormals(states),
        "optimizer_state_numbers": sum(t.numel() for t in states),
        "weight_denormals": denormals(list(payload["model"].values())),
    }
    rows: list[dict[str, Any]] = []
    for name, weights in (("fresh weights", None), ("checkpoint", payload)):
        for flush in (False, True):
            ms = update_ms(config, weights, flush, args.repeats)
            rows.append({"state": name, "denormals": "flushed" if flush else "kept", "ms_per_update": ms})
    summary = {
        "checkpoint": str(args.checkpoint),
        "frames": payload["frames"],
        **counts,
        "checkpoint_slowdown_kept": rows[2]["ms_per_update"] / rows[0]["ms_per_update"],
        "checkpoint_slowdown_flushed": rows[3]["ms_per_update"] / rows[1]["ms_per_update"],
    }
    report("trainer update with denormals", rows, summary, args.json)


if __name__ == "__main__":
    main()
