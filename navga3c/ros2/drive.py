"""The ROS 2 drive node: :class:`~navga3c.ros.driving.Driver` over DDS on one ``ROS_DOMAIN_ID`` (camera, odometry,
scan in with ROS 2's sensor-data QoS, best effort, as a robot's drivers publish them; ``/cmd_vel`` out, reliable)."""

from __future__ import annotations

from typing import Any

from navga3c.envs.signals import RewardConfig
from navga3c.ros.driving import Driver
from navga3c.ros2 import messages as m
from navga3c.ros2.dds import COMMAND_QOS, SENSOR_DATA_QOS, Latest, participant, reader, stamp_ns, wait_matched, writer
from navga3c.ros2.interface import Ros2Topics, twist_msg
from navga3c.sim.scene import SimConfig


class Ros2Driver(Driver):
    """A drive node on DDS domain ``domain``."""

    def __init__(
        self,
        domain: int,
        topics: Ros2Topics | None = None,
        sim: SimConfig | None = None,
        reward: RewardConfig | None = None,
        timeout: float = 5.0,
    ) -> None:
        t = topics or Ros2Topics()
        self._dp = participant(domain)
        kinds: dict[str, type] = {t.rgb: m.Image, t.odom: m.Odometry, t.scan: m.LaserScan}
        if t.bumper:
            kinds[t.bumper] = m.Range
        readers = {name: reader(self._dp, name, kind, SENSOR_DATA_QOS) for name, kind in kinds.items()}
        self._latest = Latest(self._dp, readers, domain)
        super().__init__(t, self._latest, sim, reward, timeout)
        self._cmd = writer(self._dp, t.cmd_vel, m.Twist, COMMAND_QOS)
        wait_matched(list(readers.values()), [self._cmd], timeout, domain)

    def _command(self, linear: float, angular: float) -> None:
        self._cmd.write(twist_msg(linear, angular))

    @staticmethod
    def _stamp_ns(msg: Any) -> int:
        return stamp_ns(msg)

    def close(self) -> None:
        self._latest.close()
