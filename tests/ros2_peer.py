"""A DDS participant that is not the project's: its own declarations of the ROS 2 Jazzy messages it uses (from
the .msg definitions of geometry_msgs, nav_msgs, sensor_msgs, std_msgs, builtin_interfaces), nothing imported
from navga3c. Run as ``python ros2_peer.py DOMAIN STEPS``; it subscribes to rt/scan and rt/odom, publishes
rt/cmd_vel (forward, turning) STEPS times, and prints as JSON what it saw. The DDS configuration comes from
``CYCLONEDDS_URI`` (the test gives it one of its own, loopback only).
"""

import json
import sys
import time
from dataclasses import dataclass, field

from cyclonedds.core import Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.idl import IdlStruct
from cyclonedds.idl.types import array, float32, float64, int32, sequence, uint32
from cyclonedds.pub import DataWriter
from cyclonedds.qos import Policy
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration


@dataclass
class Stamp(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: int32
    nanosec: uint32


@dataclass
class StdHeader(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Stamp
    frame_id: str


@dataclass
class Vec3(IdlStruct, typename="geometry_msgs::msg::dds_::Vector3_"):
    x: float64
    y: float64
    z: float64


@dataclass
class Pt(IdlStruct, typename="geometry_msgs::msg::dds_::Point_"):
    x: float64
    y: float64
    z: float64


@dataclass
class Quat(IdlStruct, typename="geometry_msgs::msg::dds_::Quaternion_"):
    x: float64
    y: float64
    z: float64
    w: float64


@dataclass
class Velocity(IdlStruct, typename="geometry_msgs::msg::dds_::Twist_"):
    linear: Vec3
    angular: Vec3


@dataclass
class PoseMsg(IdlStruct, typename="geometry_msgs::msg::dds_::Pose_"):
    position: Pt
    orientation: Quat


@dataclass
class PoseCov(IdlStruct, typename="geometry_msgs::msg::dds_::PoseWithCovariance_"):
    pose: PoseMsg
    covariance: array[float64, 36]


@dataclass
class TwistCov(IdlStruct, typename="geometry_msgs::msg::dds_::TwistWithCovariance_"):
    twist: Velocity
    covariance: array[float64, 36]


@dataclass
class Odom(IdlStruct, typename="nav_msgs::msg::dds_::Odometry_"):
    header: StdHeader
    child_frame_id: str
    pose: PoseCov
    twist: TwistCov


@dataclass
class Scan(IdlStruct, typename="sensor_msgs::msg::dds_::LaserScan_"):
    header: StdHeader
    angle_min: float32
    angle_max: float32
    angle_increment: float32
    time_increment: float32
    scan_time: float32
    range_min: float32
    range_max: float32
    ranges: sequence[float32] = field(default_factory=list)
    intensities: sequence[float32] = field(default_factory=list)


def main(domain: int, steps: int) -> None:
    dp = DomainParticipant(domain)
    sensor_qos = Qos(Policy.Reliability.BestEffort, Policy.History.KeepLast(5))  # ROS 2's sensor-data profile
    odom = DataReader(dp, Topic(dp, "rt/odom", Odom), qos=sensor_qos)
    scan = DataReader(dp, Topic(dp, "rt/scan", Scan), qos=sensor_qos)
    cmd = DataWriter(dp, Topic(dp, "rt/cmd_vel", Velocity), qos=Qos(Policy.Reliability.Reliable(duration(seconds=1))))
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and not (
        odom.get_subscription_matched_status().current_count and cmd.get_publication_matched_status().current_count
    ):
        time.sleep(0.01)
    poses, scans = [], []
    for _ in range(steps):
        cmd.write(Velocity(Vec3(0.3, 0.0, 0.0), Vec3(0.0, 0.0, 0.2)))
        until = time.monotonic() + 2
        while time.monotonic() < until:
            got = odom.take(N=10)
            scans += [len(s.ranges) for s in scan.take(N=10)]
            if got:
                poses += [(o.pose.pose.position.x, o.pose.pose.position.y, o.header.stamp.sec, o.header.stamp.nanosec)
                          for o in got]  # fmt: skip
                break
            time.sleep(0.002)
    time.sleep(0.2)
    scans += [len(s.ranges) for s in scan.take(N=10)]
    print(json.dumps({
        "odom_publishers": odom.get_subscription_matched_status().current_count,
        "cmd_subscribers": cmd.get_publication_matched_status().current_count,
        "poses": poses, "scans": scans,
    }))  # fmt: skip


if __name__ == "__main__":
    main(int(sys.argv[1]), int(sys.argv[2]))
