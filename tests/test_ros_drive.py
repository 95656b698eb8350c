"""The drive node with scripted policies against the simulator node, and ``navga3c ros-drive``'s errors."""

import time
from pathlib import Path

import pytest
from ros_support import in_process, no_ros_process_survives, require_ros, started  # noqa: F401
from typer.testing import CliRunner

require_ros()

from navga3c.cli import app  # noqa: E402
from navga3c.ros.drive import RosDriver  # noqa: E402
from navga3c.ros.driving import TrainedPolicy  # noqa: E402
from navga3c.ros.launcher import RosSim  # noqa: E402
from navga3c.sim.scene import SimConfig  # noqa: E402

SIM = SimConfig(image_width=32, image_height=32)


class TurnThenStraight:
    """Turn left for ``turns`` steps (a quarter turn: facing the west wall from the start), then go straight.

    The state is the list of observations seen, so the test can check what the policy was given.
    """

    def __init__(self, turns: int) -> None:
        self.turns = turns

    def __call__(self, obs: dict, seen: list) -> tuple[int, list]:
        seen = [*seen, obs]
        return (20 if len(seen) <= self.turns else 10), seen


def drive_scripted() -> dict:
    import rospy
    from std_srvs.srv import Empty

    with RosSim("corridor", sim=SIM, base_port=11511) as sim:
        driver = RosDriver(sim.uri, sim=SIM)
        try:
            policy = TrainedPolicy(TurnThenStraight(15), [], sim=SIM)
            into_wall = driver.drive(policy, steps=200)
            rospy.ServiceProxy("/reset_simulation", Empty)()  # back to the start, away from the wall
            shielded = driver.drive(TrainedPolicy(TurnThenStraight(15), [], sim=SIM), steps=100, shield=True)
            rospy.ServiceProxy("/reset_simulation", Empty)()
            clock = time.monotonic()
            paced = driver.drive(TrainedPolicy(lambda obs, n: (0, n + 1), 0, sim=SIM), steps=10, period=0.03)
            paced_s = time.monotonic() - clock
            with pytest.raises(ValueError, match="the policy chose action 21; actions are 0..20"):
                driver.drive(TrainedPolicy(lambda obs, state: (21, state), None, sim=SIM), steps=3)
            return {
                "pids": sim.pids(),
                "into_wall": into_wall,
                "shielded": shielded,
                "paced": paced,
                "paced_s": paced_s,
            }
        finally:
            driver.close()


def test_drive_node_runs_a_policy_on_live_topics_until_a_wall():
    result = in_process(drive_scripted)
    started(result["pids"])
    run = result["into_wall"]
    assert run.collided and 15 < run.steps < 60, "a quarter turn, then straight into the west wall"
    assert run.actions[:15] == [20] * 15 and set(run.actions[15:]) == {10}
    shielded = result["shielded"]
    assert not shielded.collided and shielded.steps == 100, "behind the shield the same policy keeps off the wall"
    assert 0 < shielded.overridden < 100 and shielded.actions[:15] == [20] * 15, "only the blocked actions replaced"
    seen = run.state
    assert len(seen) == run.steps
    assert seen[0]["prev_action"].sum() == 0 and seen[0]["prev_reward"][0] == 0, "the first observation is a reset"
    for obs, previous in zip(seen[1:], run.actions, strict=False):
        assert obs["rgb"].shape == (32, 32, 3) and obs["prev_action"][previous] == 1
    assert seen[5]["velocity"][1] == pytest.approx(1.05, abs=0.05), "odometry reports the left turn"
    assert seen[-1]["velocity"][0] == pytest.approx(0.2, abs=0.02)
    assert run.rewards[-1] == -2.0 and min(run.rewards[:-1]) > -0.1, "the lidar-based reward, the wall's penalty last"
    for obs, reward in zip(seen[1:], run.rewards, strict=False):
        assert obs["prev_reward"][0] == pytest.approx(reward)
    assert run.distance == pytest.approx(0.02 * run.steps, rel=0.1)
    paced = result["paced"]
    assert paced.steps == 10 and paced.state == 10 and not paced.collided
    assert result["paced_s"] >= 10 * 0.03


def drive_trained(run_dir: Path) -> dict:
    from navga3c.ros.driving import load_policy

    trained = load_policy(run_dir)
    with RosSim("corridor", sim=trained.sim, base_port=11531) as sim:
        driver = RosDriver(sim.uri, sim=trained.sim)
        try:
            run = driver.drive(trained, steps=30)
            # Plain values only: the LSTM state's tensors would cross processes through a socket that the
            # child removes when it exits.
            return {"pids": sim.pids(), "steps": run.steps, "actions": run.actions, "collided": run.collided,
                    "size": trained.sim.image_width}  # fmt: skip
        finally:
            driver.close()


def test_ros_drive_runs_a_trained_checkpoint(tmp_path: Path):
    from navga3c.ga3c.config import TrainConfig
    from navga3c.ga3c.server import GA3C

    run_dir = tmp_path / "run"
    config = TrainConfig(model="d2p", frames=200, image_size=32, agents=2, predictors=1, trainers=1, unroll=10)
    GA3C(config, run_dir).run()
    result = in_process(drive_trained, run_dir)
    started(result["pids"])
    assert result["size"] == 32, "the camera size the run was trained with"
    assert 0 < result["steps"] <= 30 and all(0 <= a < 21 for a in result["actions"])
    assert result["steps"] == 30 or result["collided"]


def test_ros_drive_without_a_checkpoint_is_a_clear_error(tmp_path: Path):
    result = CliRunner().invoke(app, ["ros-drive", str(tmp_path / "nowhere")])
    assert result.exit_code == 1
    assert "no such run folder" in result.output and "nowhere" in result.output
