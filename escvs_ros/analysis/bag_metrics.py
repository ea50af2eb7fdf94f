# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Metrics and experiment identification of a run recorded in a bag (ROS-free).

:func:`analyze_bag` computes the run metrics with :func:`escvs_ros.core.metrics.compute_metrics`,
with the same keys and definitions as ``escvs-sim``'s metrics.json (J from ``J_true`` -- or from
``J`` when the chain has no injector, escvs-run then remaps the plant's output to ``J`` -- uhat
from the controller's ``~/state``, command from the ``command`` components, final_state from the
plant's ``~/state``; samples with the same time, e.g. lockstep re-sends at t = 0, count once),
plus the bag-only figures:

* ``controller``: rate, period p50/p99/max and jitter p50/p99 (|period - nominal|; nominal =
  1/rate_hz for a timer-triggered controller, else the median period) from the command header
  stamps; ``counters`` from the controller state flags (nonfinite_j, uhat_clamped, saturated,
  time_backwards, not_started: steps with that bit; repeated_j_steps: steps whose J_used equals
  the previous one, i.e. stale J). ``controller_rate_hz`` and ``controller_period_jitter_p50_s`` /
  ``_p99_s`` repeat the main figures; ``counters`` holds escvs-sim's three keys.
* ``J_rate_hz`` (of ``J``), ``measured_delay_s`` (lag of J_delayed -- else J -- behind J_true by
  least squares over lags: :func:`estimate_delay`), ``measured_noise_std`` (std of J - J_delayed),
  ``delay_estimate`` (details).
* ``missing_samples`` per topic (the J topics, command, both ``~/state`` topics, /clock): in a
  lockstep run of known length, the steps without a sample (steps - distinct stamps) for a topic
  published every step; in a realtime run recorded by this package's recorder, the samples the
  publisher sent that the bag lacks (publication sequence numbers); otherwise gaps in the
  periodic series (span / median period + 1 - count). ``period_gaps``: those gaps for every
  topic (in realtime they are late timer ticks, not losses); ``recorder_lost``: messages the
  recorder saw missing from the publication sequence numbers.
* ``recording_coverage``: per topic the span of the run before its first and after its last
  recorded sample (:func:`escvs_ros.analysis.runs.recording_coverage`: lockstep by the step grid
  and the run-end record, real time by the controller's first output and the run-end record's
  duration; a topic whose first publication sequence number the recorder stored misses exactly
  the messages published before that one); those samples are in ``missing_samples`` (None when the span is unknown), and
  ``metric_labels`` names every metric that needs a part the bag lacks or may lack
  (:func:`escvs_ros.analysis.runs.coverage_labels`), also listed in ``bag.notes``.
* ``completed`` / ``error`` / ``plant_error``: from the run's own end record
  (``escvs_run_end.json``, written into the bag by escvs-run: the plant's exit code and summary
  line); a sample missing from the bag never makes a completed run "stopped". Without that
  record (a bag from ``ros2 bag record``) a lockstep bag with every step is complete, else
  unknown (None). ``error`` (and the red "plant error" line of the figures) only when the plant
  raised one (or the run failed).
* ``fault_episodes`` (:func:`escvs_ros.analysis.fault_episodes.find_episodes`): gaps of J and of
  the command, dropouts of the controller's input (``J_faulty``, else the measured J). In real
  time that input's samples are timed by the plant's stamps of the J they forward
  (:func:`escvs_ros.analysis.runs.plant_times_of_samples`), not by the recorder's reception
  times; ``fault_input_times`` says which (``reception`` with noise in the chain).
* ``bag``: path, storage, files, topics with types and counts, roles, duplicates, notes, the run
  description, analysis time.

:func:`averaged_prediction` evaluates the averaged (VOC) system of the identified
experiment for the plots (:class:`AveragedPredictionError` when it fails: the tools report it
as an error, it is not skipped silently).

