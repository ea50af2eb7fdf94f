# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Hand-serialized CDR of the plant node: the state / J / Clock it publishes and the command it
reads, without building Python message objects.

Both classes verify themselves against rclpy's serializer (``check``); the node falls back to
the message path when a check fails (see :mod:`plant_sims.nodes.telemetry`).
"""

from __future__ import annotations

import struct
from collections.abc import Sequence

from geometry_msgs.msg import Vector3Stamped, WrenchStamped
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64

from escvs_ros.ros.cdr import CDR_LE
from escvs_ros.ros.cdr import F64 as _F64
from escvs_ros.ros.cdr import TIME as _TIME
from escvs_ros.ros.cdr import JointStateCdr as _JointStateCdr

_U32 = struct.Struct("<I")


class JointStateCdr(_JointStateCdr):
    """:class:`escvs_ros.ros.cdr.JointStateCdr` whose :meth:`check` also verifies the Float64
    (J) and Clock encodings the plant publishes."""

    def check(self, x: Sequence[float] | None = None) -> bool:
        """True if the encodings of JointState, Float64 and Clock deserialize to the values."""
        from rclpy.serialization import deserialize_message

        if not super().check(x):
            return False
        try:
            f = deserialize_message(CDR_LE + _F64.pack(-0.1), Float64)
            c = deserialize_message(CDR_LE + _TIME.pack(7, 8), Clock)
        except Exception:  # noqa: BLE001 - any failure: use the message path
            return False
        return f.data == -0.1 and c.clock.sec == 7 and c.clock.nanosec == 8


class CommandCdr:
    """Reads ``(stamp_ns, tau)`` from a serialized WrenchStamped / Vector3Stamped (little-endian
    CDR) without building Python message objects. ``tau[i]`` is component ``axes[i]``.
    :meth:`check` verifies it against rclpy's serializer."""

    _WRENCH = {"force.x": 0, "force.y": 1, "force.z": 2, "torque.x": 3, "torque.y": 4, "torque.z": 5}
    _VECTOR = {"torque.x": 0, "torque.y": 1, "torque.z": 2}

    def __init__(self, kind: str, axes: Sequence[str]) -> None:
        table = self._WRENCH if kind == "wrench" else self._VECTOR
        self.kind = kind
        self.axes = tuple(axes)
        self._idx = [table[a] for a in self.axes]          # KeyError -> not representable
        self._vals = struct.Struct("<6d" if kind == "wrench" else "<3d")

    def read(self, raw: bytes) -> tuple[int, list[float]]:
        """``(header.stamp in ns, [component axes[i] for i])`` of one serialized command."""
        if raw[1] != 1:
            raise ValueError("big-endian CDR")
        sec, nsec = _TIME.unpack_from(raw, 4)
        (slen,) = _U32.unpack_from(raw, 12)
        off = 4 + ((12 + slen + 7) & ~7)                   # doubles aligned to 8 in the payload
        v = self._vals.unpack_from(raw, off)
        return sec * 1_000_000_000 + nsec, [v[i] for i in self._idx]

    def check(self) -> bool:
        """True if :meth:`read` decodes rclpy-serialized commands (several frame ids) exactly."""
        from rclpy.serialization import serialize_message

        msg_type = WrenchStamped if self.kind == "wrench" else Vector3Stamped
        try:
            for fid in ("", "a", "base_link", "abcdefg"):
                m = msg_type()
                m.header.stamp.sec, m.header.stamp.nanosec = 1234, 5678
                m.header.frame_id = fid
                vals = [0.5 + i for i in range(6 if self.kind == "wrench" else 3)]
                if self.kind == "wrench":
                    w = m.wrench
                    w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z = vals
                else:
                    m.vector.x, m.vector.y, m.vector.z = vals
                ns, tau = self.read(serialize_message(m))
                if ns != 1234 * 1_000_000_000 + 5678 or tau != [vals[i] for i in self._idx]:
                    return False
        except Exception:  # noqa: BLE001
            return False
        return True
