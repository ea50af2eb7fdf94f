"""Offline analysis of rosbag2 bags (ROS-free: numpy + rosbags only).

Reads bags written by the ``recorder`` node or by ``ros2 bag record`` (metadata version 8/9,
MCAP or sqlite3 storage, one or several files, MCAP chunks uncompressed/zstd/lz4) and turns
each topic into columns (:class:`TopicData`): the bag timestamps plus the message fields.

Speed: a 200 s run at 1 kHz has >10^6 messages. Messages are never turned into Python objects
on the fast path:

* MCAP: the chunk and message indexes give every message's offset; the raw bytes are gathered
  with numpy straight from the (memory-mapped or decompressed) chunk.
* sqlite3: one query per topic.
* CDR is parsed with numpy for ``std_msgs/Float64``, ``rosgraph_msgs/Clock``,
  ``geometry_msgs/WrenchStamped``, ``geometry_msgs/Vector3Stamped``, ``nav_msgs/Odometry`` and
  ``sensor_msgs/JointState`` (messages of one layout -- same frame_id, same joint names -- are
  decoded together; anything irregular falls back per message). Other types go through the
  Jazzy typestore's ``deserialize_cdr`` message by message.

Column names are the dotted field paths (``data``, ``header.stamp`` [int ns], ``wrench.force.x``,
``pose.pose.position.x``, ``pose.covariance.0`` ...); JointState arrays are named by joint:
``position.<name>``, ``velocity.<name>``, ``effort.<name>``.

:func:`analyze_bag` computes the run metrics with :func:`escvs_ros.core.metrics.compute_metrics`,
with the same keys and definitions as ``escvs-sim``'s metrics.json (J from ``J_true`` -- or from
``J`` when the chain has no injector, escvs-run then remaps the plant's output to ``J`` -- uhat
from the controller's ``~/state``, command from the ``command`` components, final_state from the
plant's ``~/state``; samples with the same time, e.g. lockstep re-sends at t = 0, count once),
plus the bag-only figures:

* ``controller``: rate, period p50/p99/max and jitter p50/p99 (|period - nominal|; nominal =
  1/rate_hz for a timer-triggered controller, else the median period) from the command header
  stamps; ``counters`` from the controller state flags (nonfinite_j, uhat_clamped, saturated,
  time_backwards, not_started: steps with that bit; repeated_j_steps: steps whose J_used equals
  the previous one, i.e. stale J). ``controller_rate_hz`` and ``controller_period_jitter_p50_s`` /
  ``_p99_s`` repeat the main figures; ``counters`` holds escvs-sim's three keys.
* ``J_rate_hz`` (of ``J``), ``measured_delay_s`` (lag of J_delayed -- else J -- behind J_true by
  least squares over lags: :func:`estimate_delay`), ``measured_noise_std`` (std of J - J_delayed),
  ``delay_estimate`` (details).
* ``missing_samples`` per topic (the J topics, command, both ``~/state`` topics, /clock): in a
  lockstep run of known length, the steps without a sample (steps - distinct stamps) for a topic
  published every step; in a realtime run recorded by this package's recorder, the samples the
  publisher sent that the bag lacks (publication sequence numbers); otherwise gaps in the
  periodic series (span / median period + 1 - count). ``period_gaps``: those gaps for every
  topic (in realtime they are late timer ticks, not losses); ``recorder_lost``: messages the
  recorder saw missing from the publication sequence numbers.
* ``completed`` / ``error`` / ``plant_error``: from the run's own end record
  (``escvs_run_end.json``, written into the bag by escvs-run: the plant's exit code and summary
  line); a sample missing from the bag never makes a completed run "stopped". Without that
  record (a bag from ``ros2 bag record``) a lockstep bag with every step is complete, else
  unknown (None). ``error`` (and the red "plant error" line of the figures) only when the plant
  raised one (or the run failed).
* ``bag``: path, storage, files, topics with types and counts, roles, duplicates, notes, the run
  description, analysis time.
:func:`repair_bag` rebuilds a bag whose recorder was killed (no metadata.yaml, no MCAP summary,
uncommitted sqlite3).
"""

from __future__ import annotations

import json
import math
import mmap
import shutil
import sqlite3
import struct
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

from escvs_ros.core.metrics import compute_metrics
from escvs_ros.schemas.recorder import CUSTOM_DATA_RUN, RUN_END_NAME, SIDECAR_NAME

#: Fixed leading entries of the controller's ~/state (escvs_ros.nodes.controller.STATE_HEAD).
CONTROLLER_STATE_HEAD = ("J_used", "J_filtered", "uhat", "h", "phase", "flags")
WRENCH_AXES = ("force.x", "force.y", "force.z", "torque.x", "torque.y", "torque.z")

# controller ~/state flag bits (escvs_ros.core.law.FLAG_*)
FLAG_BITS = {"nonfinite_j": 1, "uhat_clamped": 2, "saturated": 4, "time_backwards": 8, "not_started": 16}

#: Samples at which the averaged system is evaluated for the plots.
AVERAGED_SAMPLES = 4001


class BagError(Exception):
    """A bag cannot be read (message says why and what to do)."""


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


# ============================================================================= raw reading
@dataclass
class Segment:
    """Raw messages of one topic from one chunk/file: CDR bytes at ``buf[starts[i]:starts[i]+lengths[i]]``."""

    log_ns: np.ndarray
    buf: np.ndarray
    starts: np.ndarray
    lengths: np.ndarray

    @property
    def n(self) -> int:
        return int(self.log_ns.size)

    def raw(self, i: int) -> bytes:
        s = int(self.starts[i])
        return bytes(self.buf[s:s + int(self.lengths[i])])

    @classmethod
    def from_list(cls, log_ns: Sequence[int], raws: Sequence[bytes]) -> "Segment":
        lengths = np.fromiter((len(r) for r in raws), dtype=np.int64, count=len(raws))
        starts = np.zeros(len(raws), dtype=np.int64)
        if len(raws) > 1:
            np.cumsum(lengths[:-1], out=starts[1:])
        buf = np.frombuffer(b"".join(raws), dtype=np.uint8)
        return cls(np.asarray(log_ns, dtype=np.int64), buf, starts, lengths)


@dataclass
class TopicInfo:
    """A topic as listed in the bag metadata."""

    name: str
    msgtype: str
    count: int
    offered_qos: list = field(default_factory=list)


def read_metadata(path: str | Path) -> dict[str, Any]:
    """``rosbag2_bagfile_information`` of a bag directory (BagError if missing/invalid)."""
    import yaml

    path = Path(path)
    meta_path = path / "metadata.yaml"
    if not path.is_dir():
        raise BagError(f"{path}: not a bag directory")
    if not meta_path.exists():
        raise BagError(f"{path}: no metadata.yaml (recorder killed?); repair it with "
                       f"'escvs-analyze --repair {path}'")
    try:
        meta = yaml.safe_load(meta_path.read_text())["rosbag2_bagfile_information"]
    except Exception as exc:  # noqa: BLE001
        raise BagError(f"{meta_path}: not a rosbag2 metadata file ({exc})") from None
    if int(meta.get("version", 0)) < 4:
        raise BagError(f"{meta_path}: rosbag2 metadata version {meta.get('version')} is not supported")
    return meta


