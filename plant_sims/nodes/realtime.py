# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The plant node's realtime mode.

Mode ``realtime``
    A timer at 1/dt on the node clock (wall time unless ``use_sim_time``); each tick integrates
    the elapsed node-clock time since the previous tick in fixed dt RK4 substeps (the remainder
    is carried over; at most ``MAX_SUBSTEPS`` per tick, the rest is dropped with a warning) and
    publishes J, the state and telemetry stamped with the node clock. Commands are read with
    ``COMMAND_QOS`` (keep_last 10): after a stall of the plant only the newest few are taken, not
    a backlog of old commands. The latest command is held;
    if none arrived for ``input_timeout_s`` (or none yet), the input is the safe input
    (``safe_input``, default zero; logged once per timeout episode). With ``command_timeout_s``
    > 0 the held command is also absent once it is older than that: its age is the node-clock
    time since its ``header.stamp`` or, if longer, the steady time since it arrived (a command
    delayed, replayed or held across a stall of the controller is not applied); the episodes
    are counted in ``counters['command_timeouts']`` and the steps integrated with the safe
    input in ``counters['timeout_steps']`` (both in the node's last log line,
    :meth:`RealtimeMixin.realtime_summary`), and each episode is logged once with its length
    when commands come back. A tick that integrates several substeps (a late tick, a stall of
    the plant's process) holds the input applied at the previous tick over the earlier
    substeps, as an actuator would have, but only up to that command's stamp +
    ``command_timeout_s`` (then the safe input); the commands that arrived meanwhile act from
    the last substep on (they could not act while the process was stopped).
    ``duration_s > 0`` stops after that much simulated time.

    Start: with ``start_j_subscribers`` / ``start_state_subscribers`` > 0 the plant holds its
    initial state, publishing nothing and integrating no time, until the J output and
    ``~/state(+_batch)`` have that many matched subscriptions and ``start_settle_s`` more
    seconds have passed; then it publishes the initial state (stamped with the node clock) and
    starts integrating from there. So every reader that was waited for receives the run from
    its first sample: J at t0 is the plant's initial objective, not a sample taken after the
    body already moved (escvs-run waits for its probe, the chain's head and the recorder).
    With both 0 (the default) it starts at once.
"""

from __future__ import annotations

import math
import time
from typing import Any

from escvs_ros.errors import ConfigError, PlantError
from escvs_ros.ros.qos import COMMAND_QOS
from escvs_ros.util.timeconv import s_to_ns

#: Realtime: most substeps integrated in one tick (the rest of a long stall is dropped).
MAX_SUBSTEPS = 1000


class RealtimeMixin:
    """Realtime mode of :class:`plant_sims.nodes.node.PlantNode` (see the module docstring).
    Mixed into an rclpy ``Node`` that also has
    :class:`~plant_sims.nodes.telemetry.TelemetryMixin` and the node's ``_fail`` / ``_stop``."""

    plant: Any
    values: dict[str, Any]
    k: int
    t_ns: int
    dt_ns: int
    dt_s: float
    n_steps: int
    counters: dict[str, int]
    finished: bool

    def _setup_realtime(self, values: dict[str, Any], cmd_type: type) -> None:
        self._timeout_ns = s_to_ns(values["input_timeout_s"])
        self._cmd_timeout_ns = s_to_ns(values["command_timeout_s"])
        safe = [float(v) for v in values.get("safe_input") or []]
        if safe and len(safe) != len(self._tau_zero):
            raise ConfigError(f"safe_input has {len(safe)} values: the plant has {len(self._tau_zero)} "
                              f"inputs ({', '.join(self.plant.INPUT_AXES)})", parameter="safe_input")
        if not all(math.isfinite(v) for v in safe):
            raise ConfigError("safe_input: every value must be finite", parameter="safe_input")
        self._tau_safe = safe or list(self._tau_zero)
        self._tau = list(self._tau_zero)
        self._last_cmd_ns: int | None = None     # steady-clock arrival of the latest command
        self._last_cmd_stamp_ns = 0              # header.stamp of the latest command (node clock)
        self._applied_tau = list(self._tau_zero)  # input of the previous tick, and its command's stamp
        self._applied_stamp_ns = 0
        self._cmd_timed_out_ns: int | None = None   # steady time the current command timeout began
        self._zero_logged = False
        self._acc_ns = 0
        self._ticks = 0
        self._clock = self.get_clock()
        self._last_tick_ns = self._clock.now().nanoseconds
        if self._raw_cmd:
            self._cmd_sub = self.create_subscription(
                cmd_type, values["command_topic"],
                lambda raw: self._command_realtime(*self._cmd_cdr.read(raw)[::-1]), COMMAND_QOS, raw=True)
        else:
            self._cmd_sub = self.create_subscription(cmd_type, values["command_topic"],
                                                     self._on_command_realtime, COMMAND_QOS)
        self._need_j = values["start_j_subscribers"]
        self._need_state = values["start_state_subscribers"]
        self._settle_ns = s_to_ns(values["start_settle_s"])
        self._start_on_command = bool(values.get("start_on_command", False))
        self._hold_ticks = 0
        self._running = not (self._need_j or self._need_state or self._start_on_command)
        self._gate_ns: int | None = None          # steady clock: when the readers were first matched
        self._wait_logged_ns = time.monotonic_ns()
        self._timer = self.create_timer(self.dt_s, self._on_tick)
        if self._running:
            self._publish_outputs(self._last_tick_ns, clock=False)
        else:
            self.get_logger().info(
                f"realtime: holding the initial state until {self._need_j} J and {self._need_state} "
                "~/state(+_batch) subscribers are matched")

    def _hold_tick(self) -> None:
        """Before the start: check the readers (the gate); start once they are matched and settled."""
        wall = time.monotonic_ns()
        if not self._readers_matched(self._need_j, self._need_state):
            self._gate_ns = None
            if wall - self._wait_logged_ns >= 5_000_000_000:
                self._wait_logged_ns = wall
                self.get_logger().info(
                    f"realtime: waiting to start ({self._readers_status(self._need_j, self._need_state)})")
            return
        if self._gate_ns is None:
            self._gate_ns = wall
        if wall - self._gate_ns < self._settle_ns:
            return
        if self._start_on_command and self._last_cmd_ns is None:
            self._publish_held()
            return
        self._running = True
        self._last_tick_ns = self._clock.now().nanoseconds
        self._acc_ns = 0
        self.get_logger().info("realtime: started")
        self._refresh_listeners()
        self._publish_outputs(self._last_tick_ns, clock=False)

    def _publish_held(self) -> None:
        """start_on_command: the held initial state's telemetry (odom, imu; not J, not ~/state: the
        run has not started), every telemetry_every ticks, stamped now."""
        self._hold_ticks += 1
        if self._hold_ticks == 1:
            self.get_logger().info("realtime: holding the initial state until the first command "
                                   "(start_on_command), publishing its telemetry")
        if self._hold_ticks % 50 == 1:
            self._refresh_listeners()
        te = max(1, int(getattr(self, "telemetry_every", 1) or 1))
        if (self._hold_ticks - 1) % te or not self._listen_telemetry:
            return
        sec, nsec = divmod(self._clock.now().nanoseconds, 1_000_000_000)
        self._publish_telemetry(sec, nsec, self.plant.x.tolist())

    def _on_command_realtime(self, msg) -> None:
        st = msg.header.stamp
        self._command_realtime(self._reader.read(getattr(msg, self._payload)),
                               st.sec * 1_000_000_000 + st.nanosec)

    def _command_realtime(self, tau: list[float], stamp_ns: int = 0) -> None:
        self._tau = tau
        self._last_cmd_ns = time.monotonic_ns()
        self._last_cmd_stamp_ns = int(stamp_ns)
        if self._zero_logged:
            self._zero_logged = False
            self.get_logger().info("commands received again: applying them")

    def _on_tick(self) -> None:
        if not self._running:
            self._hold_tick()
            return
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
            tau = self._tau_safe
            if not self._zero_logged:
                self._zero_logged = True
                what = ("no command received yet" if self._last_cmd_ns is None else
                        f"no command for {self.values['input_timeout_s']:g} s")
                self.get_logger().warning(f"{what}: applying {self._safe_name()} input")
        elif self._command_too_old(now, wall):
            tau = self._tau_safe
        else:
            tau = self._tau
        # several substeps in one tick (late tick, stall): the previous tick's input is held over
        # the earlier substeps, up to its command's stamp + command_timeout_s (module docstring)
        taus = None
        if n > 1 and self._cmd_timeout_ns > 0 and self._applied_stamp_ns != 0:
            # -1: the previous tick applied the safe input (held as such)
            limit = self._applied_stamp_ns + self._cmd_timeout_ns if self._applied_stamp_ns > 0 else now
            taus = [self._applied_tau if now - (n - 1 - i) * self.dt_ns <= limit else self._tau_safe
                    for i in range(n - 1)] + [tau]
        if tau is self._tau_safe and self._last_cmd_ns is not None:
            self.counters["timeout_steps"] += n
        elif taus is not None:
            self.counters["timeout_steps"] += sum(1 for t in taus if t is self._tau_safe)
        self._applied_tau = tau
        self._applied_stamp_ns = (self._last_cmd_stamp_ns if tau is self._tau else -1) if self._cmd_timeout_ns else 0
        try:
            for i in range(n):
                self.plant.step(tau if taus is None else taus[i], self.dt_s)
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
            self.get_logger().info(f"realtime: done; {self.realtime_summary()}")
            self._stop(0)

    def realtime_summary(self) -> str:
        """The run's steps and actuator-side timeouts, for the last log line (at the end of
        ``duration_s`` or at SIGINT/SIGTERM)."""
        c = self.counters
        return (f"{self.k} steps; command_timeout_s episodes {c['command_timeouts']} "
                f"({c['timeout_steps']} steps with the safe input)")

    def _safe_name(self) -> str:
        return "zero" if self._tau_safe == self._tau_zero else f"the safe input {self._tau_safe}"

    def _command_too_old(self, now_ns: int, wall_ns: int) -> bool:
        """command_timeout_s: True while the held command is older than the timeout (counts and
        logs each episode once, and its end)."""
        if self._cmd_timeout_ns <= 0 or self._last_cmd_ns is None:
            return False
        age = wall_ns - self._last_cmd_ns
        if self._last_cmd_stamp_ns > 0:
            age = max(age, now_ns - self._last_cmd_stamp_ns)
        if age > self._cmd_timeout_ns:
            if self._cmd_timed_out_ns is None:
                self._cmd_timed_out_ns = wall_ns
                self.counters["command_timeouts"] += 1
                self.get_logger().warning(
                    f"command older than command_timeout_s = {self.values['command_timeout_s']:g} s "
                    f"(age {age / 1e9:.3f} s): applying {self._safe_name()} input "
                    f"(episode {self.counters['command_timeouts']})")
            return True
        if self._cmd_timed_out_ns is not None:
            self.get_logger().info(f"fresh commands again after {(wall_ns - self._cmd_timed_out_ns) / 1e9:.3f} s "
                                   "of command timeout")
            self._cmd_timed_out_ns = None
        return False

    @property
    def applying_zero_input(self) -> bool:
        """Realtime mode: True while the input is zero because of the timeout."""
        return bool(getattr(self, "_zero_logged", False))
