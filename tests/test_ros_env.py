"""RosNavEnv over a real rosmaster and simulator node against the embedded env: same episodes, clear errors."""

import math
import time

import pytest
from parity import assert_same_episodes, rollout
from ros_support import in_process, no_ros_process_survives, require_ros, started, wait_gone  # noqa: F401

require_ros()

from navga3c.envs.mujoco_env import MujocoNavEnv  # noqa: E402
from navga3c.ros import RosError  # noqa: E402
from navga3c.ros.env import RosNavEnv  # noqa: E402
from navga3c.ros.fleet import ManagedRosEnv  # noqa: E402
from navga3c.ros.interface import Topics  # noqa: E402
from navga3c.ros.launcher import RosSim  # noqa: E402

SIZE = 32


def ros_rollout(seed: int, steps: int, base_port: int) -> tuple[list[dict], list[int], int]:
    env = ManagedRosEnv(
        "corridor", image_size=SIZE, random_start=True, max_steps=40, base_port=base_port, spin_in_place=True
    )
    try:
        return rollout(env, seed, steps), env.ros.pids(), env.ros.port
    finally:
        env.close()


def test_ros_env_equals_embedded_env_step_for_step():
    """With the spins in place among the random actions: a Twist of no forward speed drives the same."""
    steps = 150
    ros, pids, _ = in_process(ros_rollout, 3, steps, 11411)
    started(pids)
    embedded_env = MujocoNavEnv("corridor", image_size=SIZE, random_start=True, max_steps=40, spin_in_place=True)
    embedded = rollout(embedded_env, 3, steps)
    embedded_env.close()
    ends = [f["ended"] for f in embedded[1:]]
    assert any(t for t, _ in ends) and any(t for _, t in ends), "the rollout covers collisions and truncations"
    assert_same_episodes(ros, embedded)
    assert not wait_gone(pids), "master and simulator stopped with the env"


def drive_into_wall_without_bumper() -> tuple[int, float, bool, list[int]]:
    no_bumper = Topics(bumper=None)  # a robot without a bumper: contact from the lidar
    env = ManagedRosEnv("corridor", image_size=SIZE, topics=no_bumper, base_port=11431)
    try:
        env.reset(options={"pose": (1.0, 8.0, math.pi / 2)})
        steps, terminated = 0, False
        while not terminated and steps < 200:
            _, reward, terminated, _, info = env.step(10)
            steps += 1
        return steps, reward, info["collision"], env.ros.pids()
    finally:
        env.close()


def test_without_a_bumper_the_lidar_tells_the_collision():
    steps, reward, collided, pids = in_process(drive_into_wall_without_bumper)
    started(pids)
    embedded = MujocoNavEnv("corridor", image_size=SIZE)
    embedded.reset(options={"pose": (1.0, 8.0, math.pi / 2)})
    expected, terminated = 0, False
    while not terminated:
        terminated = embedded.step(10)[2]
        expected += 1
    embedded.close()
    assert collided and reward == -2.0
    assert abs(steps - expected) <= 1, f"lidar contact after {steps} steps, bumper contact after {expected}"


def env_with_wrong_image_size() -> tuple[str, list[int]]:
    with RosSim("corridor", base_port=11441) as sim:  # the node renders 84×84
        env = RosNavEnv("corridor", master_uri=sim.uri, image_size=SIZE, timeout=5.0)
        try:
            env.reset()
        except RosError as err:
            return str(err), sim.pids()
        finally:
            env.close()
    raise AssertionError("a 84×84 camera was accepted by a 32×32 env")


def test_camera_of_another_size_is_a_clear_error():
    message, pids = in_process(env_with_wrong_image_size)
    started(pids)
    assert "/camera/rgb/image_raw" in message and "84×84" in message and "32×32" in message


@pytest.mark.alone
def test_no_master_is_a_clear_error_fast():
    start = time.monotonic()
    with pytest.raises(RosError, match=r"no ROS master answers at http://localhost:11299 within 1 s"):
        RosNavEnv(master_uri="http://localhost:11299", timeout=1.0)  # nothing listens there
    assert time.monotonic() - start < 3.0
    with pytest.raises(RosError, match="not a ROS master URI"):
        RosNavEnv(master_uri="localhost:11311")
