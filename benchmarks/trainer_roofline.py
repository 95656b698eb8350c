"""The trainer against a roofline: multiply-adds per trained frame, the time of each phase of a training
step (collate, forward, loss, backward, clipping, optimiser step), the GFLOP/s achieved, beside what one
core reaches on a large matrix product; then ways to make a step cheaper, each checked to leave the loss
and the gradients as they are (to 1e-5) on the same batch and weights.

    .venv/bin/python benchmarks/trainer_roofline.py [--repeats 30] [--json benchmarks/results/trainer-roofline.json]
"""

from __future__ import annotations

import argparse
import copy
import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, cast

import numpy as np
import torch
from torch.utils.flop_counter import FlopCounterMode

from navga3c.bench.report import report
from navga3c.bench.train_bench import synthetic_rollout
from navga3c.ga3c.config import TrainConfig
from navga3c.ga3c.workers import Batch, collate
from navga3c.model.losses import navga3c_loss
from navga3c.model.network import NavGA3CNet
from navga3c.model.optim import make_optimizer


def matmul_gflops(threads: int, size: int = 1024, repeats: int = 20) -> float:
    """What ``threads`` threads reach on a large float32 matrix product: the practical peak."""
    torch.set_num_threads(threads)
    a, b = torch.randn(size, size), torch.randn(size, size)
    a @ b
    start = time.perf_counter()
    for _ in range(repeats):
        a @ b
    return 2 * size**3 * repeats / (time.perf_counter() - start) / 1e9


def batch_of(config: TrainConfig, rollouts: int, seed: int = 0) -> Batch:
    """``rollouts`` rollouts of ``unroll`` random steps, collated as a trainer does."""
    rng = np.random.default_rng(seed)
    return collate([synthetic_rollout(config.image_size, config.unroll, rng) for _ in range(rollouts)],
                   torch.device("cpu"))  # fmt: skip


def lstm_flops_per_frame(net: NavGA3CNet) -> int:
    """Floating-point operations of both LSTMs for one step forward (PyTorch's flop counter does not see
    inside the fused ``aten::lstm`` kernel): 4 gates × hidden × (input + hidden) multiply-adds each."""
    return sum(2 * 4 * lstm.hidden_size * (lstm.input_size + lstm.hidden_size) for lstm in (net.lstm1, net.lstm2))


def training_flops(net: NavGA3CNet, batch: Batch, config: TrainConfig) -> tuple[int, int]:
    """Floating-point operations of the forward pass and of forward + backward on ``batch`` (the LSTMs'
    backward counted as twice their forward, as for the layers the counter sees)."""
    with FlopCounterMode(display=False) as forward:
        out, _ = net(batch.rgb, batch.prev_reward, batch.velocity, batch.prev_action, batch.goal, batch.state)
    loss, _ = navga3c_loss(out, batch.targets, config.aux, config.loss)
    with FlopCounterMode(display=False) as backward:
        loss.backward()
    net.zero_grad(set_to_none=True)
    lstm = lstm_flops_per_frame(net) * batch.frames
    return forward.get_total_flops() + lstm, forward.get_total_flops() + backward.get_total_flops() + 3 * lstm


def step_phases(
    net: torch.nn.Module, optimizer: torch.optim.Optimizer, batch: Batch, config: TrainConfig, repeats: int
) -> dict[str, float]:
    """Median milliseconds of each phase of a training step as the trainer takes it."""
    times: dict[str, list[float]] = {k: [] for k in ("forward", "loss", "backward", "clip", "step")}
    for i in range(repeats + 3):
        marks = [time.perf_counter()]
        out, _ = net(batch.rgb, batch.prev_reward, batch.velocity, batch.prev_action, batch.goal, batch.state)
        marks.append(time.perf_counter())
        loss, _ = navga3c_loss(out, batch.targets, config.aux, config.loss)
        marks.append(time.perf_counter())
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        marks.append(time.perf_counter())
        torch.nn.utils.clip_grad_norm_(net.parameters(), config.grad_clip or float("inf"))
        marks.append(time.perf_counter())
        optimizer.step()
        marks.append(time.perf_counter())
        if i >= 3:  # warm-up steps are not counted
            for values, a, b in zip(times.values(), marks, marks[1:], strict=False):
                values.append((b - a) * 1e3)
    return {name: float(np.median(values)) for name, values in times.items()}


def loss_and_grads(net: torch.nn.Module, batch: Batch, config: TrainConfig) -> tuple[float, list[torch.Tensor]]:
    out, _ = net(batch.rgb, batch.prev_reward, batch.velocity, batch.prev_action, batch.goal, batch.state)
    loss, _ = navga3c_loss(out, batch.targets, config.aux, config.loss)
    net.zero_grad(set_to_none=True)
    loss.backward()
    grads = [p.grad.detach().clone() if p.grad is not None else torch.zeros_like(p) for p in net.parameters()]
    net.zero_grad(set_to_none=True)
    return float(loss.detach()), grads


