"""A trained policy driving a robot from live topics (the paper's reason for ROS, §I, §II-B), over ROS 1
(:class:`navga3c.ros.drive.RosDriver`) or ROS 2 (:class:`navga3c.ros2.drive.Ros2Driver`).

Camera, odometry and scan in, ``/cmd_vel`` out, as on a real turtlebot. Each control period the node
assembles the observation the network was trained on (``rgb``, ``prev_reward``, ``velocity``,
``prev_action``, the same layout and the same lidar-based reward as the environments), asks the policy
for an action and publishes its Twist. It starts with a stop command and stops the robot when it ends:
after ``steps`` periods, or at the first contact with a wall (bumper, or lidar without one). With
``shield``, every action goes through the lidar safety shield first (:mod:`navga3c.envs.shield`, on the
scan and odometry topics), which replaces one the scan sees blocked.

``period=0`` is lock-step: the next observation is the first set of sensor messages after the command
(the simulator node's way). With ``period > 0`` (a robot), a command is held for that many seconds and
the next observation takes the newest message of each topic.

A policy is any callable ``policy(obs, state) -> (action, state)``; :func:`load_policy` makes one from
a training run.
"""

from __future__ import annotations

import math
import time
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from navga3c.envs.base import observation
from navga3c.envs.shield import LidarShield
from navga3c.envs.signals import RewardConfig, progress_memory, step_reward
from navga3c.envs.tasks import FORWARD_SPEED, NUM_ACTIONS, action_velocities, task_shape
from navga3c.ros import RosError
from navga3c.ros.fields import SensorTopics, contact, image_array, odom_pose_velocity, scan_ranges
from navga3c.sim.scene import SimConfig

NO_GOAL = np.zeros(0, np.float32)  # the wander task has no goal
DRIVE_AREA_M = 60.0  # the coverage reward's ground around the start when no map is known (beyond: its edge)

Policy = Callable[[dict[str, np.ndarray], Any], tuple[int, Any]]


@dataclass
class TrainedPolicy:
    """A policy with its initial recurrent state and the settings it was trained with (``velocities``: what
    each of its actions commands, :func:`navga3c.envs.tasks.action_velocities`)."""

    policy: Policy
    initial_state: Any
    sim: SimConfig = field(default_factory=SimConfig)
    reward: RewardConfig = field(default_factory=RewardConfig)
    velocities: np.ndarray = field(default_factory=lambda: action_velocities(NUM_ACTIONS, stop=False))


def load_policy(run_dir: Path, device: str = "cpu") -> TrainedPolicy:
    """The greedy policy of a training run's latest checkpoint, with the camera size it was trained on."""
    import torch

    from navga3c.evaluation.policies import batch_tensors
    from navga3c.ga3c.trained import load_trained

    net, config = load_trained(run_dir, device=device)
    if config.task != "wander":
        raise ValueError(f"{run_dir}: a {config.task} run; the drive node drives wander-task runs (it has no goal)")

    def policy(obs: dict[str, np.ndarray], state: Any) -> tuple[int, Any]:
        with torch.inference_mode():
            out, state = net(*batch_tensors([obs], device), state)
        return int(out.logits[0, 0].argmax()), state

    velocities = action_velocities(task_shape(config.task, config.spin_in_place).num_actions, stop=False)
    return TrainedPolicy(policy, net.initial_state(1, device), config.sim, config.reward, velocities)


@dataclass
class DriveResult:
    """What a drive did: control periods, metres, whether it ended at a wall, the actions driven and rewards,
    policy state, and how many of the policy's actions the shield replaced."""

    steps: int
    distance: float
    collided: bool
    actions: list[int]
    rewards: list[float]
    state: Any
    overridden: int = 0


class Sensors(Protocol):
    """The latest message of each sensor topic (:class:`navga3c.ros.sync.SensorSync`,
    :class:`navga3c.ros2.dds.Latest`)."""

    def clear(self) -> None: ...
    def wait(
        self, after: dict[str, int], timeout: float, watchdog: Callable[[], None] | None = None, same_stamp: bool = True
    ) -> dict[str, Any]: ...


