# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""One trial: run the scenario batch with the offline simulator and score it.

Every run goes through :func:`escvs_ros.offline.sim.simulate` (the compiled closed loop that
``escvs-sim`` runs), so the metrics of a trial are exactly those ``escvs-sim`` reports for the
same files. Scores, over the batch, with ``Q`` the ``quantile`` (1.0: worst case):

* ``tail`` (default): ``Q(J_tail_mean/J0 + time_weight * t_10pct/duration)`` (``t_10pct`` never
  reached counts as 2 * duration);
* ``t1pct``: ``Q(t_1pct)`` [s] (never reached: see :func:`t1pct_score`, above the duration and
  growing with the tail, so that the search still sees a slope);
* ``settle``: ``Q(t_settle_1pct)`` [s], the time from which J stays below 1 % of J0 to the end
  of the run (a first crossing followed by a re-rise does not count; never settled: as
  ``t1pct``, above the duration);
* ``multi``: the pair ``(Q(t_1pct score), Q(J_tail_mean/J0))``, both minimised (Pareto front).

Constraints (feasible when <= 0; Optuna constraints, not penalties): peak wheel speed
(satellite), peak |command| per axis, and ``Q(J_tail_mean/J0)``, each against its limit.
A run whose J leaves ``prune_factor * J0`` or whose plant stops makes the trial hopeless.
A run *converges* (:func:`converged`) when it completes without diverging and ends with
``J_tail_mean/J0 < CONVERGED_TAIL`` (0.1).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from escvs_ros.offline.sim import Experiment, simulate
from escvs_ros.tuning.scenarios import Scenario

OBJECTIVES = ("tail", "t1pct", "settle", "multi")

#: A run converges when it completes, does not diverge and ``J_tail_mean / J0`` is below this
#: (its tail stays inside the 10 % band that ``t_10pct`` measures); escvs-tune's exit status
#: says whether the best set converges in every scenario.
CONVERGED_TAIL = 0.1


@dataclass(frozen=True)
class ObjectiveSettings:
    """What a trial minimises and what it must satisfy."""

    objective: str = "tail"
    quantile: float = 1.0
    time_weight: float = 0.02
    max_wheel_speed: float | None = None     # [rad/s], satellite only
    max_command: float | None = None         # [N or N m], every published axis
    max_tail: float | None = None            # on Q(J_tail_mean / J0)
    prune_factor: float = 10.0               # J > prune_factor * J0 in a run: hopeless

    def describe(self) -> dict[str, Any]:
        return dict(self.__dict__)

    @property
    def n_objectives(self) -> int:
        return 2 if self.objective == "multi" else 1

    @property
    def directions(self) -> list[str]:
        return ["minimize"] * self.n_objectives

    def constraint_names(self) -> list[str]:
        out = []
        if self.max_wheel_speed is not None:
            out.append("wheel_speed_peak")
        if self.max_command is not None:
            out.append("command_peak")
        if self.max_tail is not None:
            out.append("tail")
        return out


def run_metrics(exp: Experiment, record_every: int = 1) -> dict[str, Any]:
    """Simulate one run and return the metrics the tuner uses (plus escvs-sim's own)."""
    r = simulate(exp, record_every=record_every)
    m = r.metrics()
    J = r.J
    finite = bool(J.size and np.all(np.isfinite(J)))
    j0 = m["J0"]
    out: dict[str, Any] = {
        "J0": j0, "t_10pct_s": m["t_10pct_s"], "t_1pct_s": m["t_1pct_s"],
        "J_tail_mean": m["J_tail_mean"], "J_tail_max": m["J_tail_max"], "J_final": m["J_final"],
        "uhat_peak": m["uhat_peak"], "completed": r.completed, "error": r.error, "finite": finite,
        "diverged": m["diverged"], "failed_at_s": m["failed_at_s"], "metrics_span_s": m["metrics_span_s"],
        "J_peak_over_J0": float(np.max(J) / j0) if finite and j0 else math.inf,
        "command_peak_max": max(m["command_peak"].values()) if m["command_peak"] else 0.0,
        "t_settle_1pct_s": settle_time(r.t, J, 0.01 * j0) if finite and j0 else None,
    }
    ok = finite and r.completed and j0 and out["J_tail_mean"] is not None and math.isfinite(out["J_tail_mean"])
    out["tail_over_J0"] = float(out["J_tail_mean"] / j0) if ok else math.inf
    if exp.system == "satellite" and len(r.x):
        idx = [r.state_names.index(n) for n in ("Wrw_x", "Wrw_y", "Wrw_z")]
        out["wheel_speed_peak"] = float(np.max(np.abs(r.x[:, idx])))
    return out


def converged(m: Mapping[str, Any]) -> bool:
    """True if the run (metrics of :func:`run_metrics` or escvs-sim's) completed, did not diverge
    and has ``J_tail_mean / J0 < CONVERGED_TAIL``."""
    j0, tail = m.get("J0"), m.get("J_tail_mean")
    if not m.get("completed") or m.get("diverged") or j0 is None or tail is None or not j0:
        return False
    r = float(tail) / float(j0)
    return math.isfinite(r) and r < CONVERGED_TAIL