class BagReader:
    """Raw access to the messages of a rosbag2 bag (see the module docstring)."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.meta = read_metadata(self.path)
        self.storage = str(self.meta.get("storage_identifier", ""))
        self.files = [self.path / f for f in self.meta.get("relative_file_paths", [])]
        self.compression_mode = str(self.meta.get("compression_mode") or "")
        cd = self.meta.get("custom_data") or {}
        self.custom_data: dict[str, str] = {str(k): str(v) for k, v in cd.items()}
        self.topics: dict[str, TopicInfo] = {}
        for t in self.meta.get("topics_with_message_count", []):
            tm = t["topic_metadata"]
            self.topics[tm["name"]] = TopicInfo(tm["name"], tm["type"], int(t.get("message_count", 0)),
                                                tm.get("offered_qos_profiles") or [])
        missing = [f for f in self.files if not f.exists()]
        if missing:
            raise BagError(f"{self.path}: storage file(s) missing: {', '.join(str(m) for m in missing)}")

    @property
    def duration_ns(self) -> int:
        return int((self.meta.get("duration") or {}).get("nanoseconds", 0))

    @property
    def message_count(self) -> int:
        return int(self.meta.get("message_count", 0))

    # ------------------------------------------------------------------ segments
    def segments(self, topics: Iterable[str] | None = None) -> dict[str, list[Segment]]:
        """Raw messages per topic (in storage order, one segment per chunk/file)."""
        want = set(self.topics) if topics is None else set(topics) & set(self.topics)
        out: dict[str, list[Segment]] = {t: [] for t in want}
        if not want:
            return out
        fast_ok = self.compression_mode in ("", "none")
        if fast_ok:
            for f in self.files:
                if f.suffix == ".mcap":
                    done = _mcap_segments(f, want, out)
                elif f.suffix == ".db3":
                    done = _sqlite_segments(f, want, out)
                else:
                    done = False
                if not done:
                    fast_ok = False
                    break
        if not fast_ok:                       # compressed files, unindexed MCAP ...: rosbags reader
            out = {t: [] for t in want}
            _anyreader_segments(self.path, want, out)
        return out


def _mcap_segments(path: Path, want: set[str], out: dict[str, list[Segment]]) -> bool:
    """Fast MCAP reading through the chunk and message indexes; False if the file has none."""
    from rosbags.rosbag2.storage_mcap import McapReader, decompress

    r = McapReader(path)
    try:
        r.open()
    except Exception as exc:  # noqa: BLE001
        raise BagError(f"{path}: {exc} (incomplete file? try 'escvs-analyze --repair')") from None
    try:
        if not r.chunks:
            return False
        chans = {cid: ch.topic for cid, ch in r.channels.items()}
        with open(path, "rb") as fh:
            mm = mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ)
            try:
                filebuf = np.frombuffer(mm, dtype=np.uint8)
                for chunk in r.chunks:
                    cids = [cid for cid in chunk.message_index_offsets if chans.get(cid) in want]
                    if not cids:
                        if any(chans.get(c) in want for c in chunk.channel_count):
                            return False       # messages of interest without a message index
                        continue
                    data_off = chunk.chunk_start_offset + 9 + 40 + len(chunk.compression)
                    if chunk.compression:
                        (crc,) = struct.unpack_from("<I", mm, chunk.chunk_start_offset + 9 + 24)
                        raw = decompress(mm[data_off:data_off + chunk.compressed_size], chunk.compression,
                                         chunk.uncompressed_size, crc)
                        cbuf = np.frombuffer(raw, dtype=np.uint8)
                    else:
                        cbuf = filebuf[data_off:data_off + chunk.uncompressed_size]
                    for cid in cids:
                        off = chunk.message_index_offsets[cid]
                        (rlen,) = struct.unpack_from("<I", mm, off + 11)
                        idx = np.frombuffer(mm, dtype="<u8", count=rlen // 8, offset=off + 15).reshape(-1, 2)
                        if idx.size == 0:
                            continue
                        log_ns = idx[:, 0].astype(np.int64)
                        rec = idx[:, 1].astype(np.int64)
                        rec_len = np.ascontiguousarray(_gather(cbuf, rec + 1, 8)).view("<u8")[:, 0].astype(np.int64)
                        seg = Segment(log_ns, cbuf, rec + 31, rec_len - 22)
                        out[chans[cid]].append(seg)
                # keep the mapping alive as long as the arrays reference it
                _KEEP.append(mm)
            except BaseException:
                mm.close()
                raise
    finally:
        r.close()
    return True


_KEEP: list = []   # mmaps referenced by Segment buffers (closed when the process ends)


def release_buffers() -> None:
    """Drop references to memory-mapped bag files (call after the columns were decoded)."""
    _KEEP.clear()


def _sqlite_segments(path: Path, want: set[str], out: dict[str, list[Segment]]) -> bool:
    """One pass over the messages table (rowid order = write order; sorted by time later)."""
    con = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
    try:
        ids = {tid: name for tid, name in con.execute("SELECT id, name FROM topics") if name in want}
        if not ids:
            return True
        marks = ",".join("?" * len(ids))
        rows = con.execute(f"SELECT topic_id, timestamp, data FROM messages WHERE topic_id IN ({marks}) "
                           "ORDER BY id", list(ids)).fetchall()
    finally:
        con.close()
    if not rows:
        return True
    tid = np.fromiter((r[0] for r in rows), dtype=np.int64, count=len(rows))
    tss = np.fromiter((r[1] for r in rows), dtype=np.int64, count=len(rows))
    for t, name in ids.items():
        sel = np.flatnonzero(tid == t)
        if sel.size:
            out[name].append(Segment.from_list(tss[sel], [rows[i][2] for i in sel.tolist()]))
    return True


def _anyreader_segments(path: Path, want: set[str], out: dict[str, list[Segment]]) -> None:
    """Generic (slow) path: rosbags AnyReader."""
    from rosbags.highlevel import AnyReader

    acc: dict[str, tuple[list, list]] = {t: ([], []) for t in want}
    with AnyReader([path], default_typestore=typestore()) as reader:
        conns = [c for c in reader.connections if c.topic in want]
        for c, t, raw in reader.messages(connections=conns):
            a = acc[c.topic]
            a[0].append(t)
            a[1].append(raw)
    for t, (ts, raws) in acc.items():
        out[t] = [Segment.from_list(ts, raws)] if ts else []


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


def _u32(buf, pos):
    return np.ascontiguousarray(_gather(buf, pos, 4)).view("<u4")[:, 0].astype(np.int64)


def _i32(buf, pos):
    return np.ascontiguousarray(_gather(buf, pos, 4)).view("<i4")[:, 0].astype(np.int64)


def _f64(buf, pos, count: int) -> np.ndarray:
    return np.ascontiguousarray(_gather(buf, pos, 8 * count)).view("<f8")


def _align(rel, a: int):
    return (rel + (a - 1)) // a * a


class _Irregular(Exception):
    """The fast decoder cannot handle these bytes: use the generic path."""


def _check_le(seg: Segment, min_len: int) -> None:
    if seg.n == 0:
        return
    if np.any(seg.lengths < min_len):
        raise _Irregular("short message")
    enc = _gather(seg.buf, seg.starts, 2)
    if np.any(enc[:, 0] != 0) or np.any(enc[:, 1] != 1):
        raise _Irregular("not little-endian plain CDR")


def _header(seg: Segment) -> tuple[np.ndarray, np.ndarray]:
    """(stamp ns, relative offset after header.frame_id) of every message."""
    base = seg.starts + 4
    sec = _i32(seg.buf, base)
    nsec = _u32(seg.buf, base + 4)
    flen = _u32(seg.buf, base + 8)
    rel = 12 + flen
    if np.any(rel > seg.lengths - 4):
        raise _Irregular("bad frame_id length")
    return sec * 1_000_000_000 + nsec, rel


def _dec_float64(seg: Segment) -> dict[str, np.ndarray]:
    _check_le(seg, 12)
    return {"data": _f64(seg.buf, seg.starts + 4, 1)[:, 0].copy()}


def _dec_clock(seg: Segment) -> dict[str, np.ndarray]:
    _check_le(seg, 12)
    base = seg.starts + 4
    return {"clock": _i32(seg.buf, base) * 1_000_000_000 + _u32(seg.buf, base + 4)}


def _stamped_doubles(seg: Segment, names: Sequence[str], *, extra_string: bool = False) -> dict[str, np.ndarray]:
    _check_le(seg, 16)
    stamp, rel = _header(seg)
    if extra_string:                           # e.g. Odometry.child_frame_id
        rel = _align(rel, 4)
        slen = _u32(seg.buf, seg.starts + 4 + rel)
        rel = rel + 4 + slen
    rel = _align(rel, 8)
    if np.any(seg.starts + 4 + rel + 8 * len(names) > seg.starts + seg.lengths):
        raise _Irregular("message too short")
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
            for fld, (cpos, off, cnt) in arrays.items():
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
    except _Irregular:
        pass
    return _generic(seg, msgtype)


# ============================================================================= topic columns
@dataclass
class TopicData:
    """One topic as columns: ``log_ns`` (bag timestamps, int ns) and the decoded fields."""

    name: str
    msgtype: str
    log_ns: np.ndarray
    cols: dict[str, np.ndarray]

    @property
    def n(self) -> int:
        return int(self.log_ns.size)

    @property
    def stamp_ns(self) -> np.ndarray | None:
        return self.cols.get("header.stamp")

    def joint_names(self, fld: str = "position") -> list[str]:
        p = fld + "."
        return [k[len(p):] for k in self.cols if k.startswith(p)]


def _concat_cols(parts: list[dict[str, np.ndarray]], sizes: list[int]) -> dict[str, np.ndarray]:
    keys: list[str] = []
    for p in parts:
        keys += [k for k in p if k not in keys]
    out = {}
    for k in keys:
        chunks = []
        for p, n in zip(parts, sizes):
            v = p.get(k)
            if v is None:
                ref = next(q[k] for q in parts if k in q)
                v = np.full(n, np.nan) if ref.dtype.kind == "f" else np.zeros(n, ref.dtype)
            chunks.append(v)
        out[k] = np.concatenate(chunks) if len(chunks) > 1 else chunks[0]
    return out


def read_topics(bag: BagReader | str | Path, topics: Iterable[str] | None = None) -> dict[str, TopicData]:
    """Decode topics of a bag into :class:`TopicData` (sorted by bag time, stable)."""
    reader = bag if isinstance(bag, BagReader) else BagReader(bag)
    segs = reader.segments(topics)
    out = {}
    for name, parts in segs.items():
        msgtype = reader.topics[name].msgtype
        dec = [decode_segment(s, msgtype) for s in parts]
        sizes = [s.n for s in parts]
        log_ns = np.concatenate([s.log_ns for s in parts]) if parts else np.zeros(0, np.int64)
        cols = _concat_cols(dec, sizes) if parts else {}
        if log_ns.size > 1 and np.any(np.diff(log_ns) < 0):
            order = np.argsort(log_ns, kind="stable")
            log_ns = log_ns[order]
            cols = {k: v[order] for k, v in cols.items()}
        out[name] = TopicData(name, msgtype, log_ns, cols)
    release_buffers()
    return out


# ============================================================================= run analysis
def _last(name: str) -> str:
    return name.rstrip("/").rsplit("/", 1)[-1]


def _plants() -> dict[str, Any]:
    try:
        from plant_sims import PLANTS

        return {c.NAME: c for c in PLANTS.values()}
    except Exception:  # noqa: BLE001
        return {}


@dataclass
class RunTopics:
    """Which bag topic plays which role."""

    J_true: str | None = None
    J_delayed: str | None = None
    J: str | None = None
    command: str | None = None
    controller_state: str | None = None
    plant_state: str | None = None
    system: str | None = None
    clock: str | None = None


def identify_topics(topics: Mapping[str, TopicInfo], plant_names: Mapping[str, Sequence[str]] | None = None
                    ) -> RunTopics:
    """Assign roles to bag topics by name (last name component) and type."""
    rt = RunTopics()
    for name, ti in sorted(topics.items()):
        last = _last(name)
        parent = _last(name.rsplit("/", 1)[0]) if name.count("/") > 1 else ""
        if ti.msgtype == "std_msgs/msg/Float64":
            if last == "J_true" and rt.J_true is None:
                rt.J_true = name
            elif last == "J_delayed" and rt.J_delayed is None:
                rt.J_delayed = name
            elif last == "J" and rt.J is None:
                rt.J = name
        elif last == "command" and ti.msgtype in ("geometry_msgs/msg/WrenchStamped",
                                                  "geometry_msgs/msg/Vector3Stamped") and rt.command is None:
            rt.command = name
        elif ti.msgtype == "rosgraph_msgs/msg/Clock" and rt.clock is None:
            rt.clock = name
        elif ti.msgtype == "sensor_msgs/msg/JointState" and last == "state":
            if parent == "escvs_controller" and rt.controller_state is None:
                rt.controller_state = name
            else:
                for sysname, cls in _plants().items():
                    if parent == cls.NODE_NAME and rt.plant_state is None:
                        rt.plant_state, rt.system = name, sysname
    return rt


def clean_j_topic(roles: RunTopics) -> str | None:
    """The topic of the clean objective: J_true; without it (no injector in the chain) J."""
    if roles.J_true is not None:
        return roles.J_true
    if roles.J is not None and roles.J_delayed is None:
        return roles.J
    return None


def clean_j(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """(t [s] from the first sample, J) of a bag's clean objective (duplicate times dropped)."""
    reader = BagReader(path)
    topic = clean_j_topic(identify_topics(reader.topics))
    if topic is None:
        raise BagError(f"{path}: no J_true/J topic")
    td = read_topics(reader, [topic])[topic]
    ns, J = _dedupe(td.log_ns, td.cols.get("data", np.zeros(0)))
    return (ns - (ns[0] if ns.size else 0)) / 1e9, J


