# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The plant node's lockstep handshake: start gate, re-send/drain, recorder credit window.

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
    waits ``start_silence_s`` of silence (no command stamped 0) and starts stepping. Duplicates at
    t = 0 are harmless while they reach every node before Clock(dt): a sim-time node that has not
    received any /clock yet also reads 0 (one that arrives later is reported by the order gate).

    With ``duration_s > 0`` the node stops after ``round(duration_s / dt)`` steps (the last
    state published is x at t = duration_s - dt, like the offline simulator's last sample),
    logs a summary and exits 0.

    Recorder flow control (``record_window`` > 0): the plant never runs more than that many
    steps ahead of the last step the recorder acknowledges on ``record_ack_topic``; after
    ``RECORD_WAIT_S`` without an acknowledgement it continues without flow control (logged).
    After the last step it waits, bounded the same way, until the recorder has acknowledged that
    step before it ends: an ended plant takes its writers, and the samples a lagging recorder has
    not read yet, with it (the last up to ``record_window`` steps were lost that way under load).
"""

from __future__ import annotations

import math
import time
from typing import Any

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from escvs_ros.errors import PlantError
from escvs_ros.ros.qos import J_QOS
from escvs_ros.util.timeconv import s_to_ns

#: Lockstep: advance after this much silence when fewer commands than expected came back.
DRAIN_TIMEOUT_S = 1.0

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


class LockstepMixin:
    """Lockstep mode of :class:`plant_sims.nodes.node.PlantNode` (see the module docstring).
    Mixed into an rclpy ``Node`` that also has :class:`~plant_sims.nodes.telemetry.TelemetryMixin`
    (``_publish_outputs``, the J / state publishers) and the node's ``_fail`` / ``_stop``."""

    plant: Any
    k: int
    t_ns: int
    dt_ns: int
    dt_s: float
    n_steps: int
    counters: dict[str, int]
    finished: bool

    def _setup_lockstep(self, values: dict[str, Any], cmd_type: type) -> None:
        if self.get_parameter("use_sim_time").value:
            self.get_logger().warning("use_sim_time is ignored in lockstep mode: this node is the "
                                      "clock (its stamps are its own step times)")
        self._clock_msg = Clock()
        self._resend_ns = s_to_ns(values["lockstep_resend_s"])
        self._settle_ns = s_to_ns(values["start_settle_s"])
        self._silence_ns = s_to_ns(values["start_silence_s"])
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
        #: all steps done (or a plant error); waiting for the recorder to acknowledge the last
        #: published step (``_hold_k``) before ending with ``_end_code``
        self._final_wait = False
        self._hold_k = -1
        self._end_code = 0
        self.counters["record_waits"] = 0
        self.counters["hold_clocks"] = 0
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

    def _publish_step(self) -> None:
        self._publish_outputs(self.t_ns, clock=True)
        self._last_pub_ns = time.monotonic_ns()

    # ---- start gate
    def _gate_open(self) -> bool:
        return (self._clock_pub.get_subscription_count() >= self._need_clock
                and self._readers_matched(self._need_j, self._need_state))

    # ---- commands and stepping
    def _on_command_lockstep_raw(self, raw: bytes) -> None:
        ns, tau = self._cmd_cdr.read(raw)
        self._command_lockstep(ns, tau)

    def _on_command_lockstep(self, msg) -> None:
        st = msg.header.stamp
        self._command_lockstep(st.sec * 1_000_000_000 + st.nanosec, None, msg)

    def _command_lockstep(self, ns: int, tau: list[float] | None, msg=None) -> None:
        if self._final_wait:
            return                                   # ended (or failed): nothing more to step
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
            if self._window and self._rec_acked_k < self.n_steps - 1:
                # the recorder has not yet acknowledged the last step: wait for it before
                # ending (an ended plant takes its writers, and their unread samples, with it)
                self._final_wait = True
                self._enter_credit_wait(self.k - 1)
                return
            self._finish()
            return
        if self._window and self.k - self._rec_acked_k > self._window:
            self._enter_credit_wait(self.k - 1)   # the recorder is behind: step k waits for it
            return
        self._publish_step()

    # ---- recorder flow control (record_window); see docs/LOCKSTEP.md, recording
    def _on_record_ack(self, msg: Clock) -> None:
        c = msg.clock
        k = (c.sec * 1_000_000_000 + c.nanosec) // self.dt_ns
        if k > self._rec_acked_k:
            self._rec_acked_k = k
        if self._final_wait:
            if self._rec_acked_k >= self._hold_k and not self.finished:
                self._credit_wait = False
                self._end()
            return
        if self._credit_wait and self.k - self._rec_acked_k <= self._window and not self.finished:
            self._credit_wait = False
            self._publish_step()

    def _end(self) -> None:
        if self._end_code:
            self.finished = True
            self._stop(self._end_code)
        else:
            self._finish()

    def _fail_lockstep(self, code: int) -> bool:
        """A plant error with recorder flow control: end with ``code`` only once the recorder
        acknowledged the last published step (bounded like every wait), so the bag holds the run
        up to the error. False when there is nothing to wait for."""
        if not (self._window and self._started) or self._final_wait:
            return False
        self._end_code = code
        self._final_wait = True
        self._enter_credit_wait(self.k)
        if self._rec_acked_k >= self._hold_k:
            self._credit_wait = False
            self._end()
        return True

    def _enter_credit_wait(self, last_k: int) -> None:
        self._hold_k = last_k
        self._credit_wait = True
        self._credit_since_ns = time.monotonic_ns()
        self.counters["record_waits"] += 1
        self._flush_batch()          # the recorder may be waiting for these rows (window < batch)
        self._publish_hold_clock()

    def _publish_hold_clock(self) -> None:
        """While waiting for the recorder: publish the latest clock (of step ``_hold_k``) again.

        The recorder times an unstamped message (J) by the latest /clock sent before it, and so
        can time it only once a *later* /clock exists. While the plant waits, Clock(t_k) does not
        exist yet; this duplicate is that later clock, so every message of step k-1 sent before
        it is timed (and acknowledged) without guessing. Repeated every watchdog tick, it also
        covers messages of step k-1 sent after the wait began (the controller's ``~/state``).
        Harmless to the other nodes: the same time again, as a lockstep re-send."""
        sec, nsec = divmod(self._hold_k * self.dt_ns, 1_000_000_000)
        self._publish_clock(sec, nsec)
        self.counters["hold_clocks"] += 1

    def _credit_watch(self, now: int) -> None:
        self._publish_hold_clock()
        if now - self._credit_since_ns >= s_to_ns(RECORD_WAIT_S):
            self.get_logger().error(
                f"lockstep: step {self.k}: the recorder acknowledged nothing after step {self._rec_acked_k} "
                f"for {RECORD_WAIT_S:g} s; continuing WITHOUT recorder flow control (the bag may "
                "lose samples)")
            self._window = 0
            self._credit_wait = False
            if self._final_wait:
                self._end()
            else:
                self._publish_step()

    # ---- watchdog: re-send, drain, start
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
                        f"{self._readers_status(self._need_j, self._need_state)})")
                self._wait_logged_ns = now
        if self._gate_ns is None or now - self._gate_ns < self._settle_ns:
            if now - self._last_pub_ns >= self._resend_ns:
                self._publish_step()                  # harmless duplicates at t = 0
            return
        if now - max(self._last_ack_ns, self._last_pub_ns) >= self._silence_ns:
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
