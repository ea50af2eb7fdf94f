"""escvs-run: the closed loop over DDS -- plant, injectors and controller as ROS 2 nodes.

    escvs-run CONFIG [--duration S] [--delay S] [--noise-std X] [--noise-dist uniform|gaussian]
              [--seed N] [--realtime] [--record DIR] [--single-process] [--domain-id N]
              [--namespace NS] [--set NODE.PARAM=VALUE ...] [--full-chain] [--timeout S] [--out DIR]

Reads the same params file as ``escvs-sim`` (validated the same way, with the same overrides),
writes one merged params file and starts the nodes:

* ``<system>_sim`` (``python -m plant_sims.nodes <system>``), ``delay_injector``,
  ``noise_injector`` and ``controller`` as separate processes (``--single-process``: all of them
  in this process, one EventsExecutor, :func:`escvs_ros.ros.spin.run_nodes`);
* the measurement chain ``plant J_true -> delay_injector -> J_delayed -> noise_injector -> J ->
  controller``; an injector that would be the identity (delay 0, noise std 0) is not started
  and the topics around it are remapped instead (:func:`chain_remaps`; ``--full-chain`` starts
  both anyway). Offline the identity injectors are exact no-ops, so either way the run equals
  ``escvs-sim``.

Lockstep (default): the plant is the clock (``mode: lockstep``, ``duration_s``), every other
node runs on ``use_sim_time: true`` and the controller with ``trigger: measurement``; the run
ends when the plant has simulated the duration and exits. J(t) is then identical to
``escvs-sim``'s (same kernels, same step sequence; see :mod:`plant_sims.nodes`). ``--realtime``:
the plant integrates wall-clock time (``mode: realtime``), the controller keeps its config's
trigger (timer at ``rate_hz``), and the run lasts ``--duration`` seconds of wall time.

Start gate: the plant holds step 0 until /clock has one matched subscription per sim-time node
plus one for this tool's probe, which subscribes /clock only once its own subscriptions
(plant and controller ``~/state``) are matched -- so no sample is missed by the metrics.

Output: the metrics of the run as JSON on stdout (same keys as ``escvs-sim``'s metrics.json,
plus ``run``: mode, wall time, speed, counts of duplicate / missing samples, nodes);
``--out DIR`` also writes DIR/metrics.json, DIR/timeseries.csv, DIR/params.yaml and the node
logs DIR/logs/<node>.{stdout,stderr} (without --out the logs go to a temporary directory that
is removed unless the run failed).

Recording (``--record DIR``): if :mod:`escvs_ros.nodes.recorder` is importable, it is started
first (``python -m escvs_ros.nodes.recorder``, params section ``recorder``: ``output_dir`` = DIR,
``use_sim_time`` = true in lockstep), counted as one /clock subscription in the start gate, and
stopped last (SIGINT). Otherwise: ``error: recording not available``.

Environment of every node: ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``, ``ROS_DOMAIN_ID`` from
``--domain-id`` or the environment, ``ROS_LOG_DIR`` (kept if set, else the logs dir),
``AMENT_PREFIX_PATH`` (the interpreter's prefix is added), ``FASTRTPS_DEFAULT_PROFILES_FILE``
(config/fastdds_profile.xml), ``PYTHONPATH`` starting with this package's parent directory.

Exit codes: 0 run completed; 1 a node failed (non-zero exit, crash, or exit before the end --
the message names it) or the run timed out; 2 configuration/usage error (one line on stderr);
3 the plant simulation stopped (PlantError, e.g. Euler-angle singularity).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import struct
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

PROG = "escvs-run"

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_CONFIG = 2
EXIT_PLANT = 3

#: Exit code of a plant node stopped by a PlantError (plant_sims.nodes.EXIT_PLANT_ERROR).
PLANT_ERROR_CODE = 3

CONTROLLER = "escvs_controller"
DELAY = "delay_injector"
NOISE = "noise_injector"
RECORDER = "recorder"
RECORDER_MODULE = "escvs_ros.nodes.recorder"

#: Console-script executable and module of each node (launch files use the executables).
EXECUTABLES = {
    "satellite_sim": "satellite_sim", "quadcopter_sim": "quadcopter_sim", "unicycle_sim": "unicycle_sim",
    "mujoco_sim": "mujoco_sim",
    CONTROLLER: "controller", DELAY: "delay_injector", NOISE: "noise_injector", RECORDER: "recorder",
}
MODULES = {CONTROLLER: "escvs_ros.nodes.controller", DELAY: "escvs_ros.nodes.delay_injector",
           NOISE: "escvs_ros.nodes.noise_injector", RECORDER: RECORDER_MODULE}
PLANT_MODULE = "plant_sims.nodes"

#: SIGINT grace period before SIGTERM, then SIGKILL [s].
STOP_GRACE_S = 10.0   # measured: a controller took 6.5-7.4 s from SIGINT to exit at load ~12 on 2 cores
#: How long to wait for the last samples after the plant finished [s].
DRAIN_S = 5.0
#: Lockstep: the probe reads the plant's states from ~/state_batch in batches of this many steps
#: (one DDS sample per batch instead of one per step: each sample costs ~0.1 ms of CPU here).
PLANT_STATE_BATCH = 200
#: Depth of the probe's subscriptions (lossless while it lags by less than this many samples).
PROBE_DEPTH = 5000
#: Lockstep recording: the plant never runs more than this many steps ahead of what the recorder
#: holds (plant ``record_window``; below the 1000-sample writer histories, docs/LOCKSTEP.md).
RECORD_WINDOW = 500
#: Lockstep recording: the recorder's acknowledgements (recorder ``ack_topic``, plant
#: ``record_ack_topic``), relative to the run's namespace.
RECORD_ACK_TOPIC = "recorder/acked"
#: Telemetry topics join the acknowledged set only when published at least this often [steps].
ACK_TELEMETRY_MAX_EVERY = 50


def recorded_step_topics(plant_cls, delay: bool, noise: bool, telemetry_every: int) -> list[str]:
    """Topics of a lockstep run published (about) once per step: what the recorder acknowledges."""
    topics = ["/clock", "J", "command", f"{CONTROLLER}/state", f"{plant_cls.NODE_NAME}/state"]
    if delay or noise:
        topics.append("J_true")
    if delay and noise:
        topics.append("J_delayed")
    if 0 < telemetry_every <= ACK_TELEMETRY_MAX_EVERY:
        topics.append("odom")
        if plant_cls.NAME == "quadcopter":
            topics.append("euler")
        elif plant_cls.NAME == "satellite":
            topics.append("wheel_speeds")
    return topics


def write_run_end(bag_dir: Path, end: dict[str, Any]) -> Path | None:
    """Write the run's end record (``escvs_run_end.json``) into a bag directory, if it exists."""
    from escvs_ros.analysis.results import to_jsonable
    from escvs_ros.schemas.recorder import RUN_END_NAME

    if not bag_dir.is_dir():
        return None
    p = bag_dir / RUN_END_NAME
    p.write_text(json.dumps(to_jsonable(end), indent=2, sort_keys=True) + "\n")
    return p


