# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The generic plant node :class:`PlantNode`, its parameters and the process entry points.

:class:`PlantNode` is parameterised by a plant class of :mod:`plant_sims`; it composes the
outputs (:mod:`plant_sims.nodes.telemetry`), the lockstep handshake
(:mod:`plant_sims.nodes.lockstep`) and the realtime mode (:mod:`plant_sims.nodes.realtime`).
Its parameters are the plant's :attr:`~plant_sims.base.Plant.SCHEMA` (physical values and
:data:`~plant_sims.base.COMMON_SPECS`) plus the node-only :data:`NODE_SPECS` below, declared
with :func:`escvs_ros.ros.node_params.declare_schema`.

Errors
    A :class:`~escvs_ros.errors.PlantError` (e.g. the quadcopter reaching theta = +-90 deg) logs
    one error line and the process exits with :data:`EXIT_PLANT_ERROR` (3). Configuration errors
    exit 2 (``error: ...`` on stderr, see :mod:`escvs_ros.ros.spin`).
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from typing import Any

from geometry_msgs.msg import Vector3Stamped, WrenchStamped
from rclpy.clock import Clock as RclpyClock
from rclpy.clock_type import ClockType
from rclpy.duration import Duration
from rclpy.node import Node
from rosgraph_msgs.msg import Clock

from escvs_ros.errors import ConfigError, PlantError
from escvs_ros.ros.node_params import declare_schema
from escvs_ros.ros.spin import run_node
from escvs_ros.ros.wrench import AxisReader
from escvs_ros.schemas.params import ParamSpec, Schema
from escvs_ros.schemas.process import PROCESS_SPECS
from escvs_ros.util.timeconv import ns_to_s, s_to_ns
from plant_sims import PLANTS, Plant, Quadcopter, Satellite, Unicycle
from plant_sims.nodes.cdr import CommandCdr
from plant_sims.nodes.lockstep import CLOCK_PUB_QOS, LockstepMixin
from plant_sims.nodes.realtime import RealtimeMixin
from plant_sims.nodes.telemetry import TelemetryMixin

#: Exit code of a plant node stopped by a PlantError (singularity, non-finite state).
EXIT_PLANT_ERROR = 3
#: Longest wait at the end of a run for the reliable readers to acknowledge what was published
#: [s] (per publisher; a reader in a starved process can take longer than half a second).
ACK_WAIT_S = 2.0

#: Node-only parameters (not part of the plant model; the offline simulator ignores them).
NODE_SPECS: tuple[ParamSpec, ...] = (
    ParamSpec("frame_id", "string", "world", "parent frame of odom (and of euler)"),
    ParamSpec("child_frame_id", "string", "base_link", "body frame: odom child_frame_id"),
    ParamSpec("telemetry_every", "integer", 1,
              "publish odom / euler / wheel_speeds every N steps (0 = never); J and ~/state are "
              "published every step", min=0),
    ParamSpec("state_batch", "integer", 0,
              "also publish the states in batches of N steps on ~/state_batch "
              "(std_msgs/Float64MultiArray, one row [sec, nanosec, J, state...] per step, each step "
              "once); 0 = off. A lossless low-rate feed for recorders and probes", min=0, max=100000),
    ParamSpec("start_clock_subscribers", "integer", 0,
              "lockstep: hold step 0 until /clock has this many matched subscriptions", min=0),
    ParamSpec("start_state_subscribers", "integer", 0,
              "hold the start (lockstep: step 0; realtime: the initial state, nothing published) "
              "until ~/state and ~/state_batch together have this many matched subscriptions",
              min=0),
    ParamSpec("start_j_subscribers", "integer", 0,
              "hold the start (lockstep: step 0; realtime: the initial state, nothing published) "
              "until the J output has this many matched subscriptions (discovery is asymmetric: a "
              "reader seen on /clock may not yet be matched on J, and "
              "J samples published before the match are lost to it)", min=0),
    ParamSpec("record_window", "integer", 0,
              "lockstep: never run more than this many steps ahead of the last step the recorder "
              "reports (record_ack_topic) to hold completely; 0 = off. Must stay below the writer "
              "histories of the recorded topics (1000 samples), so nothing can be lost "
              "(docs/LOCKSTEP.md, recording)", min=0, max=900),
    ParamSpec("record_ack_topic", "string", "recorder/acked",
              "lockstep with record_window > 0: rosgraph_msgs/Clock, the sim time of the last step "
              "the recorder holds completely"),
    ParamSpec("command_timeout_s", "double", 0.0,
              "realtime: a command older than this [s] is absent and the safe input is applied "
              "(its age: node-clock time since its header.stamp, or since its arrival if that is "
              "longer); each episode is logged and counted (counters command_timeouts, "
              "timeout_steps). 0 = off (only input_timeout_s). For a vibrational controller use "
              "a few controller periods: holding one dithered command is a constant torque",
              min=0.0, max=60.0),
    ParamSpec("safe_input", "double_array", [],
              "realtime: the input applied while no valid command is held (input_timeout_s or "
              "command_timeout_s), one value per plant input; empty = zero", allow_empty=True),
    ParamSpec("start_settle_s", "double", 0.2,
              "extra wait at the start once everything matched (lockstep: re-sending step 0; "
              "realtime: holding the initial state) [s]",
              min=0.0, max=60.0),
    ParamSpec("start_on_command", "bool", False,
              "realtime: once the readers are matched and settled (at once without a gate), keep "
              "holding the initial state "
              "until the first command arrives, publishing the telemetry (odom, imu; not J, not "
              "~/state) every telemetry_every ticks meanwhile, so the run starts with the loop "
              "closed. For a composed stack (publish_j false, the objective node builds J from "
              "odom): under load the first J can take seconds to go round, a run that starts at "
              "once spends them uncontrolled"),
    ParamSpec("start_silence_s", "double", 0.5,
              "lockstep: silence (no command stamped 0, no re-send) required before the first step, "
              "so that every re-send of step 0 has left the chain before Clock(dt) exists [s]. "
              "A re-send still in flight after it is handled downstream as step 1's J: the run is "
              "then one step behind (the order gate of the controller and injectors logs it). "
              "0.2 s was once too short at load 5 on 2 cores", min=0.0, max=60.0),
    *PROCESS_SPECS,
)


