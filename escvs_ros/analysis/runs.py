# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""One recorded run in a bag: topic roles, segmentation, run records, samples and timing.

ROS-free (numpy + rosbags only). :func:`identify_topics` finds the roles of the topics (J chain,
command, controller and plant ``~/state``, /clock); :func:`read_run_info` and
:func:`read_run_end` read the run description and the run's own end record
(``escvs_run_end.json``, written by escvs-run); :func:`missing_samples`,
:func:`topic_completeness` count the samples a topic lacks; :func:`period_stats` and
:func:`estimate_delay` give the timing figures (period, jitter, measured delay);
:func:`recording_coverage` finds the spans of the run a recording lacks at its start and end,
:func:`coverage_labels` the metrics that need them.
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
#: The command in the ros2_control shape (``command_type: float64_multi_array``): one entry per
#: joint on ``/<controller>/commands``, as a forward_command_controller takes it.
COMMAND_ARRAY_TYPE = "std_msgs/msg/Float64MultiArray"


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
        elif ti.msgtype == COMMAND_ARRAY_TYPE and last == "commands" and rt.command is None:
            rt.command = name                  # ros2_control shape: /<controller>/commands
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
    stamps, hit = matched_plant_stamps(plant_ns, plant_j, ctrl_ns, ctrl_j)
    unmatched = ~hit & np.isfinite(ctrl_j)
    if not hit.any():
        return {**empty, "unmatched": int(np.count_nonzero(unmatched))}
    ages = ctrl_ns[hit] - stamps[hit]
    a = ages.astype(np.float64) / 1e9
    settled = int(plant_ns.min()) + int(ages.max())
    return {"p50_s": float(np.percentile(a, 50)), "p99_s": float(np.percentile(a, 99)),
            "max_s": float(a.max()), "matched": int(np.count_nonzero(hit)), "outputs": int(ctrl_ns.size),
            "unmatched": int(np.count_nonzero(unmatched & (ctrl_ns >= settled))), "no_j": no_j}


