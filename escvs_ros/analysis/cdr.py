# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""CDR decoding of raw rosbag2 messages into numpy columns (ROS-free: numpy + rosbags only).

A :class:`Segment` holds the raw CDR bytes of many messages of one topic. CDR is parsed with
numpy for ``std_msgs/Float64``, ``rosgraph_msgs/Clock``, ``geometry_msgs/WrenchStamped``,
``geometry_msgs/Vector3Stamped``, ``nav_msgs/Odometry`` and ``sensor_msgs/JointState`` (messages
of one layout -- same frame_id, same joint names -- are decoded together; anything irregular
falls back per message). Other types go through the Jazzy typestore's ``deserialize_cdr``
message by message (:func:`decode_segment`).

Column names are the dotted field paths (``data``, ``header.stamp`` [int ns], ``wrench.force.x``,
``pose.pose.position.x``, ``pose.covariance.0`` ...); JointState arrays are named by joint:
``position.<name>``, ``velocity.<name>``, ``effort.<name>``.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

WRENCH_AXES = ("force.x", "force.y", "force.z", "torque.x", "torque.y", "torque.z")


def _typestore():
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_JAZZY)


_TS = None


def typestore():
    """The (cached) Jazzy typestore."""
    global _TS
    if _TS is None:
        _TS = _typestore()
    return _TS


@dataclass
class Segment:
    """Raw messages of one topic from one chunk/file: CDR bytes at ``buf[starts[i]:starts[i]+lengths[i]]``."""

    log_ns: np.ndarray
    buf: np.ndarray
    starts: np.ndarray
    lengths: np.ndarray

    @property
    def n(self) -> int:
        """Number of messages."""
        return int(self.log_ns.size)

    def raw(self, i: int) -> bytes:
        """CDR bytes of message ``i``."""
        s = int(self.starts[i])
        return bytes(self.buf[s:s + int(self.lengths[i])])

    @classmethod
    def from_list(cls, log_ns: Sequence[int] | np.ndarray, raws: Sequence[bytes]) -> Segment:
        """Segment of the messages ``raws`` (CDR bytes) logged at ``log_ns`` [ns]."""
        lengths = np.fromiter((len(r) for r in raws), dtype=np.int64, count=len(raws))
        starts = np.zeros(len(raws), dtype=np.int64)
        if len(raws) > 1:
            np.cumsum(lengths[:-1], out=starts[1:])
        buf = np.frombuffer(b"".join(raws), dtype=np.uint8)
        return cls(np.asarray(log_ns, dtype=np.int64), buf, starts, lengths)


# ============================================================================= CDR decoding
_AR = np.arange(8 * 128, dtype=np.int64)