def chain_remaps(delay: bool, noise: bool) -> dict[str, list[tuple[str, str]]]:
    """Remaps per node for a chain with/without the delay and noise injectors.

    Topic defaults: plant ``J_true``; delay ``J_true -> J_delayed``; noise ``J_delayed -> J``;
    controller ``J``. The plant key is ``"plant"``.
    """
    if delay and noise:
        return {"plant": [], DELAY: [], NOISE: []}
    if delay:
        return {"plant": [], DELAY: [("J_delayed", "J")]}
    if noise:
        return {"plant": [], NOISE: [("J_delayed", "J_true")]}
    return {"plant": [("J_true", "J")]}


# ------------------------------------------------------------------------------------- plan
@dataclass
class NodeSpec:
    """One node of the run."""

    name: str                                  # node name (section of the params file)
    module: str                                # python -m <module>
    pre_args: list[str] = field(default_factory=list)   # arguments before --ros-args
    remaps: list[tuple[str, str]] = field(default_factory=list)
    params: list[str] = field(default_factory=list)     # '-p' items (from --set)
    sim_time: bool = False
    role: str = ""                             # plant / controller / delay / noise / recorder

    @property
    def executable(self) -> str:
        return EXECUTABLES[self.name]

    def ros_args(self, params_file: Path, namespace: str) -> list[str]:
        """``--ros-args ...`` of this node."""
        a = ["--ros-args", "--params-file", str(params_file)]
        if namespace:
            a += ["-r", f"__ns:={namespace}", "-r", f"/clock:={namespace}/clock"]
        for src, dst in self.remaps:
            a += ["-r", f"{src}:={dst}"]
        for p in self.params:
            a += ["-p", p]
        return a

    def command(self, params_file: Path, namespace: str) -> list[str]:
        """Command line of this node's process."""
        return [sys.executable, "-m", self.module, *self.pre_args, *self.ros_args(params_file, namespace)]


@dataclass
class RunPlan:
    """Everything escvs-run starts: merged params and node specs in start order."""

    experiment: Any
    lockstep: bool
    params: dict[str, dict[str, Any]]
    nodes: list[NodeSpec]
    plant: NodeSpec
    namespace: str

    @property
    def params_yaml(self) -> str:
        import yaml

        # a plain '<node>' key only matches a node in the root namespace
        ns = self.namespace
        doc = {(f"{ns}/{name}" if ns else name): {"ros__parameters": vals} for name, vals in self.params.items()}
        return yaml.safe_dump(doc, default_flow_style=None, sort_keys=False)


def _parse_sets(items: Sequence[str]) -> dict[str, list[str]]:
    from escvs_ros.errors import ConfigError

    out: dict[str, list[str]] = {}
    for it in items:
        if "=" not in it or "." not in it.split("=", 1)[0]:
            raise ConfigError(f"--set {it!r}: expected NODE.PARAM=VALUE (e.g. quadcopter_sim.telemetry_every=10)")
        key, value = it.split("=", 1)
        node, param = key.split(".", 1)
        out.setdefault(node, []).append(f"{param}:={value}")
    return out


def _run_info(exp, lockstep: bool, namespace: str, sets: Sequence[str]) -> str:
    """JSON description of the run for the recorder's sidecar (escvs_run.json in the bag):
    ``Experiment.from_files(config_files, **overrides)`` rebuilds this experiment."""
    nz = exp.noise
    return json.dumps({
        "tool": PROG, "system": exp.system, "mode": "lockstep" if lockstep else "realtime",
        "config_files": [str(Path(p).resolve()) for p in exp.source],
        "overrides": {"duration_s": float(exp.duration_s), "dt_s": float(exp.dt_s),
                      "delay_s": float(exp.delay_s), "noise_std": float(nz["std"]),
                      "noise_distribution": nz["distribution"], "seed": int(nz["seed"])},
        "namespace": namespace, "sets": list(sets),
    }, sort_keys=True)