def node_schema(plant_cls: type[Plant]) -> Schema:
    """The parameters of a plant node: the plant's schema plus :data:`NODE_SPECS`."""
    return Schema(node=plant_cls.NODE_NAME, specs=(*plant_cls.SCHEMA.specs, *NODE_SPECS))


def dt_ns_of(dt_s: float) -> int:
    """The step in integer ns (ConfigError unless dt is a whole number of ns)."""
    ns = s_to_ns(dt_s)
    if ns <= 0 or abs(ns - dt_s * 1e9) > 1e-3:
        raise ConfigError(f"dt = {dt_s!r} s is not a whole number of nanoseconds", parameter="dt")
    return ns


class PlantNode(LockstepMixin, RealtimeMixin, TelemetryMixin, Node):
    """Plant simulator node for one plant class (see :mod:`plant_sims.nodes`)."""

    def __init__(self, plant_cls: type[Plant], node_name: str | None = None, **kwargs: Any) -> None:
        super().__init__(node_name or plant_cls.NODE_NAME, **kwargs)
        self.plant_cls = plant_cls
        #: Exit code requested by the node (None: none; set when it stops by itself).
        self.exit_code: int | None = None
        self.finished = False
        #: Text of the PlantError that stopped the node (None otherwise).
        self.error_message: str | None = None
        #: Shut the rclpy context down when done (run_node then returns); escvs-run's
        #: single-process mode clears it and ends the run itself.
        self.shutdown_on_finish = True
        try:
            self._setup()
        except BaseException:
            self.destroy_node()
            raise

    def _setup(self) -> None:
        values = declare_schema(self, node_schema(self.plant_cls))
        self.values = values
        self.plant: Plant = self.plant_cls(values)
        self.plant.warm_up()            # the first real-time tick would otherwise load the kernel
        self.mode = values["mode"]
        self.dt_ns = dt_ns_of(self.plant.dt_s)
        self.dt_s = ns_to_s(self.dt_ns)          # the offline simulator's dt_ns / 1e9
        dur = values["duration_s"]
        self.n_steps = int(round(dur / self.dt_s)) if dur > 0 else 0
        self.telemetry_every = values["telemetry_every"]
        self._reader = AxisReader(self.plant.INPUT_AXES, values["command_type"])
        self._tau_zero = [0.0] * len(self.plant.INPUT_AXES)
        self._wall = RclpyClock(clock_type=ClockType.STEADY_TIME)

        # /clock first: endpoints are announced in creation order, so a node that has matched
        # this node's J writer has also seen its /clock writer
        if self.mode == "lockstep":
            self._clock_pub = self.create_publisher(Clock, "/clock", CLOCK_PUB_QOS)
        self._setup_outputs(values)

        cmd_type = WrenchStamped if values["command_type"] == "wrench" else Vector3Stamped
        self._payload = "wrench" if cmd_type is WrenchStamped else "vector"
        self._cmd_cdr = CommandCdr(values["command_type"], self.plant.INPUT_AXES)
        self._raw_cmd = self._raw and self._cmd_cdr.check()
        self.k = 0
        self.t_ns = 0
        self.counters = {"steps": 0, "resends": 0, "old_commands": 0, "future_commands": 0,
                         "drain_timeouts": 0, "extra_acks": 0, "command_timeouts": 0, "timeout_steps": 0}
        if self.mode == "lockstep":
            self._setup_lockstep(values, cmd_type)
        else:
            self._setup_realtime(values, cmd_type)
        self.get_logger().info(
            f"{self.plant_cls.NAME} plant, mode {self.mode}, dt {self.dt_s:g} s"
            + (f", {self.n_steps} steps ({dur:g} s)" if self.n_steps else ", until stopped")
            + f"; {values['command_topic']} ({values['command_type']}) -> {values['j_topic']}")

    # ------------------------------------------------------------------ stopping
    def _fail(self, exc: PlantError) -> None:
        self.error_message = str(exc)
        self.get_logger().error(f"plant error: {exc}")
        if self.mode == "lockstep" and self._fail_lockstep(EXIT_PLANT_ERROR):
            return                      # ends once the recorder holds the last published step
        self.finished = True
        self._stop(EXIT_PLANT_ERROR)

    def _stop(self, code: int) -> None:
        """End the process's spin loop (run_node returns once the context is down)."""
        self.exit_code = code
        for t in (getattr(self, "_watchdog", None), getattr(self, "_timer", None)):
            if t is not None:
                t.cancel()
        self._flush_batch()
        self._wait_acked()
        if self.shutdown_on_finish:
            self.context.try_shutdown()

    def _wait_acked(self) -> None:
        """Let the reliable samples already written reach their readers before the context goes
        (at most :data:`ACK_WAIT_S` per publisher; best effort)."""
        batch = getattr(self, "_batch", None)
        for pub in (getattr(self, "_clock_pub", None), getattr(self, "_j_pub", None),
                    getattr(self, "_state_pub", None), batch.publisher if batch is not None else None):
            if pub is None:
                continue
            try:
                pub.wait_for_all_acked(_duration(ACK_WAIT_S))
            except Exception:  # noqa: BLE001 - best effort
                pass

    def on_shutdown(self) -> None:
        """Called by run_node on SIGINT/SIGTERM while the context is valid: flush the batch and
        wait for the readers to acknowledge what was published (a real-time run is stopped by
        SIGINT: a starved recorder had not yet received the plant's last states, and the
        controller's outputs that used their J matched nothing in the bag)."""
        if self._batch is not None:
            self._batch.flush()
        self._wait_acked()
        if self.mode == "realtime" and not self.finished:
            self.get_logger().info(f"realtime: stopped; {self.realtime_summary()}")


