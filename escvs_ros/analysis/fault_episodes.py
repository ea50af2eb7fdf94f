# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Fault episodes of a recorded run: gaps in the J and command streams, J dropouts, and the time
the loop took to recover after each (ROS-free).

An episode is one of

* ``J gap``: consecutive J samples further apart than the gap threshold (the plant or the
  measurement chain stalled, or a dropout that publishes nothing, in real time);
* ``command gap``: the same on the controller's command (the controller stalled);
* ``J dropout``: a run of non-finite J samples on the controller's input (a dropout in
  lockstep, where the fault injector publishes NaN; or a NaN/inf flood).

The gap threshold of a stream is ``max(min_gap_s, gap_factor * median sample interval)``
(defaults 50 ms and 10). Times are seconds from the run's first J sample. After an episode
ending at ``end``, **recovery** is the first time ``t >= end`` at which J is below
``recover_fraction`` (1 %) of J0: ``recover_s = t - end`` (0 if it never rose above);
``None`` if J is not below it again before the data end. ``J_peak/J0`` is the peak of J from
the episode's start to that time (to the data end without recovery).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

#: Episode kinds.
J_GAP = "J gap"
COMMAND_GAP = "command gap"
J_DROPOUT = "J dropout"


def stream_gaps(t_s: np.ndarray, *, min_gap_s: float = 0.05, gap_factor: float = 10.0) -> list[tuple[float, float]]:
    """(start, length) [s] of each interval between consecutive times longer than the threshold."""
    t = np.asarray(t_s, dtype=np.float64)
    if t.size < 3:
        return []
    d = np.diff(t)
    thr = max(min_gap_s, gap_factor * float(np.median(d)))
    idx = np.flatnonzero(d > thr)
    return [(float(t[i]), float(d[i])) for i in idx]


def nonfinite_runs(t_s: np.ndarray, values: np.ndarray) -> list[tuple[float, float]]:
    """(start, length) [s] of each run of non-finite values (length: to the next finite sample)."""
    t = np.asarray(t_s, dtype=np.float64)
    bad = ~np.isfinite(np.asarray(values, dtype=np.float64))
    out = []
    i = 0
    n = bad.size
    while i < n:
        if bad[i]:
            j = i
            while j < n and bad[j]:
                j += 1
            end = t[j] if j < n else t[-1]
            out.append((float(t[i]), float(end - t[i])))
            i = j
        else:
            i += 1
    return out


def find_episodes(t_s: np.ndarray, J: np.ndarray, *, j_times_s: np.ndarray | None = None,
                  command_times_s: np.ndarray | None = None,
                  measured: tuple[np.ndarray, np.ndarray] | None = None, min_gap_s: float = 0.05,
                  gap_factor: float = 10.0, recover_fraction: float = 0.01) -> list[dict[str, Any]]:
    """The episodes of a run (sorted by start) with their recovery times.

    Args:
        t_s, J: the clean objective on its time grid (for J0 and the recovery).
        j_times_s: arrival times of the J samples (default ``t_s``).
        command_times_s: arrival times of the commands (None: no command stream).
        measured: (times, values) of the controller's J input: its non-finite runs, and its
            gaps that J's own gaps cover less than half of, are dropouts.
    """
    eps: list[dict[str, Any]] = []
    for kind, times in ((J_GAP, t_s if j_times_s is None else j_times_s), (COMMAND_GAP, command_times_s)):
        if times is not None:
            eps += [{"kind": kind, "start_s": a, "length_s": d}
                    for a, d in stream_gaps(times, min_gap_s=min_gap_s, gap_factor=gap_factor)]
    if measured is not None:
        drops = nonfinite_runs(*measured)
        # a gap of the controller's input that is not a gap of J itself: a dropout that
        # publishes nothing (real time). A loaded machine can add a short J gap inside a
        # dropout; the input's gap is J's own only when J's gaps cover at least half of it.
        jg = [(e["start_s"], e["start_s"] + e["length_s"]) for e in eps if e["kind"] == J_GAP]
        for a, d in stream_gaps(measured[0], min_gap_s=min_gap_s, gap_factor=gap_factor):
            covered = sum(max(0.0, min(a + d, b1) - max(a, a1)) for a1, b1 in jg)
            if covered < 0.5 * d:
                drops.append((a, d))
        eps += [{"kind": J_DROPOUT, "start_s": a, "length_s": d} for a, d in drops]
    eps.sort(key=lambda e: e["start_s"])
    add_recovery(eps, t_s, J, recover_fraction=recover_fraction)
    return eps


def add_recovery(eps: Sequence[dict[str, Any]], t_s: np.ndarray, J: np.ndarray, *,
                 recover_fraction: float = 0.01) -> None:
    """Set ``recover_s`` and ``J_peak/J0`` (see the module docstring) on each episode, in place."""
    t = np.asarray(t_s, dtype=np.float64)
    j = np.asarray(J, dtype=np.float64)
    if t.size == 0:
        return
    j0 = float(j[0])
    level = recover_fraction * j0
    for e in eps:
        end = e["start_s"] + e["length_s"]
        after = np.flatnonzero((t >= end) & (j < level))
        e["recover_s"] = float(t[after[0]] - end) if after.size else None
        stop = t[after[0]] if after.size else np.inf
        win = (t >= e["start_s"]) & (t <= stop)
        e["J_peak/J0"] = float(np.nanmax(j[win]) / j0) if win.any() and j0 else None


def episodes_markdown(by_bag: Mapping[str, Sequence[Mapping[str, Any]]]) -> str:
    """A markdown table of the episodes of each bag ('' when there are none)."""
    rows = [(b, e) for b, eps in by_bag.items() for e in eps]
    if not rows:
        return ""

    def f(v: Any) -> str:
        return "-" if v is None else (f"{v:.4g}" if isinstance(v, float) else str(v))

    lines = ["## Fault episodes", "", "| bag | kind | start [s] | length [s] | recovery below 1 % J0 [s] | "
             "J peak / J0 |", "|---|---|---|---|---|---|"]
    for b, e in rows:
        lines.append(f"| {b} | {e['kind']} | {f(e['start_s'])} | {f(e['length_s'])} | "
                     f"{f(e.get('recover_s'))} | {f(e.get('J_peak/J0'))} |")
    return "\n".join(lines) + "\n"
