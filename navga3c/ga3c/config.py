"""Training configuration: the paper's settings as defaults, the rest chosen here and documented.

From the paper (§II-C): training batch 50; RMSProp without momentum, learning rate 0.0005. The paper ran
3 agents (one robot each), 2 predictors and 2 trainers; on this project's 2-core reference machine the
default is 2 agent processes of 12 robots each, 1 predictor and 1 trainer, the fastest counts that
``navga3c bench train`` found (benchmarks/NOTES.md); ``--agents 3 --robots 1 --predictors 2 --trainers 2``
gives the paper's. Not in the paper (our choices): unroll length 20, discount 0.99, entropy weight 0.001,
value-loss weight 0.5, log(π + ε) with ε 1e-6, PyTorch's RMSprop with decay 0.99 and ε 1e-5, losses
averaged over the batch, gradient-norm clip 40, image 84 × 84, control period 0.1 s and episode limit
2,000 steps, 40 m (env defaults).

``--settings paper`` is GA3C's algorithm as the paper ran it: TensorFlow's RMSProp (decay 0.99, ε 0.1 inside
the root: :mod:`navga3c.model.optim`) on losses summed over the batch, log(max(π, ε)) with ε 1e-6, no
gradient clipping (GA3C's USE_GRAD_CLIP is off), lr 0.0005 and batches of at least 50 frames (the paper's).
Where it departs from GA3C's Config.py, for settings the paper does not give: unroll 20 steps (GA3C: 5;
two LSTMs need longer rollouts), entropy weight 0.001 (GA3C: 0.01), and rewards not clipped (GA3C clips to
±1, which would halve the collision penalty). ``train_batch`` counts frames, as
GA3C's TRAINING_MIN_BATCH_SIZE does: a trainer concatenates whole rollouts until it holds at least 50.
``reward`` holds the task's reward (:class:`navga3c.envs.signals.RewardConfig`), saved with the run.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml
from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from navga3c.envs.fleets import backends
from navga3c.envs.pointnav import PointNavConfig
from navga3c.envs.shield import ShieldSettings
from navga3c.envs.signals import RewardConfig
from navga3c.envs.tasks import TaskName
from navga3c.model.presets import MORE_PRESETS, PRESETS, AuxWeights, preset
from navga3c.model.settings import LossConfig, OptimizerName
from navga3c.sim.scene import SimConfig

# Named groups of learning settings; a run's config.yaml records the values, not the name.
SETTINGS: dict[str, dict[str, Any]] = {
    "default": {},
    # GA3C as the paper ran it (the module docstring says where it departs from GA3C's Config.py).
    "paper": {
        "optimizer": "ga3c-rmsprop",
        "loss": {"reduction": "sum", "log_floor": "max", "gae_lambda": 1.0, "correction": "none"},
        "grad_clip": None,
        "lr": 5e-4,
        "rmsprop_alpha": 0.99,
        "rmsprop_eps": 0.1,
        "train_batch": 50,
    },
}


# What a task changes in the defaults of a new run (under everything given): PointNav episodes of 1,000 steps
# (20 m of driving, twice the longest goal distance) from random starts.
TASK_SETTINGS: dict[str, dict[str, Any]] = {"pointnav": {"max_steps": 1000, "random_start": True}}


def merged(*layers: dict[str, Any]) -> dict[str, Any]:
    """Config fields of several layers, later ones winning; nested groups (``reward``) merge field by field."""
    out: dict[str, Any] = {}
    for layer in layers:
        for key, value in layer.items():
            if isinstance(value, dict) and isinstance(out.get(key), dict):
                out[key] = merged(out[key], value)
            else:
                out[key] = value
    return out


def settings(name: str) -> dict[str, Any]:
    """The config fields of the named settings (see ``SETTINGS``)."""
    try:
        return dict(SETTINGS[name])
    except KeyError:
        raise ValueError(f"unknown settings {name!r}: choose one of {', '.join(SETTINGS)}") from None


class ShieldTraining(BaseModel):
    """The lidar safety shield (:mod:`navga3c.envs.shield`) between the policy and the robot while it learns, as
    post-posed shielding does (Alshiekh et al. 2018, "Safe Reinforcement Learning via Shielding"): the robot
    drives the shield's action, the rollout keeps the one the policy chose, and a step whose action the shield
    replaced pays ``override_penalty`` less, so the policy learns to ask for what the shield lets through."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    enabled: bool = Field(False, description="drive every action through the lidar safety shield while training")
    horizon: float | None = Field(None, description="seconds of each arc the shield judges (null: the shield's own)")
    override_penalty: float = Field(
        0.1, ge=0, description="taken off the reward of a step whose action the shield replaced"
    )

    @field_validator("horizon")
    @classmethod
    def _judged_horizon(cls, horizon: float | None) -> float | None:
        ShieldSettings(horizon)  # its own check, its own message
        return horizon

    @property
    def settings(self) -> ShieldSettings:
        return ShieldSettings(self.horizon)


