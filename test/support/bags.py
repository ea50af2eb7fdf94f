# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Synthetic rosbag2 bags for the analysis tests and benchmarks (rosbags only, no ROS).

:func:`sim_bag` writes the topics a recorded run has (``/clock``, ``J_true``, ``J_delayed``,
``J``, ``command``, ``escvs_controller/state``, ``<plant>_sim/state``, ``odom``) from an offline
:class:`escvs_ros.offline.sim.SimResult`, stamped with the simulation time like the recorder does, in the
layout ``ros2 bag record`` produces (``<bag>_0.mcap`` / ``<bag>_0.db3``, ``ros_distro: jazzy``,
offered QoS as DDS reports it; optionally split in two files and with zstd-compressed MCAP
chunks). Messages are CDR-encoded with numpy from one template per topic (rosbags'
``serialize_cdr``), so a 200 s run at 1 kHz is written in seconds.
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import yaml

STATE_HEAD = ("J_used", "J_filtered", "uhat", "h", "phase", "flags")


def typestore():
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_JAZZY)


def dds_qos(reliable: bool = True, depth: int = 0):
    """An offered QoS profile as Fast DDS reports it (history unknown, depth 0, infinite times)."""
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

    inf = QosTime(sec=9223372036, nsec=854775807)
    return Qos(history=QosHistory.UNKNOWN, depth=depth,
               reliability=QosReliability.RELIABLE if reliable else QosReliability.BEST_EFFORT,
               durability=QosDurability.VOLATILE, deadline=inf, lifespan=inf,
               liveliness=QosLiveliness.AUTOMATIC, liveliness_lease_duration=inf,
               avoid_ros_namespace_conventions=False)


def controller_state_names(axes: Sequence[str]) -> list[str]:
    labels = [a if a != "none" else str(i) for i, a in enumerate(axes)]
    return [*STATE_HEAD, *(f"u.{lb}" for lb in labels), *(f"cmd.{lb}" for lb in labels)]


# ------------------------------------------------------------------------------ CDR templates
def _header(ts, frame: str):
    H = ts.types["std_msgs/msg/Header"]
    T = ts.types["builtin_interfaces/msg/Time"]
    return H(stamp=T(sec=0, nanosec=0), frame_id=frame)


