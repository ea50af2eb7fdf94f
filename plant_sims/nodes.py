"""rclpy plant simulator nodes: ``satellite_sim``, ``quadcopter_sim``, ``unicycle_sim``, ``mujoco_sim``.

One generic :class:`PlantNode` is parameterised by a plant class of :mod:`plant_sims`
(:class:`~plant_sims.Satellite`, :class:`~plant_sims.Quadcopter`, :class:`~plant_sims.Unicycle`,
:class:`~plant_sims.mujoco_plant.MujocoPlant`: any MJCF model; its odometry comes from
:mod:`plant_sims.mujoco_node`). The node reads the state names, input axes and J from the plant
instance (``plant.STATE_NAMES``, ``plant.INPUT_AXES``, ``plant.objective(x)``).
Its parameters are the plant's :attr:`~plant_sims.base.Plant.SCHEMA` (physical values and
:data:`~plant_sims.base.COMMON_SPECS`) plus the node-only :data:`NODE_SPECS` below, declared
with :func:`escvs_ros.ros.node_params.declare_schema`.

Run: ``quadcopter_sim --ros-args --params-file config/quad.yaml`` (console scripts) or
``python -m plant_sims.nodes quadcopter --ros-args ...`` (name: satellite | quadcopter | unicycle
or the node name).

Topics (relative names, remappable)
    ``command_topic`` (default ``command``, in): geometry_msgs/WrenchStamped (``command_type:
        wrench``) or geometry_msgs/Vector3Stamped (``vector3``: ``vector`` = torque). Plant input
        ``i`` is the wrench component ``INPUT_AXES[i]`` (satellite/quadcopter ``torque.x/y/z``,
        unicycle ``torque.z`` = angular and ``force.x`` = linear acceleration command).
    ``j_topic`` (default ``J_true``, out): std_msgs/Float64, the clean objective J(x).
    ``~/state`` (out): sensor_msgs/JointState, ``name`` = ``STATE_NAMES``, ``position`` = the
        full state, ``header.stamp`` = simulation time of that state. Exact (float64) values:
        the analysis tools read the state (and J = objective(state)) from here.
    ``odom`` (out): nav_msgs/Odometry. header.frame_id = ``frame_id`` (default ``world``),
        child_frame_id = ``child_frame_id`` (default ``base_link``); the twist is in the child
        (body) frame.
        * satellite: orientation = (Q1, Q2, Q3, Q4) (the state's quaternion is scalar last, like
          ROS' (x, y, z, w)), twist.angular = body rates W, position 0.
        * quadcopter: orientation = quaternion of the 3-2-1 Euler angles
          (q = q_z(psi) q_y(theta) q_x(phi)), twist.angular = body rates (p, q, r), position 0.
        * unicycle: position (x, y, 0), orientation = yaw(heading), twist.linear.x = v,
          twist.angular.z = W.
    ``euler`` (quadcopter, out): geometry_msgs/Vector3Stamped, x = phi (roll), y = theta
        (pitch), z = psi (yaw) [rad] -- note the order is x/y/z = roll/pitch/yaw, the reverse
        of the state's (psi, theta, phi).
    ``wheel_speeds`` (satellite, out): sensor_msgs/JointState, name wheel_x/y/z,
        velocity = wheel speeds W_RW [rad/s].
    ``/clock`` (lockstep only, out): rosgraph_msgs/Clock (absolute name; remap it with
        ``-r /clock:=...``).

    QoS: :mod:`escvs_ros.ros.qos` (reliable, keep_last 10, volatile); /clock reliable
    keep_last 1 volatile (compatible with rclpy's best-effort depth-1 TimeSource reader and with
    a reliable recorder).

Mode ``lockstep`` (default): deterministic, as fast as the loop allows
    The plant owns the time: t_k = k * dt_ns (integer ns, seconds only via ``ns_to_s``),
    starting at 0. The node must *not* use sim time itself (its watchdog runs on the steady
    clock). Step k:

    1. publish Clock(t_k), then J_k = J(x_k) on ``j_topic``, then ``~/state`` (and telemetry);
    2. wait for a command with ``header.stamp == t_k`` (older stamps are ignored and counted,
       newer ones are a protocol error: logged and ignored);
    3. apply it (zero-order hold over the step), RK4-step x by dt (``Plant.step``), k += 1.

    Everything downstream runs on ``use_sim_time:=true`` and steps once per J it receives
    (controller ``trigger: measurement``): Clock(t_k) is published before J_k by the same writer
    thread, so each node's clock reads t_k when J_k arrives and the command comes back stamped
    t_k. This is exactly the step sequence of :func:`escvs_ros.offline.sim.simulate`.

    Watchdog (steady clock, every ``lockstep_resend_s / 2``): if no matching command arrived
    ``lockstep_resend_s`` after the last publication, Clock(t_k), J_k and the state are
    re-published (a lost message cannot deadlock the loop). A duplicate J_k at time t_k gives
    identical outputs downstream (the controller treats a repeated time as a zero-length step,
    the delay line replaces a same-stamp sample, the noise is a function of time), and each
    duplicate produces one more command stamped t_k. **Drain rule**: after n re-sends the plant
    advances only when 1 + n commands stamped t_k have arrived (every duplicate has left the
    chain), so no duplicate of J_k can reach a node whose clock already reads t_{k+1} (the
    /clock readers keep only the latest clock). If fewer arrive (a message was really lost),
    it advances after ``DRAIN_TIMEOUT_S`` of silence and logs a warning.

    Start (step 0): Clock(0)/J_0 are re-sent every ``lockstep_resend_s`` until (a) a command
    stamped 0 arrived, (b) /clock has at least ``start_clock_subscribers`` and ``~/state`` at
    least ``start_state_subscribers`` matched subscriptions and (c) ``start_settle_s`` more
    seconds have passed (late endpoints of already discovered nodes match meanwhile); then it
    waits ``start_settle_s`` of silence (no command stamped 0) and starts stepping. Duplicates at
    t = 0 are harmless: a sim-time node that has not received any /clock yet also reads 0.

    With ``duration_s > 0`` the node stops after ``round(duration_s / dt)`` steps (the last
    state published is x at t = duration_s - dt, like the offline simulator's last sample),
    logs a summary and exits 0.

Mode ``realtime``
    A timer at 1/dt on the node clock (wall time unless ``use_sim_time``); each tick integrates
    the elapsed node-clock time since the previous tick in fixed dt RK4 substeps (the remainder
    is carried over; at most ``MAX_SUBSTEPS`` per tick, the rest is dropped with a warning) and
    publishes J, the state and telemetry stamped with the node clock. The latest command is held;
    if none arrived for ``input_timeout_s`` (or none yet), the input is zero (logged once per
    timeout episode). ``duration_s > 0`` stops after that much simulated time.

Errors
    A :class:`~escvs_ros.errors.PlantError` (e.g. the quadcopter reaching theta = +-90 deg) logs
    one error line and the process exits with :data:`EXIT_PLANT_ERROR` (3). Configuration errors
    exit 2 (``error: ...`` on stderr, see :mod:`escvs_ros.ros.spin`).
"""

