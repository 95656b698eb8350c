"""The lidar safety shield: on hand-made scans, which actions pass and what replaces the others, and what its
scan memory remembers; on the real simulator, that it keeps a random driver off the walls."""

import math
from dataclasses import asdict

import numpy as np
import pytest
from typer.testing import CliRunner

from navga3c.cli import app
from navga3c.envs.dwa import LIDAR_RANGE
from navga3c.envs.shield import LidarShield, ScanMemory, ShieldSettings
from navga3c.envs.tasks import ACTIONS, NUM_ACTIONS
from navga3c.evaluation.evaluate import evaluate_baseline

RAYS = 64
STRAIGHT = NUM_ACTIONS // 2
SPIN_RIGHT, SPIN_LEFT = NUM_ACTIONS, NUM_ACTIONS + 1  # the wander task's spins
OPEN = np.full(RAYS, LIDAR_RANGE)


def wall_ahead(distance: float, left_open: bool = False) -> np.ndarray:
    """A wall ``distance`` metres ahead across the whole view, with (optionally) the left of it open."""
    angles = np.linspace(-math.pi / 4, math.pi / 4, RAYS)
    ranges = distance / np.cos(angles)
    if left_open:
        ranges[angles > 0.2] = LIDAR_RANGE
    return ranges


AT_REST = np.zeros(3)  # the pose of a robot whose shield has seen nothing before
FAR = ShieldSettings(horizon=3.0)  # arcs of 0.6 m: the walls below are within reach


def judge(
    action: int, ranges: np.ndarray, actions: int = NUM_ACTIONS, stop: bool = False, settings: ShieldSettings = FAR
) -> int:
    """The shield's action for ``action`` with only the current scan ``ranges`` in its memory."""
    return LidarShield(settings)(action, ranges, AT_REST, actions, stop)


def test_a_clear_action_passes_and_a_blocked_one_becomes_the_nearest_clear_one():
    assert all(judge(a, OPEN) == a for a in range(NUM_ACTIONS)), "nothing seen: every action passes"
    corner = wall_ahead(0.5, left_open=True)
    replaced = judge(STRAIGHT, corner)
    assert ACTIONS[replaced] > 0.3, "straight into the wall ahead: a left turn, towards the open side"
    assert judge(NUM_ACTIONS - 1, corner) == NUM_ACTIONS - 1, "the hardest left is clear"
    assert judge(replaced - 1, corner) == replaced, "a turn a little short of the clear ones: the least change"
    stop = NUM_ACTIONS  # PointNav's, before its spins
    assert judge(stop, wall_ahead(0.2), NUM_ACTIONS + 3, stop=True) == stop, "stopping is always safe"


def test_the_horizon_is_how_far_ahead_a_wall_blocks_and_bad_settings_are_refused():
    wall = wall_ahead(0.5)
    assert judge(STRAIGHT, wall) != STRAIGHT, "3 s at 0.2 m/s reach the wall 0.5 m ahead"
    assert judge(STRAIGHT, wall, settings=ShieldSettings(horizon=0.5)) == STRAIGHT, "0.5 s stop 0.15 m short of it"
    spins = NUM_ACTIONS + 2
    assert judge(STRAIGHT, wall, spins, settings=ShieldSettings()) == STRAIGHT, "with the spins: 0.3 s ahead"
    assert judge(STRAIGHT, wall, settings=ShieldSettings()) != STRAIGHT, "without, it must turn in time: 3 s ahead"
    for bad, field in ((dict(horizon=0.0), "horizon"), (dict(memory_steps=0), "memory_steps")):
        with pytest.raises(ValueError, match=field):
            ShieldSettings(**bad)


def test_boxed_in_it_spins_on_the_spot_or_without_spins_takes_the_arc_that_touches_last():
    boxed = wall_ahead(0.22)  # nearer than the radius plus the spins' margin, not touching
    assert judge(STRAIGHT, boxed, NUM_ACTIONS + 2) in (SPIN_RIGHT, SPIN_LEFT), "every arc touches: a spin"
    assert judge(0, boxed, NUM_ACTIONS + 2) == SPIN_RIGHT, "the hardest right turn blocked: the spin right"
    assert judge(SPIN_LEFT, boxed, NUM_ACTIONS + 2) == SPIN_LEFT, "a spin passes unless the robot touches"
    assert judge(STRAIGHT, boxed) < NUM_ACTIONS, "no spins: an arc all the same"


def test_what_the_lidar_saw_ahead_still_blocks_a_turn_once_it_is_beside_the_robot():
    memory = ScanMemory()
    memory.add(wall_ahead(0.3), np.array([2.0, 1.0, 0.0]))  # facing +x, a wall 0.3 m ahead
    turned = np.array([2.0, 1.0, math.pi / 2])  # a quarter turn left on the spot: the wall is on its right
    beside = memory.around(turned, radius=1.0)
    assert len(beside) == RAYS and np.all(beside[:, 1] < -0.29), "the wall, now on the right, in the robot's frame"
    hardest_right, shield = 0, LidarShield(FAR)
    shield.memory.add(wall_ahead(0.3), np.array([2.0, 1.0, 0.0]))
    assert shield(hardest_right, OPEN, turned, NUM_ACTIONS, False) != hardest_right, "into the unseen wall"
    shield.reset()
    assert shield(hardest_right, OPEN, turned, NUM_ACTIONS, False) == hardest_right, "forgotten: nothing seen"
    memory.clear()
    assert len(memory.around(turned, radius=1.0)) == 0


def test_behind_the_shield_a_random_driver_with_spins_keeps_off_the_walls():
    runs = {
        shielded: evaluate_baseline(
            "random",
            None,
            "validation:slots",
            episodes=6,
            random_start=True,
            max_steps=200,
            spin_in_place=True,
            shield=ShieldSettings() if shielded else None,
        )  # fmt: skip
        for shielded in (False, True)
    }
    assert runs[False]["collision_rate"] >= 0.8 and "shield_override_rate" not in runs[False]
    assert runs[True]["collision_rate"] == 0.0, "not one wall in six episodes of a random driver"
    assert runs[True]["shield"] == asdict(ShieldSettings()) and 0.2 < runs[True]["shield_override_rate"] < 1.0
    assert runs[True]["mean_path_m"] > runs[False]["mean_path_m"], "it drives on instead of ending at a wall"


def test_eval_refuses_a_shield_horizon_without_the_shield_or_one_not_positive(tmp_path):
    alone = CliRunner().invoke(app, ["eval", "--baseline", "random", "--out", str(tmp_path), "--shield-horizon", "1"])
    assert alone.exit_code == 2 and "give --shield too" in alone.output
    argv = ["eval", "--baseline", "random", "--out", str(tmp_path), "--shield", "--shield-horizon", "0"]
    zero = CliRunner().invoke(app, argv)
    assert zero.exit_code == 1 and "shield horizon 0.0" in zero.output and not any(tmp_path.iterdir())


def test_experiments_keep_a_run_behind_the_shield_only_given_the_run(tmp_path):
    root = ["--shield", "--root", str(tmp_path)]
    for argv in (["experiment", "pointnav", *root], ["experiment", "generalization", "--study", "safe-driving", *root]):
        refused = CliRunner().invoke(app, argv)
        assert refused.exit_code == 2 and "give --keep RUN too" in refused.output, refused.output
    assert not any(tmp_path.iterdir()), "nothing started"
