# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""escvs-run, the run plan: which nodes start, their merged params file, remaps, namespace.

Also the constants the other ``run_*`` modules share (tool name, exit codes, node names).
Nothing here touches ROS; :func:`make_plan` is used by the tests and the launch checks too.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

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
#: The J fault injector (started when the config has a fault_injector section), before the controller.
FAULT = "fault_injector"
#: Its output, the controller's J in a run with faults.
FAULT_TOPIC = "J_faulty"
RECORDER = "recorder"
#: The objective node (J from the plant's odometry/IMU), started when the config has its section.
OBJECTIVE = "objective"
RECORDER_MODULE = "escvs_ros.nodes.recorder"

#: Console-script executable and module of each node (launch files use the executables).
EXECUTABLES = {
    "satellite_sim": "satellite_sim", "quadcopter_sim": "quadcopter_sim", "unicycle_sim": "unicycle_sim",
    "mujoco_sim": "mujoco_sim",
    CONTROLLER: "controller", DELAY: "delay_injector", NOISE: "noise_injector", RECORDER: "recorder",
    OBJECTIVE: "objective", FAULT: "fault_injector",
}
MODULES = {CONTROLLER: "escvs_ros.nodes.controller", DELAY: "escvs_ros.nodes.delay_injector",
           NOISE: "escvs_ros.nodes.noise_injector", RECORDER: RECORDER_MODULE,
           OBJECTIVE: "escvs_ros.nodes.objective", FAULT: "escvs_ros.nodes.fault_injector"}
PLANT_MODULE = "plant_sims.nodes"

#: Lockstep: the probe reads the plant's states from ~/state_batch in batches of this many steps
#: (one DDS sample per batch instead of one per step: each sample costs ~0.1 ms of CPU here).
PLANT_STATE_BATCH = 200
#: Real time: the probe reads both nodes' states from ~/state_batch in batches of this many steps
#: (50 ms at 1 kHz), not one ~/state sample per step: the measuring tool would otherwise cost the
#: loop it measures two DDS samples per step in each of the plant and the controller, and four in
#: itself (docs/benchmarks.md, "The probe in real time"). Every step still has its row.
REALTIME_STATE_BATCH = 50
#: Lockstep recording: the plant never runs more than this many steps ahead of what the recorder
#: holds (plant ``record_window``; below the 1000-sample writer histories, docs/LOCKSTEP.md).
RECORD_WINDOW = 500
#: Lockstep recording: the recorder's acknowledgements (recorder ``ack_topic``, plant
#: ``record_ack_topic``), relative to the run's namespace.
RECORD_ACK_TOPIC = "recorder/acked"
#: Real time: the plant's command_timeout_s set by escvs-run when the config has none is this
#: fraction of the fastest dither period (:func:`realtime_command_timeout_s`).
COMMAND_TIMEOUT_DITHER_FRACTION = 0.25
#: ... and at least this many controller periods.
COMMAND_TIMEOUT_MIN_PERIODS = 5.0
#: Telemetry topics join the acknowledged set only when published at least this often [steps].
ACK_TELEMETRY_MAX_EVERY = 50


def realtime_command_timeout_s(controller) -> float:
    """The plant's ``command_timeout_s`` escvs-run sets in real time when the config has none:
    a quarter of the fastest dither period ``2 pi / omega_max``, at least 5 controller periods.

    A held command of a vibrational controller is one sample of its dither: held for a time T
    it is an impulse of up to ``A omega T`` per axis that the dither's next half-period would
    have cancelled (docs/faults.md). A quarter period is where the held sample's sign would
    have changed; after it the plant's safe input (zero: no impulse) is the better guess. For
    the tuned quadcopter (fastest channel 63.8 rad/s) that is 24.6 ms; for config/quad_robust.yaml
    (80.9 rad/s) 19.4 ms."""
    import math

    quarter = COMMAND_TIMEOUT_DITHER_FRACTION * 2.0 * math.pi / controller.law.omega_max
    return max(quarter, COMMAND_TIMEOUT_MIN_PERIODS / controller.rate_hz)


def recorded_topics(plant_cls, delay: bool, noise: bool, *, lockstep: bool = True) -> list[str]:
    """What a recorded run records by default: the loop's own messages, each step (the J chain,
    the command and, in lockstep, /clock), and the two nodes' states as ``~/state_batch`` rows
    (every step exactly once, one message per batch; :mod:`escvs_ros.ros.state_batch`).

    Not the per-step ``~/state`` topics nor the telemetry (odom, euler, wheel_speeds): they hold
    the same values as the batches and would cost the plant, the controller and the recorder
    one more DDS sample per step each (``--set recorder.topics=[...]`` records them too)."""
    topics = [*(["/clock"] if lockstep else []), "J", "command", f"{CONTROLLER}/state_batch",
              f"{plant_cls.NODE_NAME}/state_batch"]
    if delay or noise:
        topics.append("J_true")
    if delay and noise:
        topics.append("J_delayed")
    return topics


