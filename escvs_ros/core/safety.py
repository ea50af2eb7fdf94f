# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Input conditioning and safe output of the ESC-VS controller (ROS-free).

The controller node (:mod:`escvs_ros.nodes.controller`) only moves data between DDS and a
:class:`GuardedLaw`; every decision about *what* to output is taken here, so it is unit- and
property-tested without ROS (``test/test_safety.py``, ``test/test_properties.py``).

All times are integer nanoseconds of the **node clock** (wall time, or sim time with
``use_sim_time``); seconds only through :func:`escvs_ros.util.timeconv.ns_to_s`.

Input guard (:class:`InputGuard`)
    Every J message is classified on arrival:

    * ``good``: finite, and not earlier (on the node clock) than the previous good J;
    * ``nonfinite``: NaN or inf -- never used by the law (the law holds its last good sample,
      see :func:`escvs_ros.core.law.law_step`); counted;
    * ``out_of_order``: finite but arriving at a node-clock time *before* the latest node-clock
      time already seen (the clock went backwards, e.g. /clock re-published with older stamps,
      and has not caught up yet); the law ignores steps at such times
      (``FLAG_TIME_BACKWARDS``); counted, and it does not refresh the age.

    The **J age** is the node-clock time that has *elapsed forward* since the last good J (since
    start, or since a clock reset, when there was none): a clock that goes backwards neither
    ages J nor rejuvenates it. When the age exceeds ``j_timeout_s`` the guard is **stale**
    (one ``stale`` event per episode, for a log line); the next good J ends the episode (one
    ``resumed`` event, or ``first`` if there never was a good J) and asks the law to *resume*
    (below). The age is checked before a good J
    is accepted, so a J after a long gap always goes through stale -> resumed, even if no
    tick ran in between (e.g. the process was stalled, or sim time jumped forward).

    A backward jump of the node clock by more than ``j_timeout_s`` after a good J is a **clock
    reset** (a simulation restarted, a bag looped): the guard starts over (waiting for a first
    J, no J value kept) and :class:`GuardedLaw` resets the law to its initial state -- its
    uhat, h and phase belong to another timeline. Smaller backward jumps are only counted
    (the law ignores steps before its last step time, so it repeats its last output until the
    clock has caught up, which takes less than ``j_timeout_s``).

Safe output (:func:`safe_output`, parameter ``timeout_action``)
    ``zero`` (default)
        command 0 on every axis. Always safe for the plants of this package (they are
        open-loop stable or neutrally stable with zero input).
    ``hold_estimate``
        ``clip(B * C * uhat, +-command_limit)`` with uhat frozen at its last value and without
        the dither. Only meaningful when uhat is quasi-static (slow learning): in ESC-VS uhat
        itself oscillates at the dither frequency, and freezing it at an arbitrary instant
        holds an arbitrary constant torque. Not the default for that reason.

    While stale the law is **not stepped** (uhat, h and the phase stay where they were).

Resuming "smoothly"
    When J comes back (or the controller is re-enabled) the law is *not* integrated across
    the gap -- its normal step would integrate from the last step before the gap to now with
    J linearly interpolated over seconds, i.e. feed invented data into uhat. Instead
    :meth:`escvs_ros.core.law.EscVsLaw.resume` restarts the J hold at the new sample: the gap
    contributes nothing, uhat is kept, the high-pass filter state is re-seeded to its steady
    state for the new J (so the change of J across the gap does not kick uhat through the
    filter), and the dither phase is still ``omega * (t - t0)``. The output then continues
    from ``C * uhat + dither(t)``: the only discontinuity is the one from the safe output
    back to the law's output, which is inherent.

