"""Learning settings that need no PyTorch (agent processes read the config without importing it): the
loss's settings and the names of the optimisers (:mod:`navga3c.model.losses`, :mod:`navga3c.model.optim`)."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

OptimizerName = Literal["rmsprop", "ga3c-rmsprop"]


class LossConfig(BaseModel):
    """The A3C loss's settings (the paper gives none; each is a documented choice, docs/training.md)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    gamma: float = Field(0.99, gt=0, le=1, description="discount of the n-step returns")
    gae_lambda: float = Field(
        1.0, ge=0, le=1, description="λ of generalised advantage estimation (1: A3C's n-step returns)"
    )
    entropy_beta: float = Field(0.001, ge=0, description="weight of the entropy bonus")
    value_weight: float = Field(0.5, ge=0, description="weight of the value loss")
    log_epsilon: float = Field(1e-6, gt=0, description="ε that keeps log π finite (see log_floor)")
    log_floor: Literal["add", "max"] = Field(
        "add", description="log(π + ε) (add), or GA3C's log(max(π, ε)) (max), in the policy and entropy terms"
    )
    reduction: Literal["mean", "sum"] = Field("mean", description="each term averaged or summed (GA3C) over steps")
    correction: Literal["none", "vtrace"] = Field(
        "none", description="policy-lag correction: none (A3C), or V-trace's clipped importance weights (IMPALA)"
    )
    vtrace_rho: float = Field(1.0, gt=0, description="V-trace: clip ρ̄ of the importance weights of the targets")
    vtrace_c: float = Field(1.0, gt=0, description="V-trace: clip c̄ of the traces")