from __future__ import annotations

import array
import math
import struct
import sys
import time
from typing import Any, Callable, Sequence

from geometry_msgs.msg import Vector3Stamped, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock as RclpyClock
from rclpy.clock_type import ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray, MultiArrayDimension

from escvs_ros.errors import ConfigError, PlantError
from escvs_ros.schemas.params import ParamSpec, Schema
from escvs_ros.ros.cdr import CDR_LE, F64 as _F64, TIME as _TIME
from escvs_ros.ros.cdr import JointStateCdr as _JointStateCdr
from escvs_ros.ros.node_params import declare_schema
from escvs_ros.ros.qos import J_QOS, TELEMETRY_QOS
from escvs_ros.ros.spin import run_node
from escvs_ros.ros.wrench import AxisReader
from escvs_ros.util.timeconv import ns_to_s, s_to_ns

from plant_sims import PLANTS, Plant, Quadcopter, Satellite, Unicycle

#: Exit code of a plant node stopped by a PlantError (singularity, non-finite state).
EXIT_PLANT_ERROR = 3
#: Lockstep: advance after this much silence when fewer commands than expected came back.
DRAIN_TIMEOUT_S = 1.0
#: Realtime: most substeps integrated in one tick (the rest of a long stall is dropped).
MAX_SUBSTEPS = 1000