def _dedupe(t_ns: np.ndarray, *arrays: np.ndarray) -> tuple[np.ndarray, ...]:
    """Keep the first sample of every distinct time (input sorted by time)."""
    if t_ns.size == 0:
        return (t_ns, *arrays)
    keep = np.ones(t_ns.size, dtype=bool)
    keep[1:] = t_ns[1:] != t_ns[:-1]
    return (t_ns[keep], *(a[keep] for a in arrays))


def _by_stamp(td: TopicData) -> tuple[np.ndarray, np.ndarray]:
    """(sorted unique stamps, row index of their first occurrence)."""
    st = td.stamp_ns if td.stamp_ns is not None else td.log_ns
    order = np.argsort(st, kind="stable")
    sst = st[order]
    keep = np.ones(sst.size, dtype=bool)
    keep[1:] = sst[1:] != sst[:-1]
    return sst[keep], order[keep]


def _hold(src_ns: np.ndarray, y: np.ndarray, dst_ns: np.ndarray) -> np.ndarray:
    """Sample-and-hold ``y(src)`` at ``dst`` (latest at or before; NaN before the first)."""
    y = np.asarray(y, dtype=np.float64)
    if src_ns.size == 0:
        return np.full(dst_ns.size, np.nan)
    i = np.searchsorted(src_ns, dst_ns, side="right") - 1
    out = y[np.clip(i, 0, None)]
    return np.where(i >= 0, out, np.nan)


