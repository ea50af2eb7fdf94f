# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""ESC-VS controller node ``escvs_controller``.

Parameters: :data:`escvs_ros.schemas.controller.CONTROLLER_SCHEMA` (declared with descriptors
by :func:`escvs_ros.ros.node_params.declare_schema`). All numerics are in
:class:`escvs_ros.core.law.EscVsLaw` and every output decision (stale input, safe output,
enable, resume) in :class:`escvs_ros.core.safety.GuardedLaw`; this node only moves data between
DDS and those classes.

Topics and services (relative names, remappable)
    ``j_topic`` (default ``J``, std_msgs/Float64, in)
        The objective. Each message is classified by :class:`escvs_ros.core.safety.InputGuard`
        (good / non-finite / out of order) at its node-clock arrival time. Reliable, keep_last
        1000 with the measurement trigger (every J is a step); with the timer trigger best effort,
        keep_last ``j_queue_depth`` (default 10, :func:`escvs_ros.ros.qos.sensor_volatile`): after a
        stall or a starved spell the controller takes only the newest queued J, and a lost sample
        does not hold back the newer ones until it is repaired (each old J would be stepped as if
        fresh: a measurement delay).
    ``command_topic`` (default ``command``, out)
        geometry_msgs/WrenchStamped (``command_type: wrench``) or geometry_msgs/Vector3Stamped
        (``command_type: vector3``, torque axes only). ``header.stamp`` = node-clock time of the
        step (the exact integer-ns time the law was evaluated at), ``header.frame_id`` =
        ``frame_id``. Entry ``i`` of the command goes to component ``axes[i]``; entries with
        axis ``none`` and unmapped components are 0.
        ``command_type: float64_multi_array``: std_msgs/Float64MultiArray, the shape of a
        ros2_control ``forward_command_controller`` command (``/<controller>/commands``):
        ``data`` = the entries whose axis is not ``none``, in entry order, one per name of
        ``joints`` (same order as that controller's ``joints``); empty layout; no stamp or
        frame (so it cannot drive a lockstep plant, which matches commands by stamp).
    ``~/state`` (sensor_msgs/JointState, out)
        One message per output, same stamp as the command. ``velocity`` and ``effort`` are
        empty; ``name[i]`` labels ``position[i]`` (:func:`state_names`), one entry per name of
        :data:`STATE_FIELDS` (what each holds, also in the docs' generated reference), in order.

        ``<label>`` is the entry's axis name (``torque.x`` ...), or its index (``2``) for an
        entry whose axis is ``none``. The names are fixed for the life of the node; fields are
        only ever appended. The ``n_*`` counters count control *steps* (outputs at a new
        node-clock time) since the node started, so lockstep duplicates are identical.
        Published only while it has a matched subscription (checked at every output: a
        subscriber gets every output from its match on); nobody listening, nothing built.
    ``~/state_batch`` (std_msgs/Float64MultiArray, out, only with ``state_batch`` = N > 0)
        The same values for every control step exactly once (a lockstep duplicate at the same
        time is not repeated), N rows per message, row = ``[sec, nanosec, <~/state fields>]``;
        ``layout.dim[1].label`` = the comma-separated column names (``sec,nanosec,J_used,...``),
        ``layout.dim[0].size`` = the number of rows. A partly filled batch is published once its
        oldest row is 0.1 s old (steady clock) and before the final zero command. escvs-run's
        probe reads this topic in lockstep (one DDS sample per N steps instead of one per step).

    The command, ``~/state`` and the J input travel as hand-made CDR (:mod:`escvs_ros.ros.cdr`,
    ``publish(bytes)`` and a raw subscription), checked against rclpy's serializer at start-up
    (else the message objects are used).
    ``/diagnostics`` (diagnostic_msgs/DiagnosticArray, out, absolute name)
        One status every ``diagnostics_period_s`` (steady clock), name
        ``<fully qualified node name>: control loop``: achieved rate, period jitter, J age and
        rate, J counts (non-finite, out of order, superseded), saturation, enabled, stale;
        level OK/WARN/ERROR with the ``diag_*`` thresholds (:mod:`escvs_ros.core.health`).
    ``~/enable`` (std_srvs/SetBool)
        false: zero command published at once (measurement trigger: once a first J was
        received) and at every step, the law is not stepped;
        true: resumes (J hold restarted, no integration over the disabled time).
        ``start_enabled`` sets the initial state.
    ``~/reset`` (std_srvs/Trigger)
        uhat, h and the dither phase back to uhat0, h0 and 0 (EscVsLaw.reset); the next step
        with a J restarts the law's time.

Triggers
    ``timer``: a timer at ``rate_hz`` on the node clock (wall or sim time) runs one step at the
    node-clock time with the latest J; the law integrates over the measured dt (rcl timers
    skip missed periods). Before the first J the law is not stepped (its time origin is the
    first step with a J) and a *zero command* is published each tick with state flag 16, so
    downstream sees the controller alive and the plant holds zero input.
    ``measurement``: each J message runs one step at the node-clock time of its arrival and
    publishes one command (deterministic lockstep). In sim time the plant must publish
    ``/clock`` = t *before* the J of time t; the command is then stamped t. A repeated J at
    the same t (plant re-publishing after a timeout) re-runs the step without integrating
    (dt = 0) and re-publishes the same command. ``rate_hz`` should still be the plant's step
    rate: it sets the hold-compensation horizon. A watchdog timer (node clock, period
    ``max(1/rate_hz, j_timeout_s/10)``) publishes the safe output while no J at all has
    arrived for ``j_timeout_s``, once a first good J has been received (before it nothing is
    published: in lockstep a command stamped 0 that does not answer J_0 would be taken for step
    0's command). While J keeps arriving but is bad (NaN/inf), every J already gets its own
    (safe) output and the watchdog adds none: in lockstep an extra output stamped t_k, sent when
    the clock reached t_k but before J_k arrived, would let the plant advance before J_k had
    gone through the chain (a run whose J became infinite left the offline sequence that way).

Input timeout (``j_timeout_s``, ``timeout_action``; details in :mod:`escvs_ros.core.safety`)
    After ``j_timeout_s`` of node-clock time without a good J the output is the safe output
    (zero command by default), flag 32 and ``stale`` = 1 in ``~/state``, one warning in the
    log; the next good J resumes (one info line) without integrating over the gap. In sim
    time the timeout runs on the sim clock: a stopped /clock stops it too (the diagnostics,
    on the steady clock, report ``j_age_wall_s`` and "node clock not advancing").

Run-time parameters
    ``k, e, C, A, uhat_limit, command_limit, rate_hz, hold_compensation, h0, uhat0,
    kp, lpf_cutoff, leak, demod_phase, bias, delay_comp_s, delay_comp_hessian, gain_ref, gain_power,
    gain_tau_s, bounded_rate, j_timeout_s, max_step_s, resume_policy, resume_decay_s, resume_rephase,
    resume_phase, timeout_action, diagnostics_period_s, diag_*``
    may be changed while running:
    a request is validated as a whole with the full controller config and applied between
    two steps (single-threaded executor); ``rate_hz`` re-creates the timer and updates the
    hold horizon; ``h0``/``uhat0`` apply at the next reset; switching ``kp`` on restarts the
    proportional path's low-pass from zero; switching the delay predictor on seeds its
    window integral at its steady state; switching the gain schedule's mean on seeds it with the
    latest J. Structural parameters (``axes``, ``lpf_stages``, ``bounded_ref``,
    topics, ``trigger``, ``command_type``, ``omega``, ``channels``, ``channel_ratios``,
    ``input_scale``, ``frame_id``, ``start_enabled``, ``j_queue_depth``) are refused with a reason.

Shutdown
    One zero command (stamped now), waiting up to 0.5 s for it to be acknowledged, exactly
    once, on whichever comes first: :meth:`ControllerNode.on_shutdown` (called by
    ``run_node`` on SIGINT/SIGTERM before the context goes down), or a shutdown of the
    node's context by anyone else (``rclpy.shutdown()``, ``context.try_shutdown()``, via
    :mod:`escvs_ros.ros.pre_shutdown`). No output is published after it.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Sequence

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Vector3Stamped, WrenchStamped
from rclpy.clock import Clock as RclpyClock
from rclpy.clock_type import ClockType
from rclpy.duration import Duration
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray
from std_srvs.srv import SetBool, Trigger

from escvs_ros.core.health import LEVEL_NAMES, HealthMonitor, evaluate
from escvs_ros.core.law import warm_up
from escvs_ros.core.safety import (
    EV_CLOCK_RESET,
    EV_FIRST,
    EV_GAP,
    EV_J_GAP,
    EV_RESUMED,
    EV_STALE,
    NONFINITE,
    OUT_OF_ORDER,
    GuardedLaw,
)
from escvs_ros.ros.cdr import JointStateCdr, StampedCommandCdr, float64_check, read_float64
from escvs_ros.ros.clock import SimTimeOrderGate, late_duplicate_reporter, ns_reader, set_stamp
from escvs_ros.ros.node_params import ParamUpdate, add_validated_param_callback, declare_schema
from escvs_ros.ros.pre_shutdown import add_pre_shutdown_callback, remove_pre_shutdown_callback
from escvs_ros.ros.qos import COMMAND_PUB_QOS, J_QOS, STATE_QOS, TELEMETRY_QOS, sensor_volatile
from escvs_ros.ros.spin import run_node
from escvs_ros.ros.state_batch import StateBatch, state_readers
from escvs_ros.ros.wrench import ArrayWriter, AxisWriter
from escvs_ros.schemas.controller import CONTROLLER_SCHEMA, NODE_NAME, ControllerConfig

#: What each ``~/state`` entry holds, in publication order (``<label>``: the entry's axis name,
#: ``torque.x`` ..., or its index for an axis ``none``); :func:`state_names` gives the names.
STATE_FIELDS: tuple[tuple[str, str], ...] = (
    ('J_used',
     'J sample the law used (a non-finite J is replaced by the last good one)'),
    ('J_filtered',
     'high-pass filtered J, ``J_used - e*h`` (= J_used when e = 0)'),
    ('uhat',
     "control estimate uhat (channel 0's with several ``channels``)"),
    ('h',
     'high-pass filter state h'),
    ('phase',
     'dither phase omega*(t - t0) of this step, wrapped to [0, 2 pi) [rad]'),
    ('flags',
     'bit flags of the output (float): 1 non-finite J rejected, 2 uhat clamped, 4 command saturated, '
     '8 time went backwards, 16 not started (no J yet), 32 stale J (safe output), 64 disabled, '
     '128 J gap (resume_phase last_j: no new J for max_step_s; the dither winds down, then zero)'),
    ('u.<label>',
     'generalized input u_i (EscVsLaw.u; the safe output while stale)'),
    ('cmd.<label>',
     'physical command clip(B_i*u_i, +-command_limit_i), one per entry'),
    ('stale',
     '1.0 while no good J arrived for ``j_timeout_s`` (safe output), else 0.0'),
    ('j_age_s',
     'node-clock time since the last good J [s] (since start if none)'),
    ('enabled',
     '1.0 enabled, 0.0 disabled (``~/enable``)'),
    ('n_nonfinite_j',
     'steps so far at which the latest J was non-finite (held by the law, or the safe output once J is stale)'),
    ('n_uhat_clamped',
     'steps so far with uhat clamped to uhat_limit'),
    ('n_saturated',
     'steps so far with a saturated command'),
    ('n_time_backwards',
     "steps so far at a node-clock time before the law's last step"),
    ('n_stale',
     'steps so far with the safe output because J was stale'),
    ('uhat.<g>',
     'only with several ``channels``: estimate of channel g = 1..m-1'),
)
#: Fixed leading entries of ``~/state``.
STATE_HEAD = ("J_used", "J_filtered", "uhat", "h", "phase", "flags")
#: Entries of ``~/state`` after the per-axis ones (appended; never reordered).
STATE_TAIL = ("stale", "j_age_s", "enabled", "n_nonfinite_j", "n_uhat_clamped", "n_saturated",
              "n_time_backwards", "n_stale")
#: HealthMonitor step counters behind the ``n_*`` entries of STATE_TAIL (same order).
_TAIL_COUNTERS = ("nonfinite_j", "uhat_clamped", "saturated", "time_backwards", "stale")

#: Start gate (``start_command_subscribers``, ``start_state_subscribers``): check period [s, steady].
START_GATE_PERIOD_S = 0.02
#: Per-J warnings (non-finite / out-of-order J) are logged at most once per this long [ns].
LOG_THROTTLE_NS = 5_000_000_000

_LEVEL_BYTES = {0: DiagnosticStatus.OK, 1: DiagnosticStatus.WARN, 2: DiagnosticStatus.ERROR}
#: ~/state_batch: a partly filled batch is published once its oldest row is this old [s, steady].
BATCH_MAX_AGE_S = 0.1
#: ... or once no output came for this long [s, steady] (lockstep: the plant waits for the recorder).
BATCH_IDLE_S = 0.01


def state_names(axes: Sequence[str], n_channels: int = 1) -> list[str]:
    """``name[]`` of the ``~/state`` JointState for a controller with these axes and channels."""
    labels = [a if a != "none" else str(i) for i, a in enumerate(axes)]
    return [*STATE_HEAD, *(f"u.{lb}" for lb in labels), *(f"cmd.{lb}" for lb in labels), *STATE_TAIL,
            *(f"uhat.{g}" for g in range(1, n_channels))]


def _fmt(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return f"{v:.6g}"
    return str(v)


class ControllerNode(Node):
    """The ESC-VS controller (see the module docstring)."""

    def __init__(self, node_name: str = NODE_NAME, **kwargs) -> None:
        super().__init__(node_name, **kwargs)
        try:
            self._setup()
        except BaseException:
            self.destroy_node()
            raise

    def _setup(self) -> None:
        values = declare_schema(self, CONTROLLER_SCHEMA)
        self._build(values)
        self._need_cmd = int(self.config.values.get("start_command_subscribers", 0))
        self._need_state = int(self.config.values.get("start_state_subscribers", 0))
        if self._outputs_read():
            self._start()
        else:
            # start gate: J is subscribed (and the plant, waiting for its J readers, starts) only
            # once the outputs have their readers, so a recorder holds every output from the first
            self.get_logger().info(
                f"start gate: waiting for {self._need_cmd} command and {self._need_state} ~/state "
                "subscriber(s) before subscribing J")
            self._start_gate = self.create_timer(START_GATE_PERIOD_S, self._check_start_gate,
                                                 clock=self._wall)

    def _outputs_read(self) -> bool:
        """The start gate (``start_command_subscribers``, ``start_state_subscribers``) is open."""
        return (self._cmd_pub.get_subscription_count() >= self._need_cmd
                and state_readers(self._state_pub, self._batch) >= self._need_state)

    def _check_start_gate(self) -> None:
        if self._start_gate is None or self._finished or not self._outputs_read():
            return
        self.destroy_timer(self._start_gate)
        self._start_gate = None
        self.get_logger().info("start gate open: the outputs have their readers; subscribing J")
        self._make_core()                 # the law's time origin: now, not the node's start
        self._start()

    def _build(self, values: dict) -> None:
        """Validate ``values`` and create everything but the J input and the timers (the
        lifecycle variant's ``configure``; :meth:`_start` is its ``activate``)."""
        cfg = ControllerConfig.from_values(values)
        self.config = cfg
        self._clock = self.get_clock()
        self._now_ns = ns_reader(self._clock)       # == self._clock.now().nanoseconds, cheaper
        self._wall = RclpyClock(clock_type=ClockType.STEADY_TIME)
        self._make_core()
        # load the compiled law kernel now (numba cache: ~0.1-1 s), not at the first J
        warm_up(cfg.law)
        self._log_last: dict[str, int] = {}
        self._finished = False
        self._timer = None
        self._start_gate = None           # the plain node's start gate timer (_setup), if shut
        self._watchdog = None
        self._diag_timer = None
        self._j_sub = None

        #: the command message has a header (stamp, frame_id): not so for float64_multi_array
        self._stamped = cfg.command_type != "float64_multi_array"
        if cfg.command_type == "vector3":
            self._cmd_msg = Vector3Stamped()
            self._cmd_payload = self._cmd_msg.vector
        elif cfg.command_type == "float64_multi_array":
            self._cmd_msg = Float64MultiArray()
            self._cmd_payload = self._cmd_msg
        else:
            self._cmd_msg = WrenchStamped()
            self._cmd_payload = self._cmd_msg.wrench
        if self._stamped:
            self._cmd_msg.header.frame_id = cfg.frame_id
            self._writer = AxisWriter(cfg.axes, cfg.command_type)
        else:
            self._writer = ArrayWriter(cfg.axes)
        self._cmd_pub = self.create_publisher(type(self._cmd_msg), cfg.command_topic, COMMAND_PUB_QOS)

        self._state_msg = JointState()
        self._state_msg.name = state_names(cfg.axes, cfg.law.n_channels)
        self._state_msg.header.frame_id = cfg.frame_id
        self._state_pub = self.create_publisher(JointState, "~/state", STATE_QOS)
        #: In-process consumer of every output's ``~/state`` values: ``on_state(stamp_ns, values)``
        #: (escvs-run --single-process reads them without a DDS round trip).
        self.on_state: Callable[[int, list[float]], None] | None = None
        # hand-serialized CDR for the per-step messages (publish(bytes), raw J subscription),
        # used only if it round-trips through rclpy's (de)serializer here
        # (the Float64MultiArray command has no hand-made encoder: it is published as a message)
        cmd_cdr = (StampedCommandCdr(cfg.command_type, cfg.axes, cfg.frame_id) if self._stamped
                   else None)
        self._state_cdr = JointStateCdr(self._state_msg.name, cfg.frame_id, len(self._state_msg.name))
        self._raw = ((cmd_cdr is None or cmd_cdr.check()) and self._state_cdr.check()
                     and float64_check())
        #: the command's encoder, or None: publish the message
        self._cmd_cdr = cmd_cdr if self._raw else None
        if not self._raw:
            self.get_logger().warning("hand-serialized CDR does not round-trip here; publishing "
                                      "messages (slower)")
        self._setup_batch(int(self.config.values.get("state_batch", 0)))
        self._diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", TELEMETRY_QOS)
        self._diag_name = f"{self.get_fully_qualified_name()}: control loop"

        self._enable_srv = self.create_service(SetBool, "~/enable", self._on_enable)
        self._reset_srv = self.create_service(Trigger, "~/reset", self._on_reset)
        self._params = add_validated_param_callback(
            self, CONTROLLER_SCHEMA, self._apply_params, ControllerConfig.from_values, values=values)
        add_pre_shutdown_callback(self.context, self._final_zero)

    def _make_core(self) -> None:
        """A fresh guarded law and health monitor, their time origin now."""
        cfg = self.config
        now = self._clock.now().nanoseconds
        self.core = GuardedLaw(cfg.law, j_timeout_s=cfg.j_timeout_s, timeout_action=cfg.timeout_action,
                               enabled=cfg.start_enabled, now_ns=now, gap=cfg.gap)
        self.law = self.core.law
        self.health = HealthMonitor(cfg.rate_hz, now, time.monotonic_ns())
        self._had_j = False

    def _start(self) -> None:
        """Subscribe J and start the step and diagnostics timers: the node commands from now on."""
        cfg = self.config
        # timer trigger: only the newest j_queue_depth J are kept, so a stalled or starved
        # controller never steps through a backlog of old J as if it were fresh
        qos = J_QOS if cfg.trigger == "measurement" else sensor_volatile(cfg.j_queue_depth)
        if self._raw:
            cb = self._on_j_step_raw if cfg.trigger == "measurement" else self._on_j_store_raw
            self._j_sub = self.create_subscription(Float64, cfg.j_topic, cb, qos, raw=True)
        elif cfg.trigger == "measurement":
            self._j_sub = self.create_subscription(Float64, cfg.j_topic, self._on_j_step, qos)
        else:
            self._j_sub = self.create_subscription(Float64, cfg.j_topic, self._on_j_store, qos)
        # lockstep (sim time, one step per J): each J is handled at the clock time it belongs to
        self._order = SimTimeOrderGate(
            self._clock, self._receive_and_step,
            enabled=cfg.trigger == "measurement" and bool(self.get_parameter("use_sim_time").value),
            on_late_duplicate=late_duplicate_reporter(self.get_logger()))
        self._make_step_timer()
        self._make_diag_timer()
        self.get_logger().info(
            f"ESC-VS controller: {cfg.n} axes {list(cfg.axes)}, trigger={cfg.trigger}"
            + (f" at {cfg.rate_hz:g} Hz" if cfg.trigger == "timer" else "")
            + f", {cfg.j_topic} -> {cfg.command_topic} ({cfg.command_type}), j_timeout_s="
            f"{cfg.j_timeout_s:g} ({cfg.timeout_action}), {'enabled' if cfg.start_enabled else 'DISABLED'}")

    # ------------------------------------------------------------------ state batch
    def _setup_batch(self, n: int) -> None:
        # the age/idle timer only where rows can pause mid-batch: a measurement-triggered
        # controller steps on J (a lockstep plant waits for the recorder); the timer trigger adds a
        # row every tick, so its batches fill on their own (and are flushed at the end)
        clock = self._wall if self.config.trigger == "measurement" else None
        self._batch = StateBatch(self, n, self._state_msg.name, max_age_s=BATCH_MAX_AGE_S,
                                 idle_s=BATCH_IDLE_S, timer_clock=clock) if n else None

    # ------------------------------------------------------------------ timers
    def _make_step_timer(self) -> None:
        cfg = self.config
        for t in (self._timer, self._watchdog):
            if t is not None:
                self.destroy_timer(t)
        self._timer = self._watchdog = None
        if cfg.trigger == "timer":
            self._timer = self.create_timer(1.0 / cfg.rate_hz, self._on_timer)
        else:
            period = max(1.0 / cfg.rate_hz, cfg.j_timeout_s / 10.0)
            self._watchdog = self.create_timer(period, self._on_watchdog)

    def _make_diag_timer(self) -> None:
        if self._diag_timer is not None:
            self.destroy_timer(self._diag_timer)
        self._diag_timer = self.create_timer(self.config.diagnostics_period_s, self._on_diag,
                                             clock=self._wall)

    # ------------------------------------------------------------------ callbacks
    def _receive(self, value: float, t_ns: int) -> None:
        verdict = self.core.on_j(value, t_ns)
        self.health.on_j(verdict, time.monotonic_ns())
        if verdict == NONFINITE:
            if self._log_due(verdict):
                self.get_logger().warning(
                    f"non-finite J ({value!r}) rejected: the law holds the last good J "
                    f"({self.core.guard.nonfinite} so far)")
        elif verdict == OUT_OF_ORDER:
            if self._log_due(verdict):
                self.get_logger().warning(
                    "J arrived at a node-clock time before the latest one seen (clock went backwards): "
                    f"out of order, the law ignores steps before its last one "
                    f"({self.core.guard.out_of_order} so far)")
        else:
            self._had_j = True
        self._log_events()

    def _log_due(self, key: str) -> bool:
        """Throttle of the per-J warnings (one per LOG_THROTTLE_S, steady clock). rclpy's own
        ``throttle_duration_sec`` inspects the caller's frame and file on *every* call
        (~0.3 ms here): at 1 kHz of bad J that alone starved the control timer."""
        now = time.monotonic_ns()
        last = self._log_last.get(key)
        if last is not None and now - last < LOG_THROTTLE_NS:
            return False
        self._log_last[key] = now
        return True

    def _on_j_store(self, msg: Float64) -> None:
        self._receive(msg.data, self._now_ns())

    def _on_j_step(self, msg: Float64) -> None:
        t_ns = self._now_ns()
        if self._order.offer(msg.data, t_ns):
            self._receive_and_step(msg.data, t_ns)

    def _on_j_store_raw(self, raw: bytes) -> None:
        self._receive(read_float64(raw), self._now_ns())

    def _on_j_step_raw(self, raw: bytes) -> None:
        t_ns = self._now_ns()
        value = read_float64(raw)
        if self._order.offer(value, t_ns):
            self._receive_and_step(value, t_ns)

    def _receive_and_step(self, value: float, t_ns: int) -> None:
        """Measurement trigger: one output per J, at the J's node-clock time."""
        self._receive(value, t_ns)
        self._step(t_ns)

    def _on_timer(self) -> None:
        self._step(self._now_ns())

    def _on_watchdog(self) -> None:
        t_ns = self._now_ns()
        self.core.poll(t_ns)
        self._log_events()
        if self._had_j and self.core.guard.silent(t_ns):
            self._step(t_ns)              # no J arrives at all (a bad J gets its own safe output)

    def _log_events(self) -> None:
        if not self.core.events:          # the common case: nothing to log, no list built
            return
        for ev in self.core.pop_events():
            log = self.get_logger()
            timeout = self.core.guard.timeout_ns / 1e9
            if ev.kind == EV_STALE:
                why = "no J received" if ev.never else "no good J"
                if self.config.trigger == "measurement" and not self._had_j:
                    what = "nothing is published until the first J (measurement trigger)"
                else:
                    out = ("zero command" if self.core.timeout_action == "zero" or not self.law.started
                           else "held estimate C*uhat (no dither)")
                    what = f"publishing the safe output ({out}) until a good J arrives"
                log.warning(f"J stale: {why} for {ev.age_s:.3f} s (j_timeout_s = {timeout:g} s): {what}")
            elif ev.kind == EV_RESUMED:
                log.info(f"J back after {ev.age_s:.3f} s without a good J: resuming (J hold restarted "
                         "at the new sample, no integration over the gap)")
            elif ev.kind == EV_FIRST:
                log.info(f"first J received after {ev.age_s:.3f} s")
            elif ev.kind == EV_GAP:
                g = self.core.gap
                # measurement trigger: an output per J, so a gap between outputs is one without J
                what = "J gap (no J, so no output)" if self.config.trigger == "measurement" else "controller clock gap"
                log.warning(f"{what}: {ev.age_s:.3f} s between two outputs (> max_step_s = "
                            f"{g.max_step_s:g} s): not integrated; resume policy '{g.resume_policy}'"
                            + ((", dither re-phased" + (" to the last J" if g.resume_phase == "last_j" else ""))
                               if g.resume_rephase else ""))
            elif ev.kind == EV_J_GAP:
                log.warning(f"J gap: no new J for {ev.age_s:.3f} s (> max_step_s = {self.core.gap.max_step_s:g} s): "
                            "the dither winds down to whole periods since the last J, then zero command, "
                            "until a new J resumes the law at that J's phase (resume_phase 'last_j')")
            elif ev.kind == EV_CLOCK_RESET:
                log.warning(f"node clock jumped back by {ev.age_s:.3f} s (> j_timeout_s = {timeout:g} s): "
                            "clock reset, the law restarts from its initial state at the next J")

    # ------------------------------------------------------------------ stepping
    def _step(self, t_ns: int) -> None:
        if self._finished:
            return
        flags = self.core.step(t_ns)
        self._log_events()
        self._publish(t_ns, flags)

    def _publish(self, t_ns: int, flags: int) -> None:
        """The command, then ``~/state`` (only if it has a subscriber), the batch row and the
        in-process hook (each only if in use)."""
        core = self.core
        cmd = core.cmd.tolist()
        sec, nsec = divmod(t_ns, 1_000_000_000)
        if self._cmd_cdr is not None:
            self._cmd_pub.publish(self._cmd_cdr.encode(sec, nsec, cmd))
        else:
            if self._stamped:
                set_stamp(self._cmd_msg.header.stamp, t_ns)
            self._writer.write(self._cmd_payload, cmd)
            self._cmd_pub.publish(self._cmd_msg)
        self.health.on_output(t_ns, flags)
        listen = self._state_pub.get_subscription_count() > 0
        batch = self._batch is not None and self._batch.wants(t_ns)
        if not (listen or batch or self.on_state is not None):
            return
        values = self._state_values(flags, cmd)
        if listen:
            if self._raw:
                self._state_pub.publish(self._state_cdr.encode(sec, nsec, values))
            else:
                st = self._state_msg
                set_stamp(st.header.stamp, t_ns)
                st.position = values
                self._state_pub.publish(st)
        if batch:
            self._batch.add(t_ns, sec, nsec, values)
        if self.on_state is not None:
            self.on_state(t_ns, values)

    def _state_values(self, flags: int, cmd: list[float]) -> list[float]:
        """The ``~/state`` position vector of the last output (names: :func:`state_names`)."""
        core, law = self.core, self.law
        tot = self.health.totals
        g = core.guard
        values = [law.j_used, law.j_filtered, law.uhat, law.h, law.phase_rad, float(flags),
                  *core.u.tolist(), *cmd,
                  1.0 if g.stale else 0.0, g.age_s, 1.0 if core.enabled else 0.0,
                  *(float(tot[c]) for c in _TAIL_COUNTERS)]
        if law.params.n_channels > 1:
            values.extend(law.uhat_channels[1:].tolist())
        return values

    # ------------------------------------------------------------------ services
    def _on_enable(self, req: SetBool.Request, resp: SetBool.Response) -> SetBool.Response:
        changed = self.core.set_enabled(req.data)
        state = "enabled" if self.core.enabled else "disabled"
        resp.success = True
        resp.message = state if changed else f"already {state}"
        if changed:
            self.get_logger().info(f"controller {state} (~/enable)"
                                   + ("" if req.data else ": zero command, law not stepped"))
            if not req.data and not self._finished and (self.config.trigger == "timer" or self._had_j):
                t_ns = self._clock.now().nanoseconds
                self._publish(t_ns, self.core.step(t_ns))     # the zero command at once
        return resp

    def _on_reset(self, req: Trigger.Request, resp: Trigger.Response) -> Trigger.Response:  # noqa: ARG002
        self.core.reset()
        p = self.law.params
        resp.success = True
        resp.message = (f"law reset: uhat = {p.uhat0!r}, h = {p.h0!r}; the dither phase restarts at the "
                        "next step with a J")
        self.get_logger().info(resp.message + " (~/reset)")
        return resp

    # ------------------------------------------------------------------ parameters
    def _apply_params(self, upd: ParamUpdate) -> None:
        cfg: ControllerConfig = upd.checked
        old = self.config
        self.core.set_params(cfg.law, j_timeout_s=cfg.j_timeout_s, timeout_action=cfg.timeout_action,
                             gap=cfg.gap)
        self.config = cfg
        if cfg.rate_hz != old.rate_hz:
            self.health.set_rate(cfg.rate_hz)
        running = self._j_sub is not None          # lifecycle: timers exist only while active
        if running and (cfg.rate_hz != old.rate_hz
                        or (cfg.trigger == "measurement" and cfg.j_timeout_s != old.j_timeout_s)):
            self._make_step_timer()
        if running and cfg.diagnostics_period_s != old.diagnostics_period_s:
            self._make_diag_timer()

    # ------------------------------------------------------------------ diagnostics
    def diagnostics_snapshot(self) -> dict:
        """Statistics since the previous snapshot (starts a new window), with level/message."""
        snap = self.health.snapshot(self._clock.now().nanoseconds, time.monotonic_ns(),
                                    self.core, trigger=self.config.trigger,
                                    extra={"hold_s": self.law.params.hold_s})
        level, message = evaluate(snap, self.config.health)
        snap["level"] = LEVEL_NAMES[level]
        snap["message"] = message
        return snap

    def _on_diag(self) -> None:
        if self._finished:
            return
        snap = self.diagnostics_snapshot()
        arr = DiagnosticArray()
        set_stamp(arr.header.stamp, self._clock.now().nanoseconds)
        st = DiagnosticStatus()
        st.level = _LEVEL_BYTES[{"OK": 0, "WARN": 1, "ERROR": 2}[snap["level"]]]
        st.name = self._diag_name
        st.message = snap["message"]
        st.hardware_id = self.get_fully_qualified_name()
        st.values = [KeyValue(key=k, value=_fmt(v)) for k, v in snap.items()
                     if k not in ("level", "message")]
        arr.status = [st]
        self._diag_pub.publish(arr)

    # ------------------------------------------------------------------ shutdown
    def _final_zero(self) -> None:
        """Publish one zero command (stamped now), once; nothing is published after it."""
        if self._finished:
            return
        self._finished = True
        for t in (self._timer, self._watchdog, self._diag_timer, self._start_gate):
            if t is not None:
                t.cancel()
        if self._batch is not None:
            self._batch.cancel()
            self._batch.flush()
        self._publish_zero()

    def _publish_zero(self) -> None:
        """Zero the outputs and publish one zero command (stamped now), waiting for its acks."""
        self.core.zero()
        t_ns = self._clock.now().nanoseconds
        if self._stamped:
            set_stamp(self._cmd_msg.header.stamp, t_ns)
        self._writer.zero(self._cmd_payload)
        self._cmd_pub.publish(self._cmd_msg)
        self._cmd_pub.wait_for_all_acked(Duration(seconds=0.5))

    def on_shutdown(self) -> None:
        """Called by run_node before the context goes down: the final zero command."""
        self._final_zero()

    def destroy_node(self) -> None:
        remove_pre_shutdown_callback(self.context, self._final_zero)
        order = getattr(self, "_order", None)
        if order is not None:
            order.close()
        super().destroy_node()


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point: ``controller --ros-args --params-file config/quad.yaml``."""
    return run_node(ControllerNode, argv=argv, schema=CONTROLLER_SCHEMA)


if __name__ == "__main__":
    sys.exit(main())
