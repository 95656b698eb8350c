"""What an episode is for: the rules a navigation environment plays by, over any source of sensor readings.

A :class:`Task` says which actions there are and what they command, where an episode starts, what the
robot is told beyond its camera (``goal``), what a step earns and when an episode ends. Two tasks:

- ``wander`` (:class:`WanderTask`): the paper's (§II-C): drive as far as possible into new ground without
  hitting a wall; 21 turn rates at the forward speed; the reward of :mod:`navga3c.envs.signals`; no goal
  (``goal`` is empty);
- ``pointnav`` (:class:`navga3c.envs.pointnav.PointNavTask`): reach a goal given relative to the robot and
  stop there (docs/pointnav.md).

Either task may add two actions beyond the paper's (``spin_in_place``): turning in place, right and left, at the
fastest turn rate, which a differential drive can do and a robot needs to leave a dead end narrower than
its turning circle. The actions are laid out as :func:`action_velocities` says: the turn rates, the
task's stop, then the spins.

:data:`TASKS` names them with what the network needs to know of each (:class:`TaskShape`).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from navga3c.envs.signals import RewardConfig, progress_memory, reward_bounds, step_reward
from navga3c.sim.maps import Map

TaskName = Literal["wander", "pointnav"]
NUM_ACTIONS = 21  # the turn rates: every action of the wander task
ACTIONS = np.linspace(-1.05, 1.05, NUM_ACTIONS)  # rad/s, positive turns left
FORWARD_SPEED = 0.2  # m/s while turning at any of the rates
SPIN_RATE = float(ACTIONS[-1])  # rad/s of the spins in place: the fastest turn
Pose = tuple[float, float, float]


@dataclass(frozen=True)
class TaskShape:
    """What a network for the task takes and gives: the number of actions and the size of ``goal``."""

    num_actions: int
    goal_size: int


TASKS: dict[str, TaskShape] = {"wander": TaskShape(NUM_ACTIONS, 0), "pointnav": TaskShape(NUM_ACTIONS + 1, 3)}


def task_shape(name: str, spin_in_place: bool = False) -> TaskShape:
    """What a network for task ``name`` takes and gives; ``spin_in_place``: with the two spins in place."""
    try:
        shape = TASKS[name]
    except KeyError:
        raise ValueError(f"unknown task {name!r}: choose one of {', '.join(TASKS)}") from None
    return TaskShape(shape.num_actions + 2, shape.goal_size) if spin_in_place else shape


def has_spins(num_actions: int, stop: bool) -> bool:
    """Whether a task with ``num_actions`` actions (``stop``: one of them is the stop) has the spins in place."""
    return num_actions > NUM_ACTIONS + stop


def action_velocities(num_actions: int, stop: bool) -> np.ndarray:
    """(num_actions, 2): the forward (m/s) and angular (rad/s) velocity of each action of a task with
    ``num_actions`` actions, ``stop`` if it has a stop action: the turn rates at the forward speed, the stop
    (0, 0), then the spins in place, right and left, if ``num_actions`` leaves room for them."""
    base = NUM_ACTIONS + stop
    if num_actions not in (base, base + 2):
        raise ValueError(f"{num_actions} actions: a task has {base} (the turns{', stop' * stop}) or {base + 2}")
    rows = [(FORWARD_SPEED, float(rate)) for rate in ACTIONS] + [(0.0, 0.0)] * stop
    rows += [(0.0, -SPIN_RATE), (0.0, SPIN_RATE)] * has_spins(num_actions, stop)
    return np.array(rows)


@dataclass
class StepOutcome:
    """What a step earned and whether it ended the episode (``success``: the task's verdict, None while going)."""

    reward: float
    terminated: bool
    success: bool | None = None


class Task(ABC):
    """The rules of one environment's episodes (see the module docstring)."""

    name: str
    shape: TaskShape
    velocity_table: np.ndarray  # (actions, 2), :func:`action_velocities`

    def __init__(self, spin_in_place: bool) -> None:
        self.shape = task_shape(self.name, spin_in_place)
        self.velocity_table = action_velocities(self.shape.num_actions, stop=self.shape.goal_size > 0)

    def velocities(self, action: int) -> tuple[float, float]:
        """The forward (m/s) and angular (rad/s) velocity ``action`` commands."""
        forward, angular = self.velocity_table[action]
        return float(forward), float(angular)

    @abstractmethod
    def begin(self, world: Map, draw_start: Callable[[], Pose], rng: np.random.Generator) -> Pose:
        """Start an episode on ``world``; its start pose (from ``draw_start``, as often as the task needs)."""

    @abstractmethod
    def placed(self, pose: np.ndarray, free: np.ndarray, cell_size: float) -> None:
        """The robot stands at ``pose`` on a map whose grid cells are ``free`` (the episode's first pose)."""

    @abstractmethod
    def outcome(
        self, action: int, pose: np.ndarray, moved: float, ranges: np.ndarray, collided: bool, path_m: float
    ) -> StepOutcome:
        """The reward of ``action``, after which the robot is at ``pose``, ``moved`` metres on in the step,
        its lidar reading ``ranges``, ``path_m`` metres driven in the episode."""

    @abstractmethod
    def goal(self, pose: np.ndarray) -> np.ndarray:
        """What the robot is told of its goal at ``pose`` (float32, ``shape.goal_size``)."""

    @abstractmethod
    def info(self) -> dict[str, Any]:
        """The task's entries of the step's ``info``."""

    @abstractmethod
    def reward_bounds(self) -> tuple[float, float]:
        """The lowest and highest reward of one step."""

    def drawing(self) -> dict[str, Any]:
        """What the top-down view draws of the task (:func:`navga3c.envs.topdown.draw_topdown`'s options)."""
        return {}


class WanderTask(Task):
    """The paper's task: go far into new ground, avoid walls (the reward of :mod:`navga3c.envs.signals`)."""

    name = "wander"

    def __init__(
        self, reward: RewardConfig, robot_radius: float, nominal_step: float, spin_in_place: bool = False
    ) -> None:
        super().__init__(spin_in_place)
        self.config, self.robot_radius, self.nominal_step = reward, robot_radius, nominal_step
        self._progress = progress_memory(reward)
        self._goal = np.zeros(0, np.float32)

    def begin(self, world: Map, draw_start: Callable[[], Pose], rng: np.random.Generator) -> Pose:
        return draw_start()

    def placed(self, pose: np.ndarray, free: np.ndarray, cell_size: float) -> None:
        self._progress.reset(float(pose[0]), float(pose[1]), free, cell_size)

    def outcome(
        self, action: int, pose: np.ndarray, moved: float, ranges: np.ndarray, collided: bool, path_m: float
    ) -> StepOutcome:
        paid = self._progress.visit(float(pose[0]), float(pose[1]))
        reward = step_reward(moved, self.nominal_step, paid, ranges, collided, self.robot_radius, self.config)
        return StepOutcome(reward, collided)

    def goal(self, pose: np.ndarray) -> np.ndarray:
        return self._goal

    def info(self) -> dict[str, Any]:
        return {}

    def reward_bounds(self) -> tuple[float, float]:
        return reward_bounds(self.config)
