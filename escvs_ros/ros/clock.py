# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Node-clock time in seconds and builtin_interfaces/Time conversions.

Seconds are computed only through :func:`escvs_ros.util.timeconv.ns_to_s`, so a node and the
offline simulator see the same float for the same integer-nanosecond time.
"""

from __future__ import annotations

import struct
from collections.abc import Callable

from builtin_interfaces.msg import Time as TimeMsg

from escvs_ros.util.timeconv import join_ns, ns_to_s, split_ns


def now_ns(node) -> int:
    """Current time of the node's clock [ns] (ROS time: sim time if ``use_sim_time``)."""
    return node.get_clock().now().nanoseconds


def now_s(node) -> float:
    """Current time of the node's clock [s]."""
    return ns_to_s(node.get_clock().now().nanoseconds)


def stamp_to_ns(stamp) -> int:
    """builtin_interfaces/Time -> integer nanoseconds."""
    return join_ns(stamp.sec, stamp.nanosec)


def stamp_to_s(stamp) -> float:
    """builtin_interfaces/Time -> seconds (via ns_to_s)."""
    return ns_to_s(join_ns(stamp.sec, stamp.nanosec))


def set_stamp(stamp, ns: int) -> None:
    """Write integer nanoseconds into an existing builtin_interfaces/Time in place."""
    stamp.sec, stamp.nanosec = split_ns(ns)


def ns_to_stamp(ns: int) -> TimeMsg:
    """Integer nanoseconds -> new builtin_interfaces/Time."""
    sec, nsec = split_ns(ns)
    return TimeMsg(sec=sec, nanosec=nsec)


def ns_reader(clock) -> Callable[[], int]:
    """A function returning ``clock.now().nanoseconds`` without building an rclpy ``Time``.

    ``Clock.now()`` wraps the rcl time in a new ``rclpy.time.Time`` (argument checks, a second
    C object) on every call: 2-7 us here, called once per control step. This reads the rcl
    clock through ``Clock.handle`` (under its lock, as ``Clock.now`` does): same value, same
    sim-time override, about a third of the cost. Falls back to ``clock.now()`` when the rclpy
    internals differ.
    """
    handle = getattr(clock, "handle", None)
    get_now = getattr(handle, "get_now", None)
    if get_now is None or not hasattr(handle, "__enter__"):
        return lambda: clock.now().nanoseconds

    def now_ns() -> int:
        with handle:
            return get_now().nanoseconds

    try:
        now_ns()
    except Exception:  # noqa: BLE001 - unexpected internals: the public path
        return lambda: clock.now().nanoseconds
    return now_ns


#: A float's bit pattern (a re-sent sample is the same float, bit for bit; NaN included).
_f64_bits = struct.Struct("<d").pack


def late_duplicate_reporter(logger) -> Callable[[int], None]:
    """``on_late_duplicate`` for :class:`SimTimeOrderGate`: one error line on ``logger`` per event."""
    def report(t_ns: int) -> None:
        logger.error(
            f"lockstep: at t = {t_ns / 1e9:.6f} s a repeat of the previous step's J was handled as this "
            "step's J and a different J followed at the same time: a re-send arrived after the clock "
            "moved on, so this run has left the lockstep sequence (not bit-identical to escvs-sim)")
    return report


