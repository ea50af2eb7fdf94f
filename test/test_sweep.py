# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""escvs-sweep: its grid of cases, usage errors, --jobs with worker domains, and cases that
diverge (the plant stops the run) or fail to run, each with its documented exit status.

The recorded runs are real escvs-run lockstep subprocesses (short: 0.3-1 s of simulated time),
each sweep in the test's own ROS namespace (``--namespace``); worker i of ``--jobs`` uses
ROS_DOMAIN_ID = this session's + i (namespaced topics keep it apart from anything else there).
(The comparison figure and resuming are in test_recorder.py.)
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from conftest import SESSION_DOMAIN_ID

from escvs_ros.cli import sweep
from escvs_ros.cli.sweep import Case, make_cases

REPO = Path(__file__).resolve().parent.parent
QUAD = REPO / "config" / "quad.yaml"


def test_grid_every_delay_noise_pair_seeds_only_when_noisy():
    cases = make_cases([0.0, 0.01], [0.0, 1e-4], 3)
    assert cases == [Case(0.0, 0.0, 0), Case(0.0, 1e-4, 0), Case(0.0, 1e-4, 1), Case(0.0, 1e-4, 2),
                     Case(0.01, 0.0, 0), Case(0.01, 1e-4, 0), Case(0.01, 1e-4, 1), Case(0.01, 1e-4, 2)]
    assert len({c.name for c in cases}) == len(cases)
    assert Case(0.01, 1e-4, 2).name == "delay0.01_noise0.0001_seed2"
    # repeated values make no duplicate case
    assert make_cases([0.0, 0.0], [0.0], 5) == [Case(0.0, 0.0, 0)]


@pytest.mark.parametrize("argv, words", [
    (["--jobs", "0"], ["--jobs 0"]),
    (["--seeds", "0"], ["--seeds 0"]),
    (["--delay", "0,-0.01"], [">= 0"]),
    (["--domain-base", "232", "--jobs", "2"], ["[0, 232]"]),
    (["--duration", "-1"], ["duration_s"]),
])
def test_usage_errors_exit_2_with_one_line(tmp_path, capsys, argv, words):
    assert sweep.main([str(QUAD), *argv, "--out", str(tmp_path / "o")]) == sweep.EXIT_USAGE
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("escvs-sweep: error: "), err
    for w in words:
        assert w in err[0], err
    assert not (tmp_path / "o").exists()


def test_help_documents_the_exit_codes(capsys):
    assert sweep.main(["--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    for w in ("0 every case ran to its end without diverging", "1 some case failed to run",
              "3 some run diverged or was stopped by its plant", "4 a per-case output"):
        assert w in text, w


def _sweep(tmp_path: Path, ros_ns: str, config: Path, *args: str) -> tuple[Path, list[str]]:
    out = tmp_path / "sweep"
    return out, [str(config), *args, "--domain-base", str(SESSION_DOMAIN_ID), "--namespace", ros_ns,
                 "--no-case-plots", "--out", str(out)]


def test_jobs_2_runs_cases_in_parallel_worker_domains(tmp_path, ros_ns, capsys):
    out, argv = _sweep(tmp_path, ros_ns, QUAD, "--delay", "0,0.01", "--duration", "0.3", "--jobs", "2")
    assert sweep.main(argv) == sweep.EXIT_OK, capsys.readouterr().err[-3000:]
    err = capsys.readouterr().err
    assert "2 of 2 cases done;" in err and "diverged" not in err
    recs = {c: json.loads((out / "cases" / c / "done.json").read_text())
            for c in ("delay0_noise0_seed0", "delay0.01_noise0_seed0")}
    # each case ran in its own worker slot (the two domains of --jobs 2), at the same time
    assert sorted(r["domain_id"] for r in recs.values()) == [SESSION_DOMAIN_ID, SESSION_DOMAIN_ID + 1]
    first, second = sorted(recs.values(), key=lambda r: r["started_unix_s"])
    assert second["started_unix_s"] < first["started_unix_s"] + first["wall_s"]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["failed"] == [] and summary["diverged"] == []
    for row in summary["cases"]:
        assert row["status"] == "done" and row["completed"] is True and row["diverged"] is False
        assert row["metrics_span"] == "0-0.3 s"
        m = json.loads((out / "cases" / row["bag"] / "analysis" / "metrics.json").read_text())
        assert m["samples"] == 300 and row["J_tail_mean/J0"] == m["J_tail_mean"] / m["J0"]


def test_a_case_stopped_by_its_plant_is_reported_diverged_with_exit_3(tmp_path, ros_ns, capsys):
    """A pitch rate that takes the quadcopter through the Euler-angle singularity within 1 s:
    escvs-run exits 3, the sweep analyses the bag and says DIVERGED, with the metrics of the part
    before the failure, and exits 3."""
    cfg = tmp_path / "spin.yaml"
    text = QUAD.read_text()
    assert "omega0: [0.0, 0.0, 0.0]" in text
    cfg.write_text(text.replace("omega0: [0.0, 0.0, 0.0]", "omega0: [0.0, 20.0, 0.0]"))
    out, argv = _sweep(tmp_path, ros_ns, cfg, "--delay", "0", "--duration", "1")
    assert sweep.main(argv) == sweep.EXIT_DIVERGED
    err = capsys.readouterr().err
    assert "DIVERGED (plant stopped the run at" in err and "1 diverged (delay0_noise0_seed0)" in err
    rec = json.loads((out / "cases" / "delay0_noise0_seed0" / "done.json").read_text())
    assert rec["exit_code"] == 3 and rec["diverged"] is True and 0 < rec["failed_at_s"] < 1
    row = json.loads((out / "summary.json").read_text())["cases"][0]
    assert row["completed"] is False and row["diverged"] is True
    assert row["metrics_span"].endswith(f"(failed at {rec['failed_at_s']:.4g} s)")
    table = (out / "summary.md").read_text()
    assert f"- DIVERGED delay0_noise0_seed0: metrics over {row['metrics_span']}" in table


def test_a_case_that_cannot_run_fails_the_sweep_with_exit_1(tmp_path, ros_ns, capsys):
    """An invalid --set (checked by the controller node, not before): escvs-run exits 1 (a node
    failed); the case failed, the sweep exits 1, the cause (escvs-run's last error line) in the
    summary."""
    out, argv = _sweep(tmp_path, ros_ns, QUAD, "--delay", "0", "--duration", "0.3",
                       "--set", "escvs_controller.k=-1.0")
    assert sweep.main(argv) == sweep.EXIT_FAILED
    assert "FAILED delay0_noise0_seed0" in capsys.readouterr().err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["cases"][0]["status"] == "failed"
    assert summary["failed"][0]["error"].startswith("escvs-run exit code 1:")
    assert "'escvs_controller.k' = -1.0" in summary["failed"][0]["error"]
    assert "- FAILED delay0_noise0_seed0: escvs-run exit code 1" in (out / "summary.md").read_text()
