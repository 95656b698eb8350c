"""The scripted baselines on lidar scans made by hand: what each does where, and clear errors."""

import math

import numpy as np
import pytest

from navga3c.envs.base import ACTIONS, NUM_ACTIONS
from navga3c.envs.baselines import (
    LIDAR_FOV,
    STRAIGHT,
    WALL_DISTANCE,
    baseline,
    nearest_action,
    wall_follower,
)

RAYS = 64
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
    assert baseline("spin")({}, {}, rng) == 0 and baseline("straight")({}, {}, rng) == STRAIGHT
    draws = {baseline("random")({}, {}, rng) for _ in range(500)}
    assert draws == set(range(NUM_ACTIONS)), "every action, from the given generator"
    assert nearest_action(0.0) == STRAIGHT and nearest_action(10.0) == NUM_ACTIONS - 1
    assert ACTIONS[nearest_action(0.5)] == pytest.approx(0.525)
    with pytest.raises(ValueError, match="unknown baseline 'follow': choose one of random, spin, straight"):
        baseline("follow")
