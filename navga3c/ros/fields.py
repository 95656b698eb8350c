"""What the simulator's messages hold, the same in ROS 1 and ROS 2 (their ``sensor_msgs``, ``nav_msgs`` and
``geometry_msgs`` definitions share every field name): arrays ↔ field values, and one lock-step set of
messages → what the navigation env senses. Imports neither rospy nor DDS, so both sides use it.

Conventions (docs/ros.md): images ``rgb8`` (uint8 H×W×3) or ``32FC1`` (z-depth in metres, float32 H×W),
little-endian; the scan right (``angle_min = -fov/2``) to left; odometry a planar pose in the ``odom`` frame
with a body-frame twist; the bumper a fixed-distance ranger (REP 117: ``min_range == max_range == 0``,
``range = -inf`` on contact, ``+inf`` otherwise).
"""

from __future__ import annotations

import math
from typing import Any, Protocol

import numpy as np

from navga3c.envs.base import Sensed
from navga3c.ros import RosError
from navga3c.sim.scene import SimConfig

ODOM_FRAME, BASE_FRAME = "odom", "base_footprint"
RGB_FRAME, DEPTH_FRAME, SCAN_FRAME = "camera_rgb_optical_frame", "camera_depth_optical_frame", "base_scan"
INFRARED = 1  # sensor_msgs/Range radiation_type
LIDAR_CONTACT_MARGIN = 0.01  # metres: lidar-based collision when the nearest range ≤ radius + this


class SensorTopics(Protocol):
    """The topic names a lock-step set is read from (ROS 1's and ROS 2's ``Topics`` both have them)."""

    @property
    def rgb(self) -> str: ...
    @property
    def depth(self) -> str: ...
    @property
    def scan(self) -> str: ...
    @property
    def odom(self) -> str: ...
    @property
    def bumper(self) -> str | None: ...


def image_fields(array: np.ndarray) -> dict[str, Any]:
    """``height``, ``width``, ``encoding``, ``is_bigendian``, ``step``, ``data`` of an ``rgb8`` image from uint8
    H×W×3, a ``mono8`` image from uint8 H×W or a ``32FC1`` image from float32 H×W."""
    if array.dtype == np.uint8 and array.ndim == 3 and array.shape[2] == 3:
        encoding, channels = "rgb8", 3
    elif array.dtype == np.uint8 and array.ndim == 2:
        encoding, channels = "mono8", 1
    elif array.dtype == np.float32 and array.ndim == 2:
        encoding, channels = "32FC1", 1
    else:
        raise ValueError(f"no image encoding for an array of {array.dtype} with shape {array.shape}")
    data = np.ascontiguousarray(array).astype(array.dtype.newbyteorder("<"), copy=False).tobytes()
    return {"height": array.shape[0], "width": array.shape[1], "encoding": encoding, "is_bigendian": 0,
            "step": array.shape[1] * channels * array.itemsize, "data": data}  # fmt: skip


def image_array(msg: Any, topic: str) -> np.ndarray:
    """uint8 H×W×3 from ``rgb8``, uint8 H×W from ``mono8``, float32 H×W from ``32FC1`` (rows padded to ``step``
    allowed)."""
    formats: dict[str, tuple[np.dtype, int]] = {
        "rgb8": (np.dtype(np.uint8), 3), "mono8": (np.dtype(np.uint8), 1), "32FC1": (np.dtype(np.float32), 1)
    }  # fmt: skip
    if msg.encoding not in formats:
        raise RosError(f"{topic}: image encoding {msg.encoding!r} is not supported (expected {', '.join(formats)})")
    dtype, channels = formats[msg.encoding]
    dtype = dtype.newbyteorder(">" if msg.is_bigendian else "<")
    row = msg.width * channels * dtype.itemsize
    if msg.step < row or len(msg.data) < msg.step * msg.height:
        raise RosError(f"{topic}: {len(msg.data)} bytes do not hold a {msg.width}×{msg.height} {msg.encoding} image")
    data = np.frombuffer(msg.data, np.uint8, msg.step * msg.height)
    rows = data.reshape(msg.height, msg.step)[:, :row]
    pixels = rows.copy().view(dtype).astype(dtype.newbyteorder("="), copy=False)
    return pixels.reshape(msg.height, msg.width, channels) if channels == 3 else pixels.reshape(msg.height, msg.width)