#: /clock publisher: reliable keep_last(1000) volatile (matches best-effort and reliable readers;
#: rclpy's best-effort depth-1 TimeSource readers still see only the latest clock, a reliable
#: recorder can recover every clock of the last 1000 steps from the writer's history).
CLOCK_PUB_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST,
                           depth=1000, durability=DurabilityPolicy.VOLATILE)
#: Recorder flow control (lockstep, ``record_window``): the recorder's acknowledgements.
RECORD_ACK_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST,
                            depth=10, durability=DurabilityPolicy.VOLATILE)
#: Lockstep: with ``record_window``, give up waiting for the recorder after this long [s].
RECORD_WAIT_S = 10.0

#: J and ~/state publishers: reliable, keep_last(1000), volatile -- like J_QOS / TELEMETRY_QOS
#: but a deep *writer* history: over Fast DDS shared memory a reader that stalls (a recorder,
#: escvs-run's probe) can only catch up on samples still in the publisher's history, and a
#: lockstep plant publishes several thousand per second. (Compatible with every reader; the
#: readers' own depth still bounds what they queue.)
DEEP_PUB_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST,
                          depth=1000, durability=DurabilityPolicy.VOLATILE)
#: ~/state_batch: reliable, keep_last(100) (100 batches of state_batch steps), volatile.
BATCH_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST,
                       depth=100, durability=DurabilityPolicy.VOLATILE)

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
              "lockstep: hold step 0 until ~/state and ~/state_batch together have this many "
              "matched subscriptions", min=0),
    ParamSpec("start_j_subscribers", "integer", 0,
              "lockstep: hold step 0 until the J output has this many matched subscriptions "
              "(discovery is asymmetric: a reader seen on /clock may not yet be matched on J, and "
              "J samples published before the match are lost to it)", min=0),
    ParamSpec("record_window", "integer", 0,
              "lockstep: never run more than this many steps ahead of the last step the recorder "
              "reports (record_ack_topic) to hold completely; 0 = off. Must stay below the writer "
              "histories of the recorded topics (1000 samples), so nothing can be lost "
              "(docs/LOCKSTEP.md, recording)", min=0, max=900),
    ParamSpec("record_ack_topic", "string", "recorder/acked",
              "lockstep with record_window > 0: rosgraph_msgs/Clock, the sim time of the last step "
              "the recorder holds completely"),
    ParamSpec("start_settle_s", "double", 0.2,
              "lockstep: extra wait at step 0 once everything matched, and the silence required "
              "before the first step [s]", min=0.0, max=60.0),
)


def node_schema(plant_cls: type[Plant]) -> Schema:
    """The parameters of a plant node: the plant's schema plus :data:`NODE_SPECS`."""
    return Schema(node=plant_cls.NODE_NAME, specs=(*plant_cls.SCHEMA.specs, *NODE_SPECS))


