"""A3C losses with log π kept finite by ε (GA3C's log(max(π, ε)), or log(π + ε)) and the supervised
auxiliary cross-entropies scaled by β (paper §II-A); the advantage from n-step returns (the paper's), GAE,
or V-trace, which corrects for the policy lag of GA3C's asynchronous updates.

All tensors are time-major (T, B); ``mask`` is 1 on real steps and 0 on the padding of short rollouts.
Every term is a mean over real steps (``reduction="mean"``) or, as GA3C has it, a sum (``"sum"``); an
auxiliary loss is the mean over its cells (64 for depth) either way, scaled by its task's β.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F

from navga3c.model.network import NetOutput
from navga3c.model.presets import AuxWeights
from navga3c.model.settings import LossConfig


@dataclass
class Targets:
    """What a batch of rollouts provides to the loss: actions, rewards, bootstrap values and labels."""

    actions: torch.Tensor  # (T, B) int64
    rewards: torch.Tensor  # (T, B)
    bootstrap: torch.Tensor  # (B,) V of the state after each rollout's last step (0 if terminal)
    mask: torch.Tensor  # (T, B)
    labels: dict[str, torch.Tensor]  # auxiliary task name → (T, B, cells) int64
    behaviour_probs: torch.Tensor | None = None  # (T, B) μ(a_t | x_t) of the acting policy (for V-trace)


def nstep_returns(rewards: torch.Tensor, bootstrap: torch.Tensor, mask: torch.Tensor, gamma: float) -> torch.Tensor:
    """R_t = r_t + γ R_{t+1}, with R after a rollout's last real step equal to its bootstrap value."""
    returns = torch.empty_like(rewards)
    running = bootstrap
    for t in reversed(range(rewards.shape[0])):
        running = torch.where(mask[t] > 0, rewards[t] + gamma * running, bootstrap)
        returns[t] = running
    return returns


def gae_advantages(
    rewards: torch.Tensor, values: torch.Tensor, bootstrap: torch.Tensor, mask: torch.Tensor, gamma: float, lam: float
) -> torch.Tensor:
    """Generalised advantage estimates (Schulman et al. 2016): A_t = δ_t + γλ A_{t+1} with
    δ_t = r_t + γ V_{t+1} − V_t, V after a rollout's last real step being its bootstrap value. λ = 1 gives
    the n-step return minus V, λ = 0 the one-step TD error."""
    advantages = torch.empty_like(rewards)
    running, next_value = torch.zeros_like(bootstrap), bootstrap
    for t in reversed(range(rewards.shape[0])):
        real = mask[t] > 0
        delta = rewards[t] + gamma * next_value - values[t]
        running = torch.where(real, delta + gamma * lam * running, torch.zeros_like(running))
        next_value = torch.where(real, values[t], bootstrap)
        advantages[t] = running
    return advantages


def vtrace(
    rewards: torch.Tensor,
    values: torch.Tensor,
    bootstrap: torch.Tensor,
    mask: torch.Tensor,
    gamma: float,
    rhos: torch.Tensor,
    rho_bar: float,
    c_bar: float,
) -> tuple[torch.Tensor, torch.Tensor]:
    """V-trace targets and policy-gradient advantages (Espeholt et al. 2018, IMPALA, eq. 1 and §4.2) for
    steps acted by a policy μ older than the π being trained, ``rhos`` = π(a_t|x_t) / μ(a_t|x_t):

    v_t − V_t = δ_t + γ c_t (v_{t+1} − V_{t+1}), δ_t = ρ_t (r_t + γ V_{t+1} − V_t), ρ_t = min(ρ̄, rhos_t),
    c_t = min(c̄, rhos_t); the advantage is ρ_t (r_t + γ v_{t+1} − V_t). After a rollout's last real step
    V and v are its bootstrap value. With ``rhos`` = 1 (no lag) v_t is the n-step return."""
    rho, c = rhos.clamp(max=rho_bar), rhos.clamp(max=c_bar)
    targets = torch.empty_like(rewards)
    advantages = torch.empty_like(rewards)
    next_value, next_target, correction = bootstrap, bootstrap, torch.zeros_like(bootstrap)
    for t in reversed(range(rewards.shape[0])):
        real = mask[t] > 0
        delta = rho[t] * (rewards[t] + gamma * next_value - values[t])
        correction = torch.where(real, delta + gamma * c[t] * correction, torch.zeros_like(correction))
        target = values[t] + correction
        advantages[t] = torch.where(real, rho[t] * (rewards[t] + gamma * next_target - values[t]), 0.0)
        targets[t] = target
        next_value = torch.where(real, values[t], bootstrap)
        next_target = torch.where(real, target, bootstrap)
    return targets, advantages


