# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Hand-made CDR for the per-step messages of the loop (little endian, XCDR1).

rclpy converts a Python message to C on every ``publish(msg)`` and back on every take; for the
small fixed-layout messages of the closed loop that conversion is most of the per-step cost of
a publish (measured in ``docs/LOCKSTEP.md``). ``Publisher.publish`` also accepts the serialized
bytes, and a ``raw=True`` subscription hands over the bytes: these classes build and read those
bytes with one ``struct`` call.

CDR rules used: a 4-byte encapsulation header (``00 01 00 00``: CDR, little endian), then the
payload; alignment is relative to the payload start; strings are a uint32 length (with the
NUL), the bytes and a NUL; sequences a uint32 count and the items; doubles aligned to 8.

Every class has a ``check()`` that round-trips its bytes through rclpy's own serializer /
deserializer; the nodes use the hand-made path only when it passes (else the message path).
"""

from __future__ import annotations

import struct
from collections.abc import Sequence

#: CDR encapsulation header (little endian, XCDR1) of every hand-serialized message.
CDR_LE = b"\x00\x01\x00\x00"
F64 = struct.Struct("<d")
TIME = struct.Struct("<iI")
U32 = struct.Struct("<I")

WRENCH_SLOTS = {"force.x": 0, "force.y": 1, "force.z": 2, "torque.x": 3, "torque.y": 4, "torque.z": 5}
VECTOR3_SLOTS = {"torque.x": 0, "torque.y": 1, "torque.z": 2}


def _string_and_pad(s: str, start: int, align_after: int) -> bytes:
    """CDR of string ``s`` starting at payload offset ``start`` (4-aligned), padded so that the
    next field is aligned to ``align_after``."""
    e = s.encode() + b"\0"
    out = U32.pack(len(e)) + e
    end = start + len(out)
    return out + b"\0" * ((-end) % align_after)


class JointStateCdr:
    """sensor_msgs/JointState with fixed names and frame, ``n`` positions, empty velocity and
    effort: ``encode(sec, nanosec, x)`` costs one ``struct.pack``."""

    def __init__(self, names: Sequence[str], frame_id: str, n: int) -> None:
        body = bytearray(8)                                      # header.stamp

        def align(a: int) -> None:
            body.extend(b"\0" * ((-len(body)) % a))

        def string(s: str) -> None:
            align(4)
            e = s.encode() + b"\0"
            body.extend(U32.pack(len(e)))
            body.extend(e)

        string(frame_id)
        align(4)
        body.extend(U32.pack(len(names)))
        for nm in names:
            string(nm)
        align(4)
        body.extend(U32.pack(n))
        if n:
            align(8)
        self.names = list(names)
        self.frame_id = frame_id
        self.n = n
        self._mid = bytes(body[8:])
        self._vals = struct.Struct(f"<{n}d")
        self._tail = struct.pack("<II", 0, 0)                    # velocity[], effort[]

    def encode(self, sec: int, nanosec: int, x: Sequence[float]) -> bytes:
        """Serialized JointState stamped (sec, nanosec) with ``position = x``."""
        return b"".join((CDR_LE, TIME.pack(sec, nanosec), self._mid, self._vals.pack(*x), self._tail))

    def check(self, x: Sequence[float] | None = None) -> bool:
        """True if rclpy's deserializer reads these bytes back as the intended message."""
        from rclpy.serialization import deserialize_message
        from sensor_msgs.msg import JointState

        x = [0.25 * (i + 1) for i in range(self.n)] if x is None else list(x)
        try:
            m = deserialize_message(self.encode(12, 345, x), JointState)
        except Exception:  # noqa: BLE001 - any failure: use the message path
            return False
        return (m.header.stamp.sec == 12 and m.header.stamp.nanosec == 345
                and m.header.frame_id == self.frame_id and list(m.name) == self.names
                and list(m.position) == list(x) and len(m.velocity) == 0 and len(m.effort) == 0)


class StampedCommandCdr:
    """geometry_msgs/WrenchStamped (``kind='wrench'``) or Vector3Stamped (``'vector3'``, torque
    axes only) with a fixed ``frame_id``: entry ``i`` of the value vector goes to component
    ``axes[i]`` (``none``: not published); unmapped components are 0.

    ``encode(sec, nanosec, values)``: one list fill and one ``struct.pack``.
    """

    def __init__(self, kind: str, axes: Sequence[str], frame_id: str) -> None:
        if kind not in ("wrench", "vector3"):
            raise ValueError(f"kind {kind!r}: allowed 'wrench', 'vector3'")
        slots = WRENCH_SLOTS if kind == "wrench" else VECTOR3_SLOTS
        self.kind = kind
        self.axes = tuple(axes)
        self.frame_id = frame_id
        self._plan = tuple((slots[a], i) for i, a in enumerate(self.axes) if a != "none")
        self._width = len(slots)
        self._mid = _string_and_pad(frame_id, 8, 8)
        self._vals = struct.Struct(f"<{self._width}d")

    def encode(self, sec: int, nanosec: int, values: Sequence[float]) -> bytes:
        """Serialized stamped command with the mapped entries of ``values``."""
        c = [0.0] * self._width
        for slot, i in self._plan:
            c[slot] = values[i]
        return b"".join((CDR_LE, TIME.pack(sec, nanosec), self._mid, self._vals.pack(*c)))

    def check(self) -> bool:
        """True if rclpy's deserializer reads these bytes back as the intended message."""
        from geometry_msgs.msg import Vector3Stamped, WrenchStamped
        from rclpy.serialization import deserialize_message

        n = len(self.axes)
        vals = [0.5 + i for i in range(n)]
        try:
            m = deserialize_message(self.encode(1234, 5678, vals),
                                    WrenchStamped if self.kind == "wrench" else Vector3Stamped)
        except Exception:  # noqa: BLE001
            return False
        if m.header.stamp.sec != 1234 or m.header.stamp.nanosec != 5678 or m.header.frame_id != self.frame_id:
            return False
        if self.kind == "wrench":
            w = m.wrench
            got = [w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z]
        else:
            got = [m.vector.x, m.vector.y, m.vector.z]
        want = [0.0] * self._width
        for slot, i in self._plan:
            want[slot] = vals[i]
        return got == want


def read_float64(raw: bytes) -> float:
    """std_msgs/Float64 ``data`` from its serialized bytes (either byte order)."""
    if raw[1] == 1:
        return F64.unpack_from(raw, 4)[0]
    return struct.unpack_from(">d", raw, 4)[0]


def float64_check() -> bool:
    """True if :func:`read_float64` reads rclpy's serialization of Float64 correctly."""
    from rclpy.serialization import serialize_message
    from std_msgs.msg import Float64

    try:
        return all(read_float64(serialize_message(Float64(data=v))) == v for v in (-0.1, 3.5e300, 0.0))
    except Exception:  # noqa: BLE001
        return False
