"""How many updates the optimiser settings need on a contextual bandit (the right action is told by the
image's colour), the same task as the unit test: PyTorch's RMSprop at ε 1e-5 (today's default) and at
GA3C's ε 0.1 (the earlier default), and TensorFlow's RMSProp as GA3C ran it (``ga3c-rmsprop``), each on
averaged and on summed losses. Accuracy of the greedy action every 100 updates.

    .venv/bin/python benchmarks/bandit_optimizers.py [--updates 600] [--json benchmarks/results/bandit-optimizers.json]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import torch

from navga3c.bench.report import report
from navga3c.model.losses import LossConfig, Targets, navga3c_loss
from navga3c.model.network import NavGA3CNet
from navga3c.model.optim import make_optimizer
from navga3c.model.presets import PRESETS

SIZE, BATCH, LR, CLIP = 24, 32, 5e-4, 40.0
CORRECT = {0: 3, 1: 17}  # red image → action 3, blue image → action 17
VARIANTS = [("rmsprop", 1e-5, "mean"), ("rmsprop", 0.1, "mean"), ("rmsprop", 0.1, "sum"),
            ("ga3c-rmsprop", 0.1, "mean"), ("ga3c-rmsprop", 0.1, "sum")]  # fmt: skip


def contexts(rng: np.random.Generator, n: int) -> tuple[np.ndarray, tuple[torch.Tensor, ...]]:
    colour = rng.integers(0, 2, n)
    rgb = np.zeros((1, n, SIZE, SIZE, 3), dtype=np.uint8)
    rgb[0, colour == 0, ..., 0] = 255
    rgb[0, colour == 1, ..., 2] = 255
    return colour, (
        torch.from_numpy(rgb),
        torch.zeros(1, n, 1),
        torch.zeros(1, n, 2),
        torch.zeros(1, n, 21),
        torch.zeros(1, n, 0),
    )


def accuracies(optimizer: str, eps: float, reduction: str, updates: int) -> list[float]:
    torch.manual_seed(3)
    rng = np.random.default_rng(3)
    aux = PRESETS["d2p"]
    net = NavGA3CNet(SIZE, SIZE, aux=aux)
    step = make_optimizer(optimizer, net.parameters(), LR, 0.99, eps)  # type: ignore[arg-type]
    loss_config = LossConfig(reduction=reduction)
    labels = {"d2": torch.zeros(1, BATCH, 64, dtype=torch.long), "p": torch.zeros(1, BATCH, 1, dtype=torch.long)}
    found = []
    for update in range(1, updates + 1):
        colour, x = contexts(rng, BATCH)
        out, _ = net(*x, net.initial_state(BATCH))
        actions = torch.distributions.Categorical(logits=out.logits[0]).sample()
        rewards = torch.tensor([float(a == CORRECT[c]) for a, c in zip(actions.tolist(), colour, strict=True)])
        targets = Targets(actions[None], rewards[None], torch.zeros(BATCH), torch.ones(1, BATCH), labels)
        loss, _ = navga3c_loss(out, targets, aux, loss_config)
        step.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(net.parameters(), CLIP)
        step.step()
        if update % 100 == 0:
            colour, x = contexts(rng, 200)
            with torch.no_grad():
                out, _ = net(*x, net.initial_state(200))
            chosen = out.logits[0].argmax(-1).numpy()
            found.append(float(np.mean([a == CORRECT[c] for a, c in zip(chosen, colour, strict=True)])))
    return found


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--updates", type=int, default=600)
    parser.add_argument("--json", type=Path, default=Path("benchmarks/results/bandit-optimizers.json"))
    args = parser.parse_args()
    torch.set_num_threads(1)
    rows = []
    for optimizer, eps, reduction in VARIANTS:
        found = accuracies(optimizer, eps, reduction, args.updates)
        first = next((100 * (i + 1) for i, a in enumerate(found) if a > 0.95), None)
        rows.append({"optimizer": optimizer, "eps": eps, "losses": reduction,
                     **{f"acc@{100 * (i + 1)}": a for i, a in enumerate(found)},
                     "updates to 95%": first if first is not None else f"> {args.updates}"})  # fmt: skip
    report("greedy accuracy on the contextual bandit", rows, {"lr": LR, "batch": BATCH}, args.json)


if __name__ == "__main__":
    main()