def make_plan(exp, *, lockstep: bool = True, record_dir: str | None = None, namespace: str = "",
              full_chain: bool = False, sets: Sequence[str] = (), probe: bool = True,
              probe_state_topic: bool = True) -> RunPlan:
    """Merged params and node specs of a run (also used by the tests and launch checks)."""
    from escvs_ros.errors import ConfigError

    pcls = exp.plant_cls
    plant_name = pcls.NODE_NAME
    use_delay = full_chain or exp.delay_s > 0.0
    use_noise = full_chain or exp.noise["std"] > 0.0
    remaps = chain_remaps(use_delay, use_noise)
    set_map = _parse_sets(sets)
    known = {plant_name, CONTROLLER, DELAY, NOISE, RECORDER}
    for n in set_map:
        if n not in known:
            raise ConfigError(f"--set: unknown node {n!r} (nodes: {', '.join(sorted(known))})")

    params: dict[str, dict[str, Any]] = {}
    nodes: list[NodeSpec] = []
    n_clock = 1 if probe else 0          # the probe subscribes /clock once it is ready
    if record_dir is not None:
        from escvs_ros.schemas.recorder import new_bag_path

        params[RECORDER] = {"output_dir": str(record_dir), "use_sim_time": bool(lockstep),
                            "bag_name": new_bag_path(record_dir).name,
                            "run_info": _run_info(exp, lockstep, namespace, sets)}
        nodes.append(NodeSpec(RECORDER, MODULES[RECORDER], sim_time=lockstep, role="recorder"))
        n_clock += 1 if lockstep else 0
    sim = {"use_sim_time": True} if lockstep else {}
    if use_delay:
        params[DELAY] = {**exp.delay_values, "delay_s": float(exp.delay_s), **sim}
        nodes.append(NodeSpec(DELAY, MODULES[DELAY], remaps=remaps[DELAY], sim_time=lockstep, role="delay"))
    if use_noise:
        nz = exp.noise
        params[NOISE] = {**exp.noise_values, "std": float(nz["std"]), "distribution": nz["distribution"],
                         "seed": int(nz["seed"]), **sim}
        nodes.append(NodeSpec(NOISE, MODULES[NOISE], remaps=remaps[NOISE], sim_time=lockstep, role="noise"))
    ctrl = dict(exp.controller_values)
    if lockstep:
        ctrl.update(trigger="measurement", use_sim_time=True)
        if probe and probe_state_topic:
            # the probe reads the controller's states in batches too (one sample per batch)
            ctrl["state_batch"] = PLANT_STATE_BATCH
    params[CONTROLLER] = ctrl
    nodes.append(NodeSpec(CONTROLLER, MODULES[CONTROLLER], sim_time=lockstep, role="controller"))
    n_clock += sum(1 for n in nodes if n.sim_time and n.role != "recorder")

    pv = dict(exp.plant_values)
    pv.update(mode="lockstep" if lockstep else "realtime",
              duration_s=float(exp.duration_s) if lockstep else 0.0)
    if lockstep:
        # J output readers: the head of the measurement chain, plus the recorder if any
        n_j = 1 + sum(1 for n in nodes if n.role == "recorder")
        pv.update(start_clock_subscribers=n_clock, start_j_subscribers=n_j,
                  start_state_subscribers=1 if probe and probe_state_topic else 0,
                  state_batch=PLANT_STATE_BATCH if probe and probe_state_topic else 0)
    if lockstep and record_dir is not None:
        # lossless recording by construction: the recorder acknowledges the steps it holds, the
        # plant never runs more than RECORD_WINDOW steps ahead (docs/LOCKSTEP.md, recording)
        tel = int(pv.get("telemetry_every", 1))
        if any(x.startswith("telemetry_every:=") for x in set_map.get(plant_name, [])):
            tel = 0                                  # set on the command line: not acknowledged
        pv.update(record_window=RECORD_WINDOW, record_ack_topic=RECORD_ACK_TOPIC)
        params[RECORDER].update(ack_topic=RECORD_ACK_TOPIC,
                                ack_topics=recorded_step_topics(pcls, use_delay, use_noise, tel))
    pv.pop("use_sim_time", None)
    params[plant_name] = pv
    plant = NodeSpec(plant_name, PLANT_MODULE, pre_args=[pcls.NAME], remaps=remaps["plant"], role="plant")
    nodes.append(plant)
    for spec in nodes:
        spec.params = set_map.get(spec.name, [])
    return RunPlan(experiment=exp, lockstep=lockstep, params=params, nodes=nodes, plant=plant,
                   namespace=("/" + namespace.strip("/")) if namespace.strip("/") else "")


# ------------------------------------------------------------------------------------ probe
def _ns_topic(namespace: str, name: str) -> str:
    return f"{namespace}/{name}" if namespace else f"/{name}"