def quantile(values: Sequence[float], q: float) -> float:
    """``q``-quantile (linear interpolation; inf propagates as the upper values)."""
    a = np.sort(np.asarray(values, dtype=np.float64))
    if q >= 1.0:
        return float(a[-1])
    a = np.where(np.isfinite(a), a, 1e300)
    v = float(np.quantile(a, q))
    return math.inf if v >= 1e300 else v


def _t(v: float | None, duration: float) -> float:
    return 2.0 * duration if v is None else float(v)


def settle_time(t: np.ndarray, J: np.ndarray, level: float) -> float | None:
    """The time [s] from which ``J < level`` holds to the end of the record, relative to the
    first sample (as ``t_1pct_s``): the time of the sample after the last one at or above
    ``level`` (0.0 if J is below from the first sample; None if the last sample is not below,
    or the record is empty). A non-finite J counts as not below."""
    t = np.asarray(t, dtype=np.float64)
    J = np.asarray(J, dtype=np.float64)
    if J.size == 0:
        return None
    above = np.nonzero(~(J < level))[0]
    if not len(above):
        return 0.0
    if above[-1] == len(J) - 1:
        return None
    return float(t[above[-1] + 1] - t[0])


def settle_score(m: Mapping[str, Any], duration: float) -> float:
    """t_settle_1pct [s]; a run that does not end below 1 % of J0 scores as in :func:`t1pct_score`."""
    if m.get("t_settle_1pct_s") is not None:
        return float(m["t_settle_1pct_s"])
    return t1pct_score({**m, "t_1pct_s": None}, duration)


def t1pct_score(m: Mapping[str, Any], duration: float) -> float:
    """t_1pct [s]; a run that never gets below 1 % of J0 scores
    ``duration * (1 + log10(100 * J_tail_mean/J0))`` (> duration, and smaller the closer it gets)."""
    if m["t_1pct_s"] is not None:
        return float(m["t_1pct_s"])
    tail = m["tail_over_J0"]
    if not math.isfinite(tail):
        return math.inf
    return duration * (1.0 + math.log10(max(100.0 * tail, 1.0)))


def run_score(m: Mapping[str, Any], s: ObjectiveSettings, duration: float) -> float:
    """Score of one run for the single objectives (lower is better)."""
    if s.objective == "t1pct":
        return t1pct_score(m, duration)
    if s.objective == "settle":
        return settle_score(m, duration)
    return m["tail_over_J0"] + s.time_weight * _t(m["t_10pct_s"], duration) / duration


def is_hopeless(m: Mapping[str, Any], s: ObjectiveSettings) -> bool:
    """J left prune_factor * J0, went non-finite, or the plant stopped."""
    return (not m["completed"]) or (not m["finite"]) or m["J_peak_over_J0"] > s.prune_factor


def aggregate(per_run: Sequence[Mapping[str, Any]], s: ObjectiveSettings, duration: float) -> dict[str, Any]:
    """Batch summary: objective value(s), constraint values and the headline figures."""
    q = s.quantile
    tails = [m["tail_over_J0"] for m in per_run]
    t1 = [t1pct_score(m, duration) for m in per_run]
    t10 = [_t(m["t_10pct_s"], duration) for m in per_run]
    agg: dict[str, Any] = {
        "tail_q": quantile(tails, q), "tail_worst": max(tails), "tail_max_worst": max(
            (m["J_tail_max"] / m["J0"]) if m["finite"] and m["J0"] else math.inf for m in per_run),
        "t1pct_q": quantile(t1, q), "t1pct_worst": max(t1), "t10pct_q": quantile(t10, q),
        "t_settle_worst": max(settle_score(m, duration) for m in per_run),
        "command_peak_worst": max(m["command_peak_max"] for m in per_run),
    }
    if all("wheel_speed_peak" in m for m in per_run):
        agg["wheel_speed_peak_worst"] = max(m["wheel_speed_peak"] for m in per_run)
    if s.objective == "multi":
        values = [agg["t1pct_q"], agg["tail_q"]]
    else:
        values = [quantile([run_score(m, s, duration) for m in per_run], q)]
    cons = []
    if s.max_wheel_speed is not None:
        cons.append(agg.get("wheel_speed_peak_worst", 0.0) - s.max_wheel_speed)
    if s.max_command is not None:
        cons.append(agg["command_peak_worst"] - s.max_command)
    if s.max_tail is not None:
        cons.append(agg["tail_q"] - s.max_tail)
    # Optuna needs finite numbers: cap
    agg["values"] = [min(float(v), 1e12) for v in values]
    agg["constraints"] = [min(float(c), 1e12) for c in cons]
    agg["feasible"] = all(c <= 0.0 for c in cons)
    return agg


def experiment_for(base: Experiment, controller: Mapping[str, Any], sc: Scenario, duration_s: float,
                   noise_distribution: str) -> Experiment:
    """The experiment of one scenario with the controller overrides (same as ``escvs-sim
    best.yaml scenario.yaml``)."""
    return base.with_overrides(duration_s=duration_s, delay_s=sc.delay_s, noise_std=sc.noise_std, seed=sc.seed,
                               noise_distribution=noise_distribution, controller=dict(controller),
                               plant={**dict(sc.plant), "duration_s": float(duration_s)})
