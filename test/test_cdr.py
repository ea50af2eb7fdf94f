# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Hand-made CDR of the per-step messages (escvs_ros.ros.cdr) against rclpy's serializer."""

from __future__ import annotations

import struct

import pytest
from geometry_msgs.msg import Vector3Stamped, WrenchStamped
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

from escvs_ros.nodes.controller import state_names
from escvs_ros.ros.cdr import JointStateCdr, StampedCommandCdr, float64_check, read_float64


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
    # same values as rclpy's own serialization of the message
    ref = JointState(name=names, position=vals)
    ref.header.stamp.sec, ref.header.stamp.nanosec, ref.header.frame_id = 5, 6, "base_link"
    assert list(deserialize_message(serialize_message(ref), JointState).position) == vals


def test_read_float64_both_byte_orders():
    assert float64_check()
    for v in (0.0, -0.1, 3.5e300, float("inf")):
        assert read_float64(serialize_message(Float64(data=v))) == v
    assert read_float64(b"\x00\x00\x00\x00" + struct.pack(">d", 2.5)) == 2.5      # big-endian CDR