A run the plant stopped (``plant_error``) has ``failed_at_s`` (its last J sample), its J
metrics over the part before the failure (``metrics_span_s``) and ``diverged: true``.
"""

from __future__ import annotations

import json
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from escvs_ros.analysis.bags import BagError, BagReader, TopicData, read_state_batches, read_topics
from escvs_ros.analysis.cdr import WRENCH_AXES
from escvs_ros.analysis.runs import (
    COMMAND_ARRAY_TYPE,
    RunTopics,
    _by_stamp,
    _dedupe,
    _hold,
    _plants,
    add_coverage,
    clean_j_topic,
    controller_start_seen,
    counts_run_ends,
    coverage_labels,
    estimate_delay,
    identify_topics,
    is_sim_time,
    loop_latency,
    missing_samples,
    period_stats,
    plant_times_of_samples,
    read_run_end,
    read_run_info,
    recording_coverage,
    topic_completeness,
)
from escvs_ros.core.metrics import compute_metrics
from escvs_ros.schemas.recorder import RUN_END_NAME

#: Fixed leading entries of the controller's ~/state (escvs_ros.nodes.controller.STATE_HEAD).
CONTROLLER_STATE_HEAD = ("J_used", "J_filtered", "uhat", "h", "phase", "flags")
# controller ~/state flag bits (escvs_ros.core.law.FLAG_*)
FLAG_BITS = {"nonfinite_j": 1, "uhat_clamped": 2, "saturated": 4, "time_backwards": 8, "not_started": 16}

#: Samples at which the averaged system is evaluated for the plots.
AVERAGED_SAMPLES = 4001


@dataclass
class BagRun:
    """A bag turned into the columns and metrics of one run (plot_run-compatible)."""

    path: Path
    metrics: dict[str, Any]
    t: np.ndarray
    cols: dict[str, np.ndarray]
    system: str | None
    experiment: Any = None
    error: str | None = None
    run_info: dict[str, Any] | None = None
    topics: dict[str, TopicData] = field(default_factory=dict)
    roles: RunTopics = field(default_factory=RunTopics)
    clean_topic: str | None = None

    def columns(self) -> dict[str, np.ndarray]:
        """t, J, J_measured, uhat, h, plant states, cmd.<axis> on the J_true time grid."""
        return dict(self.cols)


def experiment_from_run_info(info: Mapping[str, Any] | None) -> tuple[Any, str | None]:
    """(Experiment or None, note) from a run description (``config_files`` + ``overrides``)."""
    if not info:
        return None, "no run description (escvs_run.json): config unknown"
    files = info.get("config_files") or info.get("configs") or []
    if isinstance(files, str):
        files = [files]
    if not files:
        return None, "run description has no config_files"
    try:
        from escvs_ros.offline.sim import Experiment
        from escvs_ros.schemas.files import find_config

        paths = [find_config(str(f)) for f in files]
        ov = dict(info.get("overrides") or {})
        allowed = ("duration_s", "dt_s", "delay_s", "noise_std", "noise_distribution", "seed",
                   "controller", "plant")
        ov = {k: v for k, v in ov.items() if k in allowed and v is not None}
        return Experiment.from_files(paths, **ov), None
    except Exception as exc:  # noqa: BLE001 - analysis still works without the config
        return None, f"config of the run could not be loaded: {type(exc).__name__}: {exc}"


def _axes_from_state(names: Sequence[str]) -> list[str]:
    labels = [n[4:] for n in names if n.startswith("cmd.")]
    return [lb if lb in WRENCH_AXES else "none" for lb in labels]


#: The fault injector's output (escvs-run's J_faulty, in any namespace), read as the controller's
#: input when recorded.
FAULT_TOPIC_NAME = "J_faulty"


def analyze_bag(path: str | Path, *, averaged: bool = True) -> BagRun:
    """Read a bag and compute the run's metrics (see the module docstring)."""
    t_start = time.perf_counter()
    path = Path(path)
    reader = BagReader(path)
    roles = identify_topics(reader.topics)
    info = read_run_info(path, reader)
    end = read_run_end(path)
    exp, exp_note = experiment_from_run_info(info)
    wanted = [t for t in (roles.J_true, roles.J_delayed, roles.J, roles.command, roles.controller_state,
                          roles.plant_state) if t]
    faulty = {t for t in reader.topics if t.rsplit("/", 1)[-1] == FAULT_TOPIC_NAME}
    wanted += sorted(faulty)
    clock_topics = [t for t, ti in reader.topics.items() if ti.msgtype == "rosgraph_msgs/msg/Clock"]
    wanted += [t for t in clock_topics if t not in wanted]
    topics = read_topics(reader, wanted)
    notes: list[str] = [exp_note] if exp_note else []
    # a recorded lockstep run holds the states as ~/state_batch rows (one message per batch):
    # expanded to one sample per step, they stand in for a ~/state topic the bag does not have
    for role in ("controller_state", "plant_state"):
        batch_topic = getattr(roles, role + "_batch")
        if getattr(roles, role) is None and batch_topic:
            topics.update(read_state_batches(reader, [batch_topic]))
            setattr(roles, role, batch_topic)

    system = roles.system or (exp.system if exp is not None else None)
    plant_cls = _plants().get(system) if system else None

    # ---- J (clean) and the time grid. Without injectors escvs-run remaps the plant's J_true
    # straight to J: then J is the clean objective.
    clean_topic = clean_j_topic(roles)
    if clean_topic is not None and clean_topic != roles.J_true:
        notes.append(f"no J_true topic: {roles.J} used as the clean objective (no injector in the chain)")
        if exp is not None and (exp.delay_s > 0 or exp.noise["std"] > 0):
            notes.append("WARNING: the run description has a delay/noise but there is no J_true topic")
    meas_topic = roles.J if roles.J != clean_topic else None
    if clean_topic:
        jt = topics[clean_topic]
        j_ns, J = _dedupe(jt.log_ns, jt.cols.get("data", np.zeros(0)))
    elif roles.plant_state and plant_cls is not None:
        notes.append("no J_true/J topic: J computed from the plant state")
        ps = topics[roles.plant_state]
        st, idx = _by_stamp(ps)
        x = np.column_stack([ps.cols[f"position.{n}"][idx] for n in plant_cls.STATE_NAMES])
        p = exp.plant() if exp is not None else plant_cls({})
        j_ns, J = st, np.array([p.objective(np.ascontiguousarray(row)) for row in x])
    else:
        raise BagError(f"{path}: no J_true topic (topics: {', '.join(sorted(reader.topics))})")
    t0 = int(j_ns[0]) if j_ns.size else 0
    t = (j_ns - t0) / 1e9
    cols: dict[str, np.ndarray] = {"t": t, "J": J}

    # ---- measured J
    jm_src = meas_topic or roles.J_delayed
    if jm_src:
        jm = topics[jm_src]
        m_ns, m_val = _dedupe(jm.log_ns, jm.cols.get("data", np.zeros(0)))
        cols["J_measured"] = _hold(m_ns, m_val, j_ns)
    else:
        cols["J_measured"] = J.copy()

    # ---- controller state
    uhat = np.zeros(0)
    counters: dict[str, int] = {}
    axes: list[str] = []
    ctrl_ns = np.zeros(0, np.int64)
    ctrl_j_used = np.zeros(0)
    ctrl_flags: np.ndarray | None = None
    if roles.controller_state:
        cs = topics[roles.controller_state]
        ctrl_ns, idx = _by_stamp(cs)
        names = cs.joint_names()
        axes = _axes_from_state(names)
        if "position.uhat" in cs.cols:
            uhat = cs.cols["position.uhat"][idx]
            cols["uhat"] = _hold(ctrl_ns, uhat, j_ns)
        if "position.h" in cs.cols:
            cols["h"] = _hold(ctrl_ns, cs.cols["position.h"][idx], j_ns)
        if "position.flags" in cs.cols:
            ctrl_flags = fl = cs.cols["position.flags"][idx]
            fl = np.where(np.isfinite(fl), fl, 0).astype(np.int64)
            counters = {k: int(np.count_nonzero(fl & b)) for k, b in FLAG_BITS.items()}
        if "position.J_used" in cs.cols:
            ju = cs.cols["position.J_used"][idx]
            ctrl_j_used = ju
            counters["repeated_j_steps"] = int(np.count_nonzero(ju[1:] == ju[:-1])) if ju.size > 1 else 0
    if exp is not None:
        cfg_axes = list(exp.controller.axes)
        if not axes:
            axes = cfg_axes
    # ---- command
    command = np.zeros((0, len(axes)))
    cmd_stats: dict[str, Any] = {}
    if roles.command:
        cm = topics[roles.command]
        c_ns, idx = _by_stamp(cm)
        if cm.msgtype == COMMAND_ARRAY_TYPE:
            # ros2_control shape: entry i is the command of axis i (the controller's axes, as its
            # ~/state cmd.<axis> entries or the run's config name them; else "data.i")
            n_data = sum(1 for k in cm.cols if k.startswith("data."))
            if not axes:
                axes = [f"data.{i}" for i in range(n_data)]
                notes.append(f"{roles.command}: axes unknown (no controller state, no config): "
                             "command entries named data.<i>")
            command = np.column_stack([cm.cols[f"data.{i}"][idx] if (a != "none" and f"data.{i}" in cm.cols)
                                       else np.zeros(idx.size) for i, a in enumerate(axes)]) \
                if axes else np.zeros((idx.size, 0))
        else:
            is_wrench = cm.msgtype.endswith("WrenchStamped")
            if not axes:
                axes = [a for a in (WRENCH_AXES if is_wrench else ("torque.x", "torque.y", "torque.z"))
                        if np.any(_cmd_col(cm, a, is_wrench)[idx] != 0)]
            command = np.column_stack([_cmd_col(cm, a, is_wrench)[idx] if a != "none" else np.zeros(idx.size)
                                       for a in axes]) if axes else np.zeros((idx.size, 0))
        for i, a in enumerate(axes):
            if a != "none":
                cols[f"cmd.{a}"] = _hold(c_ns, command[:, i], j_ns)
        nominal = None
        if exp is not None and exp.controller.trigger == "timer":
            nominal = 1.0 / exp.controller.rate_hz
        cmd_stats = period_stats(c_ns, nominal)
        cmd_stats["missing_samples"] = missing_samples(c_ns)

    # ---- plant state
    final_state: dict[str, float] = {}
    if roles.plant_state:
        ps = topics[roles.plant_state]
        st, idx = _by_stamp(ps)
        snames = ps.joint_names()
        if plant_cls is not None:
            snames = [n for n in plant_cls.STATE_NAMES if n in snames] + \
                     [n for n in snames if n not in plant_cls.STATE_NAMES]
        snames = [nm for nm in snames if nm != "J"]          # a batch's J column (J is the topic's)
        for nm in snames:
            cols[nm] = _hold(st, ps.cols[f"position.{nm}"][idx], j_ns)
        if st.size:
            final_state = {nm: float(ps.cols[f"position.{nm}"][idx[-1]]) for nm in snames}

    # ---- duration and completeness
    n = int(t.size)
    dt_ns = int(np.median(np.diff(j_ns))) if n > 1 else 0
    duration = (int(j_ns[-1]) - t0 + dt_ns) / 1e9 if n else 0.0
    # The run's own end (escvs_run_end.json) decides whether it completed: a sample missing from
    # the bag is a recording defect (reported per topic below), not a stopped run. Only a plant
    # that raised an error is a plant error.
    completed: bool | None = None
    error = None
    plant_error = None
    lockstep = str((info or {}).get("mode", "lockstep")) == "lockstep"
    steps_expected = exp.n_steps if (exp is not None and lockstep) else None
    if end is not None:
        completed = bool(end.get("completed"))
        plant_error = end.get("plant_error") or None
        steps_expected = end.get("steps_expected") or steps_expected
        if plant_error:
            error = f"plant error: {plant_error}"
        elif not completed:
            fails = "; ".join(f"{f.get('node')}: {f.get('reason')}" for f in end.get("failures") or [])
            error = f"the run did not complete ({fails or 'see escvs-run output'})"
        if completed and lockstep and exp is not None:
            duration = float(exp.duration_s)
    else:
        notes.append(f"no run end record ({RUN_END_NAME}): completion judged from the J sample count")
        if exp is not None and not lockstep:
            notes.append("realtime run: sample count not checked against the config's duration")
        if steps_expected:
            completed = n == steps_expected or None        # fewer samples: unknown (lost, or stopped)
            if completed:
                duration = float(exp.duration_s)
            else:
                notes.append(f"the bag has {n} distinct J steps of {steps_expected} "
                             f"({exp.duration_s:g} s at dt = {exp.dt_s:g} s)")

    # a run the plant stopped: the metrics cover the part before the failure (its last J sample)
    failed_at = (float(t[-1]) if t.size else 0.0) if plant_error else None
    m = compute_metrics(t, J, uhat, command, axes=axes, duration_s=duration, final_state=final_state,
                        failed_at_s=failed_at)
    from escvs_ros.analysis.results import flag_divergence

    m["system"] = system
    m["completed"] = completed
    m["error"] = error
    m["experiment"] = exp.describe() if exp is not None else {"system": system}
    sim_counters = {k: counters[k] for k in ("nonfinite_j", "uhat_clamped", "saturated") if k in counters}
    m["counters"] = sim_counters
    flag_divergence(m, J=J)
    m["config_files"] = [str(f) for f in ((info or {}).get("config_files") or [])]
    m["record_every"] = 1
    m["samples"] = n

    # ---- bag-only figures
    m["source"] = "bag"
    m["controller"] = {**cmd_stats, "counters": counters, "state_samples": int(ctrl_ns.size)}
    m["controller_rate_hz"] = cmd_stats.get("rate_hz")
    m["controller_period_jitter_p50_s"] = cmd_stats.get("jitter_p50_s")
    m["controller_period_jitter_p99_s"] = cmd_stats.get("jitter_p99_s")
    jrate_src = roles.J or clean_topic
    if jrate_src:
        jr_ns = _dedupe(topics[jrate_src].log_ns)[0]
        jst = period_stats(jr_ns)
        m["J_rate_hz"] = jst["rate_hz"]
        m["J_rate_topic"] = jrate_src
    else:
        m["J_rate_hz"] = None
    delay_info: dict[str, Any] = {}
    ref = roles.J_delayed or meas_topic
    if clean_topic and ref:
        max_lag = 2.0
        if exp is not None:
            max_lag = max(max_lag, 2.0 * exp.delay_s)
        max_lag = min(max_lag, 0.25 * max(duration, 1e-9))
        rd = topics[ref]
        r_ns, r_val = _dedupe(rd.log_ns, rd.cols.get("data", np.zeros(0)))
        delay_info = estimate_delay(j_ns, J, r_ns, r_val, max_lag_s=max_lag)
        delay_info["from"] = f"{clean_topic} -> {ref}"
        if meas_topic and roles.J_delayed:
            a_ns, a_val = _dedupe(topics[meas_topic].log_ns, topics[meas_topic].cols.get("data", np.zeros(0)))
            d = _hold(a_ns, a_val, r_ns) - r_val
            d = d[np.isfinite(d)]
            delay_info["noise_std"] = float(np.std(d)) if d.size > 1 else None
            delay_info["noise_mean"] = float(np.mean(d)) if d.size else None
    elif clean_topic and not ref:
        delay_info = {"delay_s": 0.0 if clean_topic == roles.J else None,
                      "from": "no measured J topic besides the clean one"}
    # ---- loop latency: the age of the J each output used (plant J stamp -> command stamp)
    latency: dict[str, Any] = {"p50_s": None, "p99_s": None, "max_s": None, "matched": 0,
                               "outputs": int(ctrl_ns.size)}
    # (J from the plant state needs the plant's parameters, i.e. the run description)
    plant_j: tuple[np.ndarray, np.ndarray] | None = None     # (stamps [ns], J) of the plant's samples
    if roles.plant_state and plant_cls is not None and plant_cls.STATE_NAMES and exp is not None:
        ps = topics[roles.plant_state]
        pst, pidx = _by_stamp(ps)
        names = ps.joint_names()
        if all(n in names for n in plant_cls.STATE_NAMES):
            px = np.column_stack([ps.cols[f"position.{n}"][pidx] for n in plant_cls.STATE_NAMES])
            pp = exp.plant()
            plant_j = (pst, np.array([pp.objective(np.ascontiguousarray(row)) for row in px]))
    if plant_j is not None and ctrl_j_used.size:
        latency = loop_latency(*plant_j, ctrl_ns, ctrl_j_used, ctrl_flags)
    m["loop_latency"] = latency
    m["loop_latency_p50_s"] = latency["p50_s"]
    m["loop_latency_p99_s"] = latency["p99_s"]
    m["measured_delay_s"] = delay_info.get("delay_s")
    m["measured_noise_std"] = delay_info.get("noise_std")
    m["delay_estimate"] = delay_info
    from escvs_ros.schemas.recorder import CUSTOM_DATA_FIRST_SEQ, CUSTOM_DATA_LOST

    rec_lost = _custom_json(reader, CUSTOM_DATA_LOST)
    first_seq = _custom_json(reader, CUSTOM_DATA_FIRST_SEQ)
    lost = {}
    gaps = {}
    run_dt = int(exp.dt_ns) if exp is not None else (dt_ns or None)
    if plant_error and lockstep and run_dt and clock_topics:
        # a plant error ends the run early: a topic is complete up to the last step published
        cv = [td.cols.get("clock") for name, td in topics.items() if name in clock_topics]
        last = max((int(c.max()) for c in cv if c is not None and c.size), default=None)
        if last is not None:
            steps_expected = last // run_dt + 1
            notes.append(f"plant error: samples counted up to the last step published "
                         f"({steps_expected} steps)")
    series: dict[str, np.ndarray] = {}
    for name, td in topics.items():
        st = _by_stamp(td)[0] if td.stamp_ns is not None else _dedupe(td.log_ns)[0]
        if name in clock_topics:
            st = np.unique(td.cols.get("clock", td.log_ns)).astype(np.int64)
        series[name] = st
    coverage = _coverage(series, topics, clock_topics, roles, exp, end, info, ctrl_ns, ctrl_flags,
                         steps_expected=steps_expected if (end is not None or plant_error) else None,
                         dt_ns=run_dt, first_seq=first_seq)
    for name, st in series.items():
        gaps[name] = missing_samples(st)
        if lockstep:
            lost[name] = topic_completeness(st, steps_expected, run_dt)
        elif isinstance(rec_lost, dict):
            # realtime: what the publisher sent (its sequence numbers) and the bag lacks; a late
            # timer tick is not a lost sample (it is in period_gaps)
            lost[name] = int(rec_lost.get(name, 0))
        else:
            lost[name] = gaps[name]
        # the spans before the first / after the last recorded sample the count does not cover
        if not (lockstep and counts_run_ends(st, steps_expected, run_dt)):
            lost[name] = add_coverage(lost[name], (coverage["topics"].get(name) or {}))
    m["missing_samples"] = lost
    m["recording_coverage"] = coverage
    m["metric_labels"] = coverage_labels(coverage, {
        "J": clean_topic, "controller_state": roles.controller_state, "command": roles.command,
        "plant_state": roles.plant_state})
    for k, why in m["metric_labels"].items():
        notes.append(f"{k}: {why}")
    m["period_gaps"] = gaps
    m["steps_expected"] = steps_expected
    m["plant_error"] = plant_error
    m["run_end"] = end
    m["recorder_lost"] = rec_lost
    m["bag"] = {
        "path": str(path), "storage": reader.storage, "files": [f.name for f in reader.files],
        "message_count": reader.message_count, "duration_s": reader.duration_ns / 1e9,
        "ros_distro": reader.meta.get("ros_distro"),
        "topics": {nm: {"type": ti.msgtype, "count": ti.count} for nm, ti in sorted(reader.topics.items())},
        "roles": {k: v for k, v in vars(roles).items() if v},
        "duplicates": {nm: int(td.n - (_by_stamp(td)[0].size if td.stamp_ns is not None
                                       else _dedupe(td.log_ns)[0].size)) for nm, td in topics.items()},
        "run_info": info,
        "notes": notes,
        "analysis_s": None,
    }
    # ---- fault episodes: gaps of J and of the command, dropouts of the controller's input
    from escvs_ros.analysis.fault_episodes import find_episodes

    cmd_times = (_dedupe(topics[roles.command].log_ns)[0] - t0) / 1e9 if roles.command in topics else None
    in_topic = sorted(faulty)[0] if faulty else meas_topic
    measured = None
    m["fault_input_times"] = None
    if in_topic and in_topic in topics:
        f_ns, f_val = _dedupe(topics[in_topic].log_ns, topics[in_topic].cols.get("data", np.zeros(0)))
        # real time: the input's samples timed by the plant's stamps of the J they forward, not
        # by a possibly starved recorder's reception times (lockstep: the bag time is sim time)
        src = None if lockstep or plant_j is None else plant_times_of_samples(*plant_j, f_ns, f_val)
        m["fault_input_times"] = "reception" if src is None else "plant stamps of the forwarded J"
        measured = (((f_ns if src is None else src) - t0) / 1e9, f_val)
    m["fault_episodes"] = find_episodes(t, J, command_times_s=cmd_times, measured=measured)
    m["bag"]["analysis_s"] = time.perf_counter() - t_start
    m["bag"]["roles"]["clean_J"] = clean_topic
    return BagRun(path=path, metrics=m, t=t, cols=cols, system=system, experiment=exp,
                  error=f"plant error: {plant_error}" if plant_error else None,
                  run_info=info, topics=topics, roles=roles, clean_topic=clean_topic)


