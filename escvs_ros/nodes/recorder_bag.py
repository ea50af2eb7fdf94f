# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The recorder's bag side (:mod:`escvs_ros.nodes.recorder`): the open rosbags writer and its
flush, one recorded topic, the QoS the recorder subscribes with and stores, and the CDR header
reads (``/clock`` and ``header.stamp``) that time the messages.
"""

from __future__ import annotations

import importlib
import struct
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from rclpy.qos import DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy


def _time_of(duration) -> Any:
    from rosbags.interfaces import QosTime

    ns = int(duration.nanoseconds)
    sec, nsec = divmod(ns, 1_000_000_000)
    return QosTime(sec=sec, nsec=nsec)


def _enum_by_name(enum_cls, value, default: str):
    name = getattr(value, "name", str(value)).upper()
    try:
        return enum_cls[name]
    except KeyError:
        return enum_cls[default]


def rosbags_qos(profile) -> Any:
    """Rclpy QoSProfile (as offered by a publisher) -> :class:`rosbags.interfaces.Qos`."""
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability

    return Qos(
        history=_enum_by_name(QosHistory, profile.history, "UNKNOWN"),
        depth=int(profile.depth),
        reliability=_enum_by_name(QosReliability, profile.reliability, "UNKNOWN"),
        durability=_enum_by_name(QosDurability, profile.durability, "UNKNOWN"),
        deadline=_time_of(profile.deadline),
        lifespan=_time_of(profile.lifespan),
        liveliness=_enum_by_name(QosLiveliness, profile.liveliness, "UNKNOWN"),
        liveliness_lease_duration=_time_of(profile.liveliness_lease_duration),
        avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions),
    )


def subscription_qos(offered: Sequence[Any], depth: int) -> QoSProfile:
    """The recorder's QoS for a topic with these offered publisher profiles (adaptive, like rosbag2)."""
    reliable = bool(offered) and all(p.reliability == ReliabilityPolicy.RELIABLE for p in offered)
    transient = bool(offered) and all(p.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in offered)
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=int(depth),
                      reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if transient else DurabilityPolicy.VOLATILE,
                      liveliness=LivelinessPolicy.AUTOMATIC)


def message_class(msgtype: str):
    """``pkg/msg/Name`` -> the Python message class (ImportError/AttributeError if unknown)."""
    pkg, kind, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{pkg}.{kind}"), name)


class BagSink:
    """The open rosbags writer plus the periodic flush (MCAP chunk / sqlite3 commit)."""

    def __init__(self, path: Path, storage: str) -> None:
        from rosbags.rosbag2 import StoragePlugin, Writer
        from rosbags.typesys import Stores, get_typestore

        self.path = path
        self.storage = storage
        self.typestore = get_typestore(Stores.ROS2_JAZZY)
        plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
        self.writer = Writer(path, version=9, storage_plugin=plugin)
        self.writer.open()
        self.closed = False
        self.flushes = 0

    def set_custom_data(self, key: str, value: str) -> None:
        self.writer.set_custom_data(key, value)

    def add_connection(self, topic: str, msgtype: str, qos: list) -> Any:
        return self.writer.add_connection(topic, msgtype, typestore=self.typestore,
                                          offered_qos_profiles=qos)

    def flush(self) -> None:
        """Make everything written so far survive a SIGKILL."""
        st = self.writer.storage
        if st is None:
            return
        chunk = getattr(st, "chunk", None)
        if chunk is not None and hasattr(st, "close_chunk"):      # MCAP (rosbags McapWriter)
            if chunk.msgs:
                st.close_chunk()
            st.bio.flush()
        elif hasattr(st, "conn"):                                   # sqlite3 (rosbags Sqlite3Writer)
            st.conn.commit()
        self.flushes += 1

    def close(self) -> None:
        if self.closed:
            return
        self.closed = True
        try:
            self.writer.close()
        except BaseException:
            try:
                self.writer.abort()
            finally:
                raise


class RecordedTopic:
    """One recorded (or internal) subscription."""

    __slots__ = ("name", "msgtype", "conn", "sub", "count", "record", "last_seq", "first_seq", "lost",
                 "track_seq", "stamped", "batch", "last_t")

    def __init__(self, name: str, msgtype: str, conn: Any, sub: Any, record: bool, track_seq: bool) -> None:
        self.name, self.msgtype, self.conn, self.sub = name, msgtype, conn, sub
        self.count = 0
        self.record = record
        self.last_seq = 0
        self.first_seq = 0         # the first recorded publication sequence number (0: none yet)
        self.lost = 0              # gaps in the publication sequence numbers (one publisher only)
        self.track_seq = track_seq
        self.stamped = False       # first field is a std_msgs/Header
        self.batch = False         # a ~/state_batch (rows stamped sec, nanosec)
        #: sim time mode: the latest step this topic is written up to [ns]: the header stamp of a
        #: stamped message, the last row's time of a state batch, else the bag time. Not the bag
        #: time of a stamped or batch message: a batch sent by an age timer after Clock(t_k+1)
        #: holds rows up to t_k only, and a late duplicate command stamped t_k sent after
        #: Clock(t_k+1) is timed t_k+1; acknowledging t_k+1 for them would let the plant end (or
        #: run on) before the recorder holds step k+1 of that topic.
        self.last_t = -1


def clock_ns(raw: bytes) -> int | None:
    """rosgraph_msgs/Clock CDR -> ns (None if not decodable)."""
    if len(raw) < 12:
        return None
    fmt = "<iI" if raw[1] == 1 else ">iI"
    sec, nsec = struct.unpack_from(fmt, raw, 4)
    return sec * 1_000_000_000 + nsec


def has_header(ts, msgtype: str) -> bool:
    """True if the first field of ``msgtype`` (in typestore ``ts``) is a std_msgs/Header."""
    try:
        first = ts.fielddefs[msgtype][1][0]
        return first[1][1] == "std_msgs/msg/Header"
    except (KeyError, IndexError, TypeError):
        return False


def stamp_ns(raw: bytes) -> int | None:
    """header.stamp of a message whose first field is a std_msgs/Header (CDR)."""
    if len(raw) < 12:
        return None
    sec, nsec = struct.unpack_from("<iI" if raw[1] == 1 else ">iI", raw, 4)
    return sec * 1_000_000_000 + nsec
