"""Scripted policies to measure the task and its metrics against: what trivial and classical controllers
earn tells whether a reward or a score measures navigation.

- ``random``: a uniformly random action each step;
- ``spin``: always the hardest right turn (action 0), circling on the spot;
- ``straight``: always straight ahead (action 10), until the first wall;
- ``wall-follower``: a reactive lidar controller, the classical baseline a roboticist compares against.
  It keeps the wall on its right at ``WALL_DISTANCE`` (the lidar's rightmost ray, 45° off the heading,
  reads ``WALL_DISTANCE / sin 45°`` off a straight wall), turns left when the way ahead is closer than
  ``FRONT_CLEARANCE`` and turns right, towards the wall, where the wall ends (an open junction or corner);
- ``dwa``: the dynamic-window approach on the lidar (:mod:`navga3c.envs.dwa`), the classical local planner
  (on the PointNav task it heads for the goal).

For the PointNav task (:mod:`navga3c.envs.pointnav`), besides ``random`` (every action, stop included) and
``dwa``:

- ``oracle``: follows the geodesic shortest path (``info["geodesic"]``, kept ``ORACLE_MARGIN`` further from
  the walls where it can be) by pure pursuit of the point ``LOOKAHEAD`` metres along it, on the true pose,
  and stops within ``STOP_DISTANCE`` of the goal: the reference;
- ``straight-to-goal``: turns towards the goal's bearing (the goal sensor), no obstacle avoidance.

Each takes the observation and ``info`` the environment gives (the lidar is in ``info["lidar"]``, ROS
LaserScan order, right to left) and returns an action of the task's action space.
"""

from __future__ import annotations

import math
from typing import Any, Protocol

import numpy as np

from navga3c.envs.dwa import LIDAR_FOV, STOP_DISTANCE, dwa
from navga3c.envs.geodesic import DistanceField, FreeSpace
from navga3c.envs.pointnav import STOP
from navga3c.envs.tasks import ACTIONS, FORWARD_SPEED, NUM_ACTIONS
from navga3c.sim.maps import Map

STRAIGHT = NUM_ACTIONS // 2
WALL_DISTANCE = 0.5  # metres from the wall on the right
FRONT_CLEARANCE = 0.5  # metres ahead below which the follower turns left
STEER_GAIN = 4.0  # rad/s of turn per metre of error in the rightmost range
PATH_HALF_WIDTH = 0.3  # metres either side of the heading that the robot sweeps, with a margin
LOOKAHEAD = 0.3  # metres along the shortest path that the oracle steers for
ORACLE_MARGIN = 0.1  # metres the oracle's path keeps from walls beyond the robot's radius


class Baseline(Protocol):
    def __call__(self, obs: dict[str, np.ndarray], info: dict[str, Any], rng: np.random.Generator) -> int: ...


def random_policy(obs: dict[str, np.ndarray], info: dict[str, Any], rng: np.random.Generator) -> int:
    return int(rng.integers(len(obs["prev_action"])))  # every action of the task


def spin(obs: dict[str, np.ndarray], info: dict[str, Any], rng: np.random.Generator) -> int:
    return 0


def straight(obs: dict[str, np.ndarray], info: dict[str, Any], rng: np.random.Generator) -> int:
    return STRAIGHT


def nearest_action(angular: float) -> int:
    """The action whose angular velocity is closest to ``angular`` rad/s."""
    return int(np.abs(ACTIONS - angular).argmin())


