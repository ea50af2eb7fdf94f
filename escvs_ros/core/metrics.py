# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Run metrics: one definition, used by ``escvs-sim`` (metrics.json) and the bag analysis.

Definitions (J is the clean objective J(x), not the measured one):

* ``J0``: J at the first sample.
* ``t_10pct_s`` / ``t_1pct_s``: first time J < 0.1 J0 / 0.01 J0, relative to the first sample
  (``None`` if never).
* ``J_tail_mean`` / ``J_tail_max``: mean / max of J over the last 20 % of the run duration.
* ``J_final``: last J sample.
* ``uhat_peak``: max |uhat|.
* ``command_peak``: per published axis, max |command|.
* ``final_state``: named state values at the last sample.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

TAIL_FRACTION = 0.2


def _first_below(t: np.ndarray, J: np.ndarray, level: float) -> float | None:
    idx = np.flatnonzero(J < level)
    return None if idx.size == 0 else float(t[idx[0]] - t[0])


def j_metrics(t: np.ndarray, J: np.ndarray, *, duration_s: float | None = None) -> dict[str, Any]:
    """The J-only metrics (J0, t_10pct_s, t_1pct_s, J_tail_mean, J_tail_max, J_final, duration_s)."""
    t = np.asarray(t, dtype=np.float64)[: len(J)]
    J = np.asarray(J, dtype=np.float64)
    if J.size == 0:
        return {"duration_s": 0.0, "J0": None, "t_10pct_s": None, "t_1pct_s": None,
                "J_tail_mean": None, "J_tail_max": None, "J_final": None}
    dur = float(duration_s) if duration_s is not None else float(t[-1] - t[0])
    j0 = float(J[0])
    tail_start = t[0] + (1.0 - TAIL_FRACTION) * dur
    tail = J[t >= tail_start - 1e-12]
    if tail.size == 0:
        tail = J[-1:]
    return {
        "duration_s": dur,
        "J0": j0,
        "t_10pct_s": _first_below(t, J, 0.1 * j0),
        "t_1pct_s": _first_below(t, J, 0.01 * j0),
        "J_tail_mean": float(np.mean(tail)),
        "J_tail_max": float(np.max(tail)),
        "J_final": float(J[-1]),
    }


def compute_metrics(t: np.ndarray, J: np.ndarray, uhat: np.ndarray, command: np.ndarray, *,
                    axes: Sequence[str], duration_s: float | None = None,
                    final_state: Mapping[str, float] | None = None) -> dict[str, Any]:
    """All run metrics (see the module docstring).

    Args:
        t: sample times [s].
        J: clean objective samples.
        uhat: control estimate samples (same length as t or empty).
        command: (samples, n_axes) physical command.
        axes: wrench component of each command column (``none`` columns are skipped).
        duration_s: run duration [s] (default: t[-1] - t[0]).
        final_state: named state at the end.
    """
    m = j_metrics(t, J, duration_s=duration_s)
    uhat = np.asarray(uhat, dtype=np.float64)
    m["uhat_peak"] = float(np.max(np.abs(uhat))) if uhat.size else None
    cmd = np.asarray(command, dtype=np.float64)
    peaks: dict[str, float] = {}
    if cmd.size:
        for i, a in enumerate(axes):
            if a != "none":
                peaks[a] = float(np.max(np.abs(cmd[:, i])))
    m["command_peak"] = peaks
    m["final_state"] = {k: float(v) for k, v in (final_state or {}).items()}
    return m


def ratio(a: float | None, b: float | None) -> float | None:
    """A / b, None if either is missing or b is 0."""
    if a is None or b is None or b == 0 or not math.isfinite(b):
        return None
    return a / b
