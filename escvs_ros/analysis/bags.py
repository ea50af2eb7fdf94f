# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Opening and reading rosbag2 bags (ROS-free: numpy + rosbags only).

Reads bags written by the ``recorder`` node or by ``ros2 bag record`` (metadata version 8/9,
MCAP or sqlite3 storage, one or several files, MCAP chunks uncompressed/zstd/lz4) and turns
each topic into columns (:class:`TopicData`): the bag timestamps plus the message fields
(decoded by :mod:`escvs_ros.analysis.cdr`); :func:`topic_table` flattens one topic for CSV.

Speed: a 200 s run at 1 kHz has >10^6 messages. Messages are never turned into Python objects
on the fast path:

* MCAP: the chunk and message indexes give every message's offset; the raw bytes are gathered
  with numpy straight from the (memory-mapped or decompressed) chunk.
* sqlite3: one query per topic.
* CDR is parsed with numpy for the common message types (:mod:`escvs_ros.analysis.cdr`).

A bag that cannot be read raises :class:`BagError` (the message says why and what to do).
"""

from __future__ import annotations

import mmap
import sqlite3
import struct
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from escvs_ros.analysis.cdr import Segment, _gather, decode_segment, typestore


class BagError(Exception):
    """A bag cannot be read (message says why and what to do)."""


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
        """Bag duration from metadata.yaml [ns] (0 when absent)."""
        return int((self.meta.get("duration") or {}).get("nanoseconds", 0))

    @property
    def message_count(self) -> int:
        """Message count from metadata.yaml (0 when absent)."""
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
                        rec_len = (np.ascontiguousarray(_gather(cbuf, rec + 1, 8)).view("<u8")[:, 0]
                                   .astype(np.int64))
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
        for c, t_ns, raw in reader.messages(connections=conns):
            a = acc[c.topic]
            a[0].append(t_ns)
            a[1].append(raw)
    for t, (ts, raws) in acc.items():
        out[t] = [Segment.from_list(ts, raws)] if ts else []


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
        """Number of messages."""
        return int(self.log_ns.size)

    @property
    def stamp_ns(self) -> np.ndarray | None:
        """Header stamps [int ns], None for a topic without header."""
        return self.cols.get("header.stamp")

    def joint_names(self, fld: str = "position") -> list[str]:
        """Joint names of a JointState topic (from the ``<fld>.<name>`` columns)."""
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


#: Message type of the ``~/state_batch`` topics (escvs_ros.ros.state_batch).
STATE_BATCH_TYPE = "std_msgs/msg/Float64MultiArray"


def is_state_batch(topic: str, msgtype: str) -> bool:
    """True for a node's ``~/state_batch`` topic (rows ``sec, nanosec, ...``)."""
    return msgtype == STATE_BATCH_TYPE and topic.rsplit("/", 1)[-1] == "state_batch"


def state_batch_rows(msg: Any) -> tuple[list[str], np.ndarray]:
    """Column names and rows (one row per step, ``[sec, nanosec, *columns]``) of a deserialized
    ``~/state_batch`` message.

    Raises:
        ValueError: the layout is not a state batch's, or the data does not fill its rows
            (the text says which, to follow "message i ...").
    """
    dims = msg.layout.dim
    names = dims[1].label.split(",") if len(dims) == 2 else []
    if len(names) < 2 or names[:2] != ["sec", "nanosec"] or dims[1].size != len(names):
        raise ValueError(f"is not a state batch (layout {[(d.label[:40], d.size) for d in dims]})")
    data = np.asarray(msg.data, dtype=np.float64)
    if data.size != dims[0].size * len(names):
        raise ValueError(f"has {data.size} values for {dims[0].size} rows of {len(names)}")
    return names, data.reshape(dims[0].size, len(names))


def read_state_batches(bag: BagReader | str | Path, topics: Iterable[str]) -> dict[str, TopicData]:
    """Decode ``~/state_batch`` topics into one row per step, shaped like a ``~/state`` topic.

    A batch (std_msgs/Float64MultiArray) holds rows ``[sec, nanosec, *columns]``, the column
    names in ``layout.dim[1].label`` joined by ``,`` (:mod:`escvs_ros.ros.state_batch`). Each
    row becomes a sample: ``header.stamp`` [int ns] = sec/nanosec, ``position.<column>`` = its
    values, ``log_ns`` = the stamp, sorted by stamp (stable). A message of another layout is a
    :class:`BagError` naming the topic.
    """
    from escvs_ros.analysis.cdr import typestore

    reader = bag if isinstance(bag, BagReader) else BagReader(bag)
    ts = typestore()
    out: dict[str, TopicData] = {}
    for name, parts in reader.segments(topics).items():
        blocks: list[np.ndarray] = []
        cols: list[str] | None = None
        for seg in parts:
            for i in range(seg.n):
                try:
                    names, block = state_batch_rows(ts.deserialize_cdr(seg.raw(i), STATE_BATCH_TYPE))
                except ValueError as exc:
                    raise BagError(f"{name}: message {i} {exc}") from None
                if cols is None:
                    cols = names
                elif names != cols:
                    raise BagError(f"{name}: the batch columns changed within the bag")
                blocks.append(block)
        rows = np.concatenate(blocks) if blocks else np.zeros((0, len(cols or ["sec", "nanosec"])))
        stamp = rows[:, 0].astype(np.int64) * 1_000_000_000 + rows[:, 1].astype(np.int64)
        order = np.argsort(stamp, kind="stable")
        rows, stamp = rows[order], stamp[order]
        c: dict[str, np.ndarray] = {"header.stamp": stamp}
        for j, nm in enumerate((cols or [])[2:], start=2):
            c[f"position.{nm}"] = rows[:, j].copy()
        out[name] = TopicData(name, STATE_BATCH_TYPE, stamp.copy(), c)
    release_buffers()
    return out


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