def _masked_mean(x: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    return (x * mask).sum() / mask.sum().clamp(min=1)


def _reduce(x: torch.Tensor, mask: torch.Tensor, reduction: str) -> torch.Tensor:
    return (x * mask).sum() if reduction == "sum" else _masked_mean(x, mask)


def _cross_entropy(logits: torch.Tensor, labels: torch.Tensor) -> torch.Tensor:
    """Per-element cross-entropy of (..., C) logits against (...) labels."""
    return F.cross_entropy(logits.flatten(0, -2), labels.flatten(), reduction="none").view(labels.shape)


def aux_loss(logits: torch.Tensor, labels: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Cross-entropy and accuracy of (T, B, cells, classes) logits against (T, B, cells) labels, each the mean
    over the cells, (T, B)."""
    loss = _cross_entropy(logits, labels).mean(-1)
    correct = (logits.argmax(-1) == labels).float().mean(-1)
    return loss, correct


def navga3c_loss(
    out: NetOutput, targets: Targets, aux: AuxWeights, config: LossConfig
) -> tuple[torch.Tensor, dict[str, float]]:
    """Total loss and its parts (policy, value, entropy, each auxiliary loss and accuracy) for logging."""
    mask = targets.mask
    probs = F.softmax(out.logits, dim=-1)
    floored = probs.clamp(min=config.log_epsilon) if config.log_floor == "max" else probs + config.log_epsilon
    log_probs = torch.log(floored)
    chosen = log_probs.gather(-1, targets.actions.unsqueeze(-1)).squeeze(-1)
    if config.correction == "vtrace":  # value targets v_t, policy advantages ρ_t (r_t + γ v_{t+1} − V_t)
        if targets.behaviour_probs is None:
            raise ValueError("the V-trace correction needs the acting policy's probabilities (behaviour_probs)")
        values = out.value.detach()
        pi = probs.detach().gather(-1, targets.actions.unsqueeze(-1)).squeeze(-1)
        rhos = pi / targets.behaviour_probs.clamp(min=config.log_epsilon)
        value_targets, policy_advantage = vtrace(
            targets.rewards, values, targets.bootstrap, mask, config.gamma, rhos, config.vtrace_rho, config.vtrace_c
        )
        advantage = value_targets - out.value
    elif config.gae_lambda == 1.0:  # A3C's n-step returns (the paper's)
        advantage = nstep_returns(targets.rewards, targets.bootstrap, mask, config.gamma) - out.value
        policy_advantage = advantage.detach()
    else:  # value targets are the λ-returns A + V
        values = out.value.detach()
        estimate = gae_advantages(targets.rewards, values, targets.bootstrap, mask, config.gamma, config.gae_lambda)
        advantage = estimate + values - out.value
        policy_advantage = advantage.detach()
    reduction = config.reduction
    policy_loss = -_reduce(chosen * policy_advantage, mask, reduction)
    entropy = _reduce(-(probs * log_probs).sum(-1), mask, reduction)
    value_loss = _reduce(advantage.pow(2), mask, reduction)
    total = policy_loss - config.entropy_beta * entropy + config.value_weight * value_loss
    parts = {"policy_loss": policy_loss.item(), "value_loss": value_loss.item(), "entropy": entropy.item()}
    for name, logits in out.aux.items():
        loss, correct = aux_loss(logits, targets.labels[name])
        loss = _reduce(loss, mask, reduction)
        total = total + aux[name] * loss
        parts[f"{name}_loss"] = loss.item()
        parts[f"{name}_accuracy"] = _masked_mean(correct, mask).item()
    parts["total_loss"] = total.item()
    return total, parts