def _coverage(series: dict[str, np.ndarray], topics: Mapping[str, TopicData], clock_topics: Sequence[str],
              roles: RunTopics, exp: Any, end: Mapping[str, Any] | None, info: Mapping[str, Any] | None,
              ctrl_ns: np.ndarray, ctrl_flags: np.ndarray | None, *, steps_expected: int | None,
              dt_ns: int | None, first_seq: Mapping[str, int] | None = None) -> dict[str, Any]:
    """:func:`recording_coverage` of a bag: simulated or wall time from the stamps, the run's start
    (lockstep: step 0; real time: the controller's first output when the bag holds it), its end
    (lockstep: the steps of the run-end record; real time: the run-end record's duration).

    In a lockstep bag written by a tool that logs on the wall clock (``ros2 bag record``), the
    un-stamped topics (J) are put on simulated time through /clock (the latest clock received
    before each sample); without /clock they are left out (unknown)."""
    stamped = [series[n] for n, td in topics.items() if td.stamp_ns is not None or n in clock_topics]
    sim = any(is_sim_time(s) for s in stamped) if stamped else \
        any(is_sim_time(s) for s in series.values())
    on_grid = dict(series)
    if sim:
        ck = next((topics[c] for c in clock_topics if "clock" in topics[c].cols), None)
        for name, st in series.items():
            if is_sim_time(st) or not st.size:
                continue
            if ck is None:
                on_grid.pop(name)
                continue
            o = np.argsort(ck.log_ns, kind="stable")
            held = _hold(ck.log_ns[o], ck.cols["clock"][o].astype(np.float64), st)
            held = held[np.isfinite(held)].astype(np.int64)
            on_grid[name] = np.unique(held)
    start_seen = None
    run_start = None
    if not sim and roles.controller_state and ctrl_ns.size:
        cs = topics[roles.controller_state]
        phase = cs.cols.get("position.phase")
        if phase is not None:
            idx = _by_stamp(cs)[1]
            per = float(np.median(np.diff(ctrl_ns))) / 1e9 if ctrl_ns.size > 1 else None
            omega = float(exp.controller.law.omega) if exp is not None else None
            start_seen = controller_start_seen(phase[idx], ctrl_flags, omega=omega, period_s=per)
            run_start = int(ctrl_ns[0])
    duration = float(end["duration_s"]) if (end is not None and end.get("duration_s")) else None
    cov = recording_coverage(on_grid, sim_time=sim, dt_ns=dt_ns, steps_expected=steps_expected,
                             duration_s=duration, run_start_ns=run_start, start_seen=start_seen,
                             first_seq=first_seq)
    cov["time"] = "simulated (lockstep step grid)" if sim else "wall clock (real time)"
    if not sim and start_seen is None:
        cov["why_unknown"] = "no controller ~/state in the bag: the run's first J cannot be located"
    return cov


