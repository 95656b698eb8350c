"""The ROS 1 drive node: :class:`~navga3c.ros.driving.Driver` on rospy (camera, odometry, scan in; ``/cmd_vel``
out, as on a real turtlebot)."""

from __future__ import annotations

from typing import Any

from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from sensor_msgs.msg import Image, LaserScan, Range

from navga3c.envs.signals import RewardConfig
from navga3c.ros.driving import Driver
from navga3c.ros.interface import Topics, twist_msg
from navga3c.ros.master import init_process_node
from navga3c.ros.sync import SensorSync, lockstep_publisher
from navga3c.sim.scene import SimConfig


class RosDriver(Driver):
    """A drive node on the ROS master at ``master_uri``: subscriptions and the ``/cmd_vel`` publisher."""

    def __init__(
        self,
        master_uri: str,
        topics: Topics | None = None,
        sim: SimConfig | None = None,
        reward: RewardConfig | None = None,
        timeout: float = 5.0,
    ) -> None:
        t = topics or Topics()
        init_process_node(master_uri, "navga3c_drive", timeout=timeout)
        kinds: dict[str, type] = {t.rgb: Image, t.odom: Odometry, t.scan: LaserScan}
        if t.bumper:
            kinds[t.bumper] = Range
        self._sync = SensorSync(kinds, master_uri)
        super().__init__(t, self._sync, sim, reward, timeout)
        self._cmd = lockstep_publisher(t.cmd_vel, Twist)
        self._sync.wait_connected([self._cmd], timeout)

    def _command(self, linear: float, angular: float) -> None:
        self._cmd.publish(twist_msg(linear, angular))

    @staticmethod
    def _stamp_ns(msg: Any) -> int:
        return int(msg.header.stamp.to_nsec())

    def close(self) -> None:
        self._sync.unregister()
        self._cmd.unregister()
