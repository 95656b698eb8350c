"""A safety layer on the lidar for any policy, as a mobile robot's safety controller overrides a command that
would drive it into what its scanner sees: the admissibility test of the dynamic-window planner
(:mod:`navga3c.envs.dwa`) applied to the action the policy chose.

The lidar sees the camera's 90° ahead, and a robot turning hard meets with its side what it saw a moment
before. So the shield keeps the obstacle points of the last ``MEMORY_STEPS`` scans in the odometry frame
(:class:`ScanMemory`, the rolling window of a ROS local costmap) and judges the arcs against them all. An
action whose arc over the shield's horizon keeps the robot's disc (radius plus margin) clear of every
point passes unchanged, as do the stop of the PointNav task and, unless the robot already touches (the
margin left out: a spin sweeps only the robot's own disc), the spins in place. Otherwise the shield drives
the admissible action nearest in turn rate to the one chosen (the least change to the command; among
equals the one nearer the scan's most open direction): with the spins, a blocked arc at the fastest turn
rate becomes the spin that way. With no admissible action (a task without the spins, boxed in) it drives
the arc that goes furthest before a contact, as the planner does. It knows nothing of the goal: the policy
decides where to go, the shield only what not to hit. Its margins are the planner's (chosen on the
validation maps, ``benchmarks/tune_dwa.py``); its horizon is its own (:class:`ShieldSettings`). The planner
looks 3 s ahead to choose a way; with the spins in place the shield need only see that the robot can still
turn on the spot after the step, so it looks 0.3 s ahead and blocks far fewer of the policy's actions
(chosen on the validation maps, ``benchmarks/shield_heldout.py --validation --horizon``). A robot without
the spins cannot stop, and must turn away in time: there it keeps the planner's 3 s.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Any

import numpy as np

from navga3c.envs.dwa import STEP, DynamicWindow, furthest, open_direction, scan_points
from navga3c.envs.tasks import action_velocities, has_spins

HORIZON = 0.3  # seconds of each arc judged, with the spins: 3 control periods, 6 cm (tune-shield.json)
FIXED_SPEED_HORIZON = 3.0  # without them: a robot that cannot stop must turn away in time (the planner's)
MEMORY_STEPS = 30  # scans remembered: 3 s at the default control period


@dataclass(frozen=True)
class ShieldSettings:
    """How far ahead the shield judges the arcs (seconds; None: ``HORIZON`` on a task with the spins in
    place, ``FIXED_SPEED_HORIZON`` without them) and how many scans it remembers."""

    horizon: float | None = None
    memory_steps: int = MEMORY_STEPS

    def __post_init__(self) -> None:
        if self.horizon is not None and not self.horizon >= STEP:
            raise ValueError(f"shield horizon {self.horizon!r}: give at least {STEP} s (one sample of the arcs)")
        if self.memory_steps < 1:
            raise ValueError(f"shield memory_steps {self.memory_steps!r}: remember at least the current scan")

    def horizon_for(self, spins: bool) -> float:
        """The horizon on a task with (``spins``) or without the spins in place."""
        return self.horizon if self.horizon is not None else HORIZON if spins else FIXED_SPEED_HORIZON


def _frame(pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The rotation (robot → world) and the position of the robot at ``pose`` (x, y, yaw)."""
    c, s = math.cos(float(pose[2])), math.sin(float(pose[2]))
    return np.array([[c, -s], [s, c]]), np.asarray(pose[:2], np.float64)


class ScanMemory:
    """The obstacle points of the last ``steps`` scans of one robot, kept in the frame its poses are given in."""

    def __init__(self, steps: int = MEMORY_STEPS) -> None:
        self.scans: deque[np.ndarray] = deque(maxlen=steps)

    def clear(self) -> None:
        """Forget everything (a new episode)."""
        self.scans.clear()

    def add(self, ranges: np.ndarray, pose: np.ndarray) -> None:
        """Remember the scan ``ranges`` taken at ``pose``."""
        rotation, position = _frame(pose)
        self.scans.append(scan_points(ranges) @ rotation.T + position)

    def around(self, pose: np.ndarray, radius: float) -> np.ndarray:
        """The remembered points within ``radius`` of the robot at ``pose``, in its frame (n, 2)."""
        rotation, position = _frame(pose)
        points = np.concatenate([*self.scans, np.zeros((0, 2))]) - position
        return points[np.einsum("ij,ij->i", points, points) < radius**2] @ rotation


class LidarShield:
    """One robot's shield: ``shield(action, ranges, pose, num_actions, stop) → action``, the action to drive
    instead of ``action`` (the same where it is safe) given the scan ``ranges`` taken at ``pose`` (added to
    its :class:`ScanMemory`), on a task with ``num_actions`` actions (``stop``: one of them is the stop).
    :meth:`reset` it when a new episode starts."""

    def __init__(self, settings: ShieldSettings | None = None) -> None:
        self.settings = settings or ShieldSettings()
        self.planners = {spins: DynamicWindow(horizon=self.settings.horizon_for(spins)) for spins in (False, True)}
        self.memory = ScanMemory(self.settings.memory_steps)

    def reset(self) -> None:
        """Forget the scans of the episode before."""
        self.memory.clear()

    def __call__(self, action: int, ranges: np.ndarray, pose: np.ndarray, num_actions: int, stop: bool) -> int:
        scan = np.asarray(ranges, np.float64)
        self.memory.add(scan, pose)
        planner = self.planners[has_spins(num_actions, stop)]
        near = self.memory.around(pose, planner.extent(num_actions, stop))  # the only points that can touch
        if not len(near):  # nothing within reach of any arc
            return action
        velocities = action_velocities(num_actions, stop)
        actions, rates, distances, contact = planner.arcs(near, num_actions, stop)
        chosen = np.flatnonzero(actions == action)
        admissible = np.logical_not(contact.any(axis=1))
        spins = velocities[actions, 0] == 0  # they sweep only the robot's own disc
        admissible[spins] = distances[spins].min(axis=1) > planner.robot_radius
        if not len(chosen) or admissible[chosen[0]]:  # the stop, or an arc that stays clear
            return action
        if not admissible.any():
            return furthest(actions, contact)
        change = np.abs(rates - rates[chosen[0]])
        off_open = np.abs(rates * planner.horizon - open_direction(scan))
        order = np.lexsort((off_open, change))  # the smallest change first, then the more open
        return int(actions[next(i for i in order if admissible[i])])

    def drive(self, action: int, obs: dict[str, np.ndarray], info: dict[str, Any]) -> int:
        """The action to drive for ``action`` chosen on an environment's observation ``obs`` (its actions and
        whether it has the stop: the sizes of ``prev_action`` and ``goal``) and ``info`` (scan and pose)."""
        return self(action, info["lidar"], info["pose"], len(obs["prev_action"]), stop=len(obs["goal"]) > 0)