def recorded_step_topics(plant_cls, delay: bool, noise: bool, telemetry_every: int) -> list[str]:
    """Topics the recorder acknowledges in a lockstep run: :func:`recorded_topics`, plus the
    per-step ``~/state`` and telemetry topics in case the recorder is told to record them (an
    acknowledged topic that is not recorded is ignored by the recorder)."""
    topics = [*recorded_topics(plant_cls, delay, noise), f"{CONTROLLER}/state", f"{plant_cls.NODE_NAME}/state"]
    if 0 < telemetry_every <= ACK_TELEMETRY_MAX_EVERY:
        topics.append("odom")
        if plant_cls.NAME == "quadcopter":
            topics.append("euler")
        elif plant_cls.NAME == "satellite":
            topics.append("wheel_speeds")
    return topics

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


def objective_section(exp) -> dict[str, Any] | None:
    """The ``objective`` section of the experiment's params files (None: the plant publishes J)."""
    from escvs_ros.schemas.files import load_params_files, node_params
    from escvs_ros.schemas.objective import ObjectiveConfig

    sections = load_params_files(list(exp.source))
    if OBJECTIVE not in sections:
        return None
    values = node_params(sections, OBJECTIVE)
    ObjectiveConfig.from_values(values)          # a bad section is a configuration error now
    return values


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
        """Console-script name of this node (what the launch files start)."""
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
        """The merged params file (one ``ros__parameters`` section per node, namespaced)."""
        import yaml

        # a plain '<node>' key only matches a node in the root namespace
        ns = self.namespace
        doc = {(f"{ns}/{name}" if ns else name): {"ros__parameters": vals}
               for name, vals in self.params.items()}
        return yaml.safe_dump(doc, default_flow_style=None, sort_keys=False)


