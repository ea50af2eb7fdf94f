# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""One recorded run in a bag: topic roles, segmentation, run records, samples and timing.

ROS-free (numpy + rosbags only). :func:`identify_topics` finds the roles of the topics (J chain,
command, controller and plant ``~/state``, /clock); :func:`read_run_info` and
:func:`read_run_end` read the run description and the run's own end record
(``escvs_run_end.json``, written by escvs-run); :func:`missing_samples`,
:func:`topic_completeness` count the samples a topic lacks; :func:`period_stats` and
:func:`estimate_delay` give the timing figures (period, jitter, measured delay).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from escvs_ros.analysis.bags import STATE_BATCH_TYPE, BagError, BagReader, TopicData, TopicInfo, read_topics
from escvs_ros.core.safety import FLAG_DISABLED, FLAG_NOT_STARTED, FLAG_STALE
from escvs_ros.schemas.recorder import CUSTOM_DATA_RUN, RUN_END_NAME, SIDECAR_NAME


# ============================================================================= run analysis
def _last(name: str) -> str:
    return name.rstrip("/").rsplit("/", 1)[-1]


def _plants() -> dict[str, Any]:
    try:
        from plant_sims import PLANTS

        return {c.NAME: c for c in PLANTS.values()}
    except Exception:  # noqa: BLE001
        return {}


@dataclass
class RunTopics:
    """Which bag topic plays which role."""

    J_true: str | None = None
    J_delayed: str | None = None
    J: str | None = None
    command: str | None = None
    controller_state: str | None = None
    plant_state: str | None = None
    system: str | None = None
    clock: str | None = None
    #: ``~/state_batch`` topics (one message per batch of steps; escvs_ros.ros.state_batch)
    controller_state_batch: str | None = None
    plant_state_batch: str | None = None


def identify_topics(topics: Mapping[str, TopicInfo], plant_names: Mapping[str, Sequence[str]] | None = None
                    ) -> RunTopics:
    """Assign roles to bag topics by name (last name component) and type."""
    rt = RunTopics()
    for name, ti in sorted(topics.items()):
        last = _last(name)
        parent = _last(name.rsplit("/", 1)[0]) if name.count("/") > 1 else ""
        if ti.msgtype == "std_msgs/msg/Float64":
            if last == "J_true" and rt.J_true is None:
                rt.J_true = name
            elif last == "J_delayed" and rt.J_delayed is None:
                rt.J_delayed = name
            elif last == "J" and rt.J is None:
                rt.J = name
        elif last == "command" and ti.msgtype in ("geometry_msgs/msg/WrenchStamped",
                                                  "geometry_msgs/msg/Vector3Stamped") and rt.command is None:
            rt.command = name
        elif ti.msgtype == "rosgraph_msgs/msg/Clock" and rt.clock is None:
            rt.clock = name
        elif ti.msgtype == "sensor_msgs/msg/JointState" and last == "state":
            if parent == "escvs_controller" and rt.controller_state is None:
                rt.controller_state = name
            else:
                for sysname, cls in _plants().items():
                    if parent == cls.NODE_NAME and rt.plant_state is None:
                        rt.plant_state, rt.system = name, sysname
        elif ti.msgtype == STATE_BATCH_TYPE and last == "state_batch":
            if parent == "escvs_controller" and rt.controller_state_batch is None:
                rt.controller_state_batch = name
            else:
                for sysname, cls in _plants().items():
                    if parent == cls.NODE_NAME and rt.plant_state_batch is None:
                        rt.plant_state_batch = name
                        rt.system = rt.system or sysname
    return rt


def clean_j_topic(roles: RunTopics) -> str | None:
    """The topic of the clean objective: J_true; without it (no injector in the chain) J."""
    if roles.J_true is not None:
        return roles.J_true
    if roles.J is not None and roles.J_delayed is None:
        return roles.J
    return None


