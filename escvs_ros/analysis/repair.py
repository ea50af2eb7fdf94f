# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Repair of rosbag2 bags whose recorder was killed (ROS-free: rosbags only).

:func:`repair_bag` rebuilds a bag whose recorder was killed (SIGKILL, power loss): no
metadata.yaml, no MCAP summary, uncommitted sqlite3. What was flushed (MCAP chunks, committed
sqlite3 rows) is salvaged into a new, complete bag; the damaged files are kept unless asked.
"""

from __future__ import annotations

import json
import shutil
import sqlite3
import struct
from dataclasses import dataclass
from pathlib import Path

from escvs_ros.analysis.bags import BagError, BagReader
from escvs_ros.analysis.cdr import typestore
from escvs_ros.analysis.runs import read_run_info
from escvs_ros.schemas.recorder import CUSTOM_DATA_RUN


# ============================================================================= repair
@dataclass
class RepairReport:
    """Outcome of :func:`repair_bag`: path, status, messages kept (total, per topic), span [ns], notes."""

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
            wc = wconn.get(key)
            if wc is not None:
                writer.write(wc, t, d)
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