class Encoder:
    """Patch stamps and float64 fields into copies of one serialized template message."""

    def __init__(self, template, *, stamp_at: int | None, data_at: int | None, count: int) -> None:
        self.template = np.frombuffer(bytes(template), dtype=np.uint8)
        self.stamp_at = stamp_at
        self.data_at = data_at
        self.count = count

    def encode(self, stamp_ns: np.ndarray, values: np.ndarray | None) -> np.ndarray:
        n = stamp_ns.size
        out = np.tile(self.template, (n, 1))
        if self.stamp_at is not None:
            sec = (stamp_ns // 1_000_000_000).astype("<i4")
            nsec = (stamp_ns % 1_000_000_000).astype("<u4")
            out[:, self.stamp_at:self.stamp_at + 4] = sec.view(np.uint8).reshape(n, 4)
            out[:, self.stamp_at + 4:self.stamp_at + 8] = nsec.view(np.uint8).reshape(n, 4)
        if values is not None and self.count:
            v = np.ascontiguousarray(np.asarray(values, dtype="<f8").reshape(n, self.count))
            out[:, self.data_at:self.data_at + 8 * self.count] = v.view(np.uint8).reshape(n, 8 * self.count)
        return out


def _find(raw, values: Sequence[float]) -> int:
    raw = bytes(raw)
    key = np.asarray(values, dtype="<f8").tobytes()
    i = raw.find(key)
    assert i >= 0 and raw.find(key, i + 1) < 0, "template sentinel not unique"
    return i


def float64_encoder(ts) -> Encoder:
    raw = ts.serialize_cdr(ts.types["std_msgs/msg/Float64"](data=1234.5678), "std_msgs/msg/Float64")
    return Encoder(raw, stamp_at=None, data_at=_find(raw, [1234.5678]), count=1)


def clock_encoder(ts) -> Encoder:
    C = ts.types["rosgraph_msgs/msg/Clock"]
    T = ts.types["builtin_interfaces/msg/Time"]
    raw = ts.serialize_cdr(C(clock=T(sec=0, nanosec=0)), "rosgraph_msgs/msg/Clock")
    return Encoder(raw, stamp_at=4, data_at=None, count=0)


def wrench_encoder(ts, frame: str = "base_link") -> Encoder:
    W = ts.types["geometry_msgs/msg/WrenchStamped"]
    V = ts.types["geometry_msgs/msg/Vector3"]
    Wr = ts.types["geometry_msgs/msg/Wrench"]
    sent = [101.25, 102.25, 103.25, 104.25, 105.25, 106.25]
    msg = W(header=_header(ts, frame), wrench=Wr(force=V(x=sent[0], y=sent[1], z=sent[2]),
                                                 torque=V(x=sent[3], y=sent[4], z=sent[5])))
    raw = ts.serialize_cdr(msg, "geometry_msgs/msg/WrenchStamped")
    return Encoder(raw, stamp_at=4, data_at=_find(raw, sent), count=6)


def joint_state_encoder(ts, names: Sequence[str], frame: str = "") -> Encoder:
    JS = ts.types["sensor_msgs/msg/JointState"]
    sent = [1000.5 + i for i in range(len(names))]
    msg = JS(header=_header(ts, frame), name=list(names), position=np.array(sent),
             velocity=np.zeros(0), effort=np.zeros(0))
    raw = ts.serialize_cdr(msg, "sensor_msgs/msg/JointState")
    return Encoder(raw, stamp_at=4, data_at=_find(raw, sent), count=len(names))


def odometry_encoder(ts) -> Encoder:
    Odom = ts.types["nav_msgs/msg/Odometry"]
    P = ts.types["geometry_msgs/msg/Point"]
    Q = ts.types["geometry_msgs/msg/Quaternion"]
    Po = ts.types["geometry_msgs/msg/Pose"]
    PwC = ts.types["geometry_msgs/msg/PoseWithCovariance"]
    Tw = ts.types["geometry_msgs/msg/Twist"]
    TwC = ts.types["geometry_msgs/msg/TwistWithCovariance"]
    V = ts.types["geometry_msgs/msg/Vector3"]
    msg = Odom(header=_header(ts, "world"), child_frame_id="base_link",
            pose=PwC(pose=Po(position=P(x=0.0, y=0.0, z=0.0), orientation=Q(x=0.0, y=0.0, z=0.0, w=1.0)),
                     covariance=np.zeros(36)),
            twist=TwC(twist=Tw(linear=V(x=0.0, y=0.0, z=0.0), angular=V(x=0.0, y=0.0, z=0.0)),
                      covariance=np.zeros(36)))
    raw = ts.serialize_cdr(msg, "nav_msgs/msg/Odometry")
    return Encoder(raw, stamp_at=4, data_at=None, count=0)


# ------------------------------------------------------------------------------ bags from runs
def delayed(J: np.ndarray, lag: int) -> np.ndarray:
    """Sample-and-hold delay by ``lag`` samples (the oldest sample until the delay elapsed)."""
    if lag <= 0:
        return J.copy()
    return np.concatenate([np.full(lag, J[0]), J[:-lag]])


def run_streams(res, *, namespace: str = "", with_odom: bool = True, duplicates_at_start: int = 0,
                delay_samples: int | None = None) -> list[tuple[str, str, np.ndarray, np.ndarray]]:
    """(topic, msgtype, log_ns, encoded rows) of every topic of a recorded run of ``res``."""
    ts = typestore()
    exp = res.experiment
    ns = namespace.rstrip("/")
    n = res.t.size
    t_ns = np.rint(res.t * 1e9).astype(np.int64)
    if delay_samples is None:
        delay_samples = int(round(exp.delay_s / exp.dt_s))
    J_delayed = delayed(res.J, delay_samples)
    axes = list(res.axes)
    names = controller_state_names(axes)
    cfg = exp.controller
    scale = np.asarray(cfg.law.scale, dtype=np.float64)
    u = np.where(scale != 0, res.command / np.where(scale != 0, scale, 1.0), 0.0)
    # the law's dither phase omega (t - t0), wrapped (t0: the first J): 0 at the run's first step
    phase = np.mod(float(cfg.law.omega) * (res.t - res.t[0]), 2.0 * np.pi) if n else np.zeros(0)
    ctrl = np.column_stack([res.J_measured, res.J_measured - cfg.law.e * res.h, res.uhat, res.h,
                            phase, np.zeros(n), u, res.command])
    wrench = np.zeros((n, 6))
    wax = ("force.x", "force.y", "force.z", "torque.x", "torque.y", "torque.z")
    for i, a in enumerate(axes):
        if a != "none":
            wrench[:, wax.index(a)] = res.command[:, i]
    plant_node = exp.plant_cls.NODE_NAME
    f64 = float64_encoder(ts)
    streams = [
        (f"{ns}/clock" if ns else "/clock", "rosgraph_msgs/msg/Clock", t_ns, clock_encoder(ts).encode(t_ns, None)),
        (f"{ns}/J_true", "std_msgs/msg/Float64", t_ns, f64.encode(t_ns, res.J)),
        (f"{ns}/J_delayed", "std_msgs/msg/Float64", t_ns, f64.encode(t_ns, J_delayed)),
        (f"{ns}/J", "std_msgs/msg/Float64", t_ns, f64.encode(t_ns, res.J_measured)),
        (f"{ns}/command", "geometry_msgs/msg/WrenchStamped", t_ns, wrench_encoder(ts).encode(t_ns, wrench)),
        (f"{ns}/escvs_controller/state", "sensor_msgs/msg/JointState", t_ns,
         joint_state_encoder(ts, names, "base_link").encode(t_ns, ctrl)),
        (f"{ns}/{plant_node}/state", "sensor_msgs/msg/JointState", t_ns,
         joint_state_encoder(ts, exp.plant_cls.STATE_NAMES).encode(t_ns, res.x)),
    ]
    if with_odom:
        streams.append((f"{ns}/odom", "nav_msgs/msg/Odometry", t_ns, odometry_encoder(ts).encode(t_ns, None)))
    if duplicates_at_start:
        out = []
        for topic, mt, lt, rows in streams:
            rep = np.repeat(rows[:1], duplicates_at_start, axis=0)
            out.append((topic, mt, np.concatenate([np.repeat(lt[:1], duplicates_at_start), lt]),
                        np.concatenate([rep, rows])))
        streams = out
    return streams


def write_bag(path: Path, streams, *, storage: str = "mcap", compress: bool = False,
              run_info: dict[str, Any] | None = None, ros2_layout: bool = True, split: bool = False,
              custom_data: dict[str, str] | None = None) -> Path:
    """Write the streams (interleaved in time order) as a bag; see the module docstring."""
    path = Path(path)
    if split:
        cut = _split_time(streams)
        parts = [[(tp, mt, lt[lt < cut], rows[lt < cut]) for tp, mt, lt, rows in streams],
                 [(tp, mt, lt[lt >= cut], rows[lt >= cut]) for tp, mt, lt, rows in streams]]
        tmp = [path.with_name(path.name + f".part{i}") for i in range(2)]
        for p, part in zip(tmp, parts):
            _write_one(p, part, storage, compress, custom_data)
        _merge(path, tmp, storage)
    else:
        _write_one(path, streams, storage, compress, custom_data)
        if ros2_layout:
            _ros2_layout(path, storage)
    if run_info is not None:
        (path / "escvs_run.json").write_text(json.dumps(run_info, indent=2, sort_keys=True))
    return path


def _split_time(streams) -> int:
    lt = streams[0][2]
    return int(lt[lt.size // 2])


def _write_one(path: Path, streams, storage: str, compress: bool, custom_data) -> None:
    from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer

    ts = typestore()
    w = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3)
    if compress:
        w.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    for k, v in (custom_data or {}).items():
        w.set_custom_data(k, v)
    w.open()
    try:
        conns = [w.add_connection(tp, mt, typestore=ts, offered_qos_profiles=[dds_qos(True)])
                 for tp, mt, _, _ in streams]
        # interleave: all topics of one time step, in stream order
        lt_all = np.concatenate([s[2] for s in streams])
        which = np.concatenate([np.full(s[2].size, i) for i, s in enumerate(streams)])
        idx = np.concatenate([np.arange(s[2].size) for s in streams])
        order = np.lexsort((which, lt_all))
        rows = [s[3] for s in streams]
        write = w.write
        for o in order:
            i = which[o]
            write(conns[i], int(lt_all[o]), rows[i][idx[o]].tobytes())
        w.close()
    except BaseException:
        w.abort()
        raise


def _ros2_layout(path: Path, storage: str) -> None:
    """Rename the storage file to ``<bag>_0.<ext>`` and write Jazzy's ros2-bag-record metadata."""
    ext = "mcap" if storage == "mcap" else "db3"
    src = path / f"{path.name}.{ext}"
    dst = path / f"{path.name}_0.{ext}"
    src.rename(dst)
    meta_path = path / "metadata.yaml"
    meta = yaml.safe_load(meta_path.read_text())
    info = meta["rosbag2_bagfile_information"]
    info["relative_file_paths"] = [dst.name]
    for f in info["files"]:
        f["path"] = dst.name
    info["ros_distro"] = "jazzy"
    info["custom_data"] = info.get("custom_data") or {}
    meta_path.write_text(yaml.safe_dump(meta, sort_keys=False))


def _merge(path: Path, parts: Sequence[Path], storage: str) -> None:
    ext = "mcap" if storage == "mcap" else "db3"
    path.mkdir(parents=True)
    infos = []
    for i, p in enumerate(parts):
        (p / f"{p.name}.{ext}").rename(path / f"{path.name}_{i}.{ext}")
        infos.append(yaml.safe_load((p / "metadata.yaml").read_text())["rosbag2_bagfile_information"])
        shutil.rmtree(p)
    first = infos[0]
    files = []
    for i, inf in enumerate(infos):
        f = dict(inf["files"][0])
        f["path"] = f"{path.name}_{i}.{ext}"
        files.append(f)
    counts: dict[str, int] = {}
    topics = {}
    for inf in infos:
        for t in inf["topics_with_message_count"]:
            nm = t["topic_metadata"]["name"]
            counts[nm] = counts.get(nm, 0) + t["message_count"]
            topics[nm] = t["topic_metadata"]
    start = min(inf["starting_time"]["nanoseconds_since_epoch"] for inf in infos)
    end = max(inf["starting_time"]["nanoseconds_since_epoch"] + inf["duration"]["nanoseconds"] for inf in infos)
    merged = dict(first)
    merged.update(relative_file_paths=[f["path"] for f in files], files=files,
                  message_count=sum(counts.values()), starting_time={"nanoseconds_since_epoch": start},
                  duration={"nanoseconds": end - start}, ros_distro="jazzy",
                  topics_with_message_count=[{"topic_metadata": topics[k], "message_count": v}
                                             for k, v in counts.items()])
    (path / "metadata.yaml").write_text(yaml.safe_dump({"rosbag2_bagfile_information": merged}, sort_keys=False))


def run_info_of(exp, config_files: Sequence[str]) -> dict[str, Any]:
    """The run description escvs-run gives the recorder, for ``exp`` built from ``config_files``."""
    nz = exp.noise
    return {"tool": "test", "system": exp.system, "mode": "lockstep",
            "config_files": [str(Path(c).resolve()) for c in config_files],
            "overrides": {"duration_s": exp.duration_s, "dt_s": exp.dt_s, "delay_s": exp.delay_s,
                          "noise_std": nz["std"], "noise_distribution": nz["distribution"], "seed": nz["seed"]}}


#: Metric keys that must be identical between escvs-sim and the bag analysis.
SIM_KEYS = ("J0", "t_10pct_s", "t_1pct_s", "J_tail_mean", "J_tail_max", "J_final", "duration_s",
            "uhat_peak", "command_peak", "final_state", "counters", "samples", "system", "completed",
            "diverged")


def sim_metrics(res) -> dict[str, Any]:
    """The metrics escvs-sim writes to metrics.json for ``res`` (escvs_ros.cli.sim.main)."""
    from escvs_ros.analysis.results import flag_divergence

    m = res.metrics()
    flag_divergence(m, J=res.J)
    m["record_every"] = 1
    m["samples"] = int(res.t.size)
    return m


def array_command_stream(res, topic: str = "/forward_torque_controller/commands"):
    """The command of ``res`` as a ros2_control controller's std_msgs/Float64MultiArray (one entry
    per axis, no stamp; logged at the step time), as (topic, msgtype, log_ns, rows)."""
    ts = typestore()
    M = ts.types["std_msgs/msg/Float64MultiArray"]
    L = ts.types["std_msgs/msg/MultiArrayLayout"]
    t_ns = np.rint(res.t * 1e9).astype(np.int64)
    rows = [ts.serialize_cdr(M(layout=L(dim=[], data_offset=0), data=np.asarray(c, dtype=np.float64)),
                             "std_msgs/msg/Float64MultiArray") for c in res.command]
    width = len(rows[0])
    return (topic, "std_msgs/msg/Float64MultiArray", t_ns,
            np.frombuffer(b"".join(bytes(r) for r in rows), dtype=np.uint8).reshape(len(rows), width))


def shift_streams(streams, offset_ns: int) -> list[tuple[str, str, np.ndarray, np.ndarray]]:
    """The streams on another clock: log times and header stamps moved by ``offset_ns`` (e.g. to
    wall-clock time, as a real-time run is stamped). /clock is dropped (no sim time in real time)."""
    out = []
    for topic, mt, lt, rows in streams:
        if mt == "rosgraph_msgs/msg/Clock":
            continue
        rows = rows.copy()
        if mt != "std_msgs/msg/Float64" and mt != "std_msgs/msg/Float64MultiArray":
            # every stamped message here starts with a Header: CDR header (4 bytes), sec, nanosec
            st = rows[:, 4:8].copy().view("<i4")[:, 0].astype(np.int64) * 1_000_000_000 + \
                rows[:, 8:12].copy().view("<u4")[:, 0].astype(np.int64) + offset_ns
            rows[:, 4:8] = (st // 1_000_000_000).astype("<i4").view(np.uint8).reshape(-1, 4)
            rows[:, 8:12] = (st % 1_000_000_000).astype("<u4").view(np.uint8).reshape(-1, 4)
        out.append((topic, mt, lt + offset_ns, rows))
    return out


def cut_bag(src: Path, dst: Path, *, keep_from_ns: int, keep_to_ns: int, storage: str = "mcap",
            copy_run_files: bool = True) -> Path:
    """Rewrite the bag ``src`` to ``dst`` with rosbags keeping only the messages logged in
    [keep_from_ns, keep_to_ns] (a recording started late and stopped early); the run description
    and run-end record are copied unless ``copy_run_files`` is false (topics only)."""
    from rosbags.rosbag2 import Reader, StoragePlugin, Writer

    ts = typestore()
    w = Writer(dst, version=9, storage_plugin=StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3)
    w.open()
    try:
        with Reader(src) as r:
            conns = {c.id: w.add_connection(c.topic, c.msgtype, typestore=ts,
                                            offered_qos_profiles=[dds_qos(True)]) for c in r.connections}
            for c, t, raw in r.messages():
                if keep_from_ns <= t <= keep_to_ns:
                    w.write(conns[c.id], t, raw)
        w.close()
    except BaseException:
        w.abort()
        raise
    if copy_run_files:
        for name in ("escvs_run.json", "escvs_run_end.json"):
            if (Path(src) / name).exists():
                shutil.copy(Path(src) / name, Path(dst) / name)
    return dst
