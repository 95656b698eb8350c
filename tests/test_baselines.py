"""The scripted baselines, the dynamic-window planner among them, on lidar scans made by hand: what each does
where, and clear errors."""

import math

import numpy as np
import pytest

from navga3c.envs.baselines import (
    LIDAR_FOV,
    STRAIGHT,
    WALL_DISTANCE,
    baseline,
    nearest_action,
    wall_follower,
)
from navga3c.envs.dwa import LIDAR_RANGE, arc_points, dwa
from navga3c.envs.tasks import ACTIONS, NUM_ACTIONS, action_velocities

RAYS = 64
WANDER_OBS = {"prev_action": np.zeros(NUM_ACTIONS, np.float32), "goal": np.zeros(0, np.float32)}  # what they read
FAR = 5.0


def scan(right: float = FAR, ahead: float = FAR) -> dict:
    """Ranges of the lidar (right to left) with the rightmost sixteenth at ``right`` and the middle at ``ahead``."""
    ranges = np.full(RAYS, FAR)
    ranges[: RAYS // 16] = right
    ranges[RAYS // 2 - 2 : RAYS // 2 + 2] = ahead
    return {"lidar": ranges}


def test_the_wall_follower_keeps_the_wall_on_its_right_and_turns_away_from_what_is_ahead():
    rng = np.random.default_rng(0)
    on_target = WALL_DISTANCE / math.sin(LIDAR_FOV / 2)
    assert wall_follower({}, scan(right=on_target), rng) == STRAIGHT, "at the set distance: straight on"
    assert wall_follower({}, scan(right=on_target - 0.2), rng) > STRAIGHT, "too close to the wall: left"
    assert wall_follower({}, scan(right=on_target + 0.2), rng) < STRAIGHT, "drifting off: back to the right"
    assert wall_follower({}, scan(right=FAR), rng) == 0, "the wall ended: the hardest right turn, round it"
    assert wall_follower({}, scan(right=on_target, ahead=0.3), rng) == NUM_ACTIONS - 1, "blocked: hardest left"


def test_trivial_baselines_and_names():
    rng = np.random.default_rng(0)
    assert baseline("spin")(WANDER_OBS, {}, rng) == 0 and baseline("straight")(WANDER_OBS, {}, rng) == STRAIGHT
    draws = {baseline("random")(WANDER_OBS, {}, rng) for _ in range(500)}
    assert draws == set(range(NUM_ACTIONS)), "every action, from the given generator"
    assert nearest_action(0.0) == STRAIGHT and nearest_action(10.0) == NUM_ACTIONS - 1
    assert ACTIONS[nearest_action(0.5)] == pytest.approx(0.525)
    with pytest.raises(ValueError, match="unknown baseline 'follow': choose one of random, spin, straight"):
        baseline("follow")


def room_scan(ahead: float, left_open: bool) -> dict:
    """A scan of a wall ``ahead`` metres in front, running across the whole view, with (optionally) the left
    half of the view open beyond it (a corridor turning left)."""
    angles = np.linspace(-math.pi / 4, math.pi / 4, RAYS)
    ranges = ahead / np.cos(angles)
    if left_open:
        ranges[angles > 0.2] = LIDAR_RANGE
    return {"lidar": ranges}


def test_the_dynamic_window_goes_straight_in_the_open_and_turns_off_a_wall_towards_the_open_side():
    rng = np.random.default_rng(0)
    assert dwa(WANDER_OBS, {"lidar": np.full(RAYS, LIDAR_RANGE)}, rng) == STRAIGHT, "nothing seen: straight on"
    turn = dwa(WANDER_OBS, room_scan(0.5, left_open=True), rng)
    assert ACTIONS[turn] > 0.3, "a wall half a metre ahead and open ground to the left: a left turn"
    corridor = np.full(RAYS, LIDAR_RANGE)
    corridor[:6], corridor[-6:] = 0.85, 0.85  # walls 0.6 m either side, seen at the edges of the view
    turn = ACTIONS[dwa(WANDER_OBS, {"lidar": corridor}, rng)]
    assert abs(turn) < 0.2, "down the middle of a corridor: about straight"
    arcs = arc_points(action_velocities(NUM_ACTIONS, stop=False), 2.0, 0.1)
    assert arcs.shape == (NUM_ACTIONS, 20, 2) and np.allclose(arcs[STRAIGHT, -1], [0.4, 0.0])
    assert np.isclose(np.linalg.norm(arcs[0, -1]), 2 * 0.2 / 1.05 * math.sin(1.05), atol=1e-9), "a chord of its arc"


def test_with_spins_in_place_the_dynamic_window_turns_on_the_spot_where_every_arc_ahead_touches():
    rng = np.random.default_rng(0)
    blocked = room_scan(0.25, left_open=False)  # a wall across the whole view, 0.25 m ahead
    spins = {"prev_action": np.zeros(NUM_ACTIONS + 2, np.float32), "goal": np.zeros(0, np.float32)}
    assert dwa(spins, blocked, rng) in (NUM_ACTIONS, NUM_ACTIONS + 1), "a spin, right or left"
    assert dwa(WANDER_OBS, blocked, rng) < NUM_ACTIONS, "without them: the arc that touches last"
    assert dwa(spins, {"lidar": np.full(RAYS, LIDAR_RANGE)}, rng) == STRAIGHT, "in the open: straight on"
    pointnav = {"prev_action": np.zeros(NUM_ACTIONS + 3, np.float32), "goal": np.array([3.0, -0.99, 0.1], np.float32)}
    assert dwa(pointnav, blocked, rng) in (NUM_ACTIONS + 1, NUM_ACTIONS + 2), "PointNav: a spin, after the stop"
    behind_left = {**pointnav, "goal": np.array([3.0, -0.8, 0.6], np.float32)}  # bearing 143°
    turn = dwa(behind_left, {"lidar": np.full(RAYS, LIDAR_RANGE)}, rng)
    assert turn == NUM_ACTIONS + 2 or (turn < NUM_ACTIONS and ACTIONS[turn] > 0.5), (
        "nothing in view and the goal behind on the left: a left turn, not straight on"
    )
    spin_arcs = arc_points(action_velocities(NUM_ACTIONS + 2, stop=False)[NUM_ACTIONS:], 3.0, 0.1)
    assert np.allclose(spin_arcs, 0.0), "a spin stays where it is"
