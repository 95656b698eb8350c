"""Scripted policies to measure the task and its metrics against: what trivial and classical controllers
earn tells whether a reward or a score measures navigation.

- ``random``: a uniformly random action each step;
- ``spin``: always the hardest right turn (action 0), circling on the spot;
- ``straight``: always straight ahead (action 10), until the first wall;
- ``wall-follower``: a reactive lidar controller, the classical baseline a roboticist compares against.
  It keeps the wall on its right at ``WALL_DISTANCE`` (the lidar's rightmost ray, 45° off the heading,
  reads ``WALL_DISTANCE / sin 45°`` off a straight wall), turns left when the way ahead is closer than
  ``FRONT_CLEARANCE`` and turns right, towards the wall, where the wall ends (an open junction or corner);
- ``dwa``: the dynamic-window approach on the lidar (:mod:`navga3c.envs.dwa`), the classical local planner.

Each takes the observation and ``info`` the environment gives (the lidar is in ``info["lidar"]``, ROS
LaserScan order, right to left) and returns an action of ``Discrete(21)``.
"""

from __future__ import annotations

import math
from typing import Any, Protocol

import numpy as np

from navga3c.envs.base import ACTIONS, NUM_ACTIONS
from navga3c.envs.dwa import LIDAR_FOV, dwa

STRAIGHT = NUM_ACTIONS // 2
WALL_DISTANCE = 0.5  # metres from the wall on the right
FRONT_CLEARANCE = 0.5  # metres ahead below which the follower turns left
STEER_GAIN = 4.0  # rad/s of turn per metre of error in the rightmost range
PATH_HALF_WIDTH = 0.3  # metres either side of the heading that the robot sweeps, with a margin


class Baseline(Protocol):
    def __call__(self, obs: dict[str, np.ndarray], info: dict[str, Any], rng: np.random.Generator) -> int: ...


def random_policy(obs: dict[str, np.ndarray], info: dict[str, Any], rng: np.random.Generator) -> int:
    return int(rng.integers(NUM_ACTIONS))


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


BASELINES: dict[str, Baseline] = {
    "random": random_policy,
    "spin": spin,
    "straight": straight,
    "wall-follower": wall_follower,
    "dwa": dwa,
}


def baseline(name: str) -> Baseline:
    try:
        return BASELINES[name]
    except KeyError:
        raise ValueError(f"unknown baseline {name!r}: choose one of {', '.join(BASELINES)}") from None
