"""The optimiser of the paper's training (§II-C: "RMSProp algorithm with no momentum and learning rate
0.0005"), in the two forms it is found in:

- ``rmsprop`` (the default): PyTorch's RMSprop, ``v ← αv + (1−α)g²``, ``θ ← θ − lr·g / (√v + ε)``,
  ``v`` starting at 0. With ε = 0.1 outside the root and gradients far below 0.1, most weights get
  plain SGD steps of about lr/ε·g = 5e-3·g. Every run of the project so far used it.
- ``ga3c-rmsprop``: TensorFlow's RMSProp as GA3C ran it, ``ms ← αms + (1−α)g²``,
  ``θ ← θ − lr·g / √(ms + ε)``, ``ms`` starting at 1, so steps start near lr·g/√1.1 and grow where
  gradients stay small. GA3C also sums its losses over the batch where this project averages them: the
  ``loss.reduction`` setting (``sum``) gives that half.
"""

from __future__ import annotations

from collections.abc import Iterable

import torch

from navga3c.model.settings import OptimizerName


class GA3CRMSprop(torch.optim.Optimizer):
    """RMSProp without momentum, with TensorFlow's ε inside the root and the mean square starting at 1."""

    def __init__(self, params: Iterable[torch.Tensor], lr: float, alpha: float = 0.99, eps: float = 0.1) -> None:
        if lr <= 0 or not 0 < alpha < 1 or eps <= 0:
            raise ValueError(f"GA3CRMSprop needs lr > 0, 0 < alpha < 1, eps > 0; got {lr}, {alpha}, {eps}")
        super().__init__(params, {"lr": lr, "alpha": alpha, "eps": eps})

    @torch.no_grad()
    def step(self, closure: None = None) -> None:  # type: ignore[override]
        for group in self.param_groups:
            lr, alpha, eps = group["lr"], group["alpha"], group["eps"]
            for param in group["params"]:
                if param.grad is None:
                    continue
                state = self.state[param]
                if not state:
                    state["mean_square"] = torch.ones_like(param)
                mean_square = state["mean_square"]
                mean_square.mul_(alpha).addcmul_(param.grad, param.grad, value=1 - alpha)
                param.addcdiv_(param.grad, mean_square.add(eps).sqrt_(), value=-lr)


def make_optimizer(
    name: OptimizerName, params: Iterable[torch.Tensor], lr: float, alpha: float, eps: float
) -> torch.optim.Optimizer:
    """The training optimiser ``name`` (see the module docstring)."""
    if name == "ga3c-rmsprop":
        return GA3CRMSprop(params, lr=lr, alpha=alpha, eps=eps)
    if name == "rmsprop":
        return torch.optim.RMSprop(params, lr=lr, alpha=alpha, eps=eps, momentum=0.0)
    raise ValueError(f"unknown optimizer {name!r}: choose rmsprop or ga3c-rmsprop")
