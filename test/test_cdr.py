# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Hand-made CDR of the per-step messages against rclpy's serializer, byte for byte.

The encoders: :class:`escvs_ros.ros.cdr.JointStateCdr` (the controller's ``~/state``, the
plant's state through :class:`plant_sims.nodes.cdr.JointStateCdr`),
:class:`escvs_ros.ros.cdr.StampedCommandCdr` (the command), and the plant's Float64 (J) and
Clock bytes (``CDR_LE + F64/TIME.pack``, :mod:`plant_sims.nodes.telemetry`). Each is compared
with ``rclpy.serialization.serialize_message`` of the same message over several values and
the edge cases of the layout (string lengths 0-8 for every alignment, no positions, signed and
extreme stamps, -0.0, subnormals, inf, NaN).

rclpy (Fast CDR) does not clear the alignment padding: those bytes of its output are whatever
was in its buffer (seen: ``3a 3a``), and a JointState's bytes may end with 8 such bytes. So the
comparison is byte for byte everywhere except the padding, whose positions :func:`padding`
derives from the CDR rules on its own (and there the hand-made bytes must be zero); rosbags'
serializer (zeroed padding) must equal them entirely."""

from __future__ import annotations

import math
import struct

import pytest
from geometry_msgs.msg import Vector3Stamped, WrenchStamped
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

from escvs_ros.nodes.controller import state_names
from escvs_ros.ros.cdr import (
    CDR_LE,
    F64,
    TIME,
    JointStateCdr,
    StampedCommandCdr,
    float64_check,
    read_float64,
)
from plant_sims.nodes.cdr import JointStateCdr as PlantJointStateCdr

FRAMES = ["", "a", "ab", "abc", "abcd", "abcde", "abcdef", "abcdefg", "base_link", "world_frame_1"]
STAMPS = [(0, 0), (17, 999_999_999), (-5, 1), (2**31 - 1, 2**32 - 1)]
VALUES = [0.0, -0.0, 1.0, -2.25, 1e-300, 5e-324, -1.7976931348623157e308, math.inf, -math.inf, math.nan]


def _string_end(off: int, s: str, pads: list[int]) -> int:
    """Payload offset after a CDR string at ``off`` (4-aligned first, the gap into ``pads``)."""
    gap = (-off) % 4
    pads.extend(range(off, off + gap))
    return off + gap + 4 + len(s.encode()) + 1


def padding(frame: str, names: list[str] | None = None, n: int = 0) -> set[int]:
    """Buffer positions of the alignment padding: a stamped command (``names`` None: header,
    then doubles aligned to 8) or a JointState (header, names, n positions, empty velocity and
    effort). Offsets are relative to the payload, after the 4-byte encapsulation header."""
    pads: list[int] = []
    off = _string_end(8, frame, pads)                   # header.stamp (8 bytes), frame_id
    if names is not None:
        gap = (-off) % 4
        pads.extend(range(off, off + gap))
        off += gap + 4                                  # name[] count
        for nm in names:
            off = _string_end(off, nm, pads)
        gap = (-off) % 4
        pads.extend(range(off, off + gap))
        off += gap + 4                                  # position[] count
        if not n:
            return {4 + p for p in pads}
    gap = (-off) % 8
    pads.extend(range(off, off + gap))
    return {4 + p for p in pads}


def assert_same_bytes(ours: bytes, ref_msg, pads: set[int], ros_type: str) -> None:
    """``ours`` equals rclpy's serialization of ``ref_msg`` outside ``pads``, is zero inside, and
    equals rosbags' serialization of the same message entirely."""
    from rosbags.typesys import Stores, get_typestore

    ref = serialize_message(ref_msg)
    # rclpy's bytes may run up to 8 bytes past the message (seen for JointState: the unused end
    # of Fast CDR's buffer, stale memory); the message is the prefix, rosbags' length is exact
    assert 0 <= len(ref) - len(ours) <= 8, (len(ours), len(ref))
    diff = [i for i in range(len(ours)) if ours[i] != ref[i] and i not in pads]
    assert not diff, (diff, ours.hex(), ref.hex())
    assert all(ours[i] == 0 for i in pads), ours.hex()
    ts = get_typestore(Stores.ROS2_JAZZY)
    assert ours == bytes(ts.serialize_cdr(ts.deserialize_cdr(ref[:len(ours)], ros_type), ros_type))


def _stamp(msg, sec: int, nanosec: int, frame: str) -> None:
    msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id = sec, nanosec, frame


@pytest.mark.parametrize("frame", FRAMES)
def test_wrench_bytes_are_rclpys(frame):
    axes = ["torque.x", "none", "force.z", "torque.z", "force.x"]
    enc = StampedCommandCdr("wrench", axes, frame)
    for k, (sec, nsec) in enumerate(STAMPS):
        vals = [VALUES[(k + i) % len(VALUES)] for i in range(len(axes))]
        ref = WrenchStamped()
        _stamp(ref, sec, nsec, frame)
        w = ref.wrench
        w.torque.x, w.force.z, w.torque.z, w.force.x = vals[0], vals[2], vals[3], vals[4]   # 'none' dropped
        assert_same_bytes(enc.encode(sec, nsec, vals), ref, padding(frame), "geometry_msgs/msg/WrenchStamped")


@pytest.mark.parametrize("frame", FRAMES)
def test_vector3_bytes_are_rclpys(frame):
    enc = StampedCommandCdr("vector3", ["torque.z", "torque.x"], frame)
    for k, (sec, nsec) in enumerate(STAMPS):
        vals = [VALUES[(2 * k) % len(VALUES)], VALUES[(2 * k + 1) % len(VALUES)]]
        ref = Vector3Stamped()
        _stamp(ref, sec, nsec, frame)
        ref.vector.z, ref.vector.x = vals
        assert_same_bytes(enc.encode(sec, nsec, vals), ref, padding(frame), "geometry_msgs/msg/Vector3Stamped")


@pytest.mark.parametrize("cls", [JointStateCdr, PlantJointStateCdr], ids=["ros", "plant"])
@pytest.mark.parametrize("names,frame", [
    ([], ""), (["x"], ""), (["ab", "abc"], "a"), (state_names(["torque.x", "torque.y", "torque.z"]), "base_link"),
    (state_names(["torque.z", "none"], 3), "abcdefg"), (["q1", "q2", "q3", "q4", "w"], "abcd"),
])
def test_joint_state_bytes_are_rclpys(cls, names, frame):
    enc = cls(names, frame, len(names))
    for k, (sec, nsec) in enumerate(STAMPS):
        vals = [VALUES[(k + i) % len(VALUES)] for i in range(len(names))]
        ref = JointState(name=names, position=vals)
        _stamp(ref, sec, nsec, frame)
        assert_same_bytes(enc.encode(sec, nsec, vals), ref, padding(frame, names, len(names)),
                          "sensor_msgs/msg/JointState")


def test_plant_float64_and_clock_bytes_are_rclpys():
    from rosgraph_msgs.msg import Clock

    for v in VALUES:
        assert CDR_LE + F64.pack(v) == serialize_message(Float64(data=v)), v
    for sec, nsec in STAMPS:
        ref = Clock()
        ref.clock.sec, ref.clock.nanosec = sec, nsec
        assert CDR_LE + TIME.pack(sec, nsec) == serialize_message(ref), (sec, nsec)


@pytest.mark.parametrize("frame", ["", "a", "base_link", "abcdefg", "world_frame_1"])
def test_wrench_encoding_deserializes_to_the_values(frame):
    enc = StampedCommandCdr("wrench", ["torque.x", "none", "force.z", "torque.z"], frame)
    assert enc.check()
    m = deserialize_message(enc.encode(17, 999_999_999, [0.5, 7.0, -2.25, 1e-300]), WrenchStamped)
    assert (m.header.stamp.sec, m.header.stamp.nanosec, m.header.frame_id) == (17, 999_999_999, frame)
    w = m.wrench
    assert [w.force.x, w.force.y, w.force.z] == [0.0, 0.0, -2.25]       # 'none' entry not published
    assert [w.torque.x, w.torque.y, w.torque.z] == [0.5, 0.0, 1e-300]


@pytest.mark.parametrize("frame", ["", "body"])
def test_vector3_encoding_deserializes_to_the_values(frame):
    enc = StampedCommandCdr("vector3", ["torque.z", "torque.x"], frame)
    assert enc.check()
    m = deserialize_message(enc.encode(3, 4, [1.5, -0.5]), Vector3Stamped)
    assert m.header.frame_id == frame and (m.header.stamp.sec, m.header.stamp.nanosec) == (3, 4)
    assert [m.vector.x, m.vector.y, m.vector.z] == [-0.5, 0.0, 1.5]


def test_controller_state_encoding_matches_the_message():
    names = state_names(["torque.x", "torque.y", "torque.z"])
    enc = JointStateCdr(names, "base_link", len(names))
    vals = [0.1 * i - 1.0 for i in range(len(names))]
    assert enc.check(vals)
    m = deserialize_message(enc.encode(5, 6, vals), JointState)
    assert list(m.name) == names and list(m.position) == vals and m.header.frame_id == "base_link"
    assert len(m.velocity) == 0 and len(m.effort) == 0


def test_read_float64_both_byte_orders():
    assert float64_check()
    for v in (0.0, -0.1, 3.5e300, float("inf")):
        assert read_float64(serialize_message(Float64(data=v))) == v
    assert read_float64(b"\x00\x00\x00\x00" + struct.pack(">d", 2.5)) == 2.5      # big-endian CDR