def _duration(seconds: float) -> Duration:
    return Duration(nanoseconds=int(seconds * 1e9))


# ---------------------------------------------------------------------- entry points
def _plant_class(name: str) -> type[Plant]:
    key = name.strip().lower()
    for cls in PLANTS.values():
        if key in (cls.NAME, cls.NODE_NAME):
            return cls
    raise ConfigError(f"unknown plant {name!r} (allowed: "
                      f"{', '.join(c.NAME for c in PLANTS.values())})")


def plant_node_class(plant_cls: type[Plant]) -> type[PlantNode]:
    """The node class of a plant: :class:`PlantNode`, or the subclass named by the plant's
    ``NODE_CLASS`` (``"module:Class"``, e.g. the MuJoCo plant's odometry publisher)."""
    ref = getattr(plant_cls, "NODE_CLASS", None)
    if not ref:
        return PlantNode
    import importlib

    mod, _, name = ref.partition(":")
    return getattr(importlib.import_module(mod), name)


def run_plant(plant_cls: type[Plant], argv: Sequence[str] | None = None) -> int:
    """Run one plant node until stopped (or done); returns the process exit code."""
    holder: list[PlantNode] = []
    node_cls = plant_node_class(plant_cls)

    def factory() -> PlantNode:
        node = node_cls(plant_cls)
        holder.append(node)
        return node

    code = run_node(factory, argv=argv, schema=node_schema(plant_cls))
    if code == 0 and holder and holder[0].exit_code:
        return holder[0].exit_code
    return code


def satellite_main(argv: Sequence[str] | None = None) -> int:
    """Entry point ``satellite_sim``."""
    return run_plant(Satellite, argv)


def quadcopter_main(argv: Sequence[str] | None = None) -> int:
    """Entry point ``quadcopter_sim``."""
    return run_plant(Quadcopter, argv)


def unicycle_main(argv: Sequence[str] | None = None) -> int:
    """Entry point ``unicycle_sim``."""
    return run_plant(Unicycle, argv)


def mujoco_main(argv: Sequence[str] | None = None) -> int:
    """Entry point ``mujoco_sim`` (a MuJoCo model, :mod:`plant_sims.mujoco_plant`)."""
    return run_plant(PLANTS["mujoco_sim"], argv)


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m plant_sims.nodes {satellite|quadcopter|unicycle|mujoco} [--ros-args ...]``."""
    args = list(sys.argv if argv is None else argv)
    if len(args) < 2 or args[1].startswith("-"):
        print("usage: python -m plant_sims.nodes {satellite|quadcopter|unicycle|mujoco} [--ros-args ...]",
              file=sys.stderr)
        return 2
    try:
        cls = _plant_class(args[1])
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return run_plant(cls, [args[0], *args[2:]])