class Probe:
    """Subscriptions of escvs-run: the plant's and the controller's ``~/state``, keyed by stamp.

    The subscriptions are raw (serialized CDR bytes): the callback only reads the stamp and
    stores the bytes, so the probe costs the loop as little CPU as possible; the messages are
    deserialized once at the end (:meth:`samples`). Duplicates (lockstep re-sends) are counted
    and compared byte for byte.
    """

    def __init__(self, node, plant_name: str, namespace: str, *, plant_topic: str | None = "batch",
                 ctrl_topic: str | None = "state") -> None:
        """``plant_topic``: ``"batch"`` (``~/state_batch``, lockstep), ``"state"`` (``~/state``) or
        None (the plant's states are fed in-process with :meth:`add_plant`); ``ctrl_topic`` the
        same for the controller (:meth:`add_ctrl`)."""
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import JointState

        self.node = node
        self.namespace = namespace
        qos = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST,
                         depth=PROBE_DEPTH, durability=DurabilityPolicy.VOLATILE)
        self._raw: dict[str, dict[int, bytes]] = {"plant": {}, "controller": {}}
        self.duplicates = {"plant": 0, "controller": 0}
        self.mismatches = {"plant": 0, "controller": 0}
        self.first_wall: float | None = None      # arrival of the first plant sample
        self.step_wall: float | None = None       # ... of the first sample with stamp > 0
        self.step_stamp: int | None = None
        self.last_wall: float | None = None
        self.last_stamp: int | None = None
        if plant_topic == "state":
            self._plant_sub = node.create_subscription(
                JointState, _ns_topic(namespace, f"{plant_name}/state"), self._on_plant, qos, raw=True)
        elif plant_topic == "batch":
            from std_msgs.msg import Float64MultiArray

            self._plant_sub = node.create_subscription(
                Float64MultiArray, _ns_topic(namespace, f"{plant_name}/state_batch"), self._on_batch,
                QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST,
                           depth=PROBE_DEPTH, durability=DurabilityPolicy.VOLATILE))
        else:
            self._plant_sub = None
        self._plant_values: dict[int, tuple[float, ...]] = {}
        self._ctrl_values: dict[int, tuple[float, ...]] = {}
        self._ctrl_names: list[str] | None = None
        if ctrl_topic == "state":
            self._ctrl_sub = node.create_subscription(
                JointState, _ns_topic(namespace, f"{CONTROLLER}/state"), self._on_ctrl, qos, raw=True)
        elif ctrl_topic == "batch":
            from std_msgs.msg import Float64MultiArray

            self._ctrl_sub = node.create_subscription(
                Float64MultiArray, _ns_topic(namespace, f"{CONTROLLER}/state_batch"), self._on_ctrl_batch, qos)
        else:
            self._ctrl_sub = None
        self._clock_sub = None
        self._clock_done = False
        self._cache: dict[str, tuple[list[str] | None, dict[int, tuple[float, ...]]]] = {}

    @staticmethod
    def _stamp(raw: bytes) -> int:
        # CDR: 4-byte encapsulation header, then header.stamp (int32 sec, uint32 nanosec)
        order = "<" if raw[1] & 1 else ">"
        sec, nsec = struct.unpack_from(order + "iI", raw, 4)
        return sec * 1_000_000_000 + nsec

    def _store(self, key: str, raw: bytes) -> int:
        ns = self._stamp(raw)
        store = self._raw[key]
        old = store.get(ns)
        if old is None:
            store[ns] = raw
        else:
            self.duplicates[key] += 1
            # rclpy leaves padding bytes uninitialised: compare the values, not the bytes
            if old != raw and self._position(old) != self._position(raw):
                self.mismatches[key] += 1
        return ns

    @staticmethod
    def _position(raw: bytes) -> tuple[float, ...]:
        from rclpy.serialization import deserialize_message
        from sensor_msgs.msg import JointState

        return tuple(deserialize_message(raw, JointState).position)

    def add_plant(self, ns: int, x: Sequence[float], *, arrival: bool = True) -> None:
        """A plant state (PlantNode.on_state hook, or one row of a ~/state_batch)."""
        vals = tuple(x)
        old = self._plant_values.get(ns)
        if old is None:
            self._plant_values[ns] = vals
            self._raw["plant"][ns] = b""
        else:
            self.duplicates["plant"] += 1
            if old != vals:
                self.mismatches["plant"] += 1
        if arrival:
            self._plant_arrival(ns)

    def _on_batch(self, msg) -> None:
        width = msg.layout.dim[1].size
        data = msg.data
        n = msg.layout.dim[0].size
        for i in range(n):
            row = data[i * width:(i + 1) * width]
            self.add_plant(int(row[0]) * 1_000_000_000 + int(row[1]), row[3:], arrival=i == n - 1)

    def _on_plant(self, raw: bytes) -> None:
        ns = self._store("plant", raw)
        self._plant_arrival(ns)

    def _plant_arrival(self, ns: int) -> None:
        now = time.monotonic()
        if self.first_wall is None:
            self.first_wall = now
        if self.step_wall is None and ns > 0:
            self.step_wall, self.step_stamp = now, ns
        self.last_wall, self.last_stamp = now, ns

    def _on_ctrl(self, raw: bytes) -> None:
        self._store("controller", raw)

    def add_ctrl(self, ns: int, values: Sequence[float]) -> None:
        """A controller state (ControllerNode.on_state hook, or one row of its ~/state_batch)."""
        vals = tuple(values)
        old = self._ctrl_values.get(ns)
        if old is None:
            self._ctrl_values[ns] = vals
            self._raw["controller"][ns] = b""
        else:
            self.duplicates["controller"] += 1
            if old != vals:
                self.mismatches["controller"] += 1

    def _on_ctrl_batch(self, msg) -> None:
        width = msg.layout.dim[1].size
        if self._ctrl_names is None:
            self._ctrl_names = msg.layout.dim[1].label.split(",")[2:]
        data = msg.data
        for i in range(msg.layout.dim[0].size):
            row = data[i * width:(i + 1) * width]
            self.add_ctrl(int(row[0]) * 1_000_000_000 + int(row[1]), row[2:])

    @property
    def plant(self) -> dict[int, bytes]:
        return self._raw["plant"]

    @property
    def ctrl(self) -> dict[int, bytes]:
        return self._raw["controller"]

    def samples(self, key: str) -> tuple[list[str] | None, dict[int, tuple[float, ...]]]:
        """(names, {stamp: position}) of one stream, deserialized."""
        from rclpy.serialization import deserialize_message
        from sensor_msgs.msg import JointState

        if key not in self._cache:
            names = None
            vals: dict[int, tuple[float, ...]] = {}
            if key == "plant" and self._plant_values:
                self._cache[key] = (None, dict(self._plant_values))
                return self._cache[key]
            if key == "controller" and self._ctrl_values:
                self._cache[key] = (self._ctrl_names, dict(self._ctrl_values))
                return self._cache[key]
            for ns, raw in self._raw[key].items():
                m = deserialize_message(raw, JointState)
                names = names or list(m.name)
                vals[ns] = tuple(m.position)
            self._cache[key] = (names, vals)
        return self._cache[key]

    def poll_ready(self) -> bool:
        """Start-gate token: subscribe /clock once both subscriptions are matched; drop it again
        once the plant is stepping (it would only cost a wake-up per step)."""
        plant_ok = self._plant_sub is None or self._plant_sub.get_publisher_count() > 0
        ctrl_ok = self._ctrl_sub is None or self._ctrl_sub.get_publisher_count() > 0
        if self._clock_sub is None and not self._clock_done and plant_ok and ctrl_ok:
            from rclpy.qos import QoSProfile, ReliabilityPolicy
            from rosgraph_msgs.msg import Clock

            self._clock_sub = self.node.create_subscription(
                Clock, _ns_topic(self.namespace, "clock"), lambda m: None,
                QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT), raw=True)
        elif self._clock_sub is not None and self.step_wall is not None:
            self.node.destroy_subscription(self._clock_sub)
            self._clock_sub = None
            self._clock_done = True
        return self._clock_sub is not None or self._clock_done

    def complete(self, n_steps: int, dt_ns: int) -> bool:
        last = (n_steps - 1) * dt_ns
        return (len(self.plant) >= n_steps and len(self.ctrl) >= n_steps
                and last in self.plant and last in self.ctrl)


def _rows(rows: list, width: int) -> np.ndarray:
    return np.array(rows, dtype=np.float64) if rows else np.zeros((0, width))


