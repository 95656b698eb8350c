"""The navigation task over ROS topics: the paper's Gym environment on top of Gazebo (§II-B, Fig. 2).

:class:`RosNavEnv` knows only topics and services (:class:`~navga3c.ros.interface.Topics`), so the same
class drives the simulator node, a Gazebo turtlebot with that interface, or a robot. Spaces, reward,
labels and episode ends are :class:`~navga3c.envs.base.NavEnvBase`'s, the embedded env's code.

A step publishes the Twist and waits for the set of sensor messages stamped after the previous one
(:class:`~navga3c.ros.sync.SensorSync`); a reset publishes the start pose on ``/reset_pose`` and waits
for the set that follows (any stamp: a fresh simulator's clock starts again). Collisions come from the
bumper (contact, as in the embedded env); with ``topics.bumper=None`` (a robot without one) the robot is
taken to have hit a wall when the nearest lidar range is within
``navga3c.ros.fields.LIDAR_CONTACT_MARGIN`` of its radius.

rospy allows one node per process, on one master: one :class:`RosNavEnv` lives in each process.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import rospy
from geometry_msgs.msg import Pose2D, Twist
from nav_msgs.msg import Odometry
from sensor_msgs.msg import Image, LaserScan, Range

from navga3c.envs.base import NavEnvBase, Sensed
from navga3c.ros import RosError
from navga3c.ros.fields import sensed
from navga3c.ros.interface import Topics, pose2d_msg, twist_msg
from navga3c.ros.master import init_process_node
from navga3c.ros.sync import SensorSync, lockstep_publisher
from navga3c.sim.maps import Map

_active: RosNavEnv | None = None  # the one open environment of this process


class RosNavEnv(NavEnvBase):
    """The navigation task on a simulator or robot behind the ROS master at ``master_uri``.

    ``timeout`` bounds every wait (master, connections, sensor messages) in seconds; ``watchdog`` is
    called while waiting and may raise (the launcher passes one that checks its processes).
    Other keyword arguments are :class:`~navga3c.envs.base.NavEnvBase`'s.
    """

    def __init__(
        self,
        map: str | Path | Map = "corridor",
        *,
        master_uri: str = "http://localhost:11311",
        topics: Topics | None = None,
        timeout: float = 5.0,
        watchdog: Callable[[], None] | None = None,
        home: Path | None = None,
        **kwargs: Any,
    ) -> None:
        super().__init__(map, **kwargs)
        global _active
        if _active is not None:
            raise RosError(
                f"this process already has an open RosNavEnv (master {_active.master_uri}); rospy allows one "
                "node per process: close it or run each environment in its own process"
            )
        self.master_uri: str = master_uri
        self.topics, self.timeout, self.watchdog = topics or Topics(), timeout, watchdog
        init_process_node(master_uri, "navga3c_env", timeout=timeout, home=home)
        self._after: dict[str, int] = {}
        self._sensors: SensorSync | None = None
        self._publishers: list[rospy.Publisher] = []
        try:
            self.connect()
        except BaseException:
            self.disconnect()
            raise
        _active = self

    def connect(self) -> None:
        """(Re)create the publishers and subscriptions and wait until the simulator is connected to all.

        Call it again after the master was restarted: a new master knows nothing of the old registrations.
        """
        self.disconnect()
        t = self.topics
        sensors: dict[str, type] = {t.rgb: Image, t.depth: Image, t.scan: LaserScan, t.odom: Odometry}
        if t.bumper:
            sensors[t.bumper] = Range
        self._sensors = SensorSync(sensors, self.master_uri)
        self._cmd = lockstep_publisher(t.cmd_vel, Twist)
        self._reset_pose = lockstep_publisher(t.reset_pose, Pose2D)
        self._publishers = [self._cmd, self._reset_pose]
        self._sensors.wait_connected(self._publishers, self.timeout, self.watchdog)

    def disconnect(self) -> None:
        if self._sensors is not None:
            self._sensors.unregister()
            self._sensors = None
        for publisher in self._publishers:
            publisher.unregister()
        self._publishers = []

    # -- NavEnvBase ---------------------------------------------------------------------------------
    def _place(self, pose: tuple[float, float, float]) -> Sensed:
        self._after = {}  # a fresh simulator's clock starts again
        return self._publish_and_sense(self._reset_pose, pose2d_msg(pose))

    def _command(self, linear: float, angular: float) -> Sensed:
        return self._publish_and_sense(self._cmd, twist_msg(linear, angular))

    def _publish_and_sense(self, publisher: rospy.Publisher, msg: Any) -> Sensed:
        if self._sensors is None:
            raise RosError("the environment is closed")
        self._sensors.clear()
        publisher.publish(msg)
        messages = self._sensors.wait(self._after, self.timeout, self.watchdog)
        self._after = {name: m.header.stamp.to_nsec() for name, m in messages.items()}
        return sensed(messages, self.topics, self.sim_config)

    def close(self) -> None:
        global _active
        self.disconnect()
        if _active is self:
            _active = None