class Driver(ABC):
    """The drive loop over any middleware: a subclass publishes the commands, ``sensors`` collects the
    camera, odometry, scan (and bumper) messages of ``topics``; ``timeout`` bounds every wait (seconds)."""

    def __init__(
        self, topics: SensorTopics, sensors: Sensors, sim: SimConfig | None, reward: RewardConfig | None, timeout: float
    ) -> None:
        self.topics, self.sim, self.reward = topics, sim or SimConfig(), reward or RewardConfig()
        self.sensors, self.timeout = sensors, timeout
        self._after: dict[str, int] = {}

    @abstractmethod
    def _command(self, linear: float, angular: float) -> None:
        """Publish one velocity command."""

    @staticmethod
    @abstractmethod
    def _stamp_ns(msg: Any) -> int:
        """A message's header stamp in nanoseconds."""

    def _act(self, linear: float, angular: float, period: float) -> dict[str, Any]:
        """Publish a command and return the sensor messages that follow it: the next lock-step set
        (``period=0``), or once the command has been held ``period`` s, the newest message of each topic."""
        sent = time.monotonic()
        if period == 0:
            self.sensors.clear()  # only what answers this command
        self._command(linear, angular)
        time.sleep(max(0.0, sent + period - time.monotonic()))
        messages = self.sensors.wait(self._after, self.timeout, same_stamp=False)
        self._after = {name: self._stamp_ns(m) for name, m in messages.items()}
        return messages

    def _observation(
        self, messages: dict[str, Any], reward: float, action: int | None, actions: int
    ) -> dict[str, np.ndarray]:
        rgb = image_array(messages[self.topics.rgb], self.topics.rgb)
        expected = (self.sim.image_height, self.sim.image_width, 3)
        if rgb.shape != expected:
            raise RosError(f"{self.topics.rgb}: a {rgb.shape} image; the policy was trained on {expected}")
        _, velocity = odom_pose_velocity(messages[self.topics.odom])
        return observation(rgb, velocity, reward, action, NO_GOAL, actions)

    def drive(self, trained: TrainedPolicy, steps: int, period: float = 0.0, shield: bool = False) -> DriveResult:
        """Drive for at most ``steps`` control periods (see the module docstring), behind the lidar safety
        shield if ``shield``; the robot is stopped after."""
        if steps < 1 or period < 0:
            raise ValueError(f"steps must be ≥ 1 and period ≥ 0, got steps={steps}, period={period}")
        t, nominal = self.topics, FORWARD_SPEED * self.sim.control_period
        state, actions, rewards, distance, collided = trained.initial_state, [], [], 0.0, False
        choices, overridden = len(trained.velocities), 0
        guard = LidarShield() if shield else None
        try:
            messages = self._act(0.0, 0.0, period)
            obs = self._observation(messages, 0.0, None, choices)
            pose, _ = odom_pose_velocity(messages[t.odom])
            progress = progress_memory(trained.reward)  # no map here: a square of ground around the start
            ox, oy = pose[0] - DRIVE_AREA_M / 2, pose[1] - DRIVE_AREA_M / 2
            progress.reset(pose[0] - ox, pose[1] - oy, np.ones((1, 1), bool), DRIVE_AREA_M)
            ranges = scan_ranges(messages[t.scan])
            for _ in range(steps):
                action, state = trained.policy(obs, state)
                if not 0 <= int(action) < choices:
                    raise ValueError(f"the policy chose action {action!r}; actions are 0..{choices - 1}")
                action = int(action)
                if guard is not None:
                    safe = guard(action, ranges, pose, choices, stop=False)
                    action, overridden = safe, overridden + (safe != action)
                forward, angular = trained.velocities[action]
                messages = self._act(float(forward), float(angular), period)
                actions.append(action)
                before, (pose, _) = pose, odom_pose_velocity(messages[t.odom])
                moved = math.hypot(pose[0] - before[0], pose[1] - before[1])
                ranges = scan_ranges(messages[t.scan])
                collided = contact(messages, t, ranges, self.sim.robot_radius)
                reward = step_reward(
                    moved, nominal, progress.visit(pose[0] - ox, pose[1] - oy), ranges, collided, self.sim.robot_radius,
                    trained.reward,
                )  # fmt: skip
                rewards.append(reward)
                distance += moved
                obs = self._observation(messages, reward, action, choices)
                if collided:
                    break
        finally:
            self._command(0.0, 0.0)
        return DriveResult(len(actions), distance, collided, actions, rewards, state, overridden)