Gaps and the resume policy (:class:`GapPolicy`: ``max_step_s``, ``resume_policy``,
``resume_decay_s``, ``resume_rephase``)
    A *gap* is either a J gap (a stale episode ended by a good J, or a re-enable) or a gap in
    the controller's own clock: two control outputs further apart than ``max_step_s`` while J
    is usable (the timer fired late, the controller's process was stalled, sim time jumped
    forward). The law never integrates a gap as one step: at the first output after it the
    resume policy is applied and the law is resumed (:meth:`EscVsLaw.resume`) at the new
    sample, so the gap contributes nothing to uhat. The length of the gap is the node-clock
    time since the law's last step. Policies:

    ``keep`` (default)
        uhat and the filters are kept (the behaviour before the policy existed).
    ``decay``
        uhat, the proportional path's low-pass states and the predictor's window are
        multiplied by ``exp(-gap / resume_decay_s)``: what was learned fades with the
        length of the gap (the plant moved meanwhile, so the estimate is less relevant).
    ``reseed``
        the law restarts from its initial state (uhat0, h0, filters 0, dither phase 0), as
        after :meth:`GuardedLaw.reset`.

    ``resume_rephase`` (default true) shifts the dither's phase reference by the gap, so the
    dither continues from the phase of the last step before the gap (:meth:`EscVsLaw.rephase`)
    instead of jumping by ``omega * gap``; the oscillating part of uhat then stays in phase
    with the dither (see docs/faults.md for why this matters for the averaged system).
    The offline loops apply the same policy, with the same kernels, at the end of a J gap
    (:func:`escvs_ros.offline.loop_step.resume_law`), so lockstep runs with stale episodes
    still equal the offline simulator bit for bit.
    The output during a controller-clock gap is whatever the actuator does without commands
    (the plants' ``command_timeout_s``: a safe input); during a J gap it is the safe output.
    Each clock gap is a ``gap`` event (one log line) and is counted (:attr:`GuardedLaw.gaps`).

    ``resume_phase`` ``last_j`` (with ``timeout_action`` zero) adds a third kind: a *J gap*, no
    new good J for more than ``max_step_s`` while the guard still holds the last one (a J
    dropout, or a stalled plant). It does not wait for ``j_timeout_s``: the dither winds down to
    a whole number of its periods since the law's last step with a new J (:func:`escvs_ros.core.law.wind_active`),
    then the output is zero (flag :data:`FLAG_J_GAP`), and the next new J resumes the law with
    the phase of that step. Each is a ``j_gap`` event and is counted (:attr:`GuardedLaw.j_gaps`).

Enable / reset (:meth:`GuardedLaw.set_enabled`, :meth:`GuardedLaw.reset`)
    Disabled: zero command, the law is not stepped; re-enabling resumes as above.
    Reset: uhat, h and the phase back to their initial values (:meth:`EscVsLaw.reset`); the
    next step with a J restarts the law's time.

Flags
    The controller's ``~/state`` ``flags`` field carries the law's bits (1, 2, 4, 8, 16, see
    :mod:`escvs_ros.core.law`; bit 1 is set at every output whose latest received J is non-finite,
    also while the output is the safe output or the controller is disabled, so the
    ``n_nonfinite_j`` counter counts every step of a non-finite flood) plus :data:`FLAG_STALE`
    (32: safe output because J is stale), :data:`FLAG_DISABLED` (64: disabled through ``~/enable``)
    and :data:`FLAG_J_GAP` (128: ``resume_phase`` last_j, no new J for ``max_step_s``: the dither
    winds down, then zero).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from escvs_ros.core.law import (
    FLAG_NONFINITE_J,
    FLAG_NOT_STARTED,
    FLAG_SATURATED,
    EscVsLaw,
    EscVsParams,
    hold_estimate_output,
    wind_active,
)
from escvs_ros.errors import ConfigError
from escvs_ros.util.timeconv import ns_to_s, s_to_ns

#: State flag: the output is the safe output because no good J arrived for j_timeout_s.
FLAG_STALE = 32
#: State flag: the controller is disabled (zero command, law not stepped).
FLAG_DISABLED = 64
#: State flag: ``resume_phase`` last_j, J still usable but no new J for more than ``max_step_s``:
#: the dither winds down to whole periods since the last new J, then the output is zero.
FLAG_J_GAP = 128

#: Allowed values of the ``timeout_action`` parameter.
TIMEOUT_ACTIONS = ("zero", "hold_estimate")
#: Allowed values of the ``resume_policy`` parameter.
RESUME_POLICIES = ("keep", "decay", "reseed")
#: ``resume_phase``: where a re-phased dither continues from after a gap.
RESUME_PHASES = ("last_step", "last_j")

# guard states
WAITING = "waiting"     # no good J yet (since start or a clock reset)
OK = "ok"               # a good J within j_timeout_s
STALE = "stale"         # no good J for more than j_timeout_s

# J verdicts
GOOD = "good"
NONFINITE = "nonfinite"
OUT_OF_ORDER = "out_of_order"

# event kinds
EV_FIRST = "first"              # first good J (since start or a clock reset)
EV_STALE = "stale"              # entered the stale state
EV_RESUMED = "resumed"          # a good J ended a stale episode
EV_CLOCK_RESET = "clock_reset"  # node clock jumped back by more than j_timeout_s
EV_GAP = "gap"                  # two outputs further apart than max_step_s (the controller's clock)
EV_J_GAP = "j_gap"              # resume_phase last_j: no new J for max_step_s, the dither winds down


@dataclass(frozen=True)
class GapPolicy:
    """What the law does across a gap (see the module docstring).

    Attributes:
        max_step_s: longest interval the law integrates in one step [s, > 0]; a longer one
            between two outputs is a gap.
        resume_policy: ``keep``, ``decay`` or ``reseed``.
        resume_decay_s: ``decay``: time constant of the forgetting [s, > 0].
        resume_rephase: continue the dither's phase across the gap.
        resume_phase: ``last_step``: from the law's last step before the gap; ``last_j``: from
            its last step with a new J, and once no new J came for more than ``max_step_s``
            (a J gap; the guard may still hold the last J) the dither winds down to a whole
            number of its periods since that step (each axis then outputs zero) and the next
            new J resumes the law, so that the plant keeps the same dither velocity whether it
            applied the outputs of the gap (a J dropout) or not (a stalled plant). The wind-down
            acts with ``timeout_action`` zero (``hold_estimate``: only the resume phase).
    """

    max_step_s: float = 0.1
    resume_policy: str = "keep"
    resume_decay_s: float = 1.0
    resume_rephase: bool = True
    resume_phase: str = "last_step"

    def __post_init__(self) -> None:
        if not (math.isfinite(self.max_step_s) and self.max_step_s > 0.0):
            raise ConfigError(f"max_step_s = {self.max_step_s!r}: must be finite and > 0", parameter="max_step_s")
        if self.resume_policy not in RESUME_POLICIES:
            raise ConfigError(f"resume_policy = {self.resume_policy!r}: allowed {', '.join(RESUME_POLICIES)}",
                              parameter="resume_policy")
        if not (math.isfinite(self.resume_decay_s) and self.resume_decay_s > 0.0):
            raise ConfigError(f"resume_decay_s = {self.resume_decay_s!r}: must be finite and > 0",
                              parameter="resume_decay_s")
        if self.resume_phase not in RESUME_PHASES:
            raise ConfigError(f"resume_phase = {self.resume_phase!r}: allowed {', '.join(RESUME_PHASES)}",
                              parameter="resume_phase")

    @property
    def max_step_ns(self) -> int:
        """:attr:`max_step_s` in integer ns."""
        return max(1, s_to_ns(self.max_step_s))


@dataclass(frozen=True)
class GuardEvent:
    """Something the node should log once.

    Attributes:
        kind: one of ``first``, ``stale``, ``resumed``, ``clock_reset``.
        t_ns: node-clock time of the event.
        age_s: ``stale``: J age at detection; ``resumed``: length of the gap (age when the good
            J arrived); ``first``: time waited; ``clock_reset``: size of the backward jump.
        never: ``stale`` without any good J since start / the last clock reset.
    """

    kind: str
    t_ns: int
    age_s: float
    never: bool = False


def j_timeout_ns(timeout_s: float) -> int:
    """``j_timeout_s`` [s] as the guard's integer nanoseconds (>= 1); ConfigError unless finite and > 0."""
    t = float(timeout_s)
    if not (math.isfinite(t) and t > 0.0):
        raise ConfigError(f"j_timeout_s = {timeout_s!r}: must be finite and > 0", parameter="j_timeout_s")
    return max(1, s_to_ns(t))


class InputGuard:
    """Classifies J messages, tracks the J age on the node clock, detects stale input.

    Args:
        timeout_s: ``j_timeout_s`` [s] (> 0).
        now_ns: node-clock time at start (the age of "no J yet" counts from here).
    """

    def __init__(self, timeout_s: float, now_ns: int) -> None:
        self.timeout_ns = j_timeout_ns(timeout_s)
        self._seen_ns = int(now_ns)
        self._high_ns = int(now_ns)     # latest node-clock time seen (high-water mark)
        self._age_ns = 0
        self._last_good_ns: int | None = None
        self.state = WAITING
        #: Last good J value (NaN before the first).
        self.value = math.nan
        #: Latest J received, whatever its verdict (NaN before the first).
        self.latest = math.nan
        self._rx_ns: int | None = None  # node-clock time of the latest J received, any verdict
        self._fresh = False
        self._resume = False
        self.events: list[GuardEvent] = []
        #: Totals since start.
        self.received = 0
        self.good = 0
        self.nonfinite = 0
        self.out_of_order = 0
        self.superseded = 0
        self.backward_jumps = 0
        self.clock_resets = 0
        self.stale_episodes = 0

    # ------------------------------------------------------------------ configuration
    def set_timeout(self, timeout_s: float) -> None:
        """Change ``j_timeout_s`` (takes effect at the next check)."""
        self.timeout_ns = j_timeout_ns(timeout_s)

    # ------------------------------------------------------------------ inputs
    def on_j(self, value: float, now_ns: int) -> str:
        """A J message arrived at node-clock time ``now_ns``; returns its verdict."""
        self.received += 1
        if self._fresh:
            self.superseded += 1          # the previous one was never used by a step
        self._fresh = True
        v = float(value)
        self.latest = v
        self._rx_ns = int(now_ns)
        self._advance(int(now_ns))
        self._check(int(now_ns))
        if not math.isfinite(v):
            self.nonfinite += 1
            return NONFINITE
        if now_ns < self._high_ns and self.state != STALE:
            self.out_of_order += 1
            return OUT_OF_ORDER
        gap_ns = self._age_ns
        first = self._last_good_ns is None
        self.good += 1
        self.value = v
        self._last_good_ns = int(now_ns)
        self._high_ns = int(now_ns)     # a resume after a backward jump rebases the mark
        self._age_ns = 0
        if first:
            self.events.append(GuardEvent(EV_FIRST, int(now_ns), ns_to_s(gap_ns)))
        elif self.state == STALE:
            self._resume = True
            self.events.append(GuardEvent(EV_RESUMED, int(now_ns), ns_to_s(gap_ns)))
        self.state = OK
        return GOOD

    def poll(self, now_ns: int) -> None:
        """Advance the age to ``now_ns`` and check the timeout (call once per tick)."""
        self._advance(int(now_ns))
        self._check(int(now_ns))

    def consume(self) -> None:
        """A step used the latest J (for the ``superseded`` count)."""
        self._fresh = False

    def request_resume(self) -> None:
        """Ask for a law resume at the next usable step (e.g. after re-enabling)."""
        self._resume = True

    def take_resume(self) -> bool:
        """True once after a stale episode ended or :meth:`request_resume` (then cleared)."""
        r, self._resume = self._resume, False
        return r

    def pop_events(self) -> list[GuardEvent]:
        """Events since the last call (oldest first)."""
        ev, self.events = self.events, []
        return ev

    # ------------------------------------------------------------------ views
    @property
    def stale(self) -> bool:
        """True while no good J arrived for more than ``j_timeout_s``."""
        return self.state == STALE

    def silent(self, now_ns: int) -> bool:
        """True while stale and no J at all (whatever its verdict) arrived for more than
        ``j_timeout_s``. With the measurement trigger only then does the watchdog publish the
        safe output: a J that arrives, even a bad one, gets its own output."""
        return self.state == STALE and (self._rx_ns is None or int(now_ns) - self._rx_ns > self.timeout_ns)

    @property
    def usable(self) -> bool:
        """True while the law may be stepped (a good J within the timeout)."""
        return self.state == OK

    @property
    def age_ns(self) -> int:
        """Node-clock time elapsed (forward) since the last good J, or since start / reset."""
        return self._age_ns

    @property
    def age_s(self) -> float:
        """:attr:`age_ns` in seconds."""
        return ns_to_s(self._age_ns)

    # ------------------------------------------------------------------ internals
    def _advance(self, now_ns: int) -> None:
        if self._seen_ns == 0 and now_ns > 0 and self._last_good_ns is None:
            # sim time: the node clock reads 0 until the first /clock; that first jump to the
            # simulation's start time is not elapsed time
            self._seen_ns = self._high_ns = now_ns
            return
        if now_ns >= self._seen_ns:
            self._age_ns += now_ns - self._seen_ns
            self._seen_ns = now_ns
            if now_ns > self._high_ns:
                self._high_ns = now_ns
            return
        jump = self._seen_ns - now_ns
        self._seen_ns = now_ns
        self.backward_jumps += 1
        if jump > self.timeout_ns:
            self._high_ns = now_ns      # a new time base (also before any J: e.g. sim time starting)
        if jump > self.timeout_ns and self._last_good_ns is not None:
            self.clock_resets += 1
            self.state = WAITING
            self._last_good_ns = None
            self._age_ns = 0
            self.value = math.nan
            self._resume = False
            self.events.append(GuardEvent(EV_CLOCK_RESET, now_ns, ns_to_s(jump)))

    def _check(self, now_ns: int) -> None:
        if self.state != STALE and self._age_ns > self.timeout_ns:
            never = self._last_good_ns is None
            self.state = STALE
            self.stale_episodes += 1
            self.events.append(GuardEvent(EV_STALE, now_ns, ns_to_s(self._age_ns), never=never))


def safe_output(action: str, params: EscVsParams, uhat: float | np.ndarray, u_out: np.ndarray,
                cmd_out: np.ndarray) -> bool:
    """Write the safe output into ``u_out`` / ``cmd_out``; returns True if it was saturated.

    ``zero``: all zeros. ``hold_estimate``: ``u = C * uhat`` (no dither) and
    ``cmd = clip(B * u, +-command_limit)``; a non-finite product gives 0 on that axis.
    ``uhat`` is the estimate per entry (:attr:`EscVsLaw.uhat_axis`), or one value for all.
    """
    if action == "zero":
        u_out[:] = 0.0
        cmd_out[:] = 0.0
        return False
    if action != "hold_estimate":
        raise ConfigError(f"timeout_action = {action!r}: allowed {', '.join(TIMEOUT_ACTIONS)}",
                          parameter="timeout_action")
    uhat_axis = np.ascontiguousarray(np.broadcast_to(np.asarray(uhat, dtype=np.float64), (params.n,)))
    return bool(hold_estimate_output(uhat_axis, np.ascontiguousarray(params.C, dtype=np.float64),
                                     np.ascontiguousarray(params.scale, dtype=np.float64),
                                     np.ascontiguousarray(params.command_limit, dtype=np.float64),
                                     u_out, cmd_out))


class GuardedLaw:
    """The ESC-VS law behind an :class:`InputGuard`, with enable/disable and a safe output.

    One call of :meth:`step` is one control output (a timer tick, or one J message with the
    measurement trigger); it fills :attr:`u` and :attr:`cmd` and returns the state flags.

    Args:
        params: law parameters.
        j_timeout_s: input timeout [s].
        timeout_action: ``'zero'`` or ``'hold_estimate'`` (see the module docstring).
        enabled: initial enable state (``start_enabled``).
        now_ns: node-clock time at start.
        gap: what to do across a gap (:class:`GapPolicy`; default: keep, re-phase).
    """

    def __init__(self, params: EscVsParams, *, j_timeout_s: float, timeout_action: str = "zero",
                 enabled: bool = True, now_ns: int = 0, gap: GapPolicy | None = None) -> None:
        self.law = EscVsLaw(params)
        self.gap = gap if gap is not None else GapPolicy()
        self._last_step_ns: int | None = None   # node-clock time of the law's last step
        self._last_j_ns: int | None = None      # ... of its last step with a new J
        self._good_seen = 0                     # the guard's good-J count at that step
        self._wind_ns: int | None = None        # resume_phase last_j: the first stale step
        self._wind_on = np.zeros(params.n_channels)
        #: Gaps in the controller's clock (outputs more than max_step_s apart), J gaps wound down
        #: (resume_phase last_j: no new J for max_step_s while J was usable), and resumes done.
        self.gaps = 0
        self.j_gaps = 0
        self.resumes = 0
        self.guard = InputGuard(j_timeout_s, now_ns)
        self.timeout_action = self._check_action(timeout_action)
        self.enabled = bool(enabled)
        self.u = np.zeros(params.n)
        self.cmd = np.zeros(params.n)
        self.flags = FLAG_NOT_STARTED
        self.events: list[GuardEvent] = []

    @staticmethod
    def _check_action(action: str) -> str:
        if action not in TIMEOUT_ACTIONS:
            raise ConfigError(f"timeout_action = {action!r}: allowed {', '.join(TIMEOUT_ACTIONS)}",
                              parameter="timeout_action")
        return action

    # ------------------------------------------------------------------ inputs
    def on_j(self, value: float, t_ns: int) -> str:
        """A J message arrived at node-clock time ``t_ns``; returns its verdict (see InputGuard)."""
        v = self.guard.on_j(value, t_ns)
        self._take_events()
        return v

    def poll(self, t_ns: int) -> None:
        """Advance the guard to ``t_ns`` without producing an output (watchdog)."""
        self.guard.poll(t_ns)
        self._take_events()

    def set_enabled(self, enabled: bool) -> bool:
        """Enable or disable; returns True if the state changed."""
        enabled = bool(enabled)
        if enabled == self.enabled:
            return False
        self.enabled = enabled
        if enabled:
            self.guard.request_resume()
        return True

    def reset(self) -> None:
        """uhat, h and the dither phase back to their initial values (EscVsLaw.reset)."""
        self.law.reset()

    def set_params(self, params: EscVsParams, *, j_timeout_s: float | None = None,
                   timeout_action: str | None = None, gap: GapPolicy | None = None) -> None:
        """Swap parameters between steps (state kept, see EscVsLaw.set_params)."""
        action = self.timeout_action if timeout_action is None else self._check_action(timeout_action)
        if gap is not None:
            self.gap = gap
        if j_timeout_s is not None:
            j_timeout_ns(j_timeout_s)
        self.law.set_params(params)
        if j_timeout_s is not None:
            self.guard.set_timeout(j_timeout_s)
        self.timeout_action = action

    def pop_events(self) -> list[GuardEvent]:
        """Guard events since the last call (oldest first)."""
        ev, self.events = self.events, []
        return ev

    # ------------------------------------------------------------------ output
    def step(self, t_ns: int) -> int:
        """One control output at node-clock time ``t_ns``; returns the state flags."""
        g = self.guard
        g.poll(t_ns)
        self._take_events()
        g.consume()
        law = self.law
        if not self.enabled:
            self.u[:] = 0.0
            self.cmd[:] = 0.0
            flags = FLAG_DISABLED | (FLAG_STALE if g.stale else 0)
        elif g.usable and (j_gap_ns := self._j_gap_ns(t_ns)) is not None:
            if self._wind_ns is None:                   # the gap's first step
                self.j_gaps += 1
                self.events.append(GuardEvent(EV_J_GAP, int(t_ns), ns_to_s(j_gap_ns)))
            self.u[:] = 0.0
            self.cmd[:] = 0.0
            self._wind_down(t_ns, g.latest)
            flags = FLAG_J_GAP
        elif g.usable:
            t_s = ns_to_s(t_ns)
            gap_ns = 0 if self._last_step_ns is None or not law.started else t_ns - self._last_step_ns
            # a J gap wound down (or a stale one) resumes at the next new J, not as a clock gap
            resume = g.take_resume() or self._wind_ns is not None
            if not resume and gap_ns > self.gap.max_step_ns:
                resume = True
                self.gaps += 1
                self.events.append(GuardEvent(EV_GAP, int(t_ns), ns_to_s(gap_ns)))
            if resume:
                if self.gap.resume_phase == "last_j" and self._last_j_ns is not None and law.started:
                    gap_ns = t_ns - self._last_j_ns
                self._resume(t_s, g.value, gap_ns)
            law.step(t_s, g.latest)
            self._last_step_ns = int(t_ns)
            if g.good != self._good_seen:
                self._good_seen = g.good
                self._last_j_ns = int(t_ns)
            self._wind_ns = None
            self.u[:] = law.u
            self.cmd[:] = law.command
            flags = law.last_flags
        elif not law.started:
            self.u[:] = 0.0
            self.cmd[:] = 0.0
            flags = FLAG_NOT_STARTED | (FLAG_STALE if g.stale else 0)
        else:
            sat = safe_output(self.timeout_action, law.params, law.uhat_axis, self.u, self.cmd)
            flags = FLAG_STALE | (FLAG_SATURATED if sat else 0)
            if self._winds:
                self._wind_down(t_ns, g.latest)
        if g.received and not math.isfinite(g.latest):
            flags |= FLAG_NONFINITE_J      # the latest J is non-finite (held, or stale output)
        self.flags = flags
        return flags

    @property
    def _winds(self) -> bool:
        """A J gap or a stale J winds the dither down: ``resume_phase`` last_j with
        ``timeout_action`` zero."""
        return self.gap.resume_phase == "last_j" and self.timeout_action == "zero"

    def _j_gap_ns(self, t_ns: int) -> int | None:
        """The time since the law's last step with a new J [ns] while no new J came since and it
        is more than ``max_step_s`` (a J gap; only where :attr:`_winds`), else None."""
        if not self._winds or self._last_j_ns is None or not self.law.started or self.guard.good != self._good_seen:
            return None
        gap_ns = t_ns - self._last_j_ns
        return gap_ns if gap_ns > self.gap.max_step_ns else None

    def _wind_down(self, t_ns: int, J: float) -> None:
        """``resume_phase`` last_j in a J gap or while stale: each axis whose channel has not yet
        completed a whole number of dither periods since the last new J gets the law's output on
        the held J (the law steps on); the others keep the safe output (zero)."""
        last_j_ns = self._last_j_ns
        if last_j_ns is None:
            return
        if self._wind_ns is None:
            self._wind_ns = int(t_ns)
        law = self.law
        p = law.params
        t_s = ns_to_s(t_ns)
        if not wind_active(t_s, ns_to_s(last_j_ns), ns_to_s(self._wind_ns), p.omegas, self._wind_on):
            return
        law.step(t_s, J)
        on = self._wind_on[p.channel_index] != 0.0
        self.u[on] = law.u[on]
        self.cmd[on] = law.command[on]

    def _resume(self, t_s: float, J: float, gap_ns: int) -> None:
        """Apply the resume policy for a gap of ``gap_ns`` and restart the law's J hold at ``t_s``."""
        self.resumes += 1
        law = self.law
        gap_s = ns_to_s(max(0, gap_ns))
        pol = self.gap
        if pol.resume_policy == "reseed":
            law.reset()                 # the next step starts the law anew (phase 0 at t_s)
            return
        if pol.resume_policy == "decay":
            law.decay(math.exp(-gap_s / pol.resume_decay_s))
        if pol.resume_rephase:
            law.rephase(gap_s)
        law.resume(t_s, J)

    def zero(self) -> None:
        """Set the outputs to zero (e.g. for the final command at shutdown)."""
        self.u[:] = 0.0
        self.cmd[:] = 0.0

    # ------------------------------------------------------------------ internals
    def _take_events(self) -> None:
        for ev in self.guard.pop_events():
            if ev.kind == EV_CLOCK_RESET:
                self.law.reset()
                self._last_step_ns = None
            self.events.append(ev)