def scan_fields(ranges: np.ndarray, fov: float, range_max: float, period: float) -> dict[str, Any]:
    """The fields of a LaserScan of ``ranges`` spread evenly over ``fov`` radians, all but its header and the
    ranges themselves (a list for rospy, a float32 array for ROS 2)."""
    return {"angle_min": -fov / 2, "angle_max": fov / 2, "angle_increment": fov / max(len(ranges) - 1, 1),
            "scan_time": period, "range_min": 0.0, "range_max": range_max}  # fmt: skip


def scan_ranges(msg: Any) -> np.ndarray:
    """Ranges in metres; no return (``inf``, NaN or beyond ``range_max``) reads ``range_max``, as in the simulator."""
    ranges = np.asarray(msg.ranges, dtype=np.float64)
    return np.where(np.isfinite(ranges) & (ranges <= msg.range_max), ranges, msg.range_max)


def yaw_quaternion(yaw: float) -> tuple[float, float]:
    """(z, w) of the rotation by ``yaw`` about the vertical axis (x = y = 0)."""
    return math.sin(yaw / 2), math.cos(yaw / 2)


def odom_pose_velocity(msg: Any) -> tuple[np.ndarray, np.ndarray]:
    """(x, y, yaw) with yaw in (-π, π], and (forward, angular) velocity, of an Odometry message."""
    p, q, t = msg.pose.pose.position, msg.pose.pose.orientation, msg.twist.twist
    yaw = math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z))
    return np.array([p.x, p.y, yaw]), np.array([t.linear.x, t.angular.z])


def bumper_fields(contact: bool) -> dict[str, Any]:
    """The fields of the bumper's Range (all but its header)."""
    return {"radiation_type": INFRARED, "field_of_view": 2 * math.pi, "min_range": 0.0, "max_range": 0.0,
            "range": -math.inf if contact else math.inf}  # fmt: skip


def bumper_contact(msg: Any) -> bool:
    """Whether a fixed-distance ranger (REP 117: ``-inf`` detected, ``+inf`` not) detected contact."""
    return msg.range == -math.inf or msg.min_range <= msg.range <= msg.max_range


def contact(messages: dict[str, Any], topics: SensorTopics, ranges: np.ndarray, robot_radius: float) -> bool:
    """Whether the robot touched a wall: the bumper's word, or the lidar's where there is no bumper."""
    if topics.bumper:
        return bumper_contact(messages[topics.bumper])
    return bool(np.min(ranges) <= robot_radius + LIDAR_CONTACT_MARGIN)


def is_lockstep_set(stamps: dict[str, int], topics: int, after: dict[str, int], same_stamp: bool) -> bool:
    """Whether the latest message of each of ``topics`` topics has come (``stamps``: topic → ns), each stamped
    after ``after[topic]`` (any if absent) and, with ``same_stamp``, all alike: one lock-step set."""
    if len(stamps) < topics or (same_stamp and len(set(stamps.values())) != 1):
        return False
    return all(stamp > after.get(name, -1) for name, stamp in stamps.items())


def sensed(messages: dict[str, Any], topics: SensorTopics, sim: SimConfig) -> Sensed:
    """What the navigation env senses from one set of messages (topic → message); images of the wrong size
    are an error that names the topic."""
    size = (sim.image_height, sim.image_width)
    rgb = image_array(messages[topics.rgb], topics.rgb)
    depth = image_array(messages[topics.depth], topics.depth)
    for name, image in ((topics.rgb, rgb), (topics.depth, depth)):
        if image.shape[:2] != size:
            raise RosError(
                f"{name}: a {image.shape[1]}×{image.shape[0]} image; the environment expects {size[1]}×{size[0]}"
            )
    ranges = scan_ranges(messages[topics.scan])
    pose, velocity = odom_pose_velocity(messages[topics.odom])
    return Sensed(rgb, depth, ranges, pose, velocity, contact(messages, topics, ranges, sim.robot_radius))