def period_stats(t_ns: np.ndarray, nominal_s: float | None = None) -> dict[str, Any]:
    """Rate and period statistics of event times (unique, sorted, ns)."""
    n = int(t_ns.size)
    if n < 2:
        return {"samples": n, "rate_hz": None, "period_p50_s": None, "period_p99_s": None,
                "jitter_p50_s": None, "jitter_p99_s": None, "period_max_s": None}
    per = np.diff(t_ns).astype(np.float64) / 1e9
    span = (int(t_ns[-1]) - int(t_ns[0])) / 1e9
    p50 = float(np.percentile(per, 50))
    nom = float(nominal_s) if nominal_s else p50
    jit = np.abs(per - nom)
    return {"samples": n, "rate_hz": (n - 1) / span if span > 0 else None,
            "period_p50_s": p50, "period_p99_s": float(np.percentile(per, 99)),
            "period_max_s": float(per.max()),
            "jitter_p50_s": float(np.percentile(jit, 50)), "jitter_p99_s": float(np.percentile(jit, 99)),
            "nominal_period_s": nom}


def missing_samples(t_ns: np.ndarray) -> int | None:
    """Missing samples of a (nearly) periodic series: span / median period + 1 - count."""
    if t_ns.size < 3:
        return None
    per = np.diff(t_ns)
    med = float(np.median(per))
    if med <= 0:
        return None
    expected = int(round((int(t_ns[-1]) - int(t_ns[0])) / med)) + 1
    return max(0, expected - int(t_ns.size))