def channels_last(net: NavGA3CNet) -> torch.nn.Module:
    return net.to(memory_format=torch.channels_last)  # type: ignore[call-overload]  # torch's stubs lack it


def compiled(net: NavGA3CNet) -> torch.nn.Module:
    return cast(torch.nn.Module, torch.compile(net, dynamic=False))  # a module, typed as a callable


VARIANTS: dict[str, tuple[Callable[[NavGA3CNet], torch.nn.Module], int, int]] = {
    # name: (how the network is prepared, intra-op threads, batches of the trainer's size per step)
    "as trained (1 thread)": (lambda net: net, 1, 1),
    "2 threads": (lambda net: net, 2, 1),
    "channels_last": (channels_last, 1, 1),
    "torch.compile": (compiled, 1, 1),
    "twice the batch (changes learning)": (lambda net: net, 1, 2),
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=30, help="training steps timed per variant and round")
    parser.add_argument("--rounds", type=int, default=3, help="rounds over all variants, alternating")
    parser.add_argument("--json", type=Path, default=Path("benchmarks/results/trainer-roofline.json"))
    args = parser.parse_args()
    config = TrainConfig()  # the default run: d1d2n, 84 × 84, unroll and batch as trained
    peak = {threads: matmul_gflops(threads) for threads in (1, 2)}
    torch.manual_seed(0)
    reference_net = NavGA3CNet(config.image_size, config.image_size, aux=config.aux)
    prepared: dict[str, dict[str, Any]] = {}
    errors: dict[str, str] = {}
    for name, (prepare, threads, batches) in VARIANTS.items():
        torch.set_num_threads(threads)
        batch = batch_of(config, batches * math.ceil(config.train_batch / config.unroll))
        base = copy.deepcopy(reference_net)
        flops = training_flops(base, batch, config)
        reference = loss_and_grads(base, batch, config)
        try:
            net = prepare(copy.deepcopy(reference_net))
            loss, grads = loss_and_grads(net, batch, config)
        except Exception as err:  # a variant this machine cannot run (say, no compiler for torch.compile)
            errors[name] = f"{type(err).__name__}: {str(err)[:300]}"
            continue
        optimizer = make_optimizer(config.optimizer, net.parameters(), config.lr, config.rmsprop_alpha,
                                   config.rmsprop_eps)  # fmt: skip
        difference = max(float((g - r).abs().max() / r.abs().max().clamp(min=1e-12))
                         for g, r in zip(grads, reference[1], strict=True))  # fmt: skip
        prepared[name] = {"net": net, "optimizer": optimizer, "batch": batch, "threads": threads, "flops": flops,
                          "loss_difference": abs(loss - reference[0]) / max(abs(reference[0]), 1e-12),
                          "grad_difference": difference, "phases": []}  # fmt: skip
    for _ in range(args.rounds):
        for item in prepared.values():
            torch.set_num_threads(item["threads"])
            item["phases"].append(step_phases(item["net"], item["optimizer"], item["batch"], config, args.repeats))
    rows: list[dict[str, Any]] = []
    for name, item in prepared.items():
        phases = {k: float(np.median([p[k] for p in item["phases"]])) for k in item["phases"][0]}
        total, frames, train_flops = sum(phases.values()), item["batch"].frames, item["flops"][1]
        totals = [sum(p.values()) / frames for p in item["phases"]]
        rows.append({
            "variant": name,
            "threads": item["threads"],
            "frames": frames,
            "ms_per_frame": total / frames,
            "ms_per_frame_rounds": " ".join(f"{v:.3f}" for v in totals),
            **{f"{k}_ms": v for k, v in phases.items()},
            "train_gflop_s": train_flops / (total / 1e3) / 1e9,
            "share_of_peak": train_flops / (total / 1e3) / 1e9 / peak[item["threads"]],
            "loss_difference": item["loss_difference"],
            "grad_difference": item["grad_difference"],
            "same_to_1e-5": item["loss_difference"] <= 1e-5 and item["grad_difference"] <= 1e-5,
        })  # fmt: skip
    forward_flops, train_flops = prepared["as trained (1 thread)"]["flops"]
    frames = prepared["as trained (1 thread)"]["batch"].frames
    summary = {
        "forward_mflop_per_frame": forward_flops / frames / 1e6,
        "forward_multiply_adds_per_frame_m": forward_flops / frames / 2e6,
        "train_mflop_per_frame": train_flops / frames / 1e6,
        "matmul_gflop_s_1_thread": peak[1],
        "matmul_gflop_s_2_threads": peak[2],
        "rounds": args.rounds,
        "torch": torch.__version__,
        "errors": errors,
    }
    report("trainer roofline", rows, summary, args.json)


if __name__ == "__main__":
    main()
