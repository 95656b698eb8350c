"""The dynamic-window approach (Fox, Burgard and Thrun 1997, "The Dynamic Window Approach to Collision
Avoidance") on the robot's lidar: the classical local planner a roboticist holds a learned policy against.

The robot's forward speed is fixed (``FORWARD_SPEED``), so the dynamic window is the 21 turn rates of the
action space, and the two spins in place where the task has them (``spin_in_place``). For each, the arc
it drives over ``HORIZON`` seconds is laid over the obstacle points of the current scan; an arc is
admissible if the robot's disc, its radius plus ``MARGIN`` (``SPIN_MARGIN`` with the spins), stays clear
of every point along it (a spin stays where it is: admissible unless the robot already touches). Among
the admissible arcs the planner maximises

    G(ω) = W_HEADING · heading(ω) + W_CLEARANCE · clearance(ω)

with heading the agreement of the arc's final heading with the most open direction of the scan (the
wander task has no goal: it is to keep going) or, on the PointNav task, with the goal's bearing (stopping
within ``STOP_DISTANCE`` of it), and clearance the smallest distance of the arc to an obstacle, capped
at ``CLEARANCE_CAP``. With no admissible arc it takes the one that drives furthest before a contact. A
spin turns ``SPIN_RATE`` × ``HORIZON``, about half a turn, on the spot: it wins where no arc ahead is
admissible and clear, as the rotate-in-place recovery of ROS's planners does. It sees what the lidar
sees (the camera's 90°): nothing beside or behind it, and keeps no map. The constants were chosen on the
validation maps of the five procedural families only (``benchmarks/tune_dwa.py``;
benchmarks/results/tune-dwa.json, and tune-dwa-spin.json for the robot that turns in place).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from navga3c.envs.tasks import ACTIONS, action_velocities, has_spins

HORIZON = 3.0  # seconds of each arc
STEP = 0.1  # seconds between the arc's samples
ROBOT_RADIUS = 0.15  # the default robot (SimConfig.robot_radius)
MARGIN = 0.03  # metres kept beyond the radius
SPIN_MARGIN = 0.1  # the same, where the task has the spins in place (benchmarks/results/tune-dwa-spin.json)
CLEARANCE_CAP = 0.8  # metres: clearance beyond this counts the same
OPEN_SMOOTHING = 5  # rays averaged when finding the most open direction
W_HEADING, W_CLEARANCE = 1.0, 0.5
LIDAR_FOV = math.pi / 2  # the default lidar (SimConfig.fov_deg)
LIDAR_RANGE = 10.0  # what a ray that hits nothing reads (SimConfig.lidar_range)
STOP_DISTANCE = 0.25  # metres from a PointNav goal at which planners stop (inside the default success radius)


def arc_points(velocities: np.ndarray, horizon: float, step: float) -> np.ndarray:
    """(actions, samples, 2) positions in the robot's frame (x ahead, y left) along the arc of each action's
    (forward m/s, angular rad/s) in ``velocities`` (actions, 2)."""
    t = np.arange(1, int(round(horizon / step)) + 1) * step
    speed, w = velocities[:, :1], velocities[:, 1:]
    straight = np.abs(w) < 1e-9
    safe = np.where(straight, 1.0, w)
    x = np.where(straight, speed * t, speed / safe * np.sin(safe * t))
    y = np.where(straight, 0.0, speed / safe * (1 - np.cos(safe * t)))
    return np.stack([x, y], axis=-1)


def scan_points(ranges: np.ndarray, fov: float = LIDAR_FOV) -> np.ndarray:
    """The points where the rays hit something, in the robot's frame (a ray at ``LIDAR_RANGE`` hit nothing)."""
    angles = np.linspace(-fov / 2, fov / 2, len(ranges))
    hit = ranges < LIDAR_RANGE - 1e-6
    return np.stack([ranges[hit] * np.cos(angles[hit]), ranges[hit] * np.sin(angles[hit])], axis=-1)