def matched_plant_stamps(plant_ns: np.ndarray, plant_j: np.ndarray, at_ns: np.ndarray,
                         values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For each event (time ``at_ns`` [ns], a J ``values``), the stamp [ns] of the latest plant
    sample stamped at or before it whose J is bit for bit that value (the controller and the
    injectors pass the plant's floats on unchanged). Returns ``(stamps, hit)`` in the events'
    order; ``stamps`` is meaningful only where ``hit``."""
    po = np.argsort(plant_ns, kind="stable")
    p_ns, p_j = plant_ns[po], plant_j[po]
    eo = np.argsort(at_ns, kind="stable")
    latest: dict[float, int] = {}
    stamps = np.zeros(at_ns.size, dtype=np.int64)
    hit = np.zeros(at_ns.size, dtype=bool)
    i = 0
    for k, t, v in zip(eo.tolist(), at_ns[eo].tolist(), values[eo].tolist()):
        while i < p_ns.size and p_ns[i] <= t:
            latest[float(p_j[i])] = int(p_ns[i])
            i += 1
        st = latest.get(v)
        if st is not None:
            stamps[k] = st
            hit[k] = True
    return stamps, hit


def plant_times_of_samples(plant_ns: np.ndarray, plant_j: np.ndarray, recv_ns: np.ndarray,
                           values: np.ndarray, *, min_matched: float = 0.9) -> np.ndarray | None:
    """Times of an unstamped J stream [ns] from the plant's stamps instead of its reception times.

    A real-time bag stamps an unstamped topic (``J_faulty``, the fault injector's output) with its
    reception time, so a recorder starved just before a dropout stamps the last sample before it
    late and the dropout reads shorter than it was (seen: 0.32 s and 0.21 s for 0.5 s). Each
    sample whose value is bit for bit a J the plant published (an injector that delays or drops
    forwards the plant's own floats; noise matches nothing) gets the stamp of the latest plant
    sample with that J received at or before it; a sample that matches none (non-finite,
    outliers) gets its reception time less the median lag of the matched ones. None if fewer
    than ``min_matched`` of the finite samples match (noise on J): use the reception times.
    """
    if plant_ns.size == 0 or recv_ns.size == 0:
        return None
    out, hit = matched_plant_stamps(plant_ns, plant_j, recv_ns, values)
    finite = np.isfinite(values)
    if not finite.any() or np.count_nonzero(hit) < min_matched * np.count_nonzero(finite):
        return None
    lag = int(np.median(recv_ns[hit] - out[hit]))
    out[~hit] = recv_ns[~hit] - lag
    return out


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


def counts_run_ends(t_ns: np.ndarray, steps: int | None, dt_ns: int | None) -> bool:
    """True when :func:`topic_completeness` counts a topic against the run's steps (so its count
    includes the steps before the first and after the last sample): a lockstep run of known
    length and a topic published every step."""
    if not (steps and dt_ns and t_ns.size >= 2):
        return False
    per = float(np.median(np.diff(t_ns)))
    return abs(per - dt_ns) <= 0.01 * dt_ns


def topic_completeness(t_ns: np.ndarray, steps: int | None, dt_ns: int | None) -> int | None:
    """Missing samples of one topic: in a lockstep run of known length, the steps without a sample
    (``steps`` - distinct stamps) for a topic published every step; otherwise gaps in the series
    (:func:`missing_samples`; a decimated topic is judged against its own period)."""
    if counts_run_ends(t_ns, steps, dt_ns):
        return max(0, int(steps or 0) - int(np.unique(t_ns).size))
    if steps and t_ns.size < 2:
        return int(steps) - int(t_ns.size)
    return missing_samples(t_ns)


# ============================================================================= recording coverage
#: Header stamps below this are simulated time (a lockstep run's step grid starts at t = 0 on
#: /clock); above it they are wall-clock time (a real-time run). 10^15 ns is about 11.6 days.
SIM_TIME_LIMIT_NS = 10**15
#: Real time: a topic whose first sample comes this much later than the run's start (the
#: controller's first output), or whose last comes this much earlier than the run's end, lacks
#: that span: the larger of this [s] and 5 of its own periods (transport and start-up latency).
REALTIME_SLACK_S = 0.5
#: Metrics that need the first samples of the run / the last ones, by the topic role they read.
START_METRICS = {"J": ("J0", "t_10pct_s", "t_1pct_s", "duration_s", "samples"),
                 "controller_state": ("uhat_peak",), "command": ("command_peak",)}
END_METRICS = {"J": ("J_tail_mean", "J_tail_max", "J_final", "duration_s", "samples", "completed"),
               "controller_state": ("uhat_peak",), "command": ("command_peak",),
               "plant_state": ("final_state",)}


def is_sim_time(stamps_ns: Sequence[int] | np.ndarray) -> bool:
    """True when the stamps are simulated time (lockstep step grid from 0), see SIM_TIME_LIMIT_NS."""
    a = np.asarray(stamps_ns)
    return bool(a.size) and int(a.max()) < SIM_TIME_LIMIT_NS


def controller_start_seen(phase: np.ndarray, flags: np.ndarray | None, *, omega: float | None,
                          period_s: float | None) -> bool | None:
    """Whether a controller ``~/state`` series begins at the controller's first J (real time).

    The law restarts its dither phase ``omega (t - t0)`` at 0 with its first J, and the outputs
    before a J carry the ``not_started`` flag. So the recording saw the start of the run when the
    first recorded output is not started yet, or its phase is within 1.5 output periods of 0
    (without omega or the period: 0.2 rad). None: no sample.
    """
    if phase.size == 0:
        return None
    if flags is not None and flags.size and np.isfinite(flags[0]) and int(flags[0]) & FLAG_NOT_STARTED:
        return True
    thr = 1.5 * omega * period_s if (omega and period_s) else 0.2
    p0 = float(phase[0])
    return bool(math.isfinite(p0) and p0 <= thr)


def _floor_periods(span_ns: float, period_ns: float) -> int:
    return max(0, int(math.floor(span_ns / period_ns + 0.01))) if period_ns > 0 else 0


def recording_coverage(series: Mapping[str, np.ndarray], *, sim_time: bool, dt_ns: int | None,
                       steps_expected: int | None, duration_s: float | None,
                       run_start_ns: int | None, start_seen: bool | None,
                       first_seq: Mapping[str, int] | None = None) -> dict[str, Any]:
    """Per topic, the span of the run before its first and after its last recorded sample.

    ``series``: the sorted distinct sample times [ns] of each topic (header stamps; /clock's
    clock). Lockstep (``sim_time``): the run's first step is t = 0 and its last
    ``(steps_expected - 1) dt`` (the run-end record or the run description; without them the
    end is unknown). Real time: the run starts with the controller's first output
    (``run_start_ns``) when ``start_seen`` says the recording saw it (:func:`controller_start_seen`);
    it ends ``duration_s`` (the run-end record) after the earliest recorded sample (the plant
    publishes before the first J has gone round the loop), within :data:`REALTIME_SLACK_S`. A topic's
    missing samples count its own periods (median spacing; a decimated topic is judged against
    its own rate). Real time, a topic whose first recorded publication sequence number is known
    (``first_seq``, this package's recorder): its start is missing exactly the ``first_seq - 1``
    messages its publisher sent before the recorder's first, none when that is 1, however late
    after the controller's first output the publisher started (a plant that comes up after the
    controller published nothing before).

    Returns ``{"start": "recorded" | "missed" | "unknown", "end": ..., "topics": {name: {...}}}``;
    each topic has ``first_s``/``last_s`` (from the run's start when known, else from the bag's
    first sample), ``period_s``, ``start_missing_s``/``_samples`` and ``end_missing_s``/
    ``_samples`` (0 when covered, None when unknown).
    """
    firsts = [int(s[0]) for s in series.values() if s.size]
    if not firsts:
        return {"start": "unknown", "end": "unknown", "topics": {}}
    if sim_time:
        t_run0: int | None = 0
        t_run1: int | None = (int(steps_expected) - 1) * int(dt_ns) if (steps_expected and dt_ns) else None
        slack = 0.0
    else:
        t_run0 = int(run_start_ns) if (start_seen and run_start_ns is not None) else None
        # the run lasts duration_s from the plant's start, which may precede the controller's
        # first output (the plant publishes before the first J has gone round the loop)
        t_run1 = min(min(firsts), t_run0) + int(round(duration_s * 1e9)) \
            if (t_run0 is not None and duration_s) else None
        slack = REALTIME_SLACK_S * 1e9
    origin = t_run0 if t_run0 is not None else min(firsts)
    topics: dict[str, dict[str, Any]] = {}
    any_start = any_end = False
    for name, st in series.items():
        if st.size == 0:
            continue
        per = float(np.median(np.diff(st))) if st.size > 1 else float(dt_ns or 0)
        tol = max(slack, 5 * per) if not sim_time else 0.5 * per
        rec: dict[str, Any] = {"first_s": (int(st[0]) - origin) / 1e9, "last_s": (int(st[-1]) - origin) / 1e9,
                               "period_s": per / 1e9 if per else None}
        if t_run0 is None:
            rec["start_missing_s"], rec["start_missing_samples"] = None, None
            if not sim_time and start_seen is False:
                rec["start_missed"] = True        # span unknown: the run's start is not in the bag
                any_start = True
        elif not sim_time and first_seq and first_seq.get(name):
            before = int(first_seq[name]) - 1      # published before the recorder's first message
            rec["start_missing_s"], rec["start_missing_samples"] = before * per / 1e9, before
            rec["start_from"] = "publication sequence numbers"
            any_start = any_start or before > 0
        else:
            gap = int(st[0]) - t_run0
            if gap > tol:
                rec["start_missing_s"], rec["start_missing_samples"] = gap / 1e9, _floor_periods(gap, per)
                any_start = True
            else:
                rec["start_missing_s"], rec["start_missing_samples"] = 0.0, 0
        if t_run1 is None:
            rec["end_missing_s"], rec["end_missing_samples"] = None, None
        else:
            gap = t_run1 - int(st[-1])
            if gap > tol:
                rec["end_missing_s"], rec["end_missing_samples"] = gap / 1e9, _floor_periods(gap, per)
                any_end = True
            else:
                rec["end_missing_s"], rec["end_missing_samples"] = 0.0, 0
        topics[name] = rec
    start = "missed" if any_start else ("recorded" if t_run0 is not None else "unknown")
    end = "missed" if any_end else ("recorded" if t_run1 is not None else "unknown")
    return {"start": start, "end": end, "topics": topics,
            "run_start": "step 0 (t = 0)" if sim_time else
            ("the controller's first output" if t_run0 is not None else None)}


def coverage_labels(coverage: Mapping[str, Any], roles: Mapping[str, str | None]) -> dict[str, str]:
    """Label of every metric that needs a part of the run the bag lacks (or may lack).

    ``roles`` maps ``J``, ``controller_state``, ``command``, ``plant_state`` to the topic the
    metrics read. A metric is "recorded span ..." when its topic misses a known span at the
    needed end (the value is computed over what the bag holds, not over the run), "coverage
    unknown ..." when the bag cannot tell (no run-end record, no controller state), and absent
    from the result when its topics cover the run.
    """
    out: dict[str, str] = {}
    topics = coverage.get("topics") or {}
    for side, table in (("start", START_METRICS), ("end", END_METRICS)):
        for role, keys in table.items():
            name = roles.get(role)
            rec = topics.get(name) if name else None
            if rec is None:
                continue
            miss = rec.get(f"{side}_missing_s")
            if miss is None:
                why = (f"coverage unknown: the bag cannot tell whether {name} holds the run's {side}"
                       if coverage.get(side) != "missed" else
                       f"recorded span only: {name} lacks the run's {side} (span unknown)")
            elif miss > 0:
                why = f"recorded span only: {name} lacks the first {miss:.3f} s" if side == "start" else \
                      f"recorded span only: {name} lacks the last {miss:.3f} s"
            else:
                continue
            for k in keys:
                if k in out:
                    if why not in out[k]:
                        out[k] += "; " + why
                else:
                    out[k] = why
    return out


def add_coverage(count: int | None, rec: Mapping[str, Any]) -> int | None:
    """A topic's missing-sample count plus the samples of its uncovered start and end spans
    (:func:`recording_coverage`); None when a span the bag lacks has an unknown length, or the
    count itself is unknown. A topic without a coverage record keeps its count."""
    if not rec:
        return count
    if count is None:
        return None
    total = int(count)
    for side in ("start", "end"):
        n = rec.get(f"{side}_missing_samples")
        if n is None:
            if rec.get(f"{side}_missing_s") is None and rec.get(f"{side}_missed"):
                return None
            continue
        total += int(n)
    return total