def euler321_to_quaternion(psi: float, theta: float, phi: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of q = q_z(psi) q_y(theta) q_x(phi) (3-2-1 yaw-pitch-roll, body -> world)."""
    cy, sy = math.cos(0.5 * psi), math.sin(0.5 * psi)
    cp, sp = math.cos(0.5 * theta), math.sin(0.5 * theta)
    cr, sr = math.cos(0.5 * phi), math.sin(0.5 * phi)
    return (sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
            cr * cp * cy + sr * sp * sy)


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
        if raw[1] != 1:
            raise ValueError("big-endian CDR")
        sec, nsec = _TIME.unpack_from(raw, 4)
        (slen,) = _U32.unpack_from(raw, 12)
        off = 4 + ((12 + slen + 7) & ~7)                   # doubles aligned to 8 in the payload
        v = self._vals.unpack_from(raw, off)
        return sec * 1_000_000_000 + nsec, [v[i] for i in self._idx]

    def check(self) -> bool:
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


def dt_ns_of(dt_s: float) -> int:
    """The step in integer ns (ConfigError unless dt is a whole number of ns)."""
    ns = s_to_ns(dt_s)
    if ns <= 0 or abs(ns - dt_s * 1e9) > 1e-3:
        raise ConfigError(f"dt = {dt_s!r} s is not a whole number of nanoseconds", parameter="dt")
    return ns


class PlantNode(Node):
    """Plant simulator node for one plant class (see the module docstring)."""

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

    # ------------------------------------------------------------------ set-up
    def _setup(self) -> None:
        values = declare_schema(self, node_schema(self.plant_cls))
        self.values = values
        self.plant: Plant = self.plant_cls(values)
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
        # messages are allocated once and mutated
        self._j_msg = Float64()
        self._state_msg = JointState()
        self._state_msg.name = list(self.plant.STATE_NAMES)
        self._j_pub = self.create_publisher(Float64, values["j_topic"], DEEP_PUB_QOS)
        self._state_pub = self.create_publisher(JointState, "~/state", DEEP_PUB_QOS)
        self._setup_telemetry(values["frame_id"], values["child_frame_id"])
        #: In-process consumer of every published state: ``on_state(stamp_ns, x_list)``
        #: (escvs-run --single-process reads the exact states without a DDS round trip).
        self.on_state: Callable[[int, list[float]], None] | None = None
        self._state_cdr = JointStateCdr(self.plant.STATE_NAMES, "", self.plant.x.size)
        self._raw = self._state_cdr.check(self.plant.x.tolist())
        if not self._raw:
            self.get_logger().warning("hand-serialized CDR does not round-trip here; publishing "
                                      "messages (slower)")
        self._setup_batch(values["state_batch"])
        self._refresh_listeners()

        cmd_type = WrenchStamped if values["command_type"] == "wrench" else Vector3Stamped
        self._payload = "wrench" if cmd_type is WrenchStamped else "vector"
        self._cmd_cdr = CommandCdr(values["command_type"], self.plant.INPUT_AXES)
        self._raw_cmd = self._raw and self._cmd_cdr.check()
        self.k = 0
        self.t_ns = 0
        self.counters = {"steps": 0, "resends": 0, "old_commands": 0, "future_commands": 0,
                         "drain_timeouts": 0, "extra_acks": 0}
        if self.mode == "lockstep":
            self._setup_lockstep(values, cmd_type)
        else:
            self._setup_realtime(values, cmd_type)
        self.get_logger().info(
            f"{self.plant_cls.NAME} plant, mode {self.mode}, dt {self.dt_s:g} s"
            + (f", {self.n_steps} steps ({dur:g} s)" if self.n_steps else ", until stopped")
            + f"; {values['command_topic']} ({values['command_type']}) -> {values['j_topic']}")

    def _setup_telemetry(self, frame_id: str, child: str) -> None:
        self._odom_msg = Odometry()
        self._odom_msg.header.frame_id = frame_id
        self._odom_msg.child_frame_id = child
        self._odom_pub = self.create_publisher(Odometry, "odom", TELEMETRY_QOS)
        self._euler_pub = self._wheel_pub = None
        if self.plant_cls is Quadcopter:
            self._euler_msg = Vector3Stamped()
            self._euler_msg.header.frame_id = frame_id
            self._euler_pub = self.create_publisher(Vector3Stamped, "euler", TELEMETRY_QOS)
        elif self.plant_cls is Satellite:
            self._wheel_msg = JointState()
            self._wheel_msg.header.frame_id = child
            self._wheel_msg.name = ["wheel_x", "wheel_y", "wheel_z"]
            self._wheel_pub = self.create_publisher(JointState, "wheel_speeds", TELEMETRY_QOS)

    def _setup_lockstep(self, values: dict[str, Any], cmd_type: type) -> None:
        if self.get_parameter("use_sim_time").value:
            self.get_logger().warning("use_sim_time is ignored in lockstep mode: this node is the "
                                      "clock (its stamps are its own step times)")
        self._clock_msg = Clock()
        self._resend_ns = s_to_ns(values["lockstep_resend_s"])
        self._settle_ns = s_to_ns(values["start_settle_s"])
        self._drain_ns = s_to_ns(max(DRAIN_TIMEOUT_S, 2 * values["lockstep_resend_s"]))
        self._need_clock = values["start_clock_subscribers"]
        self._need_state = values["start_state_subscribers"]
        self._need_j = values["start_j_subscribers"]
        self._started = False                 # step 0 left
        self._gate_ns: int | None = None      # when the start conditions were first met
        self._acks = 0                        # commands stamped t_k received
        self._resends_k = 0                   # re-sends of step k
        self._last_pub_ns = 0
        self._last_ack_ns = 0
        self._wall_start_ns = 0
        self._cpu_start_s = 0.0
        self._wait_logged_ns = 0
        # recorder flow control (record_window): steps acknowledged by the recorder
        self._window = values["record_window"]
        self._rec_acked_k = -1
        self._credit_wait = False
        self._credit_since_ns = 0
        self.counters["record_waits"] = 0
        if self._window:
            self._ack_sub = self.create_subscription(Clock, values["record_ack_topic"], self._on_record_ack,
                                                     RECORD_ACK_QOS)
        if self._raw_cmd:
            self._cmd_sub = self.create_subscription(cmd_type, values["command_topic"],
                                                     self._on_command_lockstep_raw, J_QOS, raw=True)
        else:
            self._cmd_sub = self.create_subscription(cmd_type, values["command_topic"],
                                                     self._on_command_lockstep, J_QOS)
        self._watchdog = self.create_timer(max(values["lockstep_resend_s"] / 2.0, 0.001),
                                           self._on_watchdog, clock=self._wall)
        self._publish_step()

    def _setup_realtime(self, values: dict[str, Any], cmd_type: type) -> None:
        self._timeout_ns = s_to_ns(values["input_timeout_s"])
        self._tau = list(self._tau_zero)
        self._last_cmd_ns: int | None = None     # steady-clock arrival of the latest command
        self._zero_logged = False
        self._acc_ns = 0
        self._ticks = 0
        self._clock = self.get_clock()
        self._last_tick_ns = self._clock.now().nanoseconds
        if self._raw_cmd:
            self._cmd_sub = self.create_subscription(
                cmd_type, values["command_topic"],
                lambda raw: self._command_realtime(self._cmd_cdr.read(raw)[1]), J_QOS, raw=True)
        else:
            self._cmd_sub = self.create_subscription(cmd_type, values["command_topic"],
                                                     self._on_command_realtime, J_QOS)
        self._timer = self.create_timer(self.dt_s, self._on_tick)
        self._publish_outputs(self._last_tick_ns, clock=False)

    def _setup_batch(self, n: int) -> None:
        self._batch_n = n
        self._batch_rows: list[float] = []
        self._batch_count = 0
        self._batch_last_ns = -1
        if not n:
            return
        names = ["sec", "nanosec", "J", *self.plant.STATE_NAMES]
        self._batch_width = len(names)
        self._batch_msg = Float64MultiArray()
        self._batch_msg.layout.dim = [MultiArrayDimension(label="steps", size=0, stride=0),
                                      MultiArrayDimension(label=",".join(names), size=len(names),
                                                          stride=len(names))]
        self._batch_pub = self.create_publisher(Float64MultiArray, "~/state_batch", BATCH_QOS)

    def _flush_batch(self) -> None:
        if not self._batch_count:
            return
        m = self._batch_msg
        m.layout.dim[0].size = self._batch_count
        m.layout.dim[0].stride = self._batch_count * self._batch_width
        m.data = array.array("d", self._batch_rows)
        self._batch_pub.publish(m)
        self._batch_rows = []
        self._batch_count = 0

    # ------------------------------------------------------------------ publishing
    def _refresh_listeners(self) -> None:
        """Cache whether the optional outputs have subscribers (refreshed every watchdog tick,
        i.e. at least every lockstep_resend_s / 2, and every 50 realtime ticks): nobody
        listening, nothing serialized."""
        self._listen_state = self._state_pub.get_subscription_count() > 0
        self._listen_odom = self._odom_pub.get_subscription_count() > 0
        extra = self._euler_pub or self._wheel_pub
        self._listen_extra = extra is not None and extra.get_subscription_count() > 0
        self._listen_telemetry = self._listen_odom or self._listen_extra

    def _publish_outputs(self, stamp_ns: int, *, clock: bool) -> None:
        """Publish Clock (lockstep) first, then J, then the state and the telemetry."""
        sec, nsec = divmod(stamp_ns, 1_000_000_000)
        x = self.plant.x
        j = self.plant.objective(x)
        if self._raw:            # hand-serialized CDR: no Python -> C message conversion
            if clock:
                self._clock_pub.publish(CDR_LE + _TIME.pack(sec, nsec))
            self._j_pub.publish(CDR_LE + _F64.pack(j))
        else:
            if clock:
                c = self._clock_msg.clock
                c.sec, c.nanosec = sec, nsec
                self._clock_pub.publish(self._clock_msg)
            self._j_msg.data = j
            self._j_pub.publish(self._j_msg)
        te = self.telemetry_every
        tel = self._listen_telemetry and te and self.k % te == 0
        batch = self._batch_n and stamp_ns > self._batch_last_ns
        if not (self._listen_state or tel or batch or self.on_state is not None):
            return
        xs = x.tolist()
        if batch:
            self._batch_last_ns = stamp_ns
            self._batch_rows.append(float(sec))
            self._batch_rows.append(float(nsec))
            self._batch_rows.append(j)
            self._batch_rows.extend(xs)
            self._batch_count += 1
            if self._batch_count >= self._batch_n:
                self._flush_batch()
        if self._listen_state:
            if self._raw:
                self._state_pub.publish(self._state_cdr.encode(sec, nsec, xs))
            else:
                st = self._state_msg
                st.header.stamp.sec, st.header.stamp.nanosec = sec, nsec
                st.position = xs
                self._state_pub.publish(st)
        if self.on_state is not None:
            self.on_state(stamp_ns, xs)
        if tel:
            self._publish_telemetry(sec, nsec, xs)

    def _publish_telemetry(self, sec: int, nsec: int, x: list[float]) -> None:
        od = self._odom_msg
        od.header.stamp.sec, od.header.stamp.nanosec = sec, nsec
        pose = od.pose.pose
        tw = od.twist.twist
        cls = self.plant_cls
        if cls is Quadcopter:
            psi, theta, phi, p, q, r = x
            o = pose.orientation
            o.x, o.y, o.z, o.w = euler321_to_quaternion(psi, theta, phi)
            a = tw.angular
            a.x, a.y, a.z = p, q, r
            if self._listen_extra:
                e = self._euler_msg
                e.header.stamp.sec, e.header.stamp.nanosec = sec, nsec
                v = e.vector
                v.x, v.y, v.z = phi, theta, psi
                self._euler_pub.publish(e)
        elif cls is Satellite:
            o = pose.orientation
            o.x, o.y, o.z, o.w = x[0], x[1], x[2], x[3]
            a = tw.angular
            a.x, a.y, a.z = x[4], x[5], x[6]
            if self._listen_extra:
                w = self._wheel_msg
                w.header.stamp.sec, w.header.stamp.nanosec = sec, nsec
                w.velocity = x[7:10]
                self._wheel_pub.publish(w)
        else:                                        # unicycle
            px, py, hd, om, v = x
            pose.position.x, pose.position.y = px, py
            o = pose.orientation
            o.z, o.w = math.sin(0.5 * hd), math.cos(0.5 * hd)
            tw.linear.x = v
            tw.angular.z = om
        if self._listen_odom:
            self._odom_pub.publish(od)

    def _publish_step(self) -> None:
        self._publish_outputs(self.t_ns, clock=True)
        self._last_pub_ns = time.monotonic_ns()

    # ------------------------------------------------------------------ lockstep
    def _gate_open(self) -> bool:
        return (self._clock_pub.get_subscription_count() >= self._need_clock
                and self._state_subscribers() >= self._need_state
                and self._j_pub.get_subscription_count() >= self._need_j)

    def _state_subscribers(self) -> int:
        n = self._state_pub.get_subscription_count()
        return n + (self._batch_pub.get_subscription_count() if self._batch_n else 0)

    def _on_command_lockstep_raw(self, raw: bytes) -> None:
        ns, tau = self._cmd_cdr.read(raw)
        self._command_lockstep(ns, tau)

    def _on_command_lockstep(self, msg) -> None:
        st = msg.header.stamp
        self._command_lockstep(st.sec * 1_000_000_000 + st.nanosec, None, msg)

    def _command_lockstep(self, ns: int, tau: list[float] | None, msg=None) -> None:
        if ns != self.t_ns:
            if ns < self.t_ns:
                self.counters["old_commands"] += 1
            else:
                self.counters["future_commands"] += 1
                self.get_logger().error(
                    f"lockstep: command stamped {ns} ns is ahead of the plant time {self.t_ns} ns "
                    "(another clock on this /clock topic, or a controller not on sim time?); ignored",
                    throttle_duration_sec=5.0)
            return
        self._acks += 1
        now = time.monotonic_ns()
        self._last_ack_ns = now
        if self._acks == 1:
            self._tau = tau if tau is not None else self._reader.read(getattr(msg, self._payload))
        else:
            self.counters["extra_acks"] += 1
        if not self._started:
            return                                   # step 0 is left by the watchdog
        if self._acks >= 1 + self._resends_k:
            self._advance()

    def _advance(self) -> None:
        """Apply the held command of step k, integrate one dt and publish step k + 1."""
        try:
            self.plant.step(self._tau, self.dt_s)
        except PlantError as exc:
            self._fail(exc)
            return
        self.k += 1
        self.t_ns = self.k * self.dt_ns
        self.counters["steps"] = self.k
        self._acks = 0
        self._resends_k = 0
        if self.n_steps and self.k >= self.n_steps:
            self._finish()
            return
        if self._window and self.k - self._rec_acked_k > self._window:
            self._credit_wait = True              # the recorder is behind: step k waits for it
            self._credit_since_ns = time.monotonic_ns()
            self.counters["record_waits"] += 1
            return
        self._publish_step()

    # ---- recorder flow control (record_window); see docs/LOCKSTEP.md, recording
    def _on_record_ack(self, msg: Clock) -> None:
        c = msg.clock
        k = (c.sec * 1_000_000_000 + c.nanosec) // self.dt_ns
        if k > self._rec_acked_k:
            self._rec_acked_k = k
        if self._credit_wait and self.k - self._rec_acked_k <= self._window and not self.finished:
            self._credit_wait = False
            self._publish_step()

    def _credit_watch(self, now: int) -> None:
        if now - self._credit_since_ns >= s_to_ns(RECORD_WAIT_S):
            self.get_logger().error(
                f"lockstep: step {self.k}: the recorder acknowledged nothing after step {self._rec_acked_k} "
                f"for {RECORD_WAIT_S:g} s; continuing WITHOUT recorder flow control (the bag may "
                "lose samples)")
            self._window = 0
            self._credit_wait = False
            self._publish_step()

    def _on_watchdog(self) -> None:
        if self.finished:
            return
        self._refresh_listeners()
        now = time.monotonic_ns()
        if not self._started:
            self._watch_start(now)
            return
        if self._credit_wait:
            self._credit_watch(now)
            return
        if self._acks == 0:
            if now - self._last_pub_ns >= self._resend_ns:
                self._resends_k += 1
                self.counters["resends"] += 1
                self._publish_step()
        elif now - self._last_ack_ns >= self._drain_ns:
            self.counters["drain_timeouts"] += 1
            self.get_logger().warning(
                f"lockstep: step {self.k}: {self._acks} of {1 + self._resends_k} commands came back "
                f"after {self._resends_k} re-send(s); advancing (a message was lost: determinism "
                "of this step is not guaranteed)")
            self._advance()

    def _watch_start(self, now: int) -> None:
        if self._gate_ns is None:
            if self._acks > 0 and self._gate_open():
                self._gate_ns = now
            elif now - self._wait_logged_ns >= 5_000_000_000:
                if self._wait_logged_ns:
                    self.get_logger().info(
                        f"lockstep: waiting at t = 0 (command stamped 0: {'yes' if self._acks else 'no'}, "
                        f"/clock subscribers {self._clock_pub.get_subscription_count()}/{self._need_clock}, "
                        f"~/state(+_batch) subscribers {self._state_subscribers()}/{self._need_state})")
                self._wait_logged_ns = now
        if self._gate_ns is None or now - self._gate_ns < self._settle_ns:
            if now - self._last_pub_ns >= self._resend_ns:
                self._publish_step()                  # harmless duplicates at t = 0
            return
        if now - max(self._last_ack_ns, self._last_pub_ns) >= self._settle_ns:
            self._started = True
            self._wall_start_ns = now
            self._cpu_start_s = time.process_time()
            self.get_logger().info("lockstep: started")
            self._advance()

    def _finish(self) -> None:
        self.finished = True
        wall = (time.monotonic_ns() - self._wall_start_ns) / 1e9
        cpu_us = (time.process_time() - self._cpu_start_s) / max(1, self.k) * 1e6
        sim = self.k * self.dt_s
        c = self.counters
        self.get_logger().info(
            f"lockstep: done, {self.k} steps = {sim:g} s of simulated time in {wall:.3f} s wall "
            f"({sim / wall if wall > 0 else math.inf:.2f}x real time); re-sends {c['resends']}, "
            f"old commands ignored {c['old_commands']}, drain timeouts {c['drain_timeouts']}"
            + (f", waits for the recorder {c['record_waits']}" if self._window else "")
            + f"; process CPU {cpu_us:.0f} us per step")
        self._stop(0)

    def _fail(self, exc: PlantError) -> None:
        self.finished = True
        self.error_message = str(exc)
        self.get_logger().error(f"plant error: {exc}")
        self._stop(EXIT_PLANT_ERROR)

    def _stop(self, code: int) -> None:
        """End the process's spin loop (run_node returns once the context is down)."""
        self.exit_code = code
        for t in (getattr(self, "_watchdog", None), getattr(self, "_timer", None)):
            if t is not None:
                t.cancel()
        self._flush_batch()
        # let reliable samples already written reach their readers before the context goes
        for pub in (getattr(self, "_clock_pub", None), self._j_pub, self._state_pub,
                    getattr(self, "_batch_pub", None)):
            if pub is None:
                continue
            try:
                pub.wait_for_all_acked(_duration(0.5))
            except Exception:  # noqa: BLE001 - best effort
                pass
        if self.shutdown_on_finish:
            self.context.try_shutdown()

    def on_shutdown(self) -> None:
        """Called by run_node on SIGINT/SIGTERM while the context is valid: flush the batch."""
        if self._batch_n:
            self._flush_batch()
            try:
                self._batch_pub.wait_for_all_acked(_duration(0.5))
            except Exception:  # noqa: BLE001
                pass

    # ------------------------------------------------------------------ realtime
    def _on_command_realtime(self, msg) -> None:
        self._command_realtime(self._reader.read(getattr(msg, self._payload)))

    def _command_realtime(self, tau: list[float]) -> None:
        self._tau = tau
        self._last_cmd_ns = time.monotonic_ns()
        if self._zero_logged:
            self._zero_logged = False
            self.get_logger().info("commands received again: applying them")

    def _on_tick(self) -> None:
        self._ticks += 1
        if self._ticks % 50 == 0:
            self._refresh_listeners()
        now = self._clock.now().nanoseconds
        self._acc_ns += max(0, now - self._last_tick_ns)
        self._last_tick_ns = now
        n, self._acc_ns = divmod(self._acc_ns, self.dt_ns)
        if n > MAX_SUBSTEPS:
            self.get_logger().warning(f"realtime: {n} steps behind; dropping {n - MAX_SUBSTEPS} "
                                      "(the node was stalled)", throttle_duration_sec=5.0)
            n = MAX_SUBSTEPS
        wall = time.monotonic_ns()
        if self._last_cmd_ns is None or wall - self._last_cmd_ns > self._timeout_ns:
            tau = self._tau_zero
            if not self._zero_logged:
                self._zero_logged = True
                what = ("no command received yet" if self._last_cmd_ns is None else
                        f"no command for {self.values['input_timeout_s']:g} s")
                self.get_logger().warning(f"{what}: applying zero input")
        else:
            tau = self._tau
        try:
            for _ in range(n):
                self.plant.step(tau, self.dt_s)
                self.k += 1
                if self.n_steps and self.k >= self.n_steps:
                    break
        except PlantError as exc:
            self._fail(exc)
            return
        self.counters["steps"] = self.k
        self.t_ns = self.k * self.dt_ns
        self._publish_outputs(now, clock=False)
        if self.n_steps and self.k >= self.n_steps:
            self.finished = True
            self.get_logger().info(f"realtime: done after {self.k} steps")
            self._stop(0)

    @property
    def applying_zero_input(self) -> bool:
        """Realtime mode: True while the input is zero because of the timeout."""
        return bool(getattr(self, "_zero_logged", False))


def _duration(seconds: float):
    from rclpy.duration import Duration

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

    code = run_node(factory, argv=argv)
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


if __name__ == "__main__":
    sys.exit(main())