def open_direction(ranges: np.ndarray, fov: float = LIDAR_FOV) -> float:
    """The bearing (rad, left positive) of the scan's most open direction: the middle of the widest run of
    rays that reach (within 5%) as far as the furthest, ranges averaged over ``OPEN_SMOOTHING`` neighbours."""
    smoothed = np.convolve(np.pad(ranges, OPEN_SMOOTHING // 2, mode="edge"), np.ones(OPEN_SMOOTHING), "valid")
    far = np.concatenate([[False], smoothed >= 0.95 * smoothed.max(), [False]])
    edges = np.flatnonzero(np.diff(far.astype(np.int8)))
    starts, ends = edges[::2], edges[1::2]  # each run of far rays is [start, end)
    widest = int(np.argmax(ends - starts))
    middle = (starts[widest] + ends[widest] - 1) / 2
    return float(-fov / 2 + fov * middle / (len(ranges) - 1))


def furthest(actions: np.ndarray, contact: np.ndarray) -> int:
    """Of ``actions`` whose arcs all touch (``contact``: actions × samples), the one that drives furthest
    before it does."""
    return int(actions[np.where(contact.any(axis=1), contact.argmax(axis=1), contact.shape[1]).argmax()])


class DynamicWindow:
    """The planner with its settings (the module's constants by default); a baseline: ``(obs, info, rng) →
    action``, the scan read from ``info["lidar"]``."""

    def __init__(
        self,
        horizon: float = HORIZON,
        margin: float | None = None,
        w_heading: float = W_HEADING,
        w_clearance: float = W_CLEARANCE,
        robot_radius: float = ROBOT_RADIUS,
    ) -> None:
        """``margin``: metres kept beyond ``robot_radius``; default ``MARGIN``, or ``SPIN_MARGIN`` on a task
        with the spins in place (each chosen on the validation maps for its actions)."""
        self.horizon, self.margin, self.w_heading, self.w_clearance = horizon, margin, w_heading, w_clearance
        self.robot_radius = robot_radius
        self._windows: dict[tuple[int, bool], tuple[np.ndarray, np.ndarray, np.ndarray, float]] = {}
        self._extents: dict[tuple[int, bool], float] = {}

    def window(self, num_actions: int, stop: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        """The actions that move (a task's stop left out) of a task with ``num_actions`` actions, their turn
        rates, their arcs (:func:`arc_points`) and the distance within which an obstacle point touches."""
        key = (num_actions, stop)
        if key not in self._windows:
            velocities = action_velocities(num_actions, stop)
            moving = np.flatnonzero(np.abs(velocities).sum(axis=1) > 0)
            spins = has_spins(num_actions, stop)
            margin = self.margin if self.margin is not None else SPIN_MARGIN if spins else MARGIN
            arcs = arc_points(velocities[moving], self.horizon, STEP)
            self._windows[key] = moving, velocities[moving, 1], arcs, self.robot_radius + margin
        return self._windows[key]

    def extent(self, num_actions: int, stop: bool) -> float:
        """The distance from the robot beyond which no obstacle point touches any arc of :meth:`window`."""
        key = (num_actions, stop)
        if key not in self._extents:
            _, _, arcs, reach = self.window(num_actions, stop)
            self._extents[key] = float(np.linalg.norm(arcs, axis=-1).max()) + reach
        return self._extents[key]

    def arcs(
        self, points: np.ndarray, num_actions: int, stop: bool
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The moving actions of :meth:`window`, their turn rates, the distance of each arc sample to the
        nearest obstacle of ``points`` (n, 2; the robot's frame) as (actions, samples), and whether the
        robot touches there."""
        actions, rates, arcs, reach = self.window(num_actions, stop)
        if len(points):
            offsets = arcs[:, :, None, :] - points[None, None, :, :]
            distances = np.sqrt(np.einsum("aspk,aspk->asp", offsets, offsets).min(axis=-1))
        else:  # nothing in view: every arc is clear
            distances = np.full(arcs.shape[:2], np.inf)
        return actions, rates, distances, distances < reach

    def __call__(self, obs: dict[str, np.ndarray], info: dict[str, Any], rng: np.random.Generator) -> int:
        goal = obs["goal"]
        if len(goal) and float(goal[0]) <= STOP_DISTANCE:
            return len(ACTIONS)  # PointNav's stop
        ranges = np.asarray(info["lidar"], dtype=np.float64)
        actions, rates, distances, contact = self.arcs(scan_points(ranges), len(obs["prev_action"]), len(goal) > 0)
        admissible = ~contact.any(axis=1)
        if not admissible.any():
            return furthest(actions, contact)
        if len(goal):  # the angle between the arc's final heading and the goal's bearing
            turned = rates * self.horizon - math.atan2(float(goal[2]), float(goal[1]))
            off = np.abs((turned + math.pi) % (2 * math.pi) - math.pi)
        else:
            off = np.abs(rates * self.horizon - open_direction(ranges))
        heading = 1 - off / math.pi
        clearance = np.minimum(distances.min(axis=1), CLEARANCE_CAP) / CLEARANCE_CAP
        score = np.where(admissible, self.w_heading * heading + self.w_clearance * clearance, -np.inf)
        return int(actions[score.argmax()])


dwa = DynamicWindow()