def wall_follower(obs: dict[str, np.ndarray], info: dict[str, Any], rng: np.random.Generator) -> int:
    ranges = np.asarray(info["lidar"])
    angles = np.linspace(-LIDAR_FOV / 2, LIDAR_FOV / 2, len(ranges))
    ahead, side = ranges * np.cos(angles), ranges * np.sin(angles)
    in_path = np.abs(side) < PATH_HALF_WIDTH
    if np.any(in_path & (ahead < FRONT_CLEARANCE)):
        return NUM_ACTIONS - 1  # blocked ahead: hardest left turn
    right = float(ranges[: max(1, len(ranges) // 16)].mean())
    target = WALL_DISTANCE / math.sin(LIDAR_FOV / 2)
    return nearest_action(float(np.clip(STEER_GAIN * (target - right), ACTIONS[0], ACTIONS[-1])))


def _wrapped(angle: float) -> float:
    return (angle + math.pi) % (2 * math.pi) - math.pi


def pursuit(x: float, y: float, yaw: float, target: tuple[float, float]) -> int:
    """The turn of pure pursuit from (x, y, yaw) to ``target``: the arc through it, curvature 2 sin α / L; the
    hardest turn towards it when it is behind (where that arc would be nearly straight)."""
    dx, dy = target[0] - x, target[1] - y
    alpha = _wrapped(math.atan2(dy, dx) - yaw)
    if abs(alpha) > math.pi / 2:
        return NUM_ACTIONS - 1 if alpha > 0 else 0
    curvature = 2 * math.sin(alpha) / max(math.hypot(dx, dy), 1e-6)
    return nearest_action(FORWARD_SPEED * curvature)


class ShortestPathOracle:
    """The ``oracle`` baseline: pure pursuit along the shortest path of the free space shrunk by ``margin``
    more than the task's (the robot cuts corners and sees no wall beside it), where that still reaches the
    goal, else along the task's own shortest path."""

    def __init__(self, margin: float = ORACLE_MARGIN, lookahead: float = LOOKAHEAD) -> None:
        self.margin, self.lookahead = margin, lookahead
        self._spaces: dict[int, tuple[Map, FreeSpace]] = {}
        self._fields: dict[tuple[int, tuple[float, float]], DistanceField] = {}

    def _field(self, task_field: DistanceField, x: float, y: float) -> DistanceField:
        world = task_field.space.world
        key = (id(world), task_field.goal)
        if key not in self._fields:
            if id(world) not in self._spaces:
                self._spaces = {id(world): (world, FreeSpace(world, task_field.space.radius + self.margin))}
            _, space = self._spaces[id(world)]
            try:
                field = space.field(*task_field.goal)
            except ValueError:  # the goal is nearer a wall than the margin allows
                field = task_field
            self._fields = {key: field}
        field = self._fields[key]
        return field if math.isfinite(field.at(x, y)) else task_field

    def __call__(self, obs: dict[str, np.ndarray], info: dict[str, Any], rng: np.random.Generator) -> int:
        if float(obs["goal"][0]) <= STOP_DISTANCE:
            return STOP
        x, y, yaw = (float(v) for v in info["pose"])
        field = self._field(info["geodesic"], x, y)
        path = field.path_from(x, y, self.lookahead)
        target = path[-1] if len(path) > 1 and field.at(x, y) > self.lookahead else field.goal
        return pursuit(x, y, yaw, target)


def straight_to_goal(obs: dict[str, np.ndarray], info: dict[str, Any], rng: np.random.Generator) -> int:
    distance, cos_bearing, sin_bearing = (float(v) for v in obs["goal"])
    if distance <= STOP_DISTANCE:
        return STOP
    return pursuit(0.0, 0.0, 0.0, (distance * cos_bearing, distance * sin_bearing))


BASELINES: dict[str, Baseline] = {
    "random": random_policy,
    "spin": spin,
    "straight": straight,
    "wall-follower": wall_follower,
    "dwa": dwa,
    "oracle": ShortestPathOracle(),
    "straight-to-goal": straight_to_goal,
}
GOAL_BASELINES = ("oracle", "straight-to-goal")  # PointNav only: they need a goal
WANDER_BASELINES = tuple(name for name in BASELINES if name not in GOAL_BASELINES)


def baseline(name: str) -> Baseline:
    try:
        return BASELINES[name]
    except KeyError:
        raise ValueError(f"unknown baseline {name!r}: choose one of {', '.join(BASELINES)}") from None