class TrainConfig(BaseModel):
    """Everything a training run is made of, saved as the run's ``config.yaml``: the task (map, episodes,
    ``sim`` and ``reward``), the model, GA3C's counts, the budget, the ``loss`` and the optimiser."""

    model_config = ConfigDict(extra="forbid", validate_assignment=True)

    model: str = Field(
        "d1d2n",
        description="Table I preset: " + ", ".join(PRESETS) + "; beyond the paper: " + ", ".join(MORE_PRESETS),
    )
    map: str = Field(
        "corridor",
        description="shipped map name, map .yaml path, folder or comma list of maps, procedural, "
        "procedural:FAMILY (slots, halls, rooms, mixed, mazes), procedural:all (all but mazes) or families "
        "joined by + (procedural:all+mazes)",
    )
    map_every: int = Field(10, ge=1, description="episodes a robot drives one map before drawing the next")
    image_size: int = Field(84, ge=20, le=256, description="square camera image side in pixels (the CNN needs 20)")
    max_steps: int = Field(2000, ge=1, description="episode step limit (2,000 steps of 0.1 s: 40 m)")
    random_start: bool = Field(False, description="start episodes at random clear poses instead of the map start")
    backend: str = Field(
        "embedded", description="simulator backend: embedded (in-process), ros (one master each) or one registered"
    )
    sim: SimConfig = Field(default_factory=SimConfig, description="simulator, camera and lidar (size: image_size)")
    task: TaskName = Field("wander", description="wander (the paper's: go far, avoid walls) or pointnav (reach a goal)")
    spin_in_place: bool = Field(
        False, description="two more actions, turning in place right and left (beyond the paper's turn rates)"
    )
    reward: RewardConfig = Field(default_factory=RewardConfig, description="terms and weights of the wander reward")
    pointnav: PointNavConfig = Field(
        default_factory=PointNavConfig, description="goals, success and reward of the pointnav task"
    )
    shield: ShieldTraining = Field(
        default_factory=ShieldTraining, description="the lidar safety shield between the policy and the robot"
    )

    agents: int = Field(2, ge=1, le=64, description="agent processes")
    robots_per_agent: int = Field(12, ge=1, le=64, description="robots (environments) each agent process drives")
    queued_rollouts: int | None = Field(
        None, ge=1, description="most rollouts of one agent waiting for the trainers (default: its robots)"
    )
    predictors: int = Field(1, ge=1, le=16, description="predictor threads")
    trainers: int = Field(1, ge=1, le=16, description="trainer threads")
    dynamic: bool = Field(False, description="GA3C's dynamic adjustment of the three counts")
    adjust_period: float = Field(20.0, gt=0, description="seconds between dynamic adjustments")

    frames: int | None = Field(2_000_000, ge=1, description="frame budget (null: none, the time limit alone)")
    time_limit: float | None = Field(None, gt=0, description="stop after this many seconds of wall-clock time")
    unroll: int = Field(20, ge=1, le=200, description="steps per rollout (t_max)")
    train_batch: int = Field(50, ge=1, description="minimum frames per optimiser step")
    predict_batch: int | None = Field(None, ge=1, description="most requests per prediction batch (default: agents)")

    loss: LossConfig = Field(default_factory=LossConfig, description="discount, loss weights and reduction")
    optimizer: OptimizerName = Field("rmsprop", description="rmsprop (PyTorch's) or ga3c-rmsprop (TensorFlow's)")
    lr: float = Field(5e-4, gt=0, description="learning rate")
    rmsprop_alpha: float = Field(0.99, gt=0, lt=1, description="RMSProp decay of the mean square")
    rmsprop_eps: float = Field(1e-5, gt=0, description="RMSProp ε (GA3C's 0.1 in the paper settings)")
    grad_clip: float | None = Field(40.0, gt=0, description="largest gradient norm (None: no clipping, as GA3C)")

    seed: int = Field(0, description="random seed")
    device: str = Field("cpu", description="torch device: cpu, cuda, cuda:1")
    torch_threads: int = Field(1, ge=1, description="intra-op threads of the predictors and trainers")
    checkpoint_every: float = Field(300.0, gt=0, description="seconds between checkpoints")
    keep_checkpoints: int = Field(3, ge=1, description="checkpoints kept")
    log_every: float = Field(10.0, gt=0, description="seconds between TensorBoard points")
    stall_seconds: float | None = Field(
        300.0, gt=0, description="end the run (with a checkpoint) when no frame was trained for this long (None: never)"
    )

    @field_validator("model")
    @classmethod
    def _known_preset(cls, name: str) -> str:
        preset(name)
        return name

    @field_validator("backend")
    @classmethod
    def _known_backend(cls, name: str) -> str:
        if name not in backends():
            raise ValueError(f"unknown simulator backend {name!r}: choose one of {', '.join(backends())}")
        return name

    @model_validator(mode="before")
    @classmethod
    def _camera_from_image_size(cls, data: Any) -> Any:
        """The simulator's camera is ``image_size`` square: filled in, or refused where ``sim`` says otherwise."""
        if not isinstance(data, dict):
            return data
        size = data.get("image_size", cls.model_fields["image_size"].default)
        sim = data.get("sim") or {}
        sim = sim.model_dump() if isinstance(sim, SimConfig) else dict(sim)
        for key in ("image_height", "image_width"):
            if sim.get(key, size) != size:
                raise ValueError(f"sim.{key} is {sim[key]} but image_size is {size}: set the camera with image_size")
            sim[key] = size
        return {**data, "sim": sim}

    @model_validator(mode="after")
    def _some_budget(self) -> TrainConfig:
        if self.frames is None and self.time_limit is None:
            raise ValueError("frames is null and there is no time_limit: a run needs a frame budget or a time limit")
        return self

    @property
    def aux(self) -> AuxWeights:
        return preset(self.model)

    @property
    def max_predict_batch(self) -> int:
        return self.predict_batch or self.agents

    @property
    def rollout_credits(self) -> int:
        """Rollouts an agent may have waiting for the trainers (its credits, docs/training.md)."""
        return self.queued_rollouts or self.robots_per_agent

    def save(self, path: Path) -> None:
        path.write_text(yaml.safe_dump(self.model_dump(), sort_keys=False))

    @classmethod
    def load(cls, path: Path) -> TrainConfig:
        if not path.is_file():
            raise FileNotFoundError(f"{path}: no training config (is this a run folder?)")
        return cls(**upgraded(yaml.safe_load(path.read_text())))


_LEGACY_LOSS_FIELDS = {"gamma": "gamma", "entropy_beta": "entropy_beta", "value_weight": "value_weight",
                       "log_epsilon": "log_epsilon", "loss_reduction": "reduction"}  # fmt: skip


def upgraded(fields: dict[str, Any]) -> dict[str, Any]:
    """The fields of a ``config.yaml`` written by an earlier version, in today's layout: loss settings move
    into ``loss``, and a run saved before the reward was part of the config trained with the path reward."""
    fields = dict(fields)
    loss = dict(fields.pop("loss", None) or {})
    for old, new in _LEGACY_LOSS_FIELDS.items():
        if old in fields:
            loss[new] = fields.pop(old)
    fields["loss"] = loss
    fields.setdefault("reward", {"kind": "path"})
    return fields


def upper_bound(field: str) -> int:
    """The largest value ``TrainConfig`` allows for an integer ``field``."""
    for constraint in TrainConfig.model_fields[field].metadata:
        if hasattr(constraint, "le"):
            return int(constraint.le)
    raise ValueError(f"TrainConfig.{field} has no upper bound")