def _gather(buf: np.ndarray, pos: np.ndarray, nbytes: int) -> np.ndarray:
    """(n, nbytes) uint8 array of the bytes at buf[pos[i] : pos[i] + nbytes].

    Equally spaced positions (consecutive messages of one length, e.g. from sqlite3) give a
    zero-copy strided view; otherwise the bytes are gathered in blocks (bounded index arrays).
    """
    n = pos.size
    if n == 0:
        return np.zeros((0, nbytes), dtype=np.uint8)
    if n > 1:
        step = int(pos[1] - pos[0])
        if step >= nbytes and int(pos[-1]) + nbytes <= buf.size and int(pos[0]) >= 0 \
                and np.all(np.diff(pos) == step):
            base = buf[int(pos[0]):]
            return np.lib.stride_tricks.as_strided(base, shape=(n, nbytes), strides=(step, base.strides[0]),
                                                   writeable=False)
    ar = _AR[:nbytes] if nbytes <= _AR.size else np.arange(nbytes, dtype=np.int64)
    block = max(1, (1 << 22) // max(1, nbytes))
    if n <= block:
        return buf[pos[:, None] + ar]
    out = np.empty((n, nbytes), dtype=np.uint8)
    for i in range(0, n, block):
        out[i:i + block] = buf[pos[i:i + block, None] + ar]
    return out


def _u32(buf: np.ndarray, pos: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(_gather(buf, pos, 4)).view("<u4")[:, 0].astype(np.int64)


def _i32(buf: np.ndarray, pos: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(_gather(buf, pos, 4)).view("<i4")[:, 0].astype(np.int64)


def _f64(buf: np.ndarray, pos: np.ndarray, count: int) -> np.ndarray:
    return np.ascontiguousarray(_gather(buf, pos, 8 * count)).view("<f8")


def _align(rel: Any, a: int) -> Any:
    return (rel + (a - 1)) // a * a


class _IrregularError(Exception):
    """The fast decoder cannot handle these bytes: use the generic path."""


def _check_le(seg: Segment, min_len: int) -> None:
    if seg.n == 0:
        return
    if np.any(seg.lengths < min_len):
        raise _IrregularError("short message")
    enc = _gather(seg.buf, seg.starts, 2)
    if np.any(enc[:, 0] != 0) or np.any(enc[:, 1] != 1):
        raise _IrregularError("not little-endian plain CDR")


def _header(seg: Segment) -> tuple[np.ndarray, np.ndarray]:
    """(stamp ns, relative offset after header.frame_id) of every message."""
    base = seg.starts + 4
    sec = _i32(seg.buf, base)
    nsec = _u32(seg.buf, base + 4)
    flen = _u32(seg.buf, base + 8)
    rel = 12 + flen
    if np.any(rel > seg.lengths - 4):
        raise _IrregularError("bad frame_id length")
    return sec * 1_000_000_000 + nsec, rel


def _dec_float64(seg: Segment) -> dict[str, np.ndarray]:
    _check_le(seg, 12)
    return {"data": _f64(seg.buf, seg.starts + 4, 1)[:, 0].copy()}


def _dec_clock(seg: Segment) -> dict[str, np.ndarray]:
    _check_le(seg, 12)
    base = seg.starts + 4
    return {"clock": _i32(seg.buf, base) * 1_000_000_000 + _u32(seg.buf, base + 4)}


def _stamped_doubles(seg: Segment, names: Sequence[str], *,
                     extra_string: bool = False) -> dict[str, np.ndarray]:
    _check_le(seg, 16)
    stamp, rel = _header(seg)
    if extra_string:                           # e.g. Odometry.child_frame_id
        rel = _align(rel, 4)
        slen = _u32(seg.buf, seg.starts + 4 + rel)
        rel = rel + 4 + slen
    rel = _align(rel, 8)
    if np.any(seg.starts + 4 + rel + 8 * len(names) > seg.starts + seg.lengths):
        raise _IrregularError("message too short")
    vals = _f64(seg.buf, seg.starts + 4 + rel, len(names))
    cols = {"header.stamp": stamp}
    for i, n in enumerate(names):
        cols[n] = vals[:, i].copy()
    return cols


_WRENCH_FIELDS = tuple(f"wrench.{a}" for a in WRENCH_AXES)
_VECTOR3_FIELDS = ("vector.x", "vector.y", "vector.z")
_ODOM_FIELDS = (
    *(f"pose.pose.position.{c}" for c in "xyz"), *(f"pose.pose.orientation.{c}" for c in "xyzw"),
    *(f"pose.covariance.{i}" for i in range(36)),
    *(f"twist.twist.linear.{c}" for c in "xyz"), *(f"twist.twist.angular.{c}" for c in "xyz"),
    *(f"twist.covariance.{i}" for i in range(36)),
)


def _js_layout(b: bytes) -> tuple[list[str], int, dict[str, tuple[int, int, int]], int]:
    """Python parse of one JointState.

    Returns (names, end of the names [rel], {field: (rel offset of its count, rel offset of its
    data, count)}, end [rel]); rel offsets count from the end of the 4-byte CDR header.
    """
    d = memoryview(b)[4:]
    (flen,) = struct.unpack_from("<I", d, 8)
    off = 12 + flen
    off = _align(off, 4)
    (n,) = struct.unpack_from("<I", d, off)
    off += 4
    names = []
    for _ in range(n):
        off = _align(off, 4)
        (ln,) = struct.unpack_from("<I", d, off)
        off += 4
        names.append(bytes(d[off:off + ln - 1]).decode("utf-8", "replace"))
        off += ln
    names_end = off
    arrays = {}
    for fld in ("position", "velocity", "effort"):
        off = _align(off, 4)
        cpos = off
        (cnt,) = struct.unpack_from("<I", d, off)
        off += 4
        if cnt:
            off = _align(off, 8)
        arrays[fld] = (cpos, off, cnt)
        off += 8 * cnt
    return names, names_end, arrays, off


def _js_columns(names: Sequence[str], fld: str, vals: np.ndarray) -> dict[str, np.ndarray]:
    cols = {}
    for i in range(vals.shape[1]):
        nm = names[i] if i < len(names) else str(i)
        cols[f"{fld}.{nm}"] = vals[:, i].copy()
    return cols


def _dec_joint_state(seg: Segment) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """Decode; returns (columns over the decoded rows, boolean mask of rows NOT decoded)."""
    _check_le(seg, 16)
    stamp, _rel = _header(seg)
    n = seg.n
    todo = np.ones(n, dtype=bool)
    cols: dict[str, np.ndarray] = {"header.stamp": stamp}
    ts = typestore()
    for length in np.unique(seg.lengths):
        rows = np.flatnonzero((seg.lengths == length) & todo)
        while rows.size:
            first = int(rows[0])
            raw = seg.raw(first)
            try:
                names, names_end, arrays, end = _js_layout(raw)
                ref = ts.deserialize_cdr(raw, "sensor_msgs/msg/JointState")
                pc, po, pn = arrays["position"]
                if not (list(ref.name) == names and end <= len(raw) - 4 and len(ref.position) == pn
                        and np.array_equal(np.asarray(ref.position),
                                           np.frombuffer(raw, "<f8", pn, 4 + po), equal_nan=True)):
                    raise ValueError("layout mismatch")
            except Exception:  # noqa: BLE001 - leave these rows to the generic path
                break
            base = seg.starts[rows] + 4
            # same frame_id, names and array counts as the first row of the group?
            region = _gather(seg.buf, base + 8, names_end - 8)
            same = np.all(region == region[0], axis=1)
            for cpos, _off, cnt in arrays.values():
                same &= _u32(seg.buf, base + cpos) == cnt
            good = rows[same]
            gbase = seg.starts[good] + 4
            for fld, (_cpos, off, cnt) in arrays.items():
                if cnt:
                    vals = _f64(seg.buf, gbase + off, cnt)
                    for k, v in _js_columns(names, fld, vals).items():
                        col = cols.get(k)
                        if col is None:
                            col = cols[k] = np.full(n, np.nan)
                        col[good] = v
            todo[good] = False
            rows = rows[~same]
    return cols, todo


def _flatten(obj: Any, prefix: str, out: dict[str, Any]) -> None:
    """Numeric fields of a rosbags message as ``dotted.name -> value``."""
    fields = getattr(obj, "__dataclass_fields__", None)
    if fields is None:
        return
    mt = getattr(obj, "__msgtype__", "")
    if mt in ("builtin_interfaces/msg/Time", "builtin_interfaces/msg/Duration"):
        out[prefix[:-1]] = int(obj.sec) * 1_000_000_000 + int(obj.nanosec)
        return
    if mt == "sensor_msgs/msg/JointState":
        _flatten(obj.header, prefix + "header.", out)
        names = list(obj.name)
        for fld in ("position", "velocity", "effort"):
            arr = np.asarray(getattr(obj, fld), dtype=np.float64)
            for i, v in enumerate(arr):
                out[f"{prefix}{fld}.{names[i] if i < len(names) else i}"] = float(v)
        return
    for name in fields:
        v = getattr(obj, name)
        key = prefix + name
        if isinstance(v, (bool, np.bool_)):
            out[key] = int(v)
        elif isinstance(v, (int, float, np.integer, np.floating)):
            out[key] = v
        elif isinstance(v, np.ndarray):
            if v.dtype.kind in "biuf":
                for i, x in enumerate(v.ravel()):
                    out[f"{key}.{i}"] = x
        elif isinstance(v, (list, tuple)):
            for i, x in enumerate(v):
                if hasattr(x, "__dataclass_fields__"):
                    _flatten(x, f"{key}.{i}.", out)
                elif isinstance(x, (int, float)) and not isinstance(x, bool):
                    out[f"{key}.{i}"] = x
        elif hasattr(v, "__dataclass_fields__"):
            _flatten(v, key + ".", out)


def _generic(seg: Segment, msgtype: str, rows: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Per-message deserialization (typestore) of ``rows`` (default all) into full-length columns."""
    ts = typestore()
    n = seg.n
    rows = np.arange(n) if rows is None else rows
    acc: dict[str, np.ndarray] = {}
    for i in rows:
        flat: dict[str, Any] = {}
        _flatten(ts.deserialize_cdr(seg.raw(int(i)), msgtype), "", flat)
        for k, v in flat.items():
            col = acc.get(k)
            if col is None:
                isint = k.endswith("stamp") or k == "clock" or isinstance(v, (int, np.integer))
                col = acc[k] = (np.zeros(n, dtype=np.int64) if isint and not isinstance(v, float)
                                else np.full(n, np.nan))
            col[i] = v
    return acc


def decode_segment(seg: Segment, msgtype: str) -> dict[str, np.ndarray]:
    """Columns (full length ``seg.n``) of one raw segment."""
    if seg.n == 0:
        return {}
    try:
        if msgtype == "std_msgs/msg/Float64":
            return _dec_float64(seg)
        if msgtype == "rosgraph_msgs/msg/Clock":
            return _dec_clock(seg)
        if msgtype == "geometry_msgs/msg/WrenchStamped":
            return _stamped_doubles(seg, _WRENCH_FIELDS)
        if msgtype == "geometry_msgs/msg/Vector3Stamped":
            return _stamped_doubles(seg, _VECTOR3_FIELDS)
        if msgtype == "nav_msgs/msg/Odometry":
            return _stamped_doubles(seg, _ODOM_FIELDS, extra_string=True)
        if msgtype == "sensor_msgs/msg/JointState":
            cols, todo = _dec_joint_state(seg)
            if np.any(todo):
                rest = _generic(seg, msgtype, np.flatnonzero(todo))
                for k, v in rest.items():
                    if k not in cols:
                        cols[k] = np.full(seg.n, np.nan) if v.dtype.kind == "f" else np.zeros(seg.n, v.dtype)
                    cols[k][todo] = v[todo]
            return cols
    except _IrregularError:
        pass
    return _generic(seg, msgtype)
