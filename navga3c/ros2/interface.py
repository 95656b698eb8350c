"""The simulator's ROS 2 interface: topic names and arrays → ROS 2 messages.

==========================  ========================  ==================================================
``/cmd_vel``                geometry_msgs/Twist       in (reliable): ``linear.x`` m/s, ``angular.z`` rad/s
``/reset_pose``             geometry_msgs/Pose2D      in (reliable): place the robot at rest at (x, y, theta)
``/camera/image_raw``       sensor_msgs/Image         out: ``rgb8``
``/camera/depth/image_raw`` sensor_msgs/Image         out: ``32FC1``, z-depth in metres
``/scan``                   sensor_msgs/LaserScan     out: right to left, ``angle_min = -fov/2``
``/odom``                   nav_msgs/Odometry         out: pose in the ``odom`` frame, body-frame twist
``/bumper``                 sensor_msgs/Range         out: contact with a wall during the last period
``/tf``                     tf2_msgs/TFMessage        out: ``odom`` → ``base_footprint``
``/clock``                  rosgraph_msgs/Clock       out: simulated time
==========================  ========================  ==================================================

The same conventions as ROS 1's (:mod:`navga3c.ros.fields`); every message of one control period carries
one stamp. Resetting is a topic, not a service: ROS 2 services over ``rmw_cyclonedds_cpp`` carry a
middleware-specific request header that cannot be checked here without a ROS 2 installation.
"""

from __future__ import annotations

import numpy as np
from pydantic import BaseModel, ConfigDict

from navga3c.ros.fields import (
    BASE_FRAME,
    ODOM_FRAME,
    SCAN_FRAME,
    bumper_fields,
    image_fields,
    scan_fields,
    yaw_quaternion,
)
from navga3c.ros2 import messages as m


class Ros2Topics(BaseModel):
    """Names of the ROS 2 topics; ``bumper=None`` for a robot without one (collision from the lidar)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    cmd_vel: str = "/cmd_vel"
    reset_pose: str = "/reset_pose"
    rgb: str = "/camera/image_raw"
    depth: str = "/camera/depth/image_raw"
    scan: str = "/scan"
    odom: str = "/odom"
    bumper: str | None = "/bumper"
    tf: str = "/tf"
    clock: str = "/clock"


def time_msg(ns: int) -> m.Time:
    return m.Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def header(ns: int, frame: str) -> m.Header:
    return m.Header(stamp=time_msg(ns), frame_id=frame)


def image_msg(array: np.ndarray, ns: int, frame: str) -> m.Image:
    fields = image_fields(array)
    fields["data"] = np.frombuffer(fields["data"], np.uint8)
    return m.Image(header=header(ns, frame), **fields)


def scan_msg(ranges: np.ndarray, fov: float, range_max: float, period: float, ns: int) -> m.LaserScan:
    ranges32 = np.asarray(ranges, np.float32)  # numpy arrays for the IDL sequences (navga3c.ros2.messages)
    fields = scan_fields(ranges, fov, range_max, period)
    return m.LaserScan(header=header(ns, SCAN_FRAME), ranges=ranges32, **fields)  # type: ignore[arg-type]


def _pose(pose: np.ndarray) -> tuple[m.Point, m.Quaternion]:
    z, w = yaw_quaternion(float(pose[2]))
    return m.Point(x=float(pose[0]), y=float(pose[1])), m.Quaternion(z=z, w=w)


def odom_msg(pose: np.ndarray, velocity: np.ndarray, ns: int) -> m.Odometry:
    position, orientation = _pose(pose)
    twist = m.Twist(linear=m.Vector3(x=float(velocity[0])), angular=m.Vector3(z=float(velocity[1])))
    return m.Odometry(
        header=header(ns, ODOM_FRAME),
        child_frame_id=BASE_FRAME,
        pose=m.PoseWithCovariance(pose=m.Pose(position=position, orientation=orientation)),
        twist=m.TwistWithCovariance(twist=twist),
    )


def tf_msg(pose: np.ndarray, ns: int) -> m.TFMessage:
    """The ``odom`` → ``base_footprint`` transform of a planar pose."""
    position, rotation = _pose(pose)
    translation = m.Vector3(x=position.x, y=position.y)
    transform = m.Transform(translation=translation, rotation=rotation)
    stamped = m.TransformStamped(header(ns, ODOM_FRAME), BASE_FRAME, transform)
    return m.TFMessage(transforms=[stamped])  # type: ignore[arg-type]


def bumper_msg(contact: bool, ns: int) -> m.Range:
    return m.Range(header=header(ns, BASE_FRAME), **bumper_fields(contact))


def twist_msg(linear: float, angular: float) -> m.Twist:
    return m.Twist(linear=m.Vector3(x=float(linear)), angular=m.Vector3(z=float(angular)))


def pose2d_msg(pose: tuple[float, float, float]) -> m.Pose2D:
    return m.Pose2D(x=float(pose[0]), y=float(pose[1]), theta=float(pose[2]))