def _custom_json(reader: BagReader, key: str) -> dict[str, Any] | None:
    """The JSON object the recorder stored under ``key`` in the bag's custom data (None when it
    is absent, not JSON or not an object: a bag from another tool)."""
    try:
        v = json.loads(reader.custom_data.get(key, "null"))
    except ValueError:
        return None
    return v if isinstance(v, dict) else None


def _cmd_col(td: TopicData, axis: str, is_wrench: bool) -> np.ndarray:
    key = f"wrench.{axis}" if is_wrench else f"vector.{axis.split('.')[1]}"
    if not is_wrench and not axis.startswith("torque."):
        return np.zeros(td.n)
    return td.cols.get(key, np.zeros(td.n))


class AveragedPredictionError(RuntimeError):
    """The averaged (VOC) system of a run whose config is known could not be evaluated."""


def averaged_prediction(run: BagRun) -> tuple[dict[str, np.ndarray] | None, str]:
    """The averaged-system prediction for a run whose config is known.

    Returns (columns, note), or (None, why) when it does not apply (config of the run unknown,
    no samples, a plant without an averaged system: MuJoCo).

    Raises:
        AveragedPredictionError: the averaged system failed (the message names the cause).
    """
    if run.experiment is None:
        return None, "averaged prediction not drawn: config of the run unknown"
    if run.t.size == 0:
        return None, "averaged prediction not drawn: no samples"
    from plant_sims import kernels as pk

    if run.experiment.plant_cls.PLANT_ID not in pk.DIMS:
        return None, (f"averaged prediction not drawn: the {run.experiment.system} plant has no averaged system "
                      "(it needs a plant_sims kernel)")
    t_eval = np.linspace(float(run.t[0]), float(run.t[-1]), min(run.t.size, AVERAGED_SAMPLES))
    try:
        from escvs_ros.offline.averaging import simulate_averaged

        cols = simulate_averaged(run.experiment, t_eval)
        cols = {str(k): np.asarray(v, dtype=np.float64) for k, v in dict(cols).items()}
    except Exception as exc:  # noqa: BLE001 - re-raised with its cause for the caller's report
        raise AveragedPredictionError(f"averaged prediction failed: {type(exc).__name__}: {exc}") from exc
    cols.setdefault("t", t_eval)
    return cols, f"averaged (VOC) prediction: {len(cols) - 1} columns"
