"""The ROS 2 (Jazzy) messages the project speaks, as DDS types: ROS 2's type names
(``pkg::msg::dds_::Type_``), field names, types and order, so that their CDR encoding is the one any ROS 2
node reads (tests/test_ros2_messages.py checks them against the definitions the ``rosbags`` library
ships, and decodes what these encode with it).

Cyclone DDS takes the types from these declarations (their names and the type information it sends in
discovery); the bytes of a sample are written and read by the ``rosbags`` library's CDR code for the same
ROS 2 type (:func:`_rosbags_codec`), some 4 times faster than Cyclone's Python machinery, which works field
by field. Fields that are arrays of numbers hold numpy arrays, as rosbags' messages do; a sample read from a
topic *is* a rosbags message (same field names and values).

Topic names on the wire are ``rt/`` + the ROS topic name without its leading slash (:func:`dds_topic`).
No ``from __future__ import annotations`` here: Cyclone DDS reads the field types from the annotations.
"""

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from cyclonedds.idl import IdlStruct
from cyclonedds.idl._support import Endianness
from cyclonedds.idl.types import array, float32, float64, int32, sequence, uint8, uint32
from rosbags.typesys import Stores, get_typestore

PLAIN_CDR_LE = b"\x00\x01"  # the encapsulation header rmw_cyclonedds_cpp writes: XCDR1, little-endian
_STORE = get_typestore(Stores.ROS2_JAZZY)


def dds_topic(ros_topic: str) -> str:
    """The DDS topic name of a ROS 2 topic: ``/cmd_vel`` → ``rt/cmd_vel``."""
    return "rt/" + ros_topic.lstrip("/")


@dataclass
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: int32 = 0
    nanosec: uint32 = 0


@dataclass
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time = field(default_factory=Time)
    frame_id: str = ""


@dataclass
class Vector3(IdlStruct, typename="geometry_msgs::msg::dds_::Vector3_"):
    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0


@dataclass
class Point(IdlStruct, typename="geometry_msgs::msg::dds_::Point_"):
    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0


@dataclass
class Quaternion(IdlStruct, typename="geometry_msgs::msg::dds_::Quaternion_"):
    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0
    w: float64 = 1.0


@dataclass
class Twist(IdlStruct, typename="geometry_msgs::msg::dds_::Twist_"):
    linear: Vector3 = field(default_factory=Vector3)
    angular: Vector3 = field(default_factory=Vector3)


@dataclass
class Pose2D(IdlStruct, typename="geometry_msgs::msg::dds_::Pose2D_"):
    x: float64 = 0.0
    y: float64 = 0.0
    theta: float64 = 0.0


@dataclass
class Pose(IdlStruct, typename="geometry_msgs::msg::dds_::Pose_"):
    position: Point = field(default_factory=Point)
    orientation: Quaternion = field(default_factory=Quaternion)


@dataclass
class PoseWithCovariance(IdlStruct, typename="geometry_msgs::msg::dds_::PoseWithCovariance_"):
    pose: Pose = field(default_factory=Pose)
    covariance: array[float64, 36] = field(default_factory=lambda: np.zeros(36))


@dataclass
class TwistWithCovariance(IdlStruct, typename="geometry_msgs::msg::dds_::TwistWithCovariance_"):
    twist: Twist = field(default_factory=Twist)
    covariance: array[float64, 36] = field(default_factory=lambda: np.zeros(36))


@dataclass
class Transform(IdlStruct, typename="geometry_msgs::msg::dds_::Transform_"):
    translation: Vector3 = field(default_factory=Vector3)
    rotation: Quaternion = field(default_factory=Quaternion)


@dataclass
class TransformStamped(IdlStruct, typename="geometry_msgs::msg::dds_::TransformStamped_"):
    header: Header = field(default_factory=Header)
    child_frame_id: str = ""
    transform: Transform = field(default_factory=Transform)


@dataclass
class Odometry(IdlStruct, typename="nav_msgs::msg::dds_::Odometry_"):
    header: Header = field(default_factory=Header)
    child_frame_id: str = ""
    pose: PoseWithCovariance = field(default_factory=PoseWithCovariance)
    twist: TwistWithCovariance = field(default_factory=TwistWithCovariance)


