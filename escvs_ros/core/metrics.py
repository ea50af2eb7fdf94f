# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Run metrics: one definition, used by ``escvs-sim`` (metrics.json) and the bag analysis.

Definitions (J is the clean objective J(x), not the measured one; times are sample times,
relative to the first sample, never interpolated between samples):

* ``J0``: J at the first sample.
* ``t_10pct_s`` / ``t_1pct_s``: time of the first sample with J < 0.1 J0 / 0.01 J0 (``None``
  if no sample is below; a crossing between two samples counts at the later one).
* ``metrics_span_s``: ``[0, T]``, the part of the run the metrics cover: T is the run's
  declared duration (``duration_s``), or, for a run that failed (the plant stopped it), the
  time of the failure ``failed_at_s``: the metrics of a failed run are those of the part
  before the failure, and say so.
* ``J_tail_mean`` / ``J_tail_max``: mean / max of J over the samples in the last 20 % of that
  span, ``[0.8 T, T]``; ``None`` if no sample lies there (a record that ends before its
  declared duration's tail is not given the tail of another window).
* ``J_final``: last J sample.
* ``failed_at_s``: ``None`` for a run that was not stopped, else the time it was stopped at.
* ``uhat_peak``: max |uhat|.
* ``command_peak``: per published axis, max |command|.
* ``final_state``: named state values at the last sample.
* ``diverged`` (:func:`flag_divergence`): a non-finite J, ``J_final > 10 J0``, or a run the
  plant stopped.

:func:`span_text` is the one way the tools print the span ("over 0-200 s", "over 0-43.57 s
(failed at 43.57 s)") beside a tail figure.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, MutableMapping, Sequence
from typing import Any

import numpy as np

TAIL_FRACTION = 0.2

#: ``J_final > DIVERGENCE_FACTOR * J0`` counts as divergence.
DIVERGENCE_FACTOR = 10.0

#: Metric keys holding samples of J (checked for non-finite values by :func:`flag_divergence`).
J_KEYS = ("J0", "J_final", "J_tail_mean", "J_tail_max")

CSV_FLOAT_FORMAT = "%.10g"
_CSV_CHUNK_ROWS = 50_000
#: Tolerance of the tail window's start [s] (sample times are integer ns converted to s).
_TIME_TOL_S = 1e-12


def _first_below(t: np.ndarray, J: np.ndarray, level: float) -> float | None:
    idx = np.flatnonzero(J < level)
    return None if idx.size == 0 else float(t[idx[0]] - t[0])


def j_metrics(t: np.ndarray, J: np.ndarray, *, duration_s: float | None = None,
              failed_at_s: float | None = None) -> dict[str, Any]:
    """The J-only metrics (see the module docstring).

    Args:
        t: sample times [s] (same length as J).
        J: clean objective samples.
        duration_s: declared run duration [s] (default: the record's span t[-1] - t[0]).
        failed_at_s: time [s] (same clock as t) at which the plant stopped the run; the span
            (and so the tail) then ends there.

    Returns:
        ``duration_s``, ``metrics_span_s``, ``failed_at_s``, ``J0``, ``t_10pct_s``,
        ``t_1pct_s``, ``J_tail_mean``, ``J_tail_max``, ``J_final``.

    Raises:
        ValueError: t and J of different lengths.
    """
    t = np.asarray(t, dtype=np.float64)
    J = np.asarray(J, dtype=np.float64)
    if t.shape != J.shape:
        raise ValueError(f"j_metrics: t has {t.size} samples, J {J.size}")
    fail = None if failed_at_s is None else float(failed_at_s)
    if J.size == 0:
        dur0 = float(duration_s) if duration_s is not None else 0.0
        return {"duration_s": dur0, "metrics_span_s": [0.0, 0.0 if fail is not None else dur0],
                "failed_at_s": fail, "J0": None, "t_10pct_s": None, "t_1pct_s": None,
                "J_tail_mean": None, "J_tail_max": None, "J_final": None}
    dur = float(duration_s) if duration_s is not None else float(t[-1] - t[0])
    span = dur if fail is None else max(0.0, min(dur, fail - float(t[0])))
    j0 = float(J[0])
    tail_start = t[0] + (1.0 - TAIL_FRACTION) * span
    tail = J[(t >= tail_start - _TIME_TOL_S) & (t <= t[0] + span + _TIME_TOL_S)]
    return {
        "duration_s": dur,
        "metrics_span_s": [0.0, span],
        "failed_at_s": fail,
        "J0": j0,
        "t_10pct_s": _first_below(t, J, 0.1 * j0),
        "t_1pct_s": _first_below(t, J, 0.01 * j0),
        "J_tail_mean": float(np.mean(tail)) if tail.size else None,
        "J_tail_max": float(np.max(tail)) if tail.size else None,
        "J_final": float(J[-1]),
    }


def compute_metrics(t: np.ndarray, J: np.ndarray, uhat: np.ndarray, command: np.ndarray, *,
                    axes: Sequence[str], duration_s: float | None = None,
                    final_state: Mapping[str, float] | None = None,
                    failed_at_s: float | None = None) -> dict[str, Any]:
    """All run metrics (see the module docstring).

    Args:
        t: sample times [s].
        J: clean objective samples.
        uhat: control estimate samples (same length as t or empty).
        command: (samples, n_axes) physical command.
        axes: wrench component of each command column (``none`` columns are skipped).
        duration_s: run duration [s] (default: t[-1] - t[0]).
        final_state: named state at the end.
        failed_at_s: time the plant stopped the run (see :func:`j_metrics`).
    """
    m = j_metrics(t, J, duration_s=duration_s, failed_at_s=failed_at_s)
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


def span_text(m: Mapping[str, Any]) -> str:
    """"over 0-T s" for the metrics ``m``, with "(failed at X s)" for a run the plant stopped."""
    span = m.get("metrics_span_s") or [0.0, m.get("duration_s") or 0.0]
    text = f"over {span[0]:g}-{span[1]:.4g} s"
    if m.get("failed_at_s") is not None:
        text += f" (failed at {float(m['failed_at_s']):.4g} s)"
    return text


def _is_nonfinite(v: Any) -> bool:
    return isinstance(v, (float, np.floating)) and not math.isfinite(float(v))


def flag_divergence(metrics: MutableMapping[str, Any], J: np.ndarray | None = None) -> bool:
    """Set ``metrics["diverged"]`` and return it.

    A run has diverged if any J value is non-finite (the J metrics ``J0``, ``J_final``,
    ``J_tail_mean``, ``J_tail_max`` and, when given, every sample of ``J``), if
    ``J_final > 10 * J0``, or if the plant stopped it (``failed_at_s`` set: its state became
    non-finite or singular; what was recorded before says nothing about convergence).
    Missing metrics (``None``, e.g. an empty run) are not divergence.
    """
    diverged = any(_is_nonfinite(metrics.get(k)) for k in J_KEYS)
    if metrics.get("failed_at_s") is not None:
        diverged = True
    if J is not None and np.asarray(J).size and not bool(np.all(np.isfinite(J))):
        diverged = True
    j0, jf = metrics.get("J0"), metrics.get("J_final")
    if (not diverged and j0 is not None and jf is not None
            and math.isfinite(float(j0)) and float(jf) > DIVERGENCE_FACTOR * float(j0)):
        diverged = True
    metrics["diverged"] = bool(diverged)
    return metrics["diverged"]