def estimate_delay(t_ns: np.ndarray, clean: np.ndarray, meas_t_ns: np.ndarray, meas: np.ndarray, *,
                   max_lag_s: float = 2.0) -> dict[str, Any]:
    """Lag of ``meas`` behind ``clean`` (least squares over lags on the clean time grid).

    The measured series is first held onto the clean grid; the lag L (in samples) minimising the
    mean squared difference ``meas[i] - clean[i - L]`` is searched coarse-to-fine; the delay is
    L times the median sample period. Returns ``delay_s`` (None if undeterminable), ``lag_samples``,
    ``rms_residual`` (its root mean square difference) and ``dt_s``.
    """
    ok = np.isfinite(clean)
    if t_ns.size < 10 or meas_t_ns.size < 10:
        return {"delay_s": None, "lag_samples": None, "rms_residual": None, "dt_s": None}
    dt_ns = float(np.median(np.diff(t_ns)))
    m = _hold(meas_t_ns, meas, t_ns)
    c = np.where(ok, clean, np.nan)
    n = c.size
    max_lag = int(min(n // 2, max(1, round(max_lag_s * 1e9 / dt_ns))))

    def cost(lag: int) -> float:
        a = m[lag:]
        b = c[:n - lag]
        d = a - b
        d = d[np.isfinite(d)]
        return float(np.mean(d * d)) if d.size > n // 4 else math.inf

    step = max(1, max_lag // 200)
    lags = list(range(0, max_lag + 1, step))
    costs = [cost(L) for L in lags]
    best = lags[int(np.argmin(costs))]
    lo, hi = max(0, best - step), min(max_lag, best + step)
    fine = list(range(lo, hi + 1))
    fc = [cost(L) for L in fine]
    best = fine[int(np.argmin(fc))]
    bc = min(fc)
    return {"delay_s": best * dt_ns / 1e9 if math.isfinite(bc) else None, "lag_samples": int(best),
            "rms_residual": math.sqrt(bc) if math.isfinite(bc) else None, "dt_s": dt_ns / 1e9,
            "max_lag_s": max_lag * dt_ns / 1e9}


@dataclass
class BagRun:
    """A bag turned into the columns and metrics of one run (plot_run-compatible)."""

    path: Path
    metrics: dict[str, Any]
    t: np.ndarray
    cols: dict[str, np.ndarray]
    system: str | None
    experiment: Any = None
    error: str | None = None
    run_info: dict[str, Any] | None = None
    topics: dict[str, TopicData] = field(default_factory=dict)
    roles: RunTopics = field(default_factory=RunTopics)
    clean_topic: str | None = None

    def columns(self) -> dict[str, np.ndarray]:
        """t, J, J_measured, uhat, h, plant states, cmd.<axis> on the J_true time grid."""
        return dict(self.cols)


def read_run_info(path: str | Path, reader: BagReader | None = None) -> dict[str, Any] | None:
    """The run description: ``<bag>/escvs_run.json``, else the metadata custom_data, else None."""
    path = Path(path)
    for p in (path / SIDECAR_NAME, path.parent / f"{path.name}.{SIDECAR_NAME}"):
        if p.exists():
            try:
                return json.loads(p.read_text())
            except ValueError:
                pass
    if reader is not None and CUSTOM_DATA_RUN in reader.custom_data:
        try:
            return json.loads(reader.custom_data[CUSTOM_DATA_RUN])
        except ValueError:
            return None
    return None


def read_run_end(path: str | Path) -> dict[str, Any] | None:
    """The run's end record ``<bag>/escvs_run_end.json`` written by escvs-run after the run
    (``completed``, ``plant_error``, ``plant_summary``, ``steps_expected`` ...), else None."""
    p = Path(path) / RUN_END_NAME
    if not p.exists():
        return None
    try:
        d = json.loads(p.read_text())
    except (OSError, ValueError):
        return None
    return d if isinstance(d, dict) else None


def topic_completeness(t_ns: np.ndarray, steps: int | None, dt_ns: int | None) -> int | None:
    """Missing samples of one topic: in a lockstep run of known length, the steps without a sample
    (``steps`` - distinct stamps) for a topic published every step; otherwise gaps in the series
    (:func:`missing_samples`; a decimated topic is judged against its own period)."""
    if steps and dt_ns and t_ns.size >= 2:
        per = float(np.median(np.diff(t_ns)))
        if abs(per - dt_ns) <= 0.01 * dt_ns:
            return max(0, int(steps) - int(np.unique(t_ns).size))
    if steps and t_ns.size < 2:
        return int(steps) - int(t_ns.size)
    return missing_samples(t_ns)


def experiment_from_run_info(info: Mapping[str, Any] | None) -> tuple[Any, str | None]:
    """(Experiment or None, note) from a run description (``config_files`` + ``overrides``)."""
    if not info:
        return None, "no run description (escvs_run.json): config unknown"
    files = info.get("config_files") or info.get("configs") or []
    if isinstance(files, str):
        files = [files]
    if not files:
        return None, "run description has no config_files"
    try:
        from escvs_ros.schemas.files import find_config
        from escvs_ros.offline.sim import Experiment

        paths = [find_config(str(f)) for f in files]
        ov = dict(info.get("overrides") or {})
        allowed = ("duration_s", "dt_s", "delay_s", "noise_std", "noise_distribution", "seed",
                   "controller", "plant")
        ov = {k: v for k, v in ov.items() if k in allowed and v is not None}
        return Experiment.from_files(paths, **ov), None
    except Exception as exc:  # noqa: BLE001 - analysis still works without the config
        return None, f"config of the run could not be loaded: {type(exc).__name__}: {exc}"


def _axes_from_state(names: Sequence[str]) -> list[str]:
    labels = [n[4:] for n in names if n.startswith("cmd.")]
    return [lb if lb in WRENCH_AXES else "none" for lb in labels]


def analyze_bag(path: str | Path, *, averaged: bool = True) -> BagRun:
    """Read a bag and compute the run's metrics (see the module docstring)."""
    t_start = time.perf_counter()
    path = Path(path)
    reader = BagReader(path)
    roles = identify_topics(reader.topics)
    info = read_run_info(path, reader)
    end = read_run_end(path)
    exp, exp_note = experiment_from_run_info(info)
    wanted = [t for t in (roles.J_true, roles.J_delayed, roles.J, roles.command, roles.controller_state,
                          roles.plant_state) if t]
    clock_topics = [t for t, ti in reader.topics.items() if ti.msgtype == "rosgraph_msgs/msg/Clock"]
    wanted += [t for t in clock_topics if t not in wanted]
    topics = read_topics(reader, wanted)
    notes: list[str] = [exp_note] if exp_note else []

    system = roles.system or (exp.system if exp is not None else None)
    plant_cls = _plants().get(system) if system else None

    # ---- J (clean) and the time grid. Without injectors escvs-run remaps the plant's J_true
    # straight to J: then J is the clean objective.
    clean_topic = clean_j_topic(roles)
    if clean_topic is not None and clean_topic != roles.J_true:
        notes.append(f"no J_true topic: {roles.J} used as the clean objective (no injector in the chain)")
        if exp is not None and (exp.delay_s > 0 or exp.noise["std"] > 0):
            notes.append("WARNING: the run description has a delay/noise but there is no J_true topic")
    meas_topic = roles.J if roles.J != clean_topic else None
    if clean_topic:
        jt = topics[clean_topic]
        j_ns, J = _dedupe(jt.log_ns, jt.cols.get("data", np.zeros(0)))
    elif roles.plant_state and plant_cls is not None:
        notes.append("no J_true/J topic: J computed from the plant state")
        ps = topics[roles.plant_state]
        st, idx = _by_stamp(ps)
        x = np.column_stack([ps.cols[f"position.{n}"][idx] for n in plant_cls.STATE_NAMES])
        p = exp.plant() if exp is not None else plant_cls({})
        j_ns, J = st, np.array([p.objective(np.ascontiguousarray(row)) for row in x])
    else:
        raise BagError(f"{path}: no J_true topic (topics: {', '.join(sorted(reader.topics))})")
    t0 = int(j_ns[0]) if j_ns.size else 0
    t = (j_ns - t0) / 1e9
    cols: dict[str, np.ndarray] = {"t": t, "J": J}

    # ---- measured J
    jm_src = meas_topic or roles.J_delayed
    if jm_src:
        jm = topics[jm_src]
        m_ns, m_val = _dedupe(jm.log_ns, jm.cols.get("data", np.zeros(0)))
        cols["J_measured"] = _hold(m_ns, m_val, j_ns)
    else:
        cols["J_measured"] = J.copy()

    # ---- controller state
    uhat = np.zeros(0)
    counters: dict[str, int] = {}
    axes: list[str] = []
    ctrl_ns = np.zeros(0, np.int64)
    if roles.controller_state:
        cs = topics[roles.controller_state]
        ctrl_ns, idx = _by_stamp(cs)
        names = cs.joint_names()
        axes = _axes_from_state(names)
        if "position.uhat" in cs.cols:
            uhat = cs.cols["position.uhat"][idx]
            cols["uhat"] = _hold(ctrl_ns, uhat, j_ns)
        if "position.h" in cs.cols:
            cols["h"] = _hold(ctrl_ns, cs.cols["position.h"][idx], j_ns)
        if "position.flags" in cs.cols:
            fl = cs.cols["position.flags"][idx]
            fl = np.where(np.isfinite(fl), fl, 0).astype(np.int64)
            counters = {k: int(np.count_nonzero(fl & b)) for k, b in FLAG_BITS.items()}
        if "position.J_used" in cs.cols:
            ju = cs.cols["position.J_used"][idx]
            counters["repeated_j_steps"] = int(np.count_nonzero(ju[1:] == ju[:-1])) if ju.size > 1 else 0
    if exp is not None:
        cfg_axes = list(exp.controller.axes)
        if not axes:
            axes = cfg_axes
    # ---- command
    command = np.zeros((0, len(axes)))
    cmd_stats: dict[str, Any] = {}
    if roles.command:
        cm = topics[roles.command]
        c_ns, idx = _by_stamp(cm)
        is_wrench = cm.msgtype.endswith("WrenchStamped")
        if not axes:
            axes = [a for a in (WRENCH_AXES if is_wrench else ("torque.x", "torque.y", "torque.z"))
                    if np.any(_cmd_col(cm, a, is_wrench)[idx] != 0)]
        command = np.column_stack([_cmd_col(cm, a, is_wrench)[idx] if a != "none" else np.zeros(idx.size)
                                   for a in axes]) if axes else np.zeros((idx.size, 0))
        for i, a in enumerate(axes):
            if a != "none":
                cols[f"cmd.{a}"] = _hold(c_ns, command[:, i], j_ns)
        nominal = None
        if exp is not None and exp.controller.trigger == "timer":
            nominal = 1.0 / exp.controller.rate_hz
        cmd_stats = period_stats(c_ns, nominal)
        cmd_stats["missing_samples"] = missing_samples(c_ns)

    # ---- plant state
    final_state: dict[str, float] = {}
    if roles.plant_state:
        ps = topics[roles.plant_state]
        st, idx = _by_stamp(ps)
        snames = ps.joint_names()
        if plant_cls is not None:
            snames = [n for n in plant_cls.STATE_NAMES if n in snames] + \
                     [n for n in snames if n not in plant_cls.STATE_NAMES]
        for nm in snames:
            cols[nm] = _hold(st, ps.cols[f"position.{nm}"][idx], j_ns)
        if st.size:
            final_state = {nm: float(ps.cols[f"position.{nm}"][idx[-1]]) for nm in snames}

    # ---- duration and completeness
    n = int(t.size)
    dt_ns = int(np.median(np.diff(j_ns))) if n > 1 else 0
    duration = (int(j_ns[-1]) - t0 + dt_ns) / 1e9 if n else 0.0
    # The run's own end (escvs_run_end.json) decides whether it completed: a sample missing from
    # the bag is a recording defect (reported per topic below), not a stopped run. Only a plant
    # that raised an error is a plant error.
    completed: bool | None = None
    error = None
    plant_error = None
    lockstep = str((info or {}).get("mode", "lockstep")) == "lockstep"
    steps_expected = exp.n_steps if (exp is not None and lockstep) else None
    if end is not None:
        completed = bool(end.get("completed"))
        plant_error = end.get("plant_error") or None
        steps_expected = end.get("steps_expected") or steps_expected
        if plant_error:
            error = f"plant error: {plant_error}"
        elif not completed:
            fails = "; ".join(f"{f.get('node')}: {f.get('reason')}" for f in end.get("failures") or [])
            error = f"the run did not complete ({fails or 'see escvs-run output'})"
        if completed and lockstep and exp is not None:
            duration = float(exp.duration_s)
    else:
        notes.append(f"no run end record ({RUN_END_NAME}): completion judged from the J sample count")
        if exp is not None and not lockstep:
            notes.append("realtime run: sample count not checked against the config's duration")
        if steps_expected:
            completed = n == steps_expected or None        # fewer samples: unknown (lost, or stopped)
            if completed:
                duration = float(exp.duration_s)
            else:
                notes.append(f"the bag has {n} distinct J steps of {steps_expected} "
                             f"({exp.duration_s:g} s at dt = {exp.dt_s:g} s)")

    m = compute_metrics(t, J, uhat, command, axes=axes, duration_s=duration, final_state=final_state)
    from escvs_ros.analysis.results import flag_divergence

    m["system"] = system
    m["completed"] = completed
    m["error"] = error
    m["experiment"] = exp.describe() if exp is not None else {"system": system}
    sim_counters = {k: counters[k] for k in ("nonfinite_j", "uhat_clamped", "saturated") if k in counters}
    m["counters"] = sim_counters
    flag_divergence(m, J=J)
    m["config_files"] = [str(f) for f in ((info or {}).get("config_files") or [])]
    m["record_every"] = 1
    m["samples"] = n

    # ---- bag-only figures
    m["source"] = "bag"
    m["controller"] = {**cmd_stats, "counters": counters, "state_samples": int(ctrl_ns.size)}
    m["controller_rate_hz"] = cmd_stats.get("rate_hz")
    m["controller_period_jitter_p50_s"] = cmd_stats.get("jitter_p50_s")
    m["controller_period_jitter_p99_s"] = cmd_stats.get("jitter_p99_s")
    jrate_src = roles.J or clean_topic
    if jrate_src:
        jr_ns = _dedupe(topics[jrate_src].log_ns)[0]
        jst = period_stats(jr_ns)
        m["J_rate_hz"] = jst["rate_hz"]
        m["J_rate_topic"] = jrate_src
    else:
        m["J_rate_hz"] = None
    delay_info: dict[str, Any] = {}
    ref = roles.J_delayed or meas_topic
    if clean_topic and ref:
        max_lag = 2.0
        if exp is not None:
            max_lag = max(max_lag, 2.0 * exp.delay_s)
        max_lag = min(max_lag, 0.25 * max(duration, 1e-9))
        rd = topics[ref]
        r_ns, r_val = _dedupe(rd.log_ns, rd.cols.get("data", np.zeros(0)))
        delay_info = estimate_delay(j_ns, J, r_ns, r_val, max_lag_s=max_lag)
        delay_info["from"] = f"{clean_topic} -> {ref}"
        if meas_topic and roles.J_delayed:
            a_ns, a_val = _dedupe(topics[meas_topic].log_ns, topics[meas_topic].cols.get("data", np.zeros(0)))
            d = _hold(a_ns, a_val, r_ns) - r_val
            d = d[np.isfinite(d)]
            delay_info["noise_std"] = float(np.std(d)) if d.size > 1 else None
            delay_info["noise_mean"] = float(np.mean(d)) if d.size else None
    elif clean_topic and not ref:
        delay_info = {"delay_s": 0.0 if clean_topic == roles.J else None,
                      "from": "no measured J topic besides the clean one"}
    m["measured_delay_s"] = delay_info.get("delay_s")
    m["measured_noise_std"] = delay_info.get("noise_std")
    m["delay_estimate"] = delay_info
    try:
        from escvs_ros.schemas.recorder import CUSTOM_DATA_LOST

        rec_lost = json.loads(reader.custom_data.get(CUSTOM_DATA_LOST, "null"))
    except ValueError:
        rec_lost = None
    lost = {}
    gaps = {}
    run_dt = int(exp.dt_ns) if exp is not None else (dt_ns or None)
    for name, td in topics.items():
        st = _by_stamp(td)[0] if td.stamp_ns is not None else _dedupe(td.log_ns)[0]
        if name in clock_topics:
            st = np.unique(td.cols.get("clock", td.log_ns)).astype(np.int64)
        gaps[name] = missing_samples(st)
        if lockstep:
            lost[name] = topic_completeness(st, steps_expected, run_dt)
        elif isinstance(rec_lost, dict):
            # realtime: what the publisher sent (its sequence numbers) and the bag lacks; a late
            # timer tick is not a lost sample (it is in period_gaps)
            lost[name] = int(rec_lost.get(name, 0))
        else:
            lost[name] = gaps[name]
    m["missing_samples"] = lost
    m["period_gaps"] = gaps
    m["steps_expected"] = steps_expected
    m["plant_error"] = plant_error
    m["run_end"] = end
    m["recorder_lost"] = rec_lost
    m["bag"] = {
        "path": str(path), "storage": reader.storage, "files": [f.name for f in reader.files],
        "message_count": reader.message_count, "duration_s": reader.duration_ns / 1e9,
        "ros_distro": reader.meta.get("ros_distro"),
        "topics": {nm: {"type": ti.msgtype, "count": ti.count} for nm, ti in sorted(reader.topics.items())},
        "roles": {k: v for k, v in vars(roles).items() if v},
        "duplicates": {nm: int(td.n - (_by_stamp(td)[0].size if td.stamp_ns is not None
                                       else _dedupe(td.log_ns)[0].size)) for nm, td in topics.items()},
        "run_info": info,
        "notes": notes,
        "analysis_s": None,
    }
    m["bag"]["analysis_s"] = time.perf_counter() - t_start
    m["bag"]["roles"]["clean_J"] = clean_topic
    return BagRun(path=path, metrics=m, t=t, cols=cols, system=system, experiment=exp,
                  error=f"plant error: {plant_error}" if plant_error else None,
                  run_info=info, topics=topics, roles=roles, clean_topic=clean_topic)


def _cmd_col(td: TopicData, axis: str, is_wrench: bool) -> np.ndarray:
    key = f"wrench.{axis}" if is_wrench else f"vector.{axis.split('.')[1]}"
    if not is_wrench and not axis.startswith("torque."):
        return np.zeros(td.n)
    return td.cols.get(key, np.zeros(td.n))


def averaged_prediction(run: BagRun) -> tuple[dict[str, np.ndarray] | None, str]:
    """The averaged-system prediction for a run whose config is known (None + why otherwise)."""
    if run.experiment is None:
        return None, "averaged prediction skipped: config of the run unknown"
    if run.t.size == 0:
        return None, "averaged prediction skipped: no samples"
    try:
        from escvs_ros.offline.averaging import simulate_averaged
    except ImportError as exc:
        return None, f"averaged prediction skipped: {exc}"
    t_eval = np.linspace(float(run.t[0]), float(run.t[-1]), min(run.t.size, AVERAGED_SAMPLES))
    try:
        cols = simulate_averaged(run.experiment, t_eval)
    except Exception as exc:  # noqa: BLE001 - optional extra
        return None, f"averaged prediction skipped: {type(exc).__name__}: {exc}"
    cols = {str(k): np.asarray(v, dtype=np.float64) for k, v in dict(cols).items()}
    cols.setdefault("t", t_eval)
    return cols, f"averaged (VOC) prediction: {len(cols) - 1} columns"


# ============================================================================= CSV tables
def topic_table(td: TopicData, t0_ns: int) -> dict[str, np.ndarray]:
    """Flat table of one topic: ``t`` (bag time - t0 [s]), ``stamp_t`` (header stamp - t0 [s]), fields."""
    out: dict[str, np.ndarray] = {"t": (td.log_ns - t0_ns) / 1e9}
    for k, v in td.cols.items():
        if k == "header.stamp":
            out["stamp_t"] = (v - t0_ns) / 1e9
        elif k == "clock":
            out["clock_s"] = v / 1e9
        elif k.endswith("stamp") and v.dtype.kind in "iu":
            out[k + "_t"] = (v - t0_ns) / 1e9
        else:
            out[k.replace(",", "_")] = np.asarray(v, dtype=np.float64)
    return out


# ============================================================================= repair
@dataclass
class RepairReport:
    path: Path
    status: str                 # "complete" | "repaired"
    messages: int
    topics: dict[str, int]
    start_ns: int | None
    end_ns: int | None
    notes: list[str]


def _mcap_salvage(f: Path) -> tuple[dict, dict, list, list[str]]:
    """Scan an MCAP file record by record (no summary needed): (schemas, channels, messages, notes).

    Messages are (channel id, log time, data). A truncated trailing record ends the scan.
    """
    from rosbags.rosbag2.storage_mcap import decompress

    data = f.read_bytes()
    notes = []
    if data[:8] != b"\x89MCAP0\r\n":
        raise BagError(f"{f}: not an MCAP file")
    schemas: dict[int, tuple[str, str, str]] = {}
    channels: dict[int, tuple[int, str, str, bytes]] = {}
    messages: list[tuple[int, int, bytes]] = []

    def records(buf, pos, end, nested):
        while pos + 9 <= end:
            op = buf[pos]
            (ln,) = struct.unpack_from("<Q", buf, pos + 1)
            body = pos + 9
            if body + ln > end:
                if not nested:
                    notes.append(f"{f.name}: truncated record (op 0x{op:02x}) at byte {pos}: "
                                 f"{end - pos} bytes dropped")
                return
            yield op, body, ln
            pos = body + ln

    def strng(buf, pos):
        (ln,) = struct.unpack_from("<I", buf, pos)
        return bytes(buf[pos + 4:pos + 4 + ln]).decode(), pos + 4 + ln

    def handle(buf, op, body, ln):
        if op == 0x03:
            (sid,) = struct.unpack_from("<H", buf, body)
            name, p = strng(buf, body + 2)
            enc, p = strng(buf, p)
            (dl,) = struct.unpack_from("<I", buf, p)
            schemas[sid] = (name, enc, bytes(buf[p + 4:p + 4 + dl]).decode())
        elif op == 0x04:
            cid, sid = struct.unpack_from("<HH", buf, body)
            topic, p = strng(buf, body + 4)
            enc, p = strng(buf, p)
            (ml,) = struct.unpack_from("<I", buf, p)
            channels[cid] = (sid, topic, enc, bytes(buf[p + 4:p + 4 + ml]))
        elif op == 0x05:
            cid, _seq, log_time, _pub = struct.unpack_from("<HIQQ", buf, body)
            messages.append((cid, log_time, bytes(buf[body + 22:body + ln])))

    mv = memoryview(data)
    # header record (op 0x01) first
    pos = 8
    for op, body, ln in records(mv, pos, len(data), False):
        if op == 0x06:                         # chunk
            start, end_t, usize, crc = struct.unpack_from("<QQQI", mv, body)
            comp, p = strng(mv, body + 28)
            (csize,) = struct.unpack_from("<Q", mv, p)
            raw = decompress(bytes(mv[p + 8:p + 8 + csize]), comp, usize, crc)
            rv = memoryview(raw)
            for op2, b2, l2 in records(rv, 0, len(raw), True):
                handle(rv, op2, b2, l2)
        elif op in (0x02,):                    # footer
            break
        else:
            handle(mv, op, body, ln)
    return schemas, channels, messages, notes


def _sqlite_salvage(f: Path) -> tuple[list, list, list[str]]:
    """(topics rows, messages rows, notes) of a sqlite3 bag file (committed data only)."""
    con = sqlite3.connect(str(f))          # read-write: rolls back a hot journal left by a kill
    try:
        cols = [r[1] for r in con.execute("PRAGMA table_info(topics)")]
        sel = ["id", "name", "type", "serialization_format",
               "offered_qos_profiles" if "offered_qos_profiles" in cols else "''",
               "type_description_hash" if "type_description_hash" in cols else "''"]
        topics = con.execute(f"SELECT {', '.join(sel)} FROM topics").fetchall()
        defs = {}
        if con.execute("SELECT name FROM sqlite_master WHERE name='message_definitions'").fetchone():
            for ttype, enc, text, h in con.execute(
                    "SELECT topic_type, encoding, encoded_message_definition, type_description_hash "
                    "FROM message_definitions"):
                defs[ttype] = (enc, text, h)
        msgs = con.execute("SELECT topic_id, timestamp, data FROM messages ORDER BY timestamp, id").fetchall()
    finally:
        con.close()
    return [(t, defs.get(t[2])) for t in topics], msgs, []


def _bag_is_readable(path: Path) -> tuple[bool, str]:
    try:
        r = BagReader(path)
        from rosbags.highlevel import AnyReader

        with AnyReader([path], default_typestore=typestore()) as ar:
            n = sum(c.msgcount for c in ar.connections)
        return True, f"{r.message_count} messages in metadata, {n} in the storage index"
    except Exception as exc:  # noqa: BLE001
        return False, str(exc)


def repair_bag(path: str | Path, *, keep_damaged: bool = True) -> RepairReport:
    """Make a bag readable after its recorder was killed.

    A complete bag is left alone (``status='complete'``). Otherwise every message still in the
    storage file(s) is salvaged -- MCAP: all flushed chunks, scanned record by record; sqlite3: the
    committed rows -- and a clean bag (same storage, same connections, offered QoS and
    timestamps, version 9 metadata) is written in its place. The damaged files are kept next to
    it as ``<name>.damaged`` (``keep_damaged=False`` deletes them).
    """
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.rosbag2.metadata import parse_qos
    from rosbags.rosbag2.storage_mcap import get_qos

    path = Path(path)
    if not path.is_dir():
        raise BagError(f"{path}: not a bag directory")
    ok, why = _bag_is_readable(path) if (path / "metadata.yaml").exists() else (False, "no metadata.yaml")
    if ok:
        r = BagReader(path)
        return RepairReport(path, "complete", r.message_count, {t: ti.count for t, ti in r.topics.items()},
                            int((r.meta.get("starting_time") or {}).get("nanoseconds_since_epoch", 0)),
                            None, [f"bag is complete ({why}); nothing to do"])
    files = sorted(path.glob("*.mcap")) + sorted(path.glob("*.db3"))
    if not files:
        raise BagError(f"{path}: no .mcap or .db3 storage file to repair ({why})")
    storage = "mcap" if files[0].suffix == ".mcap" else "sqlite3"
    ts = typestore()
    notes = [f"bag not readable: {why}"]
    # connections keyed by (topic, type): [msgtype, msgdef, rihs01, qos list]; messages (key, t, data)
    conns: dict[tuple[str, str], list] = {}
    messages: list[tuple[tuple[str, str], int, bytes]] = []
    for f in files:
        if f.suffix == ".mcap":
            schemas, channels, msgs, n2 = _mcap_salvage(f)
            notes += n2
            key_of = {}
            for cid, (sid, topic, enc, meta) in channels.items():
                sname, senc, sdef = schemas.get(sid, ("", "", ""))
                key = (topic, sname)
                key_of[cid] = key
                if key not in conns:
                    qos = get_qos(meta)
                    conns[key] = [sname, sdef, None, qos, enc]
            for cid, t, d in msgs:
                if cid in key_of:
                    messages.append((key_of[cid], t, d))
        else:
            topics, msgs, n2 = _sqlite_salvage(f)
            notes += n2
            key_of = {}
            for (tid, name, ttype, fmt, qos_text, thash), mdef in topics:
                key = (name, ttype)
                key_of[tid] = key
                if key not in conns:
                    try:
                        qos = parse_qos(qos_text) if qos_text else []
                    except Exception:  # noqa: BLE001
                        qos = []
                    conns[key] = [ttype, mdef[1] if mdef else None, thash or None, qos, fmt]
            for tid, t, d in msgs:
                if tid in key_of:
                    messages.append((key_of[tid], int(t), bytes(d)))
    if not conns:
        raise BagError(f"{path}: nothing salvageable (no connection records were flushed before the kill)")
    messages.sort(key=lambda m: m[1])
    tmp = path.with_name(path.name + ".repair-tmp")
    if tmp.exists():
        shutil.rmtree(tmp)
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    writer = Writer(tmp, version=9, storage_plugin=plugin)
    meta_custom = {}
    info = read_run_info(path)
    if info is not None:
        meta_custom[CUSTOM_DATA_RUN] = json.dumps(info, sort_keys=True)
    for k, v in meta_custom.items():
        writer.set_custom_data(k, v)
    writer.open()
    counts: dict[str, int] = {}
    try:
        wconn = {}
        for key, (msgtype, msgdef, rihs, qos, fmt) in conns.items():
            if msgtype in ts.fielddefs:
                c = writer.add_connection(key[0], msgtype, typestore=ts, offered_qos_profiles=qos,
                                          serialization_format=fmt or "cdr")
            elif msgdef and rihs:
                c = writer.add_connection(key[0], msgtype, msgdef=msgdef, rihs01=rihs,
                                          offered_qos_profiles=qos, serialization_format=fmt or "cdr")
            else:
                notes.append(f"{key[0]}: type {msgtype} unknown and no definition stored; dropped")
                continue
            wconn[key] = c
            counts[key[0]] = 0
        for key, t, d in messages:
            c = wconn.get(key)
            if c is not None:
                writer.write(c, t, d)
                counts[key[0]] += 1
        writer.close()
    except BaseException:
        writer.abort()
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    # swap in the repaired files
    for f in files:
        dst = f.with_name(f.name + ".damaged")
        if keep_damaged:
            f.replace(dst)
        else:
            f.unlink()
    for extra in path.glob("*.db3-journal"):
        extra.unlink()
    old_meta = path / "metadata.yaml"
    if old_meta.exists():
        old_meta.replace(path / "metadata.yaml.damaged")
    for f in tmp.iterdir():
        target = path / (f"{path.name}{f.suffix}" if f.name.startswith(tmp.name) else f.name)
        f.replace(target)
    shutil.rmtree(tmp, ignore_errors=True)
    # the metadata lists the storage file under the temporary name: rewrite it
    _fix_metadata_names(path, tmp.name)
    total = sum(counts.values())
    ts_all = [m[1] for m in messages]
    return RepairReport(path, "repaired", total, counts, min(ts_all) if ts_all else None,
                        max(ts_all) if ts_all else None, notes)


def _fix_metadata_names(path: Path, old_stem: str) -> None:
    meta = path / "metadata.yaml"
    text = meta.read_text()
    meta.write_text(text.replace(old_stem, path.name))
