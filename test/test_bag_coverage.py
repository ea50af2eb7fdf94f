# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""escvs-analyze on partial bags: a recording that starts after the run's first step or stops
before its last (issue 18, item 2), and the ros2_control command (Float64MultiArray).

A recorded run (the bag an escvs-run recording holds: the topics stamped like the recorder
stamps them, the run description and the run-end record) is rewritten with rosbags without its
first and last second; escvs-analyze must report the spans each topic lacks and label the
metrics that need them. The same for a bag written by another tool: topics only, sqlite3, no
run description, no run-end record. Real time (wall-clock stamps): the run's start is the
controller's first output (its dither phase restarts at 0 with the first J).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from support.bags import (
    array_command_stream,
    cut_bag,
    run_info_of,
    run_streams,
    shift_streams,
    sim_metrics,
    write_bag,
)

from escvs_ros.analysis import bag_analysis as ba
from escvs_ros.offline.sim import Experiment, simulate

REPO = Path(__file__).resolve().parent.parent
QUAD = REPO / "config" / "quad.yaml"
S = 1_000_000_000
WALL0 = 1_797_000_000 * S          # a wall-clock epoch (a real-time run is stamped on it)


@pytest.fixture(scope="module")
def quad4():
    exp = Experiment.from_files([QUAD], duration_s=4.0)
    return exp, simulate(exp)


def _run_end(bag: Path, exp, mode: str) -> None:
    end = {"tool": "test", "mode": mode, "completed": True,
           "steps_expected": int(exp.n_steps) if mode == "lockstep" else None,
           "duration_s": float(exp.duration_s), "dt_s": float(exp.dt_s), "plant_error": None,
           "failures": []}
    (bag / "escvs_run_end.json").write_text(json.dumps(end))


def _recorded(tmp_path: Path, exp, res, *, mode: str = "lockstep", storage: str = "mcap") -> Path:
    streams = run_streams(res)
    info = run_info_of(exp, [QUAD])
    if mode == "realtime":
        streams = shift_streams(streams, WALL0)
        info["mode"] = "realtime"
    bag = write_bag(tmp_path / f"full_{mode}_{storage}", streams, storage=storage, run_info=info)
    _run_end(bag, exp, mode)
    return bag


def test_lockstep_bag_cut_at_both_ends_reports_spans_and_labels(tmp_path, quad4):
    exp, res = quad4
    full = _recorded(tmp_path, exp, res)
    m_full = ba.analyze_bag(full).metrics
    assert m_full["recording_coverage"]["start"] == "recorded"
    assert m_full["recording_coverage"]["end"] == "recorded"
    assert all(v == 0 for v in m_full["missing_samples"].values())
    assert m_full["metric_labels"] == {}

    cut = cut_bag(full, tmp_path / "cut", keep_from_ns=1 * S, keep_to_ns=3 * S - 1)
    m = ba.analyze_bag(cut).metrics
    cov = m["recording_coverage"]
    assert cov["start"] == "missed" and cov["end"] == "missed"
    n = int(exp.n_steps)                                    # 4000 steps, last at 3.999 s
    for topic in ("/J_true", "/J", "/command", "/escvs_controller/state", "/quadcopter_sim/state", "/clock"):
        rec = cov["topics"][topic]
        assert rec["start_missing_s"] == pytest.approx(1.0), topic
        assert rec["start_missing_samples"] == 1000, topic
        assert rec["end_missing_s"] == pytest.approx(1.0), topic
        assert rec["end_missing_samples"] == 1000, topic
        assert m["missing_samples"][topic] == n - 2000, topic
    labels = m["metric_labels"]
    for k in ("J0", "t_10pct_s", "t_1pct_s", "uhat_peak", "command_peak", "J_final", "J_tail_mean",
              "final_state"):
        assert k in labels and "recorded span only" in labels[k], k
    assert "first 1.000 s" in labels["J0"] and "last 1.000 s" in labels["J_final"]
    # the values are those of the recorded part, not the run's (J0 is J at 1 s)
    assert m["J0"] == pytest.approx(float(res.J[1000]))
    assert m["J0"] != sim_metrics(res)["J0"]


def test_analyze_cli_prints_the_missing_spans(tmp_path, quad4, capsys):
    from escvs_ros.cli import analyze

    exp, res = quad4
    cut = cut_bag(_recorded(tmp_path, exp, res), tmp_path / "cut", keep_from_ns=1 * S, keep_to_ns=3 * S - 1)
    rc = analyze.main([str(cut), "--out", str(tmp_path / "an"), "--no-plots"])
    err = capsys.readouterr().err
    assert rc == 0, err
    line = next(ln for ln in err.splitlines() if "recording coverage" in ln)
    assert "start missed, end missed" in line
    assert "/J_true lacks the first 1.000 s (1000 samples)" in line
    assert "/J_true lacks the last 1.000 s (1000 samples)" in line
    assert "J0" in line and "uhat_peak" in line
    summary = json.loads((tmp_path / "an" / "summary.json").read_text())
    row = summary[0] if isinstance(summary, list) else summary["rows"][0]
    assert row["missing"] and row["missing"] != 0