def _parse_sets(items: Sequence[str]) -> dict[str, list[str]]:
    from escvs_ros.errors import ConfigError

    out: dict[str, list[str]] = {}
    for it in items:
        if "=" not in it or "." not in it.split("=", 1)[0]:
            raise ConfigError(f"--set {it!r}: expected NODE.PARAM=VALUE "
                              "(e.g. quadcopter_sim.telemetry_every=10)")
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
              probe_state_topic: bool = True, sched_priority: int = 0) -> RunPlan:
    """Merged params and node specs of a run (also used by the tests and launch checks).

    ``sched_priority`` > 0: every node's ``sched_priority`` (SCHED_FIFO for its process) where
    the config does not set one."""
    from escvs_ros.errors import ConfigError

    pcls = exp.plant_cls
    plant_name = pcls.NODE_NAME
    use_delay = full_chain or exp.delay_s > 0.0
    use_noise = full_chain or exp.noise["std"] > 0.0
    remaps = chain_remaps(use_delay, use_noise)
    set_map = _parse_sets(sets)
    #: the recorder's topic list set on the command line (then neither gated for nor replaced)
    recorder_topics_set = any(x.startswith("topics:=") for x in set_map.get(RECORDER, []))
    probe_state = 1 if probe and probe_state_topic else 0    # the probe's ~/state subscription
    known = {plant_name, CONTROLLER, DELAY, NOISE, RECORDER, FAULT}
    objective = objective_section(exp)
    if objective is not None and lockstep:
        raise ConfigError("the config has an 'objective' section (J built from the plant's odometry/IMU): "
                          "real time only (escvs-run --realtime, ros2 launch ... mode:=realtime); the "
                          "lockstep handshake answers each step's J")
    if objective is not None:
        known.add(OBJECTIVE)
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
    if objective is not None:
        # J is built from the plant's odometry/IMU: the objective node heads the chain and takes
        # the plant's place in the remaps (its output is J_true, like a plant's)
        params[OBJECTIVE] = {**objective, **sim}
        nodes.append(NodeSpec(OBJECTIVE, MODULES[OBJECTIVE], remaps=remaps["plant"], sim_time=lockstep,
                              role="objective"))
    if use_delay:
        params[DELAY] = {**exp.delay_values, "delay_s": float(exp.delay_s), **sim}
        nodes.append(NodeSpec(DELAY, MODULES[DELAY], remaps=remaps[DELAY], sim_time=lockstep, role="delay"))
    if use_noise:
        nz = exp.noise
        params[NOISE] = {**exp.noise_values, "std": float(nz["std"]), "distribution": nz["distribution"],
                         "seed": int(nz["seed"]), **sim}
        nodes.append(NodeSpec(NOISE, MODULES[NOISE], remaps=remaps[NOISE], sim_time=lockstep, role="noise"))
    ctrl = dict(exp.controller_values)
    if exp.faults().active:
        # the faults act on the controller's input: the fault injector sits between the chain's
        # end (the controller's j_topic) and the controller (escvs_ros.core.faults)
        params[FAULT] = {**exp.fault_values, "input_topic": str(ctrl.get("j_topic", "J")),
                         "output_topic": FAULT_TOPIC, **sim}
        if not lockstep:
            # real time: the injector subscribes its input once the controller (and the recorder)
            # read its output, so the plant's start gate on its J readers waits for the whole chain
            params[FAULT].setdefault("start_output_subscribers",
                                     1 + int(record_dir is not None and not recorder_topics_set))
        nodes.append(NodeSpec(FAULT, MODULES[FAULT], sim_time=lockstep, role="fault"))
        ctrl["j_topic"] = FAULT_TOPIC
    # the probe and the recorder read both nodes' states in batches, one DDS sample per batch (a
    # composed run's recorder, J from the robot's topics, keeps the per-step ~/state topics)
    batches = bool(probe_state) or (record_dir is not None and (lockstep or objective is None))
    batch_n = PLANT_STATE_BATCH if lockstep else REALTIME_STATE_BATCH
    if lockstep:
        ctrl.update(trigger="measurement", use_sim_time=True)
    if batches:
        ctrl["state_batch"] = batch_n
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
                  start_state_subscribers=probe_state,
                  state_batch=PLANT_STATE_BATCH if batches else 0)
    else:
        # real time: the plant holds its initial state until its readers are matched, so the
        # probe, the chain's head and the recorder all receive the run from its first sample
        # (J0 is the initial objective; no command uses a J the bag lacks). The recorder counts
        # only with its default topics (J and the plant's ~/state among them).
        rec = int(record_dir is not None and not recorder_topics_set)
        pv.update(start_j_subscribers=1 + rec, start_state_subscribers=probe_state + rec,
                  state_batch=batch_n if batches else 0)
        if "command_timeout_s" not in exp.plant_values:
            # actuator side: a command older than a quarter of the fastest dither period is not
            # applied: holding one dithered command across a stalled or starved controller is an
            # impulse the dither would have cancelled (docs/faults.md)
            pv["command_timeout_s"] = realtime_command_timeout_s(exp.controller)
    if lockstep and record_dir is not None:
        # lossless recording by construction: the recorder acknowledges the steps it holds, the
        # plant never runs more than RECORD_WINDOW steps ahead (docs/LOCKSTEP.md, recording)
        tel = int(pv.get("telemetry_every", 1))
        if any(x.startswith("telemetry_every:=") for x in set_map.get(plant_name, [])):
            tel = 0                                  # set on the command line: not acknowledged
        pv.update(record_window=RECORD_WINDOW, record_ack_topic=RECORD_ACK_TOPIC)
        params[RECORDER].update(ack_topic=RECORD_ACK_TOPIC,
                                ack_topics=recorded_step_topics(pcls, use_delay, use_noise, tel))
        if not recorder_topics_set:
            params[RECORDER]["topics"] = recorded_topics(pcls, use_delay, use_noise)
    elif record_dir is not None and not recorder_topics_set and objective is None:
        # real time: the same topics without /clock (the batches at 1 kHz: 20 samples a second
        # per node instead of 1000, and no telemetry)
        params[RECORDER]["topics"] = recorded_topics(pcls, use_delay, use_noise, lockstep=False)
    if FAULT in params and record_dir is not None and not recorder_topics_set:
        # the controller's input with its faults is recorded too (escvs-analyze's dropouts)
        from escvs_ros.schemas.recorder import DEFAULT_TOPICS

        rec_p = params[RECORDER]
        rec_p["topics"] = [*rec_p.get("topics", DEFAULT_TOPICS), FAULT_TOPIC]
        if "ack_topics" in rec_p:
            rec_p["ack_topics"] = [*rec_p["ack_topics"], FAULT_TOPIC]
    pv.pop("use_sim_time", None)
    params[plant_name] = pv
    if objective is not None and record_dir is not None and not recorder_topics_set and not lockstep:
        # the command and the IMU of a composed run (names from the config) are recorded too
        from escvs_ros.schemas.recorder import DEFAULT_TOPICS

        extra = [str(ctrl.get("command_topic", "command")), "imu"]
        params[RECORDER]["topics"] = [*DEFAULT_TOPICS, *(t for t in extra if t not in DEFAULT_TOPICS)]
    if not lockstep:
        # real time: the controller subscribes J once its outputs have their readers (the plant,
        # the probe and the recorder), so the plant's start gate on its J readers waits for them
        # and the bag holds every command and ~/state from the first (the recorder subscribes a
        # topic only once it has discovered its publisher)
        from escvs_ros.schemas.recorder import DEFAULT_TOPICS

        rec_topics = set(params[RECORDER].get("topics", DEFAULT_TOPICS)) if (
            RECORDER in params and not recorder_topics_set) else set()
        ctrl.setdefault("start_command_subscribers",
                        1 + int(str(ctrl.get("command_topic", "command")) in rec_topics))
        ctrl.setdefault("start_state_subscribers", probe_state + int(
            bool({f"{CONTROLLER}/state", f"{CONTROLLER}/state_batch"} & rec_topics)))
    if sched_priority:
        for vals in params.values():
            vals.setdefault("sched_priority", int(sched_priority))
    plant = NodeSpec(plant_name, PLANT_MODULE, pre_args=[pcls.NAME],
                     remaps=[] if objective is not None else remaps["plant"], role="plant")
    nodes.append(plant)
    for spec in nodes:
        spec.params = set_map.get(spec.name, [])
    return RunPlan(experiment=exp, lockstep=lockstep, params=params, nodes=nodes, plant=plant,
                   namespace=("/" + namespace.strip("/")) if namespace.strip("/") else "")
