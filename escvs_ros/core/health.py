# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Health statistics of the ESC-VS controller and their OK/WARN/ERROR evaluation (ROS-free).

The controller node publishes one ``diagnostic_msgs/DiagnosticStatus`` on ``/diagnostics``
every ``diagnostics_period_s`` (steady clock, so it keeps reporting when sim time stops); the
numbers come from :meth:`HealthMonitor.snapshot` and the level from :func:`evaluate`.

Window statistics (since the previous snapshot)
    ``achieved_rate_hz``   outputs per second of node-clock time (what the law sees; in sim
                           time, per simulated second). 0 if the node clock did not advance.
    ``wall_rate_hz``       outputs per second of steady-clock time.
    ``period_jitter_p99_s`` 99th percentile of ``|period - 1/rate_hz|`` over the window's
                           output periods (node clock); ``period_max_s`` the longest period.
    ``j_rate_hz``          good J messages per node-clock second.
    counts of J messages: received, non-finite, out of order, superseded (arrived and was
    replaced by a newer one before any step used it: J faster than the timer);
    steps with a saturated command / a clamped uhat / time going backwards / a stale output.
Totals since start are reported next to them (``*_total``).

Levels (thresholds are controller parameters ``diag_*``)
    ERROR: J stale (no good J for ``j_timeout_s``, or none at all); achieved rate below
    ``diag_rate_error_fraction * rate_hz``; jitter above ``diag_jitter_error_s``.
    WARN: disabled; waiting for the first J; J age above ``diag_j_age_warn_s``; rate below
    ``diag_rate_warn_fraction * rate_hz``; jitter above ``diag_jitter_warn_s``; non-finite or
    out-of-order J in the window; a clock reset in the window; command saturated or uhat
    clamped in more than ``diag_saturation_warn_fraction`` of the window's steps; node clock
    not advancing (sim time stopped).
    OK otherwise. The message lists every reason, errors first.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from escvs_ros.core.law import FLAG_NONFINITE_J, FLAG_SATURATED, FLAG_TIME_BACKWARDS, FLAG_UHAT_CLAMPED
from escvs_ros.core.safety import FLAG_STALE, GOOD, NONFINITE, OUT_OF_ORDER, WAITING, GuardedLaw
from escvs_ros.util.timeconv import ns_to_s

OK_LEVEL, WARN_LEVEL, ERROR_LEVEL = 0, 1, 2
LEVEL_NAMES = {OK_LEVEL: "OK", WARN_LEVEL: "WARN", ERROR_LEVEL: "ERROR"}

#: Step counters kept by :class:`HealthMonitor` (state flag bit -> name).
STEP_COUNTERS = ((FLAG_NONFINITE_J, "nonfinite_j"), (FLAG_UHAT_CLAMPED, "uhat_clamped"),
                 (FLAG_SATURATED, "saturated"), (FLAG_TIME_BACKWARDS, "time_backwards"),
                 (FLAG_STALE, "stale"))

#: Most output periods kept per window (bounded memory for long windows at high rates).
MAX_PERIODS = 200_000


@dataclass(frozen=True)
class HealthThresholds:
    """Thresholds of :func:`evaluate` (controller parameters ``diag_*``)."""

    rate_warn_fraction: float = 0.8
    rate_error_fraction: float = 0.5
    jitter_warn_s: float = 0.005
    jitter_error_s: float = 0.05
    j_age_warn_s: float = 0.1
    saturation_warn_fraction: float = 0.1