class SimTimeOrderGate:
    """Hands each lockstep sample to its handler at the node-clock time it belongs to.

    In lockstep the plant publishes ``Clock(t_k)`` and then ``J_k``, and a sim-time node takes
    ``J_k``'s time from its clock. The two travel on different topics, and rclpy's ``/clock``
    reader is best effort with depth 1: under load ``J_k`` can be handled while the clock still
    reads ``t_{k-1}`` (the Clock sample late or lost). Handled then, ``J_k`` would replace the
    sample of step ``k-1`` (a zero-length step) and the run would leave the offline sequence.

    The gate tells the two cases apart by value: a sample arriving at the time of the previous
    one is a *re-send* when it equals that sample bit for bit (handled at once: the drain rule
    of the lockstep protocol counts its output), and an *early* sample otherwise. An early
    sample is held and handed over from a clock jump callback as soon as the clock moves
    forward, so it is handled at exactly ``t_k``. Only for ``use_sim_time`` nodes; with a
    wall clock the gate passes every sample through.

    ``offer(value, now_ns)`` returns True when the caller should handle the sample now; False
    when the gate holds it (it then calls ``handler(value, t_ns)`` itself later).

    What the gate cannot repair, it reports: a re-send of step ``k-1`` that reaches the node only
    after its clock moved to ``t_k`` (the start gate's re-sends of step 0 under heavy load) is
    handled as ``J_k`` -- a Float64 carries no stamp, and a J equal to the previous one can be
    genuine (a delay injector holds its first value). It shows when a *different* sample then
    arrives at the same ``t_k``: the real ``J_k``, held to ``t_{k+1}``. A genuine repeat followed
    by an early ``J_{k+1}`` looks the same, so the gate waits for the step after: in a shifted
    chain the next J again meets the released one at ``t_{k+1}``. That is counted
    (``n_late_duplicates``) and passed to ``on_late_duplicate(t_ns)``: the run has left the
    lockstep sequence.
    """

    def __init__(self, clock, handler: Callable[[float, int], None], *, enabled: bool,
                 on_late_duplicate: Callable[[int], None] | None = None) -> None:
        self._clock = clock
        self._handler = handler
        self.enabled = enabled
        self._on_late = on_late_duplicate
        self._last_ns: int | None = None
        self._last_bits: bytes | None = None
        self._held: float | None = None
        self._jump = None
        self._repeat_ns: int | None = None    # time at which a repeat of the previous sample was handled
        self._suspect = False                 # ... and then a different sample came at that time
        self._confirm_ns: int | None = None   # the held sample's release time: early again = shifted
        #: samples held until the clock moved (lockstep order repaired)
        self.n_held = 0
        #: a repeat of the previous step's sample was handled, then a different one came at that time
        self.n_late_duplicates = 0

    def offer(self, value: float, now_ns: int) -> bool:
        """True: handle ``value`` at ``now_ns`` now. False: held until the clock moves on."""
        if not self.enabled:
            return True
        bits = _f64_bits(value)
        if self._held is not None:
            # still waiting for the clock: a repeat of the held sample adds nothing
            if bits == _f64_bits(self._held):
                return False
            # a different one too: the clock is not coming; hand the held one over as it is
            self._release(now_ns)
        if now_ns == self._last_ns and bits != self._last_bits:
            if self._confirm_ns == now_ns:
                # the step after the suspicion is early again: the chain runs one step behind
                self._confirm_ns = None
                self.n_late_duplicates += 1
                if self._on_late is not None:
                    self._on_late(now_ns)
            elif self._repeat_ns == now_ns:
                self._suspect = True         # a late re-send, or a genuine repeat and an early J
            self._held = value
            self.n_held += 1
            if self._jump is None:
                from rclpy.clock import JumpThreshold
                from rclpy.duration import Duration
                self._jump = self._clock.create_jump_callback(
                    JumpThreshold(min_forward=Duration(nanoseconds=1), min_backward=None,
                                  on_clock_change=False),
                    post_callback=self._on_jump)
            return False
        if self._last_ns is not None and now_ns > self._last_ns:
            self._confirm_ns = None
            if bits == self._last_bits:
                self._repeat_ns = now_ns
        self._last_ns, self._last_bits = now_ns, bits
        return True

    def _on_jump(self, _jump) -> None:
        if self._held is not None:
            self._release(self._clock.now().nanoseconds)

    def _release(self, t_ns: int) -> None:
        if self._suspect:
            self._suspect = False
            self._confirm_ns = t_ns
        value, self._held = self._held, None
        self._last_ns, self._last_bits = t_ns, _f64_bits(value)
        self._handler(value, t_ns)

    def close(self) -> None:
        """Drop the jump callback (before the node is destroyed)."""
        if self._jump is not None:
            self._jump.unregister()
            self._jump = None