@dataclass
class LaserScan(IdlStruct, typename="sensor_msgs::msg::dds_::LaserScan_"):
    header: Header = field(default_factory=Header)
    angle_min: float32 = 0.0
    angle_max: float32 = 0.0
    angle_increment: float32 = 0.0
    time_increment: float32 = 0.0
    scan_time: float32 = 0.0
    range_min: float32 = 0.0
    range_max: float32 = 0.0
    ranges: sequence[float32] = field(default_factory=lambda: np.zeros(0, np.float32))
    intensities: sequence[float32] = field(default_factory=lambda: np.zeros(0, np.float32))


@dataclass
class Image(IdlStruct, typename="sensor_msgs::msg::dds_::Image_"):
    header: Header = field(default_factory=Header)
    height: uint32 = 0
    width: uint32 = 0
    encoding: str = ""
    is_bigendian: uint8 = 0
    step: uint32 = 0
    data: sequence[uint8] = field(default_factory=lambda: np.zeros(0, np.uint8))


@dataclass
class Range(IdlStruct, typename="sensor_msgs::msg::dds_::Range_"):
    header: Header = field(default_factory=Header)
    radiation_type: uint8 = 0
    field_of_view: float32 = 0.0
    min_range: float32 = 0.0
    max_range: float32 = 0.0
    range: float32 = 0.0
    variance: float32 = 0.0


@dataclass
class TFMessage(IdlStruct, typename="tf2_msgs::msg::dds_::TFMessage_"):
    transforms: sequence[TransformStamped] = field(default_factory=list)


@dataclass
class Clock(IdlStruct, typename="rosgraph_msgs::msg::dds_::Clock_"):
    clock: Time = field(default_factory=Time)


MESSAGES: dict[str, type[IdlStruct]] = {  # ROS 2 type name → its DDS type
    "builtin_interfaces/msg/Time": Time,
    "std_msgs/msg/Header": Header,
    "geometry_msgs/msg/Vector3": Vector3,
    "geometry_msgs/msg/Point": Point,
    "geometry_msgs/msg/Quaternion": Quaternion,
    "geometry_msgs/msg/Twist": Twist,
    "geometry_msgs/msg/Pose2D": Pose2D,
    "geometry_msgs/msg/Pose": Pose,
    "geometry_msgs/msg/PoseWithCovariance": PoseWithCovariance,
    "geometry_msgs/msg/TwistWithCovariance": TwistWithCovariance,
    "geometry_msgs/msg/Transform": Transform,
    "geometry_msgs/msg/TransformStamped": TransformStamped,
    "nav_msgs/msg/Odometry": Odometry,
    "sensor_msgs/msg/LaserScan": LaserScan,
    "sensor_msgs/msg/Image": Image,
    "sensor_msgs/msg/Range": Range,
    "tf2_msgs/msg/TFMessage": TFMessage,
    "rosgraph_msgs/msg/Clock": Clock,
}


def _rosbags_codec(kind: type[IdlStruct], ros_name: str) -> None:
    """Give ``kind`` rosbags' CDR code for ROS 2 type ``ros_name`` in place of Cyclone's (see the module
    docstring): ``DataWriter.write`` calls a sample's ``serialize``, ``DataReader.take`` its type's
    ``deserialize``. Anything but plain little-endian CDR (which every writer here and rmw_cyclonedds_cpp
    write) is left to Cyclone's own code."""

    def serialize(
        self: IdlStruct, buffer: Any = None, endianness: Endianness | None = None, use_version_2: bool | None = None
    ) -> bytes:
        if buffer is None and endianness in (None, Endianness.Little) and not use_version_2:
            return bytes(_STORE.serialize_cdr(self, ros_name))
        cyclone = {"buffer": buffer, "endianness": endianness, "use_version_2": use_version_2}
        return kind.__idl__.serialize(self, **cyclone)

    def deserialize(cls: type[IdlStruct], data: bytes, has_header: bool = True, **kwargs: Any) -> Any:
        if has_header and data[:2] == PLAIN_CDR_LE and not kwargs.get("use_version_2"):
            return _STORE.deserialize_cdr(data, ros_name)
        return cls.__idl__.deserialize(data, has_header=has_header, **kwargs)

    setattr(kind, "serialize", serialize)  # noqa: B010  (assigning a method to a class is not a type error)
    setattr(kind, "deserialize", classmethod(deserialize))  # noqa: B010


for _name, _kind in MESSAGES.items():
    _rosbags_codec(_kind, _name)
