"""The simulator's ROS interface: a Gazebo turtlebot's topics and services, and message ↔ array conversion.

The paper's environment talks to Gazebo over ROS (§II-B), so that the same code can drive a real robot.
These are the names (configurable, :class:`Topics`) and the message types, all standard ones from
Debian's packages:

==========================  =====================  ==============================================
``/cmd_vel``                geometry_msgs/Twist    in: ``linear.x`` m/s, ``angular.z`` rad/s
``/camera/rgb/image_raw``   sensor_msgs/Image      out: ``rgb8``
``/camera/depth/image_raw`` sensor_msgs/Image      out: ``32FC1``, z-depth in metres
``/scan``                   sensor_msgs/LaserScan  out: right to left, ``angle_min = -fov/2``
``/odom``                   nav_msgs/Odometry      out: pose in the map frame, body-frame twist
``/bumper``                 sensor_msgs/Range      out: contact with a wall during the last period
``/clock``                  rosgraph_msgs/Clock    out: simulated time
``/reset_pose``             geometry_msgs/Pose2D   in: place the robot at rest at (x, y, theta)
``/reset_simulation``       std_srvs/Empty         place the robot at rest at the map's start pose
``/pause_physics``          std_srvs/Empty         hold commands until ``/unpause_physics``
==========================  =====================  ==============================================

What the messages hold (encodings, frames, the bumper's REP 117 convention) is
:mod:`navga3c.ros.fields`, shared with ROS 2. Every message of one control period carries the same stamp.
"""

from __future__ import annotations

import numpy as np
from pydantic import BaseModel, ConfigDict

from navga3c.ros import require_ros
from navga3c.ros.fields import (
    BASE_FRAME,
    ODOM_FRAME,
    SCAN_FRAME,
    bumper_fields,
    image_fields,
    scan_fields,
    yaw_quaternion,
)

require_ros()

import genpy  # noqa: E402
from geometry_msgs.msg import Pose2D, Twist  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from sensor_msgs.msg import Image, LaserScan, Range  # noqa: E402


class Topics(BaseModel):
    """Names of the topics and services; ``bumper=None`` for a robot without one (collision from the lidar)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    cmd_vel: str = "/cmd_vel"
    rgb: str = "/camera/rgb/image_raw"
    depth: str = "/camera/depth/image_raw"
    scan: str = "/scan"
    odom: str = "/odom"
    bumper: str | None = "/bumper"
    clock: str = "/clock"
    reset_pose: str = "/reset_pose"
    reset: str = "/reset_simulation"
    pause: str = "/pause_physics"
    unpause: str = "/unpause_physics"


def stamp_of(ns: int) -> genpy.Time:
    return genpy.Time(ns // 1_000_000_000, ns % 1_000_000_000)


def image_msg(array: np.ndarray, stamp: genpy.Time, frame: str) -> Image:
    """An ``rgb8`` Image from uint8 H×W×3 or a ``32FC1`` Image from float32 H×W."""
    msg = Image(**image_fields(array))
    msg.header.stamp, msg.header.frame_id = stamp, frame
    return msg


def scan_msg(ranges: np.ndarray, fov: float, range_max: float, period: float, stamp: genpy.Time) -> LaserScan:
    """A LaserScan of ``ranges`` spread evenly over ``fov`` radians, right (``-fov/2``) to left."""
    msg = LaserScan(ranges=ranges.tolist(), **scan_fields(ranges, fov, range_max, period))
    msg.header.stamp, msg.header.frame_id = stamp, SCAN_FRAME
    return msg


def odom_msg(pose: np.ndarray, velocity: np.ndarray, stamp: genpy.Time) -> Odometry:
    """Odometry of a planar pose (x, y, yaw) and body-frame velocity (forward, angular)."""
    msg = Odometry(child_frame_id=BASE_FRAME)
    msg.header.stamp, msg.header.frame_id = stamp, ODOM_FRAME
    msg.pose.pose.position.x, msg.pose.pose.position.y = float(pose[0]), float(pose[1])
    msg.pose.pose.orientation.z, msg.pose.pose.orientation.w = yaw_quaternion(float(pose[2]))
    msg.twist.twist.linear.x, msg.twist.twist.angular.z = float(velocity[0]), float(velocity[1])
    return msg


def bumper_msg(contact: bool, stamp: genpy.Time) -> Range:
    msg = Range(**bumper_fields(contact))
    msg.header.stamp, msg.header.frame_id = stamp, BASE_FRAME
    return msg


def twist_msg(linear: float, angular: float) -> Twist:
    msg = Twist()
    msg.linear.x, msg.angular.z = float(linear), float(angular)
    return msg


def pose2d_msg(pose: tuple[float, float, float]) -> Pose2D:
    return Pose2D(x=float(pose[0]), y=float(pose[1]), theta=float(pose[2]))