def _result_from_probe(exp, probe: Probe, *, lockstep: bool, error: str | None):
    """A SimResult built from the probe's samples (lockstep: the stamps k*dt of the run)."""
    from escvs_ros.nodes.controller import state_names
    from escvs_ros.offline.sim import SimResult

    pcls = exp.plant_cls
    plant = exp.plant()
    cfg = exp.controller
    names = state_names(cfg.axes)
    ctrl_names, ctrl = probe.samples("controller")
    _, pstate = probe.samples("plant")
    if ctrl_names is not None and ctrl_names != names:
        names = ctrl_names
    i_j, i_uhat, i_h, i_flags = (names.index(n) for n in ("J_used", "uhat", "h", "flags"))
    cmd_cols = [names.index(n) for n in names if n.startswith("cmd.")]
    p_stamps = sorted(pstate)
    c_stamps = sorted(ctrl)
    missing = {"plant": 0, "controller": 0}
    if lockstep:
        end_ns = exp.n_steps * exp.dt_ns
        have = [s for s in p_stamps if s < end_ns]
        stamps = [s for s in have if s in ctrl]
        expected = exp.n_steps if error is None else ((have[-1] // exp.dt_ns + 1) if have else 0)
        missing["plant"] = max(0, expected - len(have))
        missing["controller"] = len(have) - len(stamps)
        t = np.array([s / 1e9 for s in stamps], dtype=np.float64)
        X = _rows([pstate[s] for s in stamps], len(plant.STATE_NAMES))
        cx = _rows([ctrl[s] for s in stamps], len(names))
    else:
        t0 = p_stamps[0] if p_stamps else 0
        t = np.array([(s - t0) / 1e9 for s in p_stamps], dtype=np.float64)
        X = _rows([pstate[s] for s in p_stamps], len(plant.STATE_NAMES))
        cx = _rows([ctrl[s] for s in c_stamps], len(names))
    J = np.array([plant.objective(np.ascontiguousarray(x)) for x in X], dtype=np.float64)
    flags = cx[:, i_flags].astype(np.int64) if len(cx) else np.zeros(0, dtype=np.int64)
    counters = {"nonfinite_j": int(np.count_nonzero(flags & 1)), "uhat_clamped": int(np.count_nonzero(flags & 2)),
                "saturated": int(np.count_nonzero(flags & 4))}
    res = SimResult(experiment=exp, t=t, J=J, J_measured=cx[:, i_j] if lockstep else np.zeros(0),
                    uhat=cx[:, i_uhat], h=cx[:, i_h] if lockstep else np.zeros(0), x=X,
                    command=cx[:, cmd_cols], state_names=plant.STATE_NAMES, axes=cfg.axes,
                    error=error, counters=counters)
    return res, missing


# ---------------------------------------------------------------------------------- helpers
def _package_root() -> Path:
    return Path(__file__).resolve().parents[2]


def _fastdds_profile() -> Path | None:
    try:
        from escvs_ros.schemas.files import find_config

        p = find_config("fastdds_profile.xml")
        return Path(p).resolve()
    except Exception:  # noqa: BLE001
        return None


def ros_environment(domain_id: int | None, log_dir: Path) -> dict[str, str]:
    """Environment of the node processes (and of this process's rclpy)."""
    env = dict(os.environ)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    if domain_id is not None:
        env["ROS_DOMAIN_ID"] = str(int(domain_id))
    env.setdefault("ROS_LOG_DIR", str(log_dir))
    prefixes = [p for p in env.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    if sys.prefix not in prefixes:
        prefixes.insert(0, sys.prefix)
    env["AMENT_PREFIX_PATH"] = os.pathsep.join(prefixes)
    prof = _fastdds_profile()
    if prof is not None:
        env.setdefault("FASTRTPS_DEFAULT_PROFILES_FILE", str(prof))
    root = str(_package_root())
    paths = [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p and p != root]
    env["PYTHONPATH"] = os.pathsep.join([root, *paths])
    env["PYTHONUNBUFFERED"] = "1"
    env.setdefault("RCUTILS_COLORIZED_OUTPUT", "0")
    return env


def _tail(path: Path, lines: int = 8) -> str:
    try:
        text = path.read_text(errors="replace").strip().splitlines()
    except OSError:
        return ""
    return "\n".join("    " + ln for ln in text[-lines:])


def _plant_error_line(path: Path) -> str | None:
    try:
        text = path.read_text(errors="replace")
    except OSError:
        return None
    for ln in reversed(text.splitlines()):
        if "plant error:" in ln:
            return ln.split("plant error:", 1)[1].strip()
    return None


def _describe_exit(rc: int) -> str:
    if rc < 0:
        try:
            return f"killed by signal {signal.Signals(-rc).name}"
        except ValueError:
            return f"killed by signal {-rc}"
    return {1: "exit code 1 (unexpected error)", 2: "exit code 2 (configuration error)",
            3: "exit code 3 (plant error)"}.get(rc, f"exit code {rc}")


class _Child:
    def __init__(self, spec: NodeSpec, proc: subprocess.Popen, out: Path, err: Path, files) -> None:
        self.spec = spec
        self.proc = proc
        self.stdout = out
        self.stderr = err
        self._files = files
        self.stopped_by_us = False

    def close(self) -> None:
        for f in self._files:
            f.close()


def _stop_children(children: Sequence[_Child]) -> None:
    """SIGINT all (by PID), wait STOP_GRACE_S; then SIGTERM, then SIGKILL the stragglers."""
    live = [c for c in children if c.proc.poll() is None]
    for sig, wait in ((signal.SIGINT, STOP_GRACE_S), (signal.SIGTERM, 3.0), (signal.SIGKILL, 3.0)):
        if not live:
            break
        for c in live:
            c.stopped_by_us = True
            try:
                c.proc.send_signal(sig)
            except ProcessLookupError:
                pass
        end = time.monotonic() + wait
        while live and time.monotonic() < end:
            live = [c for c in live if c.proc.poll() is None]
            if live:
                time.sleep(0.02)


# ------------------------------------------------------------------------------------- runs
@dataclass
class RunOutcome:
    """What happened: the result, failures (node, reason) and run statistics."""

    result: Any
    failures: list[tuple[str, str]]
    plant_error: str | None
    stats: dict[str, Any]


def _build_outcome(plan: RunPlan, probe: Probe, failures, plant_error, stats) -> RunOutcome:
    res, missing = _result_from_probe(plan.experiment, probe, lockstep=plan.lockstep, error=plant_error)
    stats["missing_samples"] = missing
    stats["duplicate_samples"] = dict(probe.duplicates)
    stats["mismatched_duplicates"] = dict(probe.mismatches)
    if probe.first_wall is not None and probe.last_wall is not None:
        stats["wall_time_s"] = probe.last_wall - probe.first_wall
        stats["realtime_factor"] = None
        if plan.lockstep and probe.step_wall is not None and probe.last_wall > probe.step_wall:
            # simulated time per wall time while stepping (the start gate at t = 0 excluded)
            stats["realtime_factor"] = ((probe.last_stamp - probe.step_stamp) / 1e9
                                        / (probe.last_wall - probe.step_wall))
    return RunOutcome(result=res, failures=failures, plant_error=plant_error, stats=stats)


def run_multiprocess(plan: RunPlan, *, params_file: Path, logs: Path, env: dict[str, str],
                     timeout_s: float, progress: Callable[[str], None]) -> RunOutcome:
    """Start every node as a process, collect the probe's samples, stop everything."""
    import rclpy
    from rclpy.context import Context
    from rclpy.experimental import EventsExecutor

    exp = plan.experiment
    children: list[_Child] = []
    failures: list[tuple[str, str]] = []
    plant_error: str | None = None
    stats: dict[str, Any] = {"processes": "multi"}
    ctx = Context()
    domain = int(env.get("ROS_DOMAIN_ID", "0") or 0)
    for k in ("ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_DOMAIN_ID", "FASTRTPS_DEFAULT_PROFILES_FILE",
              "ROS_LOG_DIR", "AMENT_PREFIX_PATH"):
        if k in env:
            os.environ[k] = env[k]
    rclpy.init(context=ctx, domain_id=domain, signal_handler_options=_no_signals())
    node = rclpy.create_node(f"escvs_run_probe_{os.getpid()}", context=ctx,
                             namespace=plan.namespace or None, use_global_arguments=False)
    ex = EventsExecutor(context=ctx)
    ex.add_node(node)
    topic = "batch" if plan.lockstep else "state"
    probe = Probe(node, plan.plant.name, plan.namespace, plant_topic=topic, ctrl_topic=topic)
    interrupted = False

    def handler(signum, frame):  # noqa: ARG001
        nonlocal interrupted
        interrupted = True

    old = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        for spec in plan.nodes:
            out = logs / f"{spec.name}.stdout"
            err = logs / f"{spec.name}.stderr"
            fo, fe = open(out, "wb"), open(err, "wb")
            proc = subprocess.Popen(spec.command(params_file, plan.namespace), env=env, stdout=fo, stderr=fe,
                                    stdin=subprocess.DEVNULL, start_new_session=True)
            children.append(_Child(spec, proc, out, err, (fo, fe)))
            if spec.role == "recorder":
                # started first; give it a moment to create its subscriptions
                end = time.monotonic() + 10.0
                while time.monotonic() < end and proc.poll() is None and \
                        RECORDER not in node.get_node_names():
                    ex.spin_once(timeout_sec=0.05)
        progress(f"started {', '.join(c.spec.name for c in children)} (pids "
                 f"{', '.join(str(c.proc.pid) for c in children)})")
        t_start = time.monotonic()
        plant_child = next(c for c in children if c.spec.role == "plant")
        done = False
        last_poll = 0.0
        while not done:
            ex.spin_once(timeout_sec=0.02)
            now = time.monotonic()
            if now - last_poll < 0.05:
                continue
            last_poll = now
            probe.poll_ready()
            if interrupted:
                failures.append((PROG, "interrupted"))
                break
            for c in children:
                rc = c.proc.poll()
                if rc is None:
                    continue
                if c is plant_child and plan.lockstep and rc == 0:
                    done = True
                elif c is plant_child and rc == PLANT_ERROR_CODE:
                    plant_error = _plant_error_line(c.stderr) or "plant error"
                    done = True
                else:
                    failures.append((c.spec.name, f"exited early: {_describe_exit(rc)}"))
                    done = True
            if done:
                break
            if not plan.lockstep and probe.first_wall is not None and now - probe.first_wall >= exp.duration_s:
                break
            if now - t_start > timeout_s:
                failures.append((PROG, f"timeout: the run did not finish within {timeout_s:g} s of wall time"))
                break
        if plan.lockstep and not failures:
            end = time.monotonic() + DRAIN_S
            n = exp.n_steps if plant_error is None else 0
            while time.monotonic() < end and not (probe.complete(n, exp.dt_ns) if n else False):
                ex.spin_once(timeout_sec=0.02)
                if plant_error is not None:
                    break
            if plant_error is not None:
                t_end = time.monotonic() + 0.5
                while time.monotonic() < t_end:
                    ex.spin_once(timeout_sec=0.02)
    finally:
        order = [c for c in reversed(children) if c.spec.role != "recorder"] + \
                [c for c in children if c.spec.role == "recorder"]
        _stop_children([c for c in order if c.spec.role != "recorder"])
        _stop_children([c for c in order if c.spec.role == "recorder"])
        for c in children:
            rc = c.proc.poll()
            if rc not in (None, 0) and not any(f[0] == c.spec.name for f in failures):
                if c.spec.role == "plant" and rc == PLANT_ERROR_CODE:
                    continue
                failures.append((c.spec.name, _describe_exit(rc) + (" while stopping" if c.stopped_by_us else "")))
            c.close()
        for s, h in old.items():
            signal.signal(s, h)
        try:
            ex.remove_node(node)
            ex.shutdown()
        except Exception:  # noqa: BLE001
            pass
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
    stats["nodes"] = {c.spec.name: {"pid": c.proc.pid, "exit_code": c.proc.returncode,
                                    "stderr": str(c.stderr)} for c in children}
    return _build_outcome(plan, probe, failures, plant_error, stats)


def _plant_summary_line(path: Path) -> str | None:
    """The plant's own end-of-run log line (``lockstep: done ...`` / ``realtime: done ...``)."""
    try:
        text = path.read_text(errors="replace")
    except OSError:
        return None
    for ln in reversed(text.splitlines()):
        if "lockstep: done" in ln or "realtime: done" in ln:
            return ln
    return None


def _record_run_end(plan: RunPlan, outcome: RunOutcome, run: dict[str, Any], record_dir: Path, *,
                    sets: Sequence[str]) -> None:
    """Write the run's end (escvs_run_end.json) into the bag: what the analysis reads to tell a
    completed run from a stopped one (the bag alone cannot: a lost sample looks like a short run)."""
    name = plan.params.get(RECORDER, {}).get("bag_name")
    for it in sets:
        if it.startswith(f"{RECORDER}.bag_name="):
            name = it.split("=", 1)[1]
    if not name:
        return
    exp = plan.experiment
    node = (run.get("nodes") or {}).get(plan.plant.name) or {}
    summary = _plant_summary_line(Path(node["stderr"])) if node.get("stderr") else None
    completed = (not outcome.failures and outcome.plant_error is None
                 and (not plan.lockstep or node.get("exit_code") == 0))
    end = {
        "tool": PROG, "mode": "lockstep" if plan.lockstep else "realtime",
        "completed": completed,
        "steps_expected": int(exp.n_steps) if plan.lockstep else None,
        "duration_s": float(exp.duration_s), "dt_s": float(exp.dt_s),
        "plant_exit_code": node.get("exit_code"),
        "plant_error": outcome.plant_error,
        "plant_summary": summary,
        "failures": [{"node": n, "reason": r} for n, r in outcome.failures],
        "wall_time_s": run.get("wall_time_s"), "realtime_factor": run.get("realtime_factor"),
    }
    try:
        write_run_end(Path(record_dir) / name, end)
    except OSError as exc:
        print(f"{PROG}: warning: cannot write the run's end record into the bag: {exc}", file=sys.stderr)


def _no_signals():
    from rclpy.signals import SignalHandlerOptions

    return SignalHandlerOptions.NO


def run_single_process(plan: RunPlan, *, params_file: Path, env: dict[str, str],
                       timeout_s: float, progress: Callable[[str], None]) -> RunOutcome:
    """All nodes in this process, one EventsExecutor (escvs_ros.ros.spin.run_nodes)."""
    from rclpy.node import Node

    from plant_sims.nodes import plant_node_class

    from escvs_ros.ros.spin import run_nodes

    exp = plan.experiment
    for k in ("ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_DOMAIN_ID", "FASTRTPS_DEFAULT_PROFILES_FILE",
              "ROS_LOG_DIR", "AMENT_PREFIX_PATH"):
        if k in env:
            os.environ[k] = env[k]
    created: dict[str, Any] = {}
    holder: dict[str, Any] = {}
    failures: list[tuple[str, str]] = []

    def cli(spec: NodeSpec) -> dict[str, Any]:
        return {"cli_args": spec.ros_args(params_file, plan.namespace), "use_global_arguments": False}

    def factory(spec: NodeSpec) -> Callable[[], Any]:
        def make():
            if spec.role == "plant":
                n = plant_node_class(exp.plant_cls)(exp.plant_cls, **cli(spec))
                n.shutdown_on_finish = False        # the probe ends the run once it has every sample
                n.on_state = holder["probe"].add_plant      # exact states, no DDS round trip
            elif spec.role == "controller":
                from escvs_ros.nodes.controller import ControllerNode
                n = ControllerNode(**cli(spec))
                n.on_state = holder["probe"].add_ctrl       # exact states, no DDS round trip
            elif spec.role == "delay":
                from escvs_ros.nodes.delay_injector import DelayInjectorNode
                n = DelayInjectorNode(**cli(spec))
            elif spec.role == "noise":
                from escvs_ros.nodes.noise_injector import NoiseInjectorNode
                n = NoiseInjectorNode(**cli(spec))
            else:
                import importlib
                mod = importlib.import_module(RECORDER_MODULE)
                cls = getattr(mod, "RecorderNode", None)
                if cls is None:
                    from escvs_ros.errors import ConfigError
                    raise ConfigError("recording not available in --single-process "
                                      f"({RECORDER_MODULE} has no RecorderNode class)")
                n = cls(**cli(spec))
            created[spec.name] = n
            return n
        return make

    def probe_factory():
        n = Node(f"escvs_run_probe_{os.getpid()}", namespace=plan.namespace or None, use_global_arguments=False)
        holder["probe"] = Probe(n, plan.plant.name, plan.namespace, plant_topic=None, ctrl_topic=None)
        holder["t0"] = time.monotonic()

        def tick():
            probe: Probe = holder["probe"]
            probe.poll_ready()
            now = time.monotonic()
            plant = created.get(plan.plant.name)
            if plant is not None and plant.finished:
                holder.setdefault("t_fin", now)
                n_ok = plant.exit_code == 0 and probe.complete(exp.n_steps, exp.dt_ns)
                if n_ok or now - holder["t_fin"] > (DRAIN_S if plant.exit_code == 0 else 0.5):
                    n.context.try_shutdown()
                return
            if not plan.lockstep and probe.first_wall is not None and now - probe.first_wall >= exp.duration_s:
                n.context.try_shutdown()
            elif now - holder["t0"] > timeout_s:
                failures.append((PROG, f"timeout: the run did not finish within {timeout_s:g} s of wall time"))
                n.context.try_shutdown()

        holder["timer"] = n.create_timer(0.05, tick)
        return n

    # the probe first (its subscriptions exist before the plant starts), the plant last
    factories = [probe_factory] + [factory(s) for s in plan.nodes]
    code = run_nodes(factories, argv=[PROG])
    plant = created.get(plan.plant.name)
    plant_error = None
    if plant is not None and plant.exit_code == PLANT_ERROR_CODE:
        plant_error = getattr(plant, "error_message", None) or "plant error"
    if code != 0:
        missing = [s.name for s in plan.nodes if s.name not in created]
        who = missing[0] if missing else "single-process run"
        failures.append((who, _describe_exit(code)))
    elif plan.lockstep and plant is not None and not plant.finished and not failures:
        failures.append((PROG, "the run stopped before the plant finished"))
    probe = holder.get("probe")
    if probe is None:
        raise RuntimeError("probe node was not created")
    return _build_outcome(plan, probe, failures, plant_error, {"processes": "single"})


# -------------------------------------------------------------------------------------- CLI
def build_parser() -> argparse.ArgumentParser:
    """The argument parser of escvs-run."""
    p = argparse.ArgumentParser(
        prog=PROG, description="Run the ESC-VS closed loop over ROS 2 (plant, injectors and controller "
        "nodes); deterministic lockstep by default. Prints the run's metrics as JSON.")
    p.add_argument("config", metavar="CONFIG", help="params file (e.g. config/quad.yaml, or a name: quad)")
    p.add_argument("--duration", type=float, metavar="S", help="run length [s] (default: plant duration_s)")
    p.add_argument("--delay", type=float, metavar="S", help="measurement delay on J [s]")
    p.add_argument("--noise-std", type=float, metavar="X", help="additive measurement noise std (unit of J)")
    p.add_argument("--noise-dist", choices=("uniform", "gaussian"), help="noise distribution")
    p.add_argument("--seed", type=int, metavar="N", help="noise seed")
    p.add_argument("--realtime", action="store_true", help="plant on wall-clock time instead of lockstep")
    p.add_argument("--record", metavar="DIR", help="also start the recorder node writing into DIR")
    p.add_argument("--single-process", action="store_true", help="all nodes in this process (one executor)")
    p.add_argument("--domain-id", type=int, metavar="N", help="ROS_DOMAIN_ID (default: environment)")
    p.add_argument("--namespace", default="", metavar="NS", help="ROS namespace of every node (and of /clock)")
    p.add_argument("--set", action="append", default=[], metavar="NODE.PARAM=VALUE",
                   help="extra parameter on one node's command line (not validated here; e.g. "
                   "quadcopter_sim.telemetry_every=10); may be repeated")
    p.add_argument("--full-chain", action="store_true",
                   help="start the delay and noise injectors even when they are the identity")
    p.add_argument("--timeout", type=float, metavar="S",
                   help="wall-time limit of a lockstep run [s] (default: 60 + 20 * duration)")
    p.add_argument("--out", metavar="DIR", help="write metrics.json, timeseries.csv, params.yaml and logs/ here")
    p.add_argument("--quiet", action="store_true", help="no progress messages on stderr")
    return p


def _load(args):
    from escvs_ros.schemas.files import find_config
    from escvs_ros.errors import ConfigError
    from escvs_ros.offline.sim import Experiment

    path = find_config(args.config)
    exp = Experiment.from_files([path], duration_s=args.duration, delay_s=args.delay,
                                noise_std=args.noise_std, noise_distribution=args.noise_dist, seed=args.seed)
    exp.dt_ns  # noqa: B018 - validates dt
    if exp.n_steps < 1:
        raise ConfigError(f"duration_s = {exp.duration_s:g} s is shorter than one step dt = {exp.dt_s:g} s",
                          parameter="duration_s")
    if args.domain_id is not None and not (0 <= args.domain_id <= 232):
        raise ConfigError(f"--domain-id {args.domain_id}: must be in [0, 232]")
    return exp, path


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``escvs-run``; returns the exit code."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:
        return int(exc.code) if isinstance(exc.code, int) else EXIT_CONFIG

    from escvs_ros.errors import ConfigError
    from escvs_ros.analysis.results import flag_divergence, write_metrics_json, write_timeseries_csv

    def progress(msg: str) -> None:
        if not args.quiet:
            print(f"{PROG}: {msg}", file=sys.stderr, flush=True)

    try:
        exp, path = _load(args)
        record_dir = None
        if args.record is not None:
            import importlib.util

            try:
                found = importlib.util.find_spec(RECORDER_MODULE) is not None
            except (ImportError, ValueError):
                found = False
            if not found:
                raise ConfigError(f"recording not available ({RECORDER_MODULE} is not installed)")
            record_dir = Path(args.record).resolve()
            record_dir.mkdir(parents=True, exist_ok=True)
        plan = make_plan(exp, lockstep=not args.realtime, record_dir=str(record_dir) if record_dir else None,
                         namespace=args.namespace, full_chain=args.full_chain, sets=args.set,
                         probe_state_topic=not args.single_process)
        out = Path(args.out) if args.out else None
        if out is not None:
            out.mkdir(parents=True, exist_ok=True)
            workdir = out
        else:
            workdir = Path(tempfile.mkdtemp(prefix="escvs_run_"))
        logs = workdir / "logs"
        logs.mkdir(parents=True, exist_ok=True)
    except ConfigError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return EXIT_CONFIG
    except OSError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return EXIT_CONFIG

    params_file = workdir / "params.yaml"
    params_file.write_text(plan.params_yaml)
    env = ros_environment(args.domain_id, logs)
    timeout_s = args.timeout if args.timeout else 60.0 + 20.0 * exp.duration_s
    progress(f"{exp.system}: {'lockstep' if plan.lockstep else 'realtime'}, {exp.duration_s:g} s, nodes "
             f"{' -> '.join(s.name for s in plan.nodes)}, ROS_DOMAIN_ID={env.get('ROS_DOMAIN_ID', '0')}")
    t0 = time.monotonic()
    try:
        if args.single_process:
            outcome = run_single_process(plan, params_file=params_file, env=env, timeout_s=timeout_s,
                                         progress=progress)
        else:
            outcome = run_multiprocess(plan, params_file=params_file, logs=logs, env=env,
                                       timeout_s=timeout_s, progress=progress)
    except ConfigError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return EXIT_CONFIG
    total_s = time.monotonic() - t0

    res = outcome.result
    metrics = res.metrics()
    flag_divergence(metrics, J=res.J)
    metrics["config_files"] = [str(path)]
    metrics["record_every"] = 1
    metrics["samples"] = int(res.t.size)
    run = dict(outcome.stats)
    run.update(mode="lockstep" if plan.lockstep else "realtime", total_time_s=total_s,
               domain_id=int(env.get("ROS_DOMAIN_ID", "0") or 0), namespace=plan.namespace,
               chain=[s.name for s in plan.nodes], record_dir=str(args.record) if args.record else None,
               failures=[{"node": n, "reason": r} for n, r in outcome.failures])
    metrics["run"] = run
    if outcome.failures:
        metrics["completed"] = False
        metrics["error"] = metrics.get("error") or "; ".join(f"{n}: {r}" for n, r in outcome.failures)
    from escvs_ros.analysis.results import to_jsonable

    if args.out:
        write_metrics_json(Path(args.out) / "metrics.json", metrics)
        if plan.lockstep and len(res.t):
            write_timeseries_csv(Path(args.out) / "timeseries.csv", res.columns())
    print(json.dumps(to_jsonable(metrics), indent=2, sort_keys=True))

    code = EXIT_OK
    for name, reason in outcome.failures:
        print(f"{PROG}: error: node {name} failed: {reason}", file=sys.stderr)
        node_info = run.get("nodes", {}).get(name)
        if node_info:
            tail = _tail(Path(node_info["stderr"]))
            if tail:
                print(f"{PROG}: last lines of {name}'s stderr ({node_info['stderr']}):\n{tail}", file=sys.stderr)
        code = EXIT_FAILED
    if outcome.plant_error is not None:
        print(f"{PROG}: error: node {plan.plant.name} failed: plant error: {outcome.plant_error}", file=sys.stderr)
        code = code or EXIT_PLANT
    if record_dir is not None:
        _record_run_end(plan, outcome, run, record_dir, sets=args.set or [])
    missing = run.get("missing_samples") or {}
    if code == EXIT_OK and plan.lockstep and any(missing.values()):
        print(f"{PROG}: warning: samples missing from the probe: {missing}", file=sys.stderr)
    if code == EXIT_OK and args.out is None:
        shutil.rmtree(workdir, ignore_errors=True)
    elif code != EXIT_OK and args.out is None:
        print(f"{PROG}: logs kept in {logs}", file=sys.stderr)
    rf = run.get("realtime_factor")
    progress(f"done in {total_s:.2f} s" + (f", {rf:.2f}x real time" if rf else ""))
    return code


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