def test_topics_only_sqlite3_bag_from_another_tool(tmp_path, quad4):
    """No run description, no run-end record: the step grid still shows the missed start; the
    end of the run cannot be known, and the metrics that need it say so."""
    exp, res = quad4
    whole = write_bag(tmp_path / "other_tool", run_streams(res), storage="sqlite3")
    m_whole = ba.analyze_bag(whole).metrics
    assert m_whole["recording_coverage"]["start"] == "recorded"
    assert m_whole["recording_coverage"]["end"] == "unknown"
    assert "coverage unknown" in m_whole["metric_labels"]["J_final"]
    assert "J0" not in m_whole["metric_labels"]

    cut = cut_bag(whole, tmp_path / "other_tool_cut", keep_from_ns=1 * S, keep_to_ns=3 * S - 1,
                  storage="sqlite3", copy_run_files=False)
    assert not (cut / "escvs_run.json").exists()
    m = ba.analyze_bag(cut).metrics
    cov = m["recording_coverage"]
    assert cov["start"] == "missed" and cov["end"] == "unknown"
    assert cov["topics"]["/J_true"]["start_missing_samples"] == 1000
    assert cov["topics"]["/J_true"]["end_missing_s"] is None
    assert all(v and v >= 1000 for v in m["missing_samples"].values()), m["missing_samples"]
    assert "recorded span only" in m["metric_labels"]["J0"]
    assert "coverage unknown" in m["metric_labels"]["J_final"]


def test_realtime_bag_start_by_first_j_end_by_run_end(tmp_path, quad4):
    """Wall-clock stamps: the whole bag is whole (0 missing, no label); without its first second
    the controller's first recorded output is not its first (dither phase), so the start is
    missed with an unknown span and no count is 0; without its last second only, the run-end
    record's duration shows the missing end."""
    exp, res = quad4
    full = _recorded(tmp_path, exp, res, mode="realtime")
    m_full = ba.analyze_bag(full).metrics
    assert m_full["recording_coverage"]["start"] == "recorded"
    assert m_full["recording_coverage"]["end"] == "recorded"
    assert all(v == 0 for v in m_full["missing_samples"].values()), m_full["missing_samples"]
    assert m_full["metric_labels"] == {}

    late = ba.analyze_bag(cut_bag(full, tmp_path / "late", keep_from_ns=WALL0 + 1 * S + 300_000,
                                  keep_to_ns=WALL0 + 3 * S)).metrics
    assert late["recording_coverage"]["start"] == "missed"
    assert all(v is None for v in late["missing_samples"].values()), late["missing_samples"]
    assert "lacks the run's start (span unknown)" in late["metric_labels"]["J0"]
    assert "uhat_peak" in late["metric_labels"]

    early_stop = ba.analyze_bag(cut_bag(full, tmp_path / "early", keep_from_ns=WALL0,
                                        keep_to_ns=WALL0 + 3 * S - 1)).metrics
    cov = early_stop["recording_coverage"]
    assert cov["start"] == "recorded" and cov["end"] == "missed"
    assert cov["topics"]["/J"]["end_missing_s"] == pytest.approx(1.0, abs=0.002)
    assert "J0" not in early_stop["metric_labels"]
    assert "last 1.0" in early_stop["metric_labels"]["J_final"]
    assert early_stop["missing_samples"]["/J"] == pytest.approx(1000, abs=2)


def test_float64_multi_array_command_is_the_command(tmp_path, quad4):
    """The ros2_control shape (controller command_type float64_multi_array): the command topic,
    its rate and peaks, like the WrenchStamped command's."""
    exp, res = quad4
    streams = [s for s in run_streams(res) if s[0] != "/command"] + [array_command_stream(res)]
    bag = write_bag(tmp_path / "array_cmd", streams, run_info=run_info_of(exp, [QUAD]))
    m = ba.analyze_bag(bag).metrics
    assert m["bag"]["roles"]["command"] == "/forward_torque_controller/commands"
    assert m["command_peak"] == sim_metrics(res)["command_peak"]
    assert m["controller_rate_hz"] == pytest.approx(1000.0)
    assert np.isfinite(m["controller"]["period_p50_s"])


def test_realtime_start_of_a_late_publisher_is_counted_from_its_sequence_numbers():
    """Real time: the controller publishes from t = 0 (safe outputs before any J), the plant's
    topics begin 0.9 s later. With the recorder's first publication sequence numbers the plant's
    start is missing exactly ``first - 1`` messages (none when the recorder has its first), not
    the 900 periods between the controller's first output and the plant's first sample (a busy
    machine once started the plant that late, and the span counted as 900 lost samples)."""
    from escvs_ros.analysis.runs import recording_coverage

    ms = 1_000_000
    series = {"ctrl": np.arange(0, 4000) * ms, "J": np.arange(900, 4000) * ms, "state": np.arange(950, 4000) * ms}
    kw = dict(sim_time=False, dt_ns=ms, steps_expected=None, duration_s=4.0, run_start_ns=0, start_seen=True)
    span = recording_coverage(series, **kw)["topics"]
    assert span["J"]["start_missing_samples"] == 900 and span["ctrl"]["start_missing_samples"] == 0
    cov = recording_coverage(series, **kw, first_seq={"J": 1, "state": 51})
    assert cov["topics"]["J"]["start_missing_samples"] == 0
    assert cov["topics"]["state"]["start_missing_samples"] == 50
    assert cov["topics"]["state"]["start_missing_s"] == pytest.approx(0.05)
    assert cov["topics"]["ctrl"]["start_missing_samples"] == 0 and cov["start"] == "missed"
    assert recording_coverage(series, **kw, first_seq={"J": 1, "state": 1})["start"] == "recorded"
