"""Gymnasium environments of the paper's robot: its navigation task (§II-C: drive as far as possible, avoid
walls) or the PointNav task (reach a goal), over any source of sensor readings.

:class:`NavEnvBase` holds everything that does not depend on where the sensors come from: spaces,
observation, labels, episode end, top-down rendering; the task (:mod:`navga3c.envs.tasks`) says what the
actions are, where episodes start, what a step earns and when an episode ends.
:class:`~navga3c.envs.mujoco_env.MujocoNavEnv` commands the embedded MuJoCo simulator; the ROS environment
commands a simulator or robot over topics.

Actions: ``Discrete(21)``, angular velocity ``ACTIONS[a]`` rad/s (``linspace(-1.05, 1.05, 21)``, positive
turns left) at ``FORWARD_SPEED`` = 0.2 m/s; PointNav adds a 22nd, stop; ``spin_in_place`` two more, turning
in place right and left (:func:`navga3c.envs.tasks.action_velocities`).

Observation (a ``Dict``):
  ``rgb``          uint8 (H, W, 3) camera image;
  ``prev_reward``  float32 (1,), the reward of the previous step (0 after reset);
  ``velocity``     float32 (2,), measured forward (m/s) and angular (rad/s) velocity;
  ``prev_action``  float32 (actions,), one-hot of the previous action (all zeros after reset);
  ``goal``         float32: empty for the wander task; PointNav's (3,) distance (m), cos and sin of the
                   goal's bearing.

``info``: ``depth_label`` int64 (4, 16) in 0..7, ``position_label`` int in 0..255, ``pose`` float64
(x, y, yaw), ``collision`` bool, ``lidar`` float64 ranges, the episode's navigation metrics so far
(:mod:`navga3c.envs.metrics`): ``path_m`` (metres driven), ``max_displacement_m``, ``coverage_cells``, and
the task's own (PointNav: :mod:`navga3c.envs.pointnav`).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from navga3c.envs.metrics import EpisodeTrack
from navga3c.envs.pointnav import PointNavConfig, PointNavTask
from navga3c.envs.signals import RewardConfig, depth_label, position_label
from navga3c.envs.tasks import FORWARD_SPEED, Task, WanderTask, task_shape
from navga3c.envs.topdown import draw_topdown, map_image
from navga3c.sim.map_sources import MapSource
from navga3c.sim.maps import Map
from navga3c.sim.scene import SimConfig

MAX_SPEED = 5.0  # bound of the velocity observation, far above what the actuators reach


@dataclass
class Sensed:
    """What the robot senses after an action: the inputs of observation, reward and labels."""

    rgb: np.ndarray
    depth: np.ndarray
    ranges: np.ndarray
    pose: np.ndarray
    velocity: np.ndarray
    collided: bool = False


def observation(
    rgb: np.ndarray, velocity: np.ndarray, reward: float, action: int | None, goal: np.ndarray, actions: int
) -> dict[str, np.ndarray]:
    """The observation dict (see the module docstring) after ``action`` of ``actions`` earned ``reward`` (None
    after reset)."""
    prev_action = np.zeros(actions, dtype=np.float32)
    if action is not None:
        prev_action[action] = 1.0
    return {
        "rgb": rgb,
        "prev_reward": np.array([reward], dtype=np.float32),
        "velocity": velocity.astype(np.float32),
        "prev_action": prev_action,
        "goal": goal,
    }


def make_task(
    name: str,
    reward: RewardConfig,
    pointnav: PointNavConfig | dict[str, Any] | None,
    sim: SimConfig,
    step: float,
    spin_in_place: bool = False,
) -> Task:
    """The task ``name`` with its settings (``reward``: the wander task's; ``pointnav``: PointNav's;
    ``spin_in_place``: with the spins in place)."""
    task_shape(name)
    if name == "pointnav":
        config = pointnav if isinstance(pointnav, PointNavConfig) else PointNavConfig(**(pointnav or {}))
        return PointNavTask(config, sim.robot_radius, spin_in_place)
    return WanderTask(reward, sim.robot_radius, step, spin_in_place)


def make_sim_config(sim: SimConfig | dict[str, Any] | None, image_size: int | tuple[int, int] | None) -> SimConfig:
    """A :class:`SimConfig` from a config, a dict of its fields, and an ``image_size`` shortcut (square or (H, W))."""
    fields = sim.model_dump() if isinstance(sim, SimConfig) else dict(sim or {})
    if image_size is not None:
        height, width = (image_size, image_size) if isinstance(image_size, int) else image_size
        fields.update(image_height=height, image_width=width)
    return SimConfig(**fields)


class NavEnvBase(gym.Env, ABC):
    """The navigation task over any source of sensor readings (see the module docstring)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(
        self,
        map: str | Path | Map | MapSource = "corridor",
        sim: SimConfig | dict[str, Any] | None = None,
        image_size: int | tuple[int, int] | None = None,
        reward: RewardConfig | dict[str, Any] | None = None,
        max_steps: int = 2000,
        random_start: bool = False,
        render_mode: str | None = None,
        map_every: int = 10,
        task: str = "wander",
        pointnav: PointNavConfig | dict[str, Any] | None = None,
        spin_in_place: bool = False,
    ) -> None:
        """
        :param map: a shipped map name (``corridor``, ``maze``, ``office``), a map file, a folder or comma list of
            maps, ``procedural`` (training maps drawn at random), a :class:`~navga3c.sim.maps.Map` or a
            :class:`~navga3c.sim.map_sources.MapSource`
        :param sim: simulator, camera, lidar and randomization settings (:class:`~navga3c.sim.scene.SimConfig`
            or a dict of its fields)
        :param image_size: camera image side in pixels, or (height, width); overrides ``sim``'s
        :param reward: the reward's terms and weights (:class:`~navga3c.envs.signals.RewardConfig` or a dict)
        :param max_steps: steps after which an episode is truncated
        :param random_start: start episodes at random clear poses instead of the map's start pose
        :param render_mode: ``"rgb_array"`` for :meth:`render`'s top-down view, or None
        :param map_every: episodes a robot drives one map before drawing the next (map distributions only)
        :param task: ``wander`` (the paper's) or ``pointnav`` (:mod:`navga3c.envs.tasks`)
        :param pointnav: the PointNav task's settings (:class:`~navga3c.envs.pointnav.PointNavConfig` or a dict)
        :param spin_in_place: add the two spins in place to the task's actions (:mod:`navga3c.envs.tasks`)
        """
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        if not isinstance(max_steps, int) or max_steps < 1:
            raise ValueError(f"max_steps must be a positive integer, got {max_steps!r}")
        if not isinstance(map_every, int) or map_every < 1:
            raise ValueError(f"map_every must be a positive integer, got {map_every!r}")
        self.maps = map if isinstance(map, MapSource) else MapSource(map)
        self.map_every = map_every
        self._episodes_on_map = map_every  # a distribution draws the first map at the first reset
        self.world = self.maps.first()
        self.sim_config = make_sim_config(sim, image_size)
        self.reward_config = reward if isinstance(reward, RewardConfig) else RewardConfig(**(reward or {}))
        self.max_steps = max_steps
        self.random_start = random_start
        self.render_mode = render_mode
        self._nominal_step = FORWARD_SPEED * self.sim_config.control_period
        self.task = make_task(task, self.reward_config, pointnav, self.sim_config, self._nominal_step, spin_in_place)
        actions, goal_size = self.task.shape.num_actions, self.task.shape.goal_size
        h, w = self.sim_config.image_height, self.sim_config.image_width
        low_reward, high_reward = self.task.reward_bounds()
        self.observation_space = gym.spaces.Dict(
            {
                "rgb": gym.spaces.Box(0, 255, (h, w, 3), np.uint8),
                "prev_reward": gym.spaces.Box(low_reward, high_reward, (1,), np.float32),
                "velocity": gym.spaces.Box(-MAX_SPEED, MAX_SPEED, (2,), np.float32),
                "prev_action": gym.spaces.Box(0.0, 1.0, (actions,), np.float32),
                "goal": gym.spaces.Box(-np.inf, np.inf, (goal_size,), np.float32),
            }
        )
        self.action_space = gym.spaces.Discrete(actions)
        self._start_cells = self._clear_cells()
        self._free = self.world.free_mask()
        self._map_picture: np.ndarray | None = None
        self._track = EpisodeTrack(0.0, 0.0)
        self._last: Sensed | None = None

    # -- what a concrete environment provides ------------------------------------------------------
    @abstractmethod
    def _place(self, pose: tuple[float, float, float]) -> Sensed:
        """Put the robot at rest at ``pose`` and sense."""

    @abstractmethod
    def _command(self, linear: float, angular: float) -> Sensed:
        """Command the velocities for one control period and sense (``collided`` set if a wall was hit)."""

    def _move_to(self, world: Map) -> None:
        self.world = world
        self._load(world)
        self._start_cells, self._map_picture, self._episodes_on_map = self._clear_cells(), None, 0
        self._free = world.free_mask()

    def _load(self, world: Map) -> None:
        """Move the robot's simulation to another map (only environments over a map distribution)."""
        raise NotImplementedError(f"{type(self).__name__} drives one map only")

    # -- the task ----------------------------------------------------------------------------------
    def _clear_cells(self) -> list[tuple[int, int]]:
        """Free cells whose eight neighbours are free too: safe random start positions."""
        free = self.world.free_mask()
        rows, cols = free.shape
        return [
            (r, c) for r in range(1, rows - 1) for c in range(1, cols - 1) if free[r - 1 : r + 2, c - 1 : c + 2].all()
        ]

    def _start_pose(self, options: dict[str, Any] | None) -> tuple[float, float, float]:
        if options and "pose" in options:
            x, y, yaw = (float(v) for v in options["pose"])
            return x, y, yaw
        random_start = (options or {}).get("random_start", self.random_start)
        if not random_start:
            return self.world.start_pose
        r, c = self._start_cells[int(self.np_random.integers(len(self._start_cells)))]
        x, y = self.world.cell_center(r, c)
        return x, y, float(self.np_random.uniform(-math.pi, math.pi))

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Start an episode at the map's start pose, a random clear pose (``random_start``) or ``options['pose']``
        (a task may draw it again: PointNav, until a goal is in range); on ``options['map']`` where given (a
        :class:`~navga3c.sim.maps.Map`: environments over a map distribution), else on the map the
        distribution draws every ``map_every`` episodes."""
        super().reset(seed=seed)
        given = (options or {}).get("map")
        if given is not None and given is not self.world:
            self._move_to(given)
        elif given is None and not self.maps.fixed and self._episodes_on_map >= self.map_every:
            self._move_to(self.maps.draw(self.np_random))
        self._episodes_on_map += 1
        sensed = self._place(self.task.begin(self.world, lambda: self._start_pose(options), self.np_random))
        self._track = EpisodeTrack(float(sensed.pose[0]), float(sensed.pose[1]))
        self.task.placed(sensed.pose, self._free, self.world.cell_size)
        self._last = sensed
        return self._observation(sensed, 0.0, None), self._info(sensed)

    def step(self, action: Any) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        action = self._check_action(action)
        return self._complete_step(action, self._command(*self.task.velocities(action)))

    def _check_action(self, action: Any) -> int:
        if self._last is None:
            raise RuntimeError("call reset() before step()")
        if not self.action_space.contains(action):
            raise ValueError(f"invalid action {action!r}: expected an integer in 0..{self.task.shape.num_actions - 1}")
        return int(action)

    def _complete_step(
        self, action: int, sensed: Sensed
    ) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        """Reward, episode end, observation and info of ``action`` once the robot sensed its result."""
        assert self._last is not None
        x, y = float(sensed.pose[0]), float(sensed.pose[1])
        moved = self._track.advance(x, y, sensed.collided)
        self._last = sensed
        outcome = self.task.outcome(action, sensed.pose, moved, sensed.ranges, sensed.collided, self._track.path_m)
        truncated = self._track.steps >= self.max_steps and not outcome.terminated
        obs = self._observation(sensed, outcome.reward, action)
        return obs, outcome.reward, outcome.terminated, truncated, self._info(sensed)

    def _observation(self, sensed: Sensed, reward: float, action: int | None) -> dict[str, np.ndarray]:
        goal = self.task.goal(sensed.pose)
        return observation(sensed.rgb, sensed.velocity, reward, action, goal, self.task.shape.num_actions)

    def _info(self, sensed: Sensed) -> dict[str, Any]:
        x, y = float(sensed.pose[0]), float(sensed.pose[1])
        return {
            "depth_label": depth_label(sensed.depth),
            "position_label": position_label(x, y, self.world.width, self.world.height),
            "pose": sensed.pose.copy(),
            "collision": sensed.collided,
            "lidar": sensed.ranges,
            "path_m": self._track.path_m,
            "max_displacement_m": self._track.max_displacement_m,
            "coverage_cells": self._track.coverage_cells,
            **self.task.info(),
        }

    @property
    def steps(self) -> int:
        """Steps taken in the current episode."""
        return self._track.steps

    @property
    def last_depth(self) -> np.ndarray | None:
        """The depth image (metres) of the latest observation."""
        return None if self._last is None else self._last.depth

    def render(self, predicted_cell: int | None = None) -> np.ndarray | None:
        """Top-down view of the map with the robot and its trajectory (``rgb_array`` mode)."""
        if self.render_mode != "rgb_array" or self._last is None:
            return None
        if self._map_picture is None:
            self._map_picture = map_image(self.world)
        x, y, yaw = (float(v) for v in self._last.pose)
        pose = (x, y, yaw)
        return draw_topdown(
            self.world, self._map_picture, self._track.points, pose, self.sim_config.robot_radius, predicted_cell,
            collided=self._last.collided, **self.task.drawing(),
        )  # fmt: skip
