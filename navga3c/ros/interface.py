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

The bumper is a fixed-distance ranger as ``sensor_msgs/Range`` defines it (REP 117):
``min_range == max_range == 0`` and ``range = -inf`` on contact, ``+inf`` otherwise. Every message of
one control period carries the same stamp.
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import BaseModel, ConfigDict

from navga3c.ros import RosError, require_ros

require_ros()

import genpy  # noqa: E402
from geometry_msgs.msg import Pose2D, Twist  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from sensor_msgs.msg import Image, LaserScan, Range  # noqa: E402

ODOM_FRAME, BASE_FRAME = "odom", "base_footprint"
RGB_FRAME, DEPTH_FRAME, SCAN_FRAME = "camera_rgb_optical_frame", "camera_depth_optical_frame", "base_scan"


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
    if array.dtype == np.uint8 and array.ndim == 3 and array.shape[2] == 3:
        encoding, channels = "rgb8", 3
    elif array.dtype == np.float32 and array.ndim == 2:
        encoding, channels = "32FC1", 1
    else:
        raise ValueError(f"no image encoding for an array of {array.dtype} with shape {array.shape}")
    msg = Image(height=array.shape[0], width=array.shape[1], encoding=encoding, is_bigendian=0)
    msg.header.stamp, msg.header.frame_id = stamp, frame
    msg.step = array.shape[1] * channels * array.itemsize
    msg.data = np.ascontiguousarray(array).astype(array.dtype.newbyteorder("<"), copy=False).tobytes()
    return msg


def image_array(msg: Image, topic: str) -> np.ndarray:
    """uint8 H×W×3 from ``rgb8``, float32 H×W from ``32FC1`` (rows padded to ``step`` allowed)."""
    formats: dict[str, tuple[np.dtype, int]] = {"rgb8": (np.dtype(np.uint8), 3), "32FC1": (np.dtype(np.float32), 1)}
    if msg.encoding not in formats:
        raise RosError(f"{topic}: image encoding {msg.encoding!r} is not supported (expected rgb8 or 32FC1)")
    dtype, channels = formats[msg.encoding]
    dtype = dtype.newbyteorder(">" if msg.is_bigendian else "<")
    row = msg.width * channels * dtype.itemsize
    if msg.step < row or len(msg.data) < msg.step * msg.height:
        raise RosError(f"{topic}: {len(msg.data)} bytes do not hold a {msg.width}×{msg.height} {msg.encoding} image")
    rows = np.frombuffer(msg.data, np.uint8, msg.step * msg.height).reshape(msg.height, msg.step)[:, :row]
    pixels = rows.copy().view(dtype).astype(dtype.newbyteorder("="), copy=False)
    return pixels.reshape(msg.height, msg.width, channels) if channels == 3 else pixels.reshape(msg.height, msg.width)


def scan_msg(ranges: np.ndarray, fov: float, range_max: float, period: float, stamp: genpy.Time) -> LaserScan:
    """A LaserScan of ``ranges`` spread evenly over ``fov`` radians, right (``-fov/2``) to left."""
    msg = LaserScan(angle_min=-fov / 2, angle_max=fov / 2, angle_increment=fov / max(len(ranges) - 1, 1))
    msg.header.stamp, msg.header.frame_id = stamp, SCAN_FRAME
    msg.scan_time, msg.range_min, msg.range_max = period, 0.0, range_max
    msg.ranges = ranges.tolist()
    return msg


def scan_ranges(msg: LaserScan) -> np.ndarray:
    """Ranges in metres; no return (``inf``, NaN or beyond ``range_max``) reads ``range_max``, as in the simulator."""
    ranges = np.asarray(msg.ranges, dtype=np.float64)
    return np.where(np.isfinite(ranges) & (ranges <= msg.range_max), ranges, msg.range_max)


def odom_msg(pose: np.ndarray, velocity: np.ndarray, stamp: genpy.Time) -> Odometry:
    """Odometry of a planar pose (x, y, yaw) and body-frame velocity (forward, angular)."""
    msg = Odometry(child_frame_id=BASE_FRAME)
    msg.header.stamp, msg.header.frame_id = stamp, ODOM_FRAME
    msg.pose.pose.position.x, msg.pose.pose.position.y = float(pose[0]), float(pose[1])
    msg.pose.pose.orientation.z = math.sin(pose[2] / 2)
    msg.pose.pose.orientation.w = math.cos(pose[2] / 2)
    msg.twist.twist.linear.x, msg.twist.twist.angular.z = float(velocity[0]), float(velocity[1])
    return msg


def odom_pose_velocity(msg: Odometry) -> tuple[np.ndarray, np.ndarray]:
    """(x, y, yaw) with yaw in (-π, π], and (forward, angular) velocity."""
    p, q, t = msg.pose.pose.position, msg.pose.pose.orientation, msg.twist.twist
    yaw = math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z))
    return np.array([p.x, p.y, yaw]), np.array([t.linear.x, t.angular.z])


def bumper_msg(contact: bool, stamp: genpy.Time) -> Range:
    msg = Range(radiation_type=Range.INFRARED, field_of_view=2 * math.pi, min_range=0.0, max_range=0.0)
    msg.header.stamp, msg.header.frame_id = stamp, BASE_FRAME
    msg.range = -math.inf if contact else math.inf
    return msg


def bumper_contact(msg: Range) -> bool:
    """Whether a fixed-distance ranger (REP 117: ``-inf`` detected, ``+inf`` not) detected contact."""
    return msg.range == -math.inf or msg.min_range <= msg.range <= msg.max_range


def twist_msg(linear: float, angular: float) -> Twist:
    msg = Twist()
    msg.linear.x, msg.angular.z = float(linear), float(angular)
    return msg


def pose2d_msg(pose: tuple[float, float, float]) -> Pose2D:
    return Pose2D(x=float(pose[0]), y=float(pose[1]), theta=float(pose[2]))
