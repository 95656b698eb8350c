"""The navigation task over ROS 2 topics on one ``ROS_DOMAIN_ID``: ``navga3c/Corridor-v0`` (or PointNav)
with the simulator, or a robot, behind DDS.

:class:`Ros2NavEnv` knows only the topics (:class:`~navga3c.ros2.interface.Ros2Topics`); spaces, reward,
labels and episode ends are :class:`~navga3c.envs.base.NavEnvBase`'s, the embedded env's code. A step
publishes the Twist and waits for the set of messages stamped after the previous one; a reset publishes the
start pose on ``/reset_pose`` (again every ``RESEND_S`` until answered) and waits for the set that follows
(any stamp: a fresh simulator's clock starts again). Unlike rospy, DDS allows any number of participants
in a process: several of these envs, on several domains, may live in one process.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from navga3c.envs.base import NavEnvBase, Sensed
from navga3c.ros.fields import sensed
from navga3c.ros2 import DdsError
from navga3c.ros2 import messages as m
from navga3c.ros2.dds import (
    COMMAND_QOS,
    SENSOR_QOS,
    Latest,
    SensorTimeout,
    participant,
    reader,
    stamp_ns,
    wait_matched,
    writer,
)
from navga3c.ros2.interface import Ros2Topics, pose2d_msg, twist_msg
from navga3c.sim.maps import Map

RESEND_S = 1.0  # seconds before a reset pose is published again


class Ros2NavEnv(NavEnvBase):
    """The navigation task on a simulator or robot on DDS domain ``domain``.

    ``timeout`` bounds every wait (discovery, sensor messages) in seconds; ``watchdog`` is called while
    waiting and may raise (the launcher passes one that checks its process). Other keyword arguments are
    :class:`~navga3c.envs.base.NavEnvBase`'s.
    """

    def __init__(
        self,
        map: str | Path | Map = "corridor",
        *,
        domain: int = 0,
        topics: Ros2Topics | None = None,
        timeout: float = 5.0,
        watchdog: Callable[[], None] | None = None,
        **kwargs: Any,
    ) -> None:
        super().__init__(map, **kwargs)
        self.domain, self.topics, self.timeout, self.watchdog = domain, topics or Ros2Topics(), timeout, watchdog
        self._dp = participant(domain)
        self._sensors: Latest | None = None
        self._after: dict[str, int] = {}
        self.connect()

    def connect(self) -> None:
        """(Re)create the readers and writers and wait until the simulator has matched all of them."""
        self.disconnect()
        t = self.topics
        kinds: dict[str, type] = {t.rgb: m.Image, t.depth: m.Image, t.scan: m.LaserScan, t.odom: m.Odometry}
        if t.bumper:
            kinds[t.bumper] = m.Range
        readers = {name: reader(self._dp, name, kind, SENSOR_QOS) for name, kind in kinds.items()}
        self._cmd = writer(self._dp, t.cmd_vel, m.Twist, COMMAND_QOS)
        self._reset_pose = writer(self._dp, t.reset_pose, m.Pose2D, COMMAND_QOS)
        self._sensors = Latest(self._dp, readers, self.domain, last=t.odom)
        wait_matched(list(readers.values()), [self._cmd, self._reset_pose], self.timeout, self.domain, self.watchdog)

    def disconnect(self) -> None:
        """Drop the readers and writers (Cyclone deletes an entity with its last reference)."""
        if self._sensors is not None:
            self._sensors.close()
            self._sensors = None

    # -- NavEnvBase ---------------------------------------------------------------------------------
    def _place(self, pose: tuple[float, float, float]) -> Sensed:
        """Publish the pose until the set that answers it arrives: placing twice is placing once, and a
        simulator that has just (re)started may not have matched the first."""
        self._after = {}  # a fresh simulator's clock starts again
        deadline = time.monotonic() + self.timeout
        while True:
            try:
                return self._publish_and_sense(self._reset_pose, pose2d_msg(pose), min(RESEND_S, self.timeout))
            except SensorTimeout:
                if time.monotonic() + RESEND_S > deadline:
                    raise

    def _command(self, linear: float, angular: float) -> Sensed:
        return self._publish_and_sense(self._cmd, twist_msg(linear, angular), self.timeout)

    def _publish_and_sense(self, out: Any, msg: Any, timeout: float) -> Sensed:
        if self._sensors is None:
            raise DdsError("the environment is closed")
        self._sensors.clear()
        out.write(msg)
        messages = self._sensors.wait(self._after, timeout, self.watchdog)
        self._after = {name: stamp_ns(msg) for name, msg in messages.items()}
        return sensed(messages, self.topics, self.sim_config)

    def close(self) -> None:
        self.disconnect()
