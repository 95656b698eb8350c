"""Predictor and trainer threads around the one shared network (GA3C's ThreadPredictor, ThreadTrainer).

Predictors take one request, drain the queue up to the largest batch, run one forward pass without
gradients and reply. Trainers concatenate rollouts until they hold ``train_batch`` frames, pad them to
one length with a mask, recompute the forward pass with the current weights and step RMSProp.

Both run with denormal floats flushed to zero: RMSProp's mean squares of weights whose gradients have
stopped decay through the denormal range, where every operation on them is tens of times slower, and
training slowed down as a run went on (benchmarks/NOTES.md).

Several trainers collect and collate in parallel; the forward, backward and optimiser step run under
one lock, since PyTorch's autograd refuses weights changed in place by another thread's step. Predictors
do not take the lock: they read the weights as they are (GA3C's policy lag, measured in ``Stats``).
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import cast

import numpy as np
import torch

from navga3c.ga3c.config import TrainConfig
from navga3c.ga3c.link import OBSERVATION_KEYS, Prediction, Rollout, ServerTransport, State
from navga3c.ga3c.stats import Stats
from navga3c.ga3c.trained import network
from navga3c.model.losses import Targets, navga3c_loss
from navga3c.model.network import LSTMState
from navga3c.model.optim import make_optimizer
from navga3c.model.presets import AuxWeights

POLL_SECONDS = 0.1


class NonFiniteLoss(RuntimeError):
    """A loss, gradient, weight or policy became NaN or infinite: training cannot go on."""


class SharedModel:
    """The network all threads share, its RMSProp optimiser, the training lock and the weights version."""

    def __init__(self, config: TrainConfig, device: torch.device) -> None:
        self.device = device
        self.aux: AuxWeights = config.aux
        self.net = network(config).to(device)
        self.optimizer = make_optimizer(
            config.optimizer, self.net.parameters(), config.lr, config.rmsprop_alpha, config.rmsprop_eps
        )
        self.lock = threading.Lock()
        self.version = 0  # optimiser steps so far


ErrorHandler = Callable[[str, BaseException], None]  # (worker name, what it raised)


class Worker(threading.Thread):
    """A thread that loops until told to stop and hands any exception to ``on_error``."""

    def __init__(self, name: str, on_error: ErrorHandler) -> None:
        super().__init__(name=name, daemon=True)
        self.stop_event = threading.Event()
        self._on_error = on_error

    def run(self) -> None:
        try:
            torch.set_flush_denormal(True)  # this thread's floating-point mode (the CPU's, per thread)
            while not self.stop_event.is_set():
                self.step()
        except BaseException as err:  # reported to the server, which stops the run with the message
            self._on_error(self.name, err)

    def step(self) -> None:
        raise NotImplementedError


def _stack_states(states: list[tuple[np.ndarray, ...]], device: torch.device) -> LSTMState:
    return LSTMState(*(torch.from_numpy(np.stack(parts)).to(device) for parts in zip(*states, strict=True)))


class Predictor(Worker):
    def __init__(
        self,
        name: str,
        shared: SharedModel,
        link: ServerTransport,
        max_batch: int,
        stats: Stats,
        on_error: ErrorHandler,
    ) -> None:
        super().__init__(name, on_error)
        self.shared, self.link, self.max_batch, self.stats = shared, link, max_batch, stats

    def step(self) -> None:
        batch = self.link.requests(self.max_batch, POLL_SECONDS)
        if not batch:
            return
        keys, observations, states = zip(*batch, strict=True)
        device = self.shared.device
        bounds = np.cumsum([0] + [len(o["rgb"]) for o in observations])

        def joined(parts: tuple[np.ndarray, ...]) -> torch.Tensor:
            alone = len(parts) == 1 and parts[0].flags.writeable  # (arrays from Ray's object store are read-only)
            return torch.from_numpy(parts[0] if alone else np.concatenate(parts)).to(device)

        version = self.shared.version
        with torch.inference_mode():
            out, new_state = self.shared.net(
                *(joined(tuple(o[k] for o in observations))[None] for k in OBSERVATION_KEYS),
                LSTMState(*(joined(parts) for parts in zip(*states, strict=True))),
                with_aux=False,
            )
            probs = torch.softmax(out.logits[0], dim=-1).numpy(force=True)
            if not np.isfinite(probs).all():
                raise NonFiniteLoss(f"the policy is not finite at weights version {self.shared.version}")
            values = out.value[0].numpy(force=True)
            new_states = [s.numpy(force=True) for s in new_state]
        for key, start, end in zip(keys, bounds[:-1], bounds[1:], strict=True):
            state = cast(State, tuple(s[start:end] for s in new_states))
            self.link.reply(key, Prediction(probs[start:end], values[start:end], state, version))
        self.stats.add_predictions(int(bounds[-1]))


@dataclass
class Batch:
    """Rollouts padded to one length T, time-major (T, B, ...), with the mask of real steps."""

    rgb: torch.Tensor
    prev_reward: torch.Tensor
    velocity: torch.Tensor
    prev_action: torch.Tensor
    goal: torch.Tensor
    state: LSTMState
    targets: Targets
    versions: np.ndarray  # (T, B), -1 on padding
    frames: int


def _padded_labels(rollouts: list[Rollout], name: str, steps: int) -> np.ndarray:
    first = rollouts[0].labels[name]
    out = np.zeros((steps, len(rollouts), *first.shape[1:]), dtype=first.dtype)
    for b, rollout in enumerate(rollouts):
        out[: len(rollout), b] = rollout.labels[name]
    return out


def collate(rollouts: list[Rollout], device: torch.device) -> Batch:
    """Pad rollouts to the longest and stack them time-major; padding is zeros and masked out."""
    steps, count = max(len(r) for r in rollouts), len(rollouts)

    def padded(field: str, fill: float = 0) -> np.ndarray:
        first = getattr(rollouts[0], field)
        out = np.full((steps, count, *first.shape[1:]), fill, dtype=first.dtype)
        for b, rollout in enumerate(rollouts):
            out[: len(rollout), b] = getattr(rollout, field)
        return out

    def tensor(array: np.ndarray) -> torch.Tensor:
        return torch.from_numpy(array).to(device)

    mask = np.zeros((steps, count), dtype=np.float32)
    for b, rollout in enumerate(rollouts):
        mask[: len(rollout), b] = 1
    targets = Targets(
        actions=tensor(padded("actions")),
        rewards=tensor(padded("rewards")),
        bootstrap=tensor(np.array([r.bootstrap for r in rollouts], dtype=np.float32)),
        mask=tensor(mask),
        behaviour_probs=tensor(padded("behaviour_probs", fill=1)),
        labels={name: tensor(_padded_labels(rollouts, name, steps)) for name in rollouts[0].labels},
    )
    return Batch(
        rgb=tensor(padded("rgb")),
        prev_reward=tensor(padded("prev_reward")),
        velocity=tensor(padded("velocity")),
        prev_action=tensor(padded("prev_action")),
        goal=tensor(padded("goal")),
        state=_stack_states([r.initial_state for r in rollouts], device),
        targets=targets,
        versions=padded("versions", fill=-1),
        frames=int(mask.sum()),
    )


class Trainer(Worker):
    def __init__(
        self,
        name: str,
        shared: SharedModel,
        link: ServerTransport,
        config: TrainConfig,
        stats: Stats,
        on_error: ErrorHandler,
    ) -> None:
        super().__init__(name, on_error)
        self.shared, self.link, self.stats = shared, link, stats
        self.train_batch = config.train_batch
        self.grad_clip = float("inf") if config.grad_clip is None else config.grad_clip  # inf: the norm, unclipped
        self.loss_config = config.loss

    def step(self) -> None:
        rollouts: list[Rollout] = []
        frames = 0
        while frames < self.train_batch:
            rollout = self.link.rollout(POLL_SECONDS)
            if self.stop_event.is_set():
                return
            if rollout is not None:
                self.stats.add_rollout()
                rollouts.append(rollout)
                frames += len(rollout)
        batch = collate(rollouts, self.shared.device)
        self.train(batch)

    def train(self, batch: Batch) -> None:
        shared = self.shared
        with shared.lock:
            inputs = (batch.rgb, batch.prev_reward, batch.velocity, batch.prev_action, batch.goal)
            out, _ = shared.net(*inputs, batch.state)
            loss, parts = navga3c_loss(out, batch.targets, shared.aux, self.loss_config)
            if not torch.isfinite(loss):
                raise NonFiniteLoss(f"loss is {loss.item()} at update {shared.version} ({parts})")
            shared.optimizer.zero_grad(set_to_none=True)
            loss.backward()
            grad_norm = torch.nn.utils.clip_grad_norm_(shared.net.parameters(), self.grad_clip)
            if not torch.isfinite(grad_norm):
                raise NonFiniteLoss(f"gradient norm is {grad_norm.item()} at update {shared.version}")
            shared.optimizer.step()
            shared.version += 1
            version = shared.version
        real = batch.versions >= 0
        lag = float(np.mean(version - 1 - batch.versions[real]))
        parts["grad_norm"] = float(grad_norm)
        self.stats.add_update(batch.frames, parts, lag)
