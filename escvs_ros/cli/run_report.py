# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""escvs-run, reporting: the run's result from the probe's samples, the outcome (failures,
missing / duplicate samples, wall time), the run end record (``escvs_run_end.json``) and the
log excerpts printed on failure."""

from __future__ import annotations

import json
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from escvs_ros.cli.run_plan import PROG, RECORDER, RunPlan
from escvs_ros.cli.run_probe import Probe


def write_run_end(bag_dir: Path, end: dict[str, Any]) -> Path | None:
    """Write the run's end record (``escvs_run_end.json``) into a bag directory, if it exists."""
    from escvs_ros.analysis.results import to_jsonable
    from escvs_ros.schemas.recorder import RUN_END_NAME

    if not bag_dir.is_dir():
        return None
    p = bag_dir / RUN_END_NAME
    p.write_text(json.dumps(to_jsonable(end), indent=2, sort_keys=True) + "\n")
    return p


def _rows(rows: list, width: int) -> np.ndarray:
    return np.array(rows, dtype=np.float64) if rows else np.zeros((0, width))


def _result_from_probe(exp, probe: Probe, *, lockstep: bool, error: str | None):
    """A SimResult built from the probe's samples (lockstep: the stamps k*dt of the run)."""
    from escvs_ros.nodes.controller import state_names
    from escvs_ros.offline.sim import SimResult

    plant = exp.plant()
    cfg = exp.controller
    names = state_names(cfg.axes, cfg.law.n_channels)
    ctrl_names, ctrl = probe.samples("controller")
    _, pstate = probe.samples("plant")
    if ctrl_names is not None and ctrl_names != names:
        names = ctrl_names
    i_j, i_uhat, i_h, i_flags = (names.index(n) for n in ("J_used", "uhat", "h", "flags"))
    cmd_cols = [names.index(n) for n in names if n.startswith("cmd.")]
    p_stamps = sorted(pstate)
    c_stamps = sorted(ctrl)
    missing = {"plant": 0, "controller": 0}
    if lockstep:
        end_ns = exp.n_steps * exp.dt_ns
        have = [s for s in p_stamps if s < end_ns]
        stamps = [s for s in have if s in ctrl]
        expected = exp.n_steps if error is None else ((have[-1] // exp.dt_ns + 1) if have else 0)
        missing["plant"] = max(0, expected - len(have))
        missing["controller"] = len(have) - len(stamps)
        t = np.array([s / 1e9 for s in stamps], dtype=np.float64)
        X = _rows([pstate[s] for s in stamps], len(plant.STATE_NAMES))
        cx = _rows([ctrl[s] for s in stamps], len(names))
    else:
        t0 = p_stamps[0] if p_stamps else 0
        # the run's span from the plant's first state: what came in after it (the probe reads on
        # briefly for the last state batches) is not part of the run
        end_ns = t0 + exp.n_steps * exp.dt_ns
        p_stamps = [s for s in p_stamps if s <= end_ns]
        c_stamps = [s for s in c_stamps if s <= end_ns]
        t = np.array([(s - t0) / 1e9 for s in p_stamps], dtype=np.float64)
        X = _rows([pstate[s] for s in p_stamps], len(plant.STATE_NAMES))
        cx = _rows([ctrl[s] for s in c_stamps], len(names))
    J = np.array([plant.objective(np.ascontiguousarray(x)) for x in X], dtype=np.float64)
    flags = cx[:, i_flags].astype(np.int64) if len(cx) else np.zeros(0, dtype=np.int64)
    counters = {"nonfinite_j": int(np.count_nonzero(flags & 1)),
                "uhat_clamped": int(np.count_nonzero(flags & 2)),
                "saturated": int(np.count_nonzero(flags & 4))}
    res = SimResult(experiment=exp, t=t, J=J, J_measured=cx[:, i_j] if lockstep else np.zeros(0),
                    uhat=cx[:, i_uhat], h=cx[:, i_h] if lockstep else np.zeros(0), x=X,
                    command=cx[:, cmd_cols], state_names=plant.STATE_NAMES, axes=cfg.axes,
                    error=error, counters=counters)
    return res, missing


def _tail(path: Path, lines: int = 8) -> str:
    try:
        text = path.read_text(errors="replace").strip().splitlines()
    except OSError:
        return ""
    return "\n".join("    " + ln for ln in text[-lines:])


# ------------------------------------------------------------------------------------- runs
@dataclass
class RunOutcome:
    """What happened: the result, failures (node, reason) and run statistics."""

    result: Any
    failures: list[tuple[str, str]]
    plant_error: str | None
    stats: dict[str, Any]


def _build_outcome(plan: RunPlan, probe: Probe, failures, plant_error, stats, *,
                   span_end_wall: float | None = None) -> RunOutcome:
    """The run's outcome from what the probe collected. ``span_end_wall`` (time.monotonic) is
    where a real-time run's span ended (the probe reads on after it for the last batches): the
    wall time is counted up to it."""
    res, missing = _result_from_probe(plan.experiment, probe, lockstep=plan.lockstep, error=plant_error)
    stats["missing_samples"] = missing
    stats["duplicate_samples"] = dict(probe.duplicates)
    stats["mismatched_duplicates"] = dict(probe.mismatches)
    if probe.first_wall is not None and probe.last_wall is not None:
        last = probe.last_wall if span_end_wall is None else min(probe.last_wall, span_end_wall)
        stats["wall_time_s"] = last - probe.first_wall
        stats["realtime_factor"] = None
        if plan.lockstep and probe.step_wall is not None and probe.last_wall > probe.step_wall:
            # simulated time per wall time while stepping (the start gate at t = 0 excluded)
            stats["realtime_factor"] = ((probe.last_stamp - probe.step_stamp) / 1e9
                                        / (probe.last_wall - probe.step_wall))
    return RunOutcome(result=res, failures=failures, plant_error=plant_error, stats=stats)


def _plant_summary_line(path: Path) -> str | None:
    """The plant's own end-of-run log line (``lockstep: done ...`` / ``realtime: done ...``)."""
    try:
        text = path.read_text(errors="replace")
    except OSError:
        return None
    for ln in reversed(text.splitlines()):
        if "lockstep: done" in ln or "realtime: done" in ln:
            return ln
    return None


def _record_run_end(plan: RunPlan, outcome: RunOutcome, run: dict[str, Any], record_dir: Path, *,
                    sets: Sequence[str]) -> None:
    """Write the run's end (escvs_run_end.json) into the bag: what the analysis reads to tell a
    completed run from a stopped one (the bag alone cannot: a lost sample looks like a short run)."""
    name = plan.params.get(RECORDER, {}).get("bag_name")
    for it in sets:
        if it.startswith(f"{RECORDER}.bag_name="):
            name = it.split("=", 1)[1]
    if not name:
        return
    exp = plan.experiment
    node = (run.get("nodes") or {}).get(plan.plant.name) or {}
    summary = _plant_summary_line(Path(node["stderr"])) if node.get("stderr") else None
    completed = (not outcome.failures and outcome.plant_error is None
                 and (not plan.lockstep or node.get("exit_code") == 0))
    end = {
        "tool": PROG, "mode": "lockstep" if plan.lockstep else "realtime",
        "completed": completed,
        "steps_expected": int(exp.n_steps) if plan.lockstep else None,
        "duration_s": float(exp.duration_s), "dt_s": float(exp.dt_s),
        "plant_exit_code": node.get("exit_code"),
        "plant_error": outcome.plant_error,
        "plant_summary": summary,
        "failures": [{"node": n, "reason": r} for n, r in outcome.failures],
        "wall_time_s": run.get("wall_time_s"), "realtime_factor": run.get("realtime_factor"),
    }
    try:
        write_run_end(Path(record_dir) / name, end)
    except OSError as exc:
        print(f"{PROG}: warning: cannot write the run's end record into the bag: {exc}", file=sys.stderr)


