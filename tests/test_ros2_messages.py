"""The ROS 2 messages as DDS types are ROS 2's: the field names and order of the definitions the rosbags
library ships (ROS 2 Jazzy), and, for a message with a distinct value in every field (each out of reach of a
narrower type or of the other signedness, so a type, width or order that differs cannot pass), the same CDR
bytes and values both ways through Cyclone's own code for the declared types (what any Cyclone participant
makes of the declarations) and through the codec the project writes and reads samples with."""

import dataclasses
from typing import Any

import numpy as np
import pytest
from cyclonedds.idl._support import Endianness
from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.store import Nodetype

from navga3c.ros2.messages import MESSAGES, dds_topic

STORE = get_typestore(Stores.ROS2_JAZZY)
BASE_VALUES = {"bool": True, "string": "frame_7"}


def sample(name: str, counter: list[int]) -> Any:
    """A message of ROS 2 type ``name`` whose every number is different (the next value of ``counter``)."""
    _, fields = STORE.fielddefs[name]
    values = {}
    for field_name, (kind, detail) in fields:
        values[field_name] = _value(kind, detail, counter)
    return STORE.types[name](**values)


def _value(kind: Nodetype, detail: Any, counter: list[int]) -> Any:
    if kind == Nodetype.NAME:
        return sample(detail, counter)
    if kind == Nodetype.BASE:
        base = detail[0]
        if base in BASE_VALUES:
            return BASE_VALUES[base]
        counter[0] += 1
        return float(counter[0]) + 0.25 if base.startswith("float") else _integer(base, counter[0])
    (element_kind, element_detail), length = detail
    count = length if kind == Nodetype.ARRAY else 3
    items = [_value(element_kind, element_detail, counter) for _ in range(count)]
    if element_kind == Nodetype.BASE and element_detail[0] != "string":
        dtype = {"float32": np.float32, "float64": np.float64, "uint8": np.uint8}.get(element_detail[0], np.int64)
        return np.array(items, dtype=dtype)
    return items


def _integer(base: str, n: int) -> int:
    """A value of integer type ``base`` that no narrower type, nor the type of the other signedness, holds."""
    if base.startswith("int"):
        return -n
    return {"uint8": 128 + n % 100, "uint16": 40_000 + n, "uint32": 3_000_000_000 + n}.get(base, 2**63 + n)


@pytest.mark.parametrize("name", sorted(MESSAGES))
def test_each_message_has_ros2_s_type_name_fields_and_encoding(name: str):
    dds_type = MESSAGES[name]
    package, _, message = name.split("/")
    assert dds_type.__idl_typename__ == f"{package}::msg::dds_::{message}_"
    _, fields = STORE.fielddefs[name]
    assert [f.name for f in dataclasses.fields(dds_type)] == [field_name for field_name, _ in fields]
    ros = sample(name, [0])
    wire = bytes(STORE.serialize_cdr(ros, name))
    declared = dds_type.__idl__.deserialize(wire)
    assert dds_type.__idl__.serialize(declared) == wire, "the same bytes both ways by Cyclone's code"
    assert_same(declared, ros, name)
    ours = with_arrays(declared)
    assert isinstance(ours, dds_type) and ours.serialize() == wire, "the same bytes written by the project's codec"
    assert_same(dds_type.deserialize(wire), ros, name)
    big_endian = dds_type.__idl__.serialize(declared, endianness=Endianness.Big)
    assert_same(dds_type.deserialize(big_endian), ros, name)  # read by Cyclone's code


def with_arrays(message: Any) -> Any:
    """``message`` with each list of numbers (as Cyclone's code reads them) a numpy array of its declared
    type, as the project's messages hold them."""
    values = {}
    for item in dataclasses.fields(message):
        value = getattr(message, item.name)
        if dataclasses.is_dataclass(value):
            value = with_arrays(value)
        elif isinstance(value, list) and value and dataclasses.is_dataclass(value[0]):
            value = [with_arrays(v) for v in value]
        elif isinstance(value, list):
            value = np.array(value, dtype=item.default_factory().dtype)  # type: ignore[misc]
        values[item.name] = value
    return type(message)(**values)


def assert_same(dds: Any, ros: Any, where: str) -> None:
    """Every field of the decoded DDS message holds the value the ROS 2 message was made with."""
    for name, _ in STORE.fielddefs[ros.__msgtype__][1]:
        mine, theirs = getattr(dds, name), getattr(ros, name)
        if dataclasses.is_dataclass(mine):
            assert_same(mine, theirs, f"{where}.{name}")
        elif isinstance(theirs, list) and theirs and hasattr(theirs[0], "__msgtype__"):
            for a, b in zip(mine, theirs, strict=True):
                assert_same(a, b, f"{where}.{name}[]")
        else:
            assert np.array_equal(np.asarray(mine), np.asarray(theirs)), f"{where}.{name}: {mine} != {theirs}"


def test_ros2_topic_names_on_the_wire():
    assert dds_topic("/cmd_vel") == "rt/cmd_vel" and dds_topic("camera/image_raw") == "rt/camera/image_raw"