class HealthMonitor:
    """Collects per-output and per-J statistics between two snapshots.

    Step counters count *control steps*, i.e. outputs at a node-clock time different from the
    previous output's (a lockstep re-send of J_k re-runs step k at the same time and is not
    counted twice), so they are identical for duplicate samples.
    """

    def __init__(self, rate_hz: float, now_ns: int, wall_ns: int) -> None:
        self.rate_hz = float(rate_hz)
        self._last_t: int | None = None
        self.totals = {name: 0 for _, name in STEP_COUNTERS}
        self.outputs_total = 0
        self._last_good_wall: int | None = None
        self._resets_seen = 0
        self._new_window(now_ns, wall_ns)

    def set_rate(self, rate_hz: float) -> None:
        """New nominal rate (the jitter statistic restarts with the next window)."""
        self.rate_hz = float(rate_hz)
        self._periods.clear()
        self._last_t = None

    def _new_window(self, now_ns: int, wall_ns: int) -> None:
        self._w_start = int(now_ns)
        self._w_wall = int(wall_ns)
        self._periods: list[int] = []
        self._w_outputs = 0
        self._w = {name: 0 for _, name in STEP_COUNTERS}
        self._w_j = {GOOD: 0, NONFINITE: 0, OUT_OF_ORDER: 0}

    # ------------------------------------------------------------------ inputs
    def on_j(self, verdict: str, wall_ns: int) -> None:
        """A J message with this verdict arrived (steady-clock time ``wall_ns``)."""
        self._w_j[verdict] = self._w_j.get(verdict, 0) + 1
        if verdict == GOOD:
            self._last_good_wall = int(wall_ns)

    def on_output(self, t_ns: int, flags: int) -> None:
        """An output was published at node-clock time ``t_ns`` with these state flags."""
        self.outputs_total += 1
        self._w_outputs += 1
        last = self._last_t
        if last is not None and t_ns > last and len(self._periods) < MAX_PERIODS:
            self._periods.append(t_ns - last)
        if last is None or t_ns != last:
            if flags:
                for bit, name in STEP_COUNTERS:
                    if flags & bit:
                        self.totals[name] += 1
                        self._w[name] += 1
        self._last_t = t_ns

    # ------------------------------------------------------------------ output
    def snapshot(self, now_ns: int, wall_ns: int, core: GuardedLaw, *, trigger: str = "timer",
                 extra: dict[str, Any] | None = None) -> dict[str, Any]:
        """Statistics of the window ending now (a new window starts)."""
        g = core.guard
        span_ns = int(now_ns) - self._w_start
        wall_span = max(0, int(wall_ns) - self._w_wall)
        span_s = ns_to_s(span_ns) if span_ns > 0 else 0.0
        n_out = self._w_outputs
        nominal = 1e9 / self.rate_hz
        if self._periods:
            per = np.asarray(self._periods, dtype=np.float64)
            jitter = float(np.percentile(np.abs(per - nominal), 99.0)) / 1e9
            pmax = float(per.max()) / 1e9
        else:
            jitter = 0.0
            pmax = 0.0
        steps = max(1, n_out)
        snap: dict[str, Any] = {
            "state": g.state,
            "enabled": core.enabled,
            "stale": g.stale,
            "trigger": trigger,
            "timeout_action": core.timeout_action,
            "target_rate_hz": self.rate_hz,
            "achieved_rate_hz": (n_out / span_s) if span_s > 0 else 0.0,
            "wall_rate_hz": (n_out / (wall_span / 1e9)) if wall_span > 0 else 0.0,
            "node_clock_advancing": span_ns > 0,
            "window_s": span_s,
            "window_wall_s": wall_span / 1e9,
            "outputs": n_out,
            "period_jitter_p99_s": jitter,
            "period_max_s": pmax,
            "j_timeout_s": ns_to_s(g.timeout_ns),
            "j_age_s": g.age_s,
            "j_age_wall_s": ((int(wall_ns) - self._last_good_wall) / 1e9
                             if self._last_good_wall is not None else math.inf),
            "j_rate_hz": (self._w_j[GOOD] / span_s) if span_s > 0 else 0.0,
            "j_good": self._w_j[GOOD],
            "j_nonfinite": self._w_j[NONFINITE],
            "j_out_of_order": self._w_j[OUT_OF_ORDER],
            "j_received_total": g.received,
            "j_good_total": g.good,
            "j_nonfinite_total": g.nonfinite,
            "j_out_of_order_total": g.out_of_order,
            "j_superseded_total": g.superseded,
            "clock_resets_total": g.clock_resets,
            "stale_episodes_total": g.stale_episodes,
            "uhat": core.law.uhat,
        }
        for _, name in STEP_COUNTERS:
            snap[f"{name}_steps"] = self._w[name]
            snap[f"{name}_steps_total"] = self.totals[name]
        snap["saturated_fraction"] = self._w["saturated"] / steps
        snap["uhat_clamped_fraction"] = self._w["uhat_clamped"] / steps
        snap["clock_resets"] = g.clock_resets - self._resets_seen
        self._resets_seen = g.clock_resets
        if extra:
            snap.update(extra)
        self._new_window(now_ns, wall_ns)
        return snap


def evaluate(snap: dict[str, Any], th: HealthThresholds) -> tuple[int, str]:
    """(level, message) of a snapshot: see the module docstring."""
    errors: list[str] = []
    warns: list[str] = []
    if snap["stale"]:
        if snap["j_good_total"] == 0 or snap["state"] == WAITING:
            errors.append(f"no J received (for {snap['j_age_s']:.2f} s; j_timeout_s = "
                          f"{snap['j_timeout_s']:g} s)")
        else:
            errors.append(f"J stale: no good J for {snap['j_age_s']:.2f} s (j_timeout_s = "
                          f"{snap['j_timeout_s']:g} s): {snap['timeout_action']} output")
    elif snap["state"] == WAITING:
        warns.append("waiting for the first J")
    elif snap["j_age_s"] > th.j_age_warn_s:
        warns.append(f"J age {snap['j_age_s']:.3f} s > {th.j_age_warn_s:g} s")
    if not snap["enabled"]:
        warns.append("disabled (~/enable): zero command")
    if not snap["node_clock_advancing"]:
        warns.append("node clock not advancing (sim time stopped?)")
    else:
        target = snap["target_rate_hz"]
        rate = snap["achieved_rate_hz"]
        if rate < th.rate_error_fraction * target:
            errors.append(f"rate {rate:.1f} Hz < {th.rate_error_fraction:g} x {target:g} Hz")
        elif rate < th.rate_warn_fraction * target:
            warns.append(f"rate {rate:.1f} Hz < {th.rate_warn_fraction:g} x {target:g} Hz")
        jit = snap["period_jitter_p99_s"]
        if jit > th.jitter_error_s:
            errors.append(f"period jitter p99 {jit * 1e3:.2f} ms > {th.jitter_error_s * 1e3:g} ms")
        elif jit > th.jitter_warn_s:
            warns.append(f"period jitter p99 {jit * 1e3:.2f} ms > {th.jitter_warn_s * 1e3:g} ms")
    if snap["j_nonfinite"]:
        warns.append(f"{snap['j_nonfinite']} non-finite J rejected")
    if snap["j_out_of_order"]:
        warns.append(f"{snap['j_out_of_order']} J out of order (clock went backwards)")
    if snap.get("clock_resets"):
        warns.append("node clock reset (jumped back): law restarted")
    if snap["saturated_fraction"] > th.saturation_warn_fraction:
        warns.append(f"command saturated in {100 * snap['saturated_fraction']:.0f}% of steps")
    if snap["uhat_clamped_fraction"] > th.saturation_warn_fraction:
        warns.append(f"uhat clamped in {100 * snap['uhat_clamped_fraction']:.0f}% of steps")
    level = ERROR_LEVEL if errors else WARN_LEVEL if warns else OK_LEVEL
    return level, "; ".join(errors + warns) if (errors or warns) else "running"