def clean_j(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """(t [s] from the first sample, J) of a bag's clean objective (duplicate times dropped)."""
    reader = BagReader(path)
    topic = clean_j_topic(identify_topics(reader.topics))
    if topic is None:
        raise BagError(f"{path}: no J_true/J topic")
    td = read_topics(reader, [topic])[topic]
    ns, J = _dedupe(td.log_ns, td.cols.get("data", np.zeros(0)))
    return (ns - (ns[0] if ns.size else 0)) / 1e9, J


def _dedupe(t_ns: np.ndarray, *arrays: np.ndarray) -> tuple[np.ndarray, ...]:
    """Keep the first sample of every distinct time (input sorted by time)."""
    if t_ns.size == 0:
        return (t_ns, *arrays)
    keep = np.ones(t_ns.size, dtype=bool)
    keep[1:] = t_ns[1:] != t_ns[:-1]
    return (t_ns[keep], *(a[keep] for a in arrays))


def _by_stamp(td: TopicData) -> tuple[np.ndarray, np.ndarray]:
    """(sorted unique stamps, row index of their first occurrence)."""
    st = td.stamp_ns if td.stamp_ns is not None else td.log_ns
    order = np.argsort(st, kind="stable")
    sst = st[order]
    keep = np.ones(sst.size, dtype=bool)
    keep[1:] = sst[1:] != sst[:-1]
    return sst[keep], order[keep]


def _hold(src_ns: np.ndarray, y: np.ndarray, dst_ns: np.ndarray) -> np.ndarray:
    """Sample-and-hold ``y(src)`` at ``dst`` (latest at or before; NaN before the first)."""
    y = np.asarray(y, dtype=np.float64)
    if src_ns.size == 0:
        return np.full(dst_ns.size, np.nan)
    i = np.searchsorted(src_ns, dst_ns, side="right") - 1
    out = y[np.clip(i, 0, None)]
    return np.where(i >= 0, out, np.nan)


def period_stats(t_ns: np.ndarray, nominal_s: float | None = None) -> dict[str, Any]:
    """Rate and period statistics of event times (unique, sorted, ns)."""
    n = int(t_ns.size)
    if n < 2:
        return {"samples": n, "rate_hz": None, "period_p50_s": None, "period_p99_s": None,
                "jitter_p50_s": None, "jitter_p99_s": None, "period_max_s": None}
    per = np.diff(t_ns).astype(np.float64) / 1e9
    span = (int(t_ns[-1]) - int(t_ns[0])) / 1e9
    p50 = float(np.percentile(per, 50))
    nom = float(nominal_s) if nominal_s else p50
    jit = np.abs(per - nom)
    return {"samples": n, "rate_hz": (n - 1) / span if span > 0 else None,
            "period_p50_s": p50, "period_p99_s": float(np.percentile(per, 99)),
            "period_max_s": float(per.max()),
            "jitter_p50_s": float(np.percentile(jit, 50)), "jitter_p99_s": float(np.percentile(jit, 99)),
            "nominal_period_s": nom}


def missing_samples(t_ns: np.ndarray) -> int | None:
    """Missing samples of a (nearly) periodic series: span / median period + 1 - count."""
    if t_ns.size < 3:
        return None
    per = np.diff(t_ns)
    med = float(np.median(per))
    if med <= 0:
        return None
    expected = int(round((int(t_ns[-1]) - int(t_ns[0])) / med)) + 1
    return max(0, expected - int(t_ns.size))


def estimate_delay(t_ns: np.ndarray, clean: np.ndarray, meas_t_ns: np.ndarray, meas: np.ndarray, *,
                   max_lag_s: float = 2.0) -> dict[str, Any]:
    """Lag of ``meas`` behind ``clean`` (least squares over lags on the clean time grid).

    The measured series is first held onto the clean grid; the lag L (in samples) minimising the
    mean squared difference ``meas[i] - clean[i - L]`` is searched coarse-to-fine; the delay is
    L times the median sample period. Returns ``delay_s`` (None if undeterminable), ``lag_samples``,
    ``rms_residual`` (its root mean square difference) and ``dt_s``.
    """
    ok = np.isfinite(clean)
    if t_ns.size < 10 or meas_t_ns.size < 10:
        return {"delay_s": None, "lag_samples": None, "rms_residual": None, "dt_s": None}
    dt_ns = float(np.median(np.diff(t_ns)))
    m = _hold(meas_t_ns, meas, t_ns)
    c = np.where(ok, clean, np.nan)
    n = c.size
    max_lag = int(min(n // 2, max(1, round(max_lag_s * 1e9 / dt_ns))))

    def cost(lag: int) -> float:
        a = m[lag:]
        b = c[:n - lag]
        d = a - b
        d = d[np.isfinite(d)]
        return float(np.mean(d * d)) if d.size > n // 4 else math.inf

    step = max(1, max_lag // 200)
    lags = list(range(0, max_lag + 1, step))
    costs = [cost(L) for L in lags]
    best = lags[int(np.argmin(costs))]
    lo, hi = max(0, best - step), min(max_lag, best + step)
    fine = list(range(lo, hi + 1))
    fc = [cost(L) for L in fine]
    best = fine[int(np.argmin(fc))]
    bc = min(fc)
    return {"delay_s": best * dt_ns / 1e9 if math.isfinite(bc) else None, "lag_samples": int(best),
            "rms_residual": math.sqrt(bc) if math.isfinite(bc) else None, "dt_s": dt_ns / 1e9,
            "max_lag_s": max_lag * dt_ns / 1e9}


#: ``~/state`` flag bits of an output that used no J (not started, stale safe output, disabled):
#: its ``J_used`` is the law's placeholder, not a sample.
NO_J_FLAGS = FLAG_NOT_STARTED | FLAG_STALE | FLAG_DISABLED


def loop_latency(plant_ns: np.ndarray, plant_j: np.ndarray, ctrl_ns: np.ndarray,
                 ctrl_j: np.ndarray, ctrl_flags: np.ndarray | None = None) -> dict[str, Any]:
    """Age of the J each controller output used [s]: the output's stamp minus the stamp of the
    plant sample whose J it used.

    The controller's ``~/state`` carries ``J_used`` and the output's stamp; the plant's
    ``~/state`` carries the stamp of each J it published. An output is matched to the latest
    plant sample, not after it, with exactly the same J (bit for bit: the controller uses the
    published float). With a delay injector the matched sample is older by the injected delay;
    with noise no J matches (``matched`` 0). In lockstep every output is stamped with the J's own
    step, so the figures are 0 there by construction; in real time they are the loop's latency:
    DDS transport, executor wake-up, and (timer trigger) the time J waited for the next tick.
    ``unmatched`` counts the outputs that used a finite J but match no plant sample, among those
    stamped at least the largest matched age after the plant's first recorded sample (earlier
    outputs may use a J sent before the recorder subscribed): without injectors it is 0.
    With ``ctrl_flags`` (the outputs' ``flags``), the outputs that used no J (:data:`NO_J_FLAGS`:
    before the first J, the stale safe output, disabled) are left out and counted in ``no_j``:
    under load a controller's first J can arrive after the plant's first recorded sample, and
    the placeholder ``J_used`` of the outputs before it matches nothing.
    """
    no_j = 0
    if ctrl_flags is not None:
        fl = np.where(np.isfinite(ctrl_flags), ctrl_flags, 0).astype(np.int64)
        used = (fl & NO_J_FLAGS) == 0
        no_j = int(np.count_nonzero(~used))
        ctrl_ns, ctrl_j = ctrl_ns[used], ctrl_j[used]
    empty = {"p50_s": None, "p99_s": None, "max_s": None, "matched": 0, "outputs": int(ctrl_ns.size),
             "unmatched": None, "no_j": no_j}
    if plant_ns.size == 0 or ctrl_ns.size == 0:
        return empty
    po = np.argsort(plant_ns, kind="stable")
    p_ns, p_j = plant_ns[po], plant_j[po]
    co = np.argsort(ctrl_ns, kind="stable")
    latest: dict[float, int] = {}
    ages = []
    unmatched_at = []
    i = 0
    for c, j in zip(ctrl_ns[co].tolist(), ctrl_j[co].tolist()):
        while i < p_ns.size and p_ns[i] <= c:
            latest[float(p_j[i])] = int(p_ns[i])
            i += 1
        s = latest.get(j)
        if s is not None:
            ages.append(c - s)
        elif math.isfinite(j):
            unmatched_at.append(c)
    if not ages:
        return {**empty, "unmatched": len(unmatched_at)}
    a = np.asarray(ages, dtype=np.float64) / 1e9
    settled = int(p_ns[0]) + int(max(ages))
    return {"p50_s": float(np.percentile(a, 50)), "p99_s": float(np.percentile(a, 99)),
            "max_s": float(a.max()), "matched": len(ages), "outputs": int(ctrl_ns.size),
            "unmatched": sum(1 for c in unmatched_at if c >= settled), "no_j": no_j}


def read_run_info(path: str | Path, reader: BagReader | None = None) -> dict[str, Any] | None:
    """The run description: ``<bag>/escvs_run.json``, else the metadata custom_data, else None."""
    path = Path(path)
    for p in (path / SIDECAR_NAME, path.parent / f"{path.name}.{SIDECAR_NAME}"):
        if p.exists():
            try:
                return json.loads(p.read_text())
            except ValueError:
                pass
    if reader is not None and CUSTOM_DATA_RUN in reader.custom_data:
        try:
            return json.loads(reader.custom_data[CUSTOM_DATA_RUN])
        except ValueError:
            return None
    return None


def read_run_end(path: str | Path) -> dict[str, Any] | None:
    """The run's end record ``<bag>/escvs_run_end.json`` written by escvs-run after the run
    (``completed``, ``plant_error``, ``plant_summary``, ``steps_expected`` ...), else None."""
    p = Path(path) / RUN_END_NAME
    if not p.exists():
        return None
    try:
        d = json.loads(p.read_text())
    except (OSError, ValueError):
        return None
    return d if isinstance(d, dict) else None


def topic_completeness(t_ns: np.ndarray, steps: int | None, dt_ns: int | None) -> int | None:
    """Missing samples of one topic: in a lockstep run of known length, the steps without a sample
    (``steps`` - distinct stamps) for a topic published every step; otherwise gaps in the series
    (:func:`missing_samples`; a decimated topic is judged against its own period)."""
    if steps and dt_ns and t_ns.size >= 2:
        per = float(np.median(np.diff(t_ns)))
        if abs(per - dt_ns) <= 0.01 * dt_ns:
            return max(0, int(steps) - int(np.unique(t_ns).size))
    if steps and t_ns.size < 2:
        return int(steps) - int(t_ns.size)
    return missing_samples(t_ns)
