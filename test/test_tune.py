# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""escvs-tune: resumable Optuna studies, shared storage, best.yaml in the node and escvs-sim.

Real studies (short runs, few trials) on real SQLite storage; the controller is the real node
over DDS; escvs-sim is run on the written files.
"""

from __future__ import annotations

import json
import math
import os
import re
import signal
import socket
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from geometry_msgs.msg import WrenchStamped
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

from escvs_ros.cli import sim as sim_cli
from escvs_ros.cli import tune
from escvs_ros.ros.qos import COMMAND_MONITOR_QOS, STATE_QOS
from escvs_ros.tuning.report import SIM_KEYS

REPO = Path(__file__).resolve().parent.parent
QUAD = str(REPO / "config" / "quad.yaml")

#: A tiny box (+-0.05 %) around the paper's quadcopter values (k 3.95, omega 25, e 4): the
#: machinery (sampling, resuming, sharing, reports) is exercised, while every set behaves like
#: the config's own, so the outcome is known: 3 s runs (SHORT) end at J_tail_mean/J0 = 0.14
#: (nominal) and 0.33 (scenario 1), 4 s runs at 0.103-0.109 (nominal; the others worse), above the 0.1 of
#: "converged" (exit 5), and 8 s nominal runs at 0.041, below it (exit 0). (J_tail_mean/J0 of the
#: quadcopter is steep in the gains: a +-2.5 % box already spans 0.07-0.23 in 3 s nominal runs.)
SPACE = {"params": {"k": {"low": 3.948, "high": 3.952, "log": True}, "omega": {"low": 24.99, "high": 25.01},
                    "A": {"low": 0.9995, "high": 1.0005}, "e": {"low": 3.998, "high": 4.002}}}
#: Short studies; the figures only where a test looks at them (they are most of a short study's time).
SHORT_WITH_PLOTS = ["--duration", "3", "--n-scenarios", "2", "--no-progress"]
SHORT = [*SHORT_WITH_PLOTS, "--no-plots"]
NOT_CONVERGED, INFEASIBLE = tune.EXIT_NOT_CONVERGED, tune.EXIT_INFEASIBLE


def _space(tmp_path: Path, doc=SPACE) -> Path:
    p = tmp_path / "space.yaml"
    p.write_text(yaml.safe_dump(doc))
    return p


def _trials(db: Path) -> list[tuple[int, str]]:
    """(number, state) of every trial in a SQLite study file, read with sqlite3 directly."""
    con = sqlite3.connect(db)
    try:
        return sorted(con.execute("SELECT number, state FROM trials").fetchall())
    finally:
        con.close()


def _one_error_line(err: str) -> str:
    lines = [ln for ln in err.strip().splitlines() if ln.strip()]
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


def test_study_resumes_and_trial_count_adds_up(tmp_path):
    out = tmp_path / "study"
    args = [QUAD, "--out", str(out), "--trials", "3", "--space", str(_space(tmp_path)), *SHORT]
    assert tune.main(args) == NOT_CONVERGED
    first = _trials(out / "study.db")
    assert [n for n, _ in first] == [0, 1, 2]
    assert tune.main(args) == NOT_CONVERGED
    second = _trials(out / "study.db")
    assert [n for n, _ in second] == list(range(6))
    assert second[:3] == first                               # the earlier trials are kept as they were
    assert all(s in ("COMPLETE", "PRUNED") for _, s in second)
    rows = (out / "trials.csv").read_text().strip().splitlines()
    assert len(rows) == 1 + 6
    # --no-plots: every output but the figures, and the report names none
    assert (out / "best.yaml").is_file() and (out / "best_metrics.json").is_file()
    assert not list(out.glob("*.png")) and "## Figures" not in (out / "report.md").read_text()
    # the second run did not replay the first one's samples (sampler seeded by the trial count)
    import optuna
    st = optuna.load_study(study_name="escvs-quad-tail", storage=f"sqlite:///{out / 'study.db'}")
    params = [tuple(sorted(t.params.items())) for t in st.trials]
    assert len(set(params)) == len(params)
    # the first trial of a new study is the config's own values
    assert st.trials[0].user_attrs["enqueued"] == "config values"
    assert st.trials[0].user_attrs["controller"]["k"] == 3.95
    assert st.trials[0].user_attrs["controller"]["A"] == [6.6667e-4, 1.0e-3, 6.5385e-4]


def test_changed_settings_refuse_to_continue_a_study(tmp_path, capsys):
    out = tmp_path / "study"
    base = [QUAD, "--out", str(out), "--trials", "1", "--space", str(_space(tmp_path)), *SHORT]
    assert tune.main(base) == NOT_CONVERGED
    capsys.readouterr()
    assert tune.main([*base, "--quantile", "0.9"]) == 2
    line = _one_error_line(capsys.readouterr().err)
    assert "escvs-quad-tail" in line and "objective" in line
    assert len(_trials(out / "study.db")) == 1


def test_edited_config_of_the_same_name_refuses_to_continue_a_study(tmp_path, capsys):
    """A study is tied to its config's values, not only to its file name: a comment may change,
    a value may not."""
    cfg = tmp_path / "quad.yaml"
    text = Path(QUAD).read_text()
    cfg.write_text(text)
    out = tmp_path / "study"
    base = [str(cfg), "--out", str(out), "--trials", "1", "--space", str(_space(tmp_path)), *SHORT]
    assert tune.main(base) == NOT_CONVERGED
    cfg.write_text("# a new comment\n" + text)
    assert tune.main(base) == NOT_CONVERGED            # same values: continued
    assert len(_trials(out / "study.db")) == 2
    doc = yaml.safe_load(text)
    doc["quadcopter_sim"]["ros__parameters"]["k_r"] = [0.2, 0.2, 0.2]
    cfg.write_text(yaml.safe_dump(doc))
    capsys.readouterr()
    assert tune.main(base) == 2
    line = _one_error_line(capsys.readouterr().err)
    assert "config_sha256" in line and "another --study" in line
    assert len(_trials(out / "study.db")) == 2


def test_two_processes_share_one_sqlite_study(tmp_path):
    """Two independent escvs-tune processes on one storage: every trial is kept once."""
    out = tmp_path / "shared"
    out.mkdir()
    db = out / "study.db"
    space = _space(tmp_path)
    cmd = [sys.executable, "-m", "escvs_ros.cli.tune", QUAD, "--out", str(out), "--trials", "4",
           "--space", str(space), "--storage", f"sqlite:///{db}", *SHORT]
    # create the study first (as a first machine would), then two workers at once
    # (no trial finished yet: "none feasible")
    assert subprocess.run([*cmd[:-len(SHORT)], "--trials", "0", *SHORT], capture_output=True).returncode == INFEASIBLE
    procs = [subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE) for _ in range(2)]
    try:
        outs = [p.communicate(timeout=600) for p in procs]
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
    for p, (_, err) in zip(procs, outs):
        assert p.returncode == NOT_CONVERGED, err.decode()
    trials = _trials(db)
    assert [n for n, _ in trials] == list(range(8)), trials    # 4 + 4, no number lost or doubled
    assert all(s in ("COMPLETE", "PRUNED") for _, s in trials)


def test_jobs_2_runs_worker_processes_on_one_study(tmp_path):
    out = tmp_path / "jobs"
    rc = tune.main([QUAD, "--out", str(out), "--trials", "5", "--jobs", "2", "--space", str(_space(tmp_path)), *SHORT])
    assert rc == NOT_CONVERGED
    trials = _trials(out / "study.db")
    assert [n for n, _ in trials] == list(range(5))
    assert all(s in ("COMPLETE", "PRUNED") for _, s in trials)
    with sqlite3.connect(out / "study.db") as db:
        enq = db.execute("SELECT COUNT(*) FROM trial_user_attributes WHERE key = 'enqueued'").fetchone()[0]
    assert enq == 1                                    # the config's own values ran once, in one worker


def test_later_workers_wait_until_the_enqueued_trial_is_taken():
    """On SQLite two workers can both take one WAITING trial (the second then fails with
    "Cannot tell a COMPLETE trial"): workers after the first wait until no trial is WAITING."""
    import threading

    import optuna

    from escvs_ros.tuning.study import wait_for_waiting_trials

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.create_study()
    study.enqueue_trial({"x": 1.0})
    assert wait_for_waiting_trials(study, 0.2, poll_s=0.01) is False     # nobody takes it: timeout
    t = threading.Timer(0.3, lambda: study.optimize(lambda tr: tr.suggest_float("x", 0, 2), n_trials=1))
    t.start()
    try:
        assert wait_for_waiting_trials(study, 30.0, poll_s=0.01) is True
    finally:
        t.join()
    assert study.trials[0].params == {"x": 1.0} and len(study.trials) == 1


@pytest.fixture(scope="module")
def tuned(tmp_path_factory):
    """A short finished study with a best.yaml."""
    tmp = tmp_path_factory.mktemp("tuned")
    out = tmp / "out"
    rc = tune.main([QUAD, "--out", str(out), "--trials", "4", "--space", str(_space(tmp)),
                    "--duration", "4", "--n-scenarios", "3", "--no-progress"])
    assert rc == NOT_CONVERGED          # 4 s runs do not reach J_tail_mean/J0 < 0.1 (best.yaml is written)
    return out


def test_best_yaml_reproduces_its_metrics_in_escvs_sim_exactly(tuned, tmp_path):
    doc = json.loads((tuned / "best_metrics.json").read_text())
    text = (tuned / "best.yaml").read_text()
    assert text.startswith("# escvs-tune: trial ") and "rerun one scenario" in text
    best = yaml.safe_load(text)["escvs_controller"]["ros__parameters"]
    for k, v in doc["controller"].items():
        assert best[k] == v
    rows = doc["metrics"]["tuned"]
    assert len(rows) == 3
    for i, row in enumerate(rows):
        d = tmp_path / f"sim{i}"
        assert sim_cli.main([str(tuned / "best.yaml"), str(tuned / row["scenario_file"]), "--out", str(d),
                             "--no-plots"]) == 0
        m = json.loads((d / "metrics.json").read_text())
        for k in SIM_KEYS:
            assert m[k] == row[k], (i, k)
        # and the values the study recorded for that trial during optimisation are the same
        rec = doc["trial_runs"][i]
        for k in ("J0", "t_10pct_s", "t_1pct_s", "J_tail_mean", "J_tail_max", "J_final", "uhat_peak"):
            assert rec[k] == m[k], (i, k)
    # the report quotes these metrics and the averaged system's eigenvalues at the best set
    rep = (tuned / "report.md").read_text()
    assert "Averaged (VOC) system" in rep and "| tuned |" in rep
    assert doc["eigenvalues"]["tuned"]["eigenvalues"]
    for png in ("history.png", "best_J.png"):
        assert (tuned / png).stat().st_size > 1000


def test_best_yaml_loads_in_the_controller_node(tuned, spawn, ros_probe):
    doc = json.loads((tuned / "best_metrics.json").read_text())
    p = spawn.node("escvs_ros.nodes.controller", "--params-file", str(spawn.ns_params(tuned / "best.yaml")))
    cmd = ros_probe.subscribe(WrenchStamped, "command", COMMAND_MONITOR_QOS)
    state = ros_probe.subscribe(JointState, "escvs_controller/state", STATE_QOS)
    jpub = ros_probe.publisher(Float64, "J")
    assert ros_probe.spin_until(lambda: len(cmd) >= 5), spawn.stderr(p)
    got = ros_probe.get_parameters("escvs_controller", list(doc["controller"]))
    for k, v in doc["controller"].items():
        assert got[k] == pytest.approx(v, rel=0, abs=0) if not isinstance(v, list) else list(got[k]) == v, k
    # it runs: J in, a nonzero command out
    for _ in range(60):
        jpub.publish(Float64(data=0.05))
        if ros_probe.spin_until(lambda: len(state) > 0 and any(
                abs(m.wrench.torque.x) > 0 for m in cmd.msgs[-5:]), 0.5):
            break
    assert any(abs(m.wrench.torque.x) > 0 for m in cmd.msgs), spawn.stderr(p)
    assert "error" not in spawn.stderr(p).lower()
    assert spawn.stop(p) == 0


@pytest.mark.parametrize("doc, words", [
    ({"params": {"kk": {"low": 1.0, "high": 2.0}}}, ["'kk'", "unknown controller parameter"]),
    ({"params": {"k": {"low": 1.0, "hi": 2.0}}}, ["'k'", "hi"]),
    # an unquoted `off:` key is a YAML boolean: named, with the fix, not a TypeError
    ({"params": {"leak": {"low": 0.001, "high": 0.5, False: 0.0}}}, ["'leak'", "False", '"off"']),
    ({"params": {"k": {"low": 2.0, "high": 1.0}}}, ["'k'", "low"]),
    ({"params": {"k": {"low": 0.0, "high": 1.0, "log": True}}}, ["'k'", "log"]),
    ({"params": {"axes": {"choices": [["torque.x"]]}}}, ["'axes'", "not tunable"]),
    ({"params": {"omega": {"low": 10.0, "high": 5000.0}}}, ["'omega'", "5000"]),
    ({"k": {"low": 1.0}}, ["params"]),
])
def test_bad_space_file_is_one_clear_error(tmp_path, capsys, doc, words):
    rc = tune.main([QUAD, "--out", str(tmp_path / "o"), "--space", str(_space(tmp_path, doc)), "--trials", "1", *SHORT])
    assert rc == 2
    line = _one_error_line(capsys.readouterr().err)
    assert line.startswith("escvs-tune: error: ") and "space.yaml" in line
    for w in words:
        assert w in line, line
    assert not (tmp_path / "o" / "study.db").exists()


def test_bad_scenario_file_names_the_parameter(tmp_path, capsys):
    sc = tmp_path / "sc.yaml"
    sc.write_text(yaml.safe_dump({"perturb": {"inertai": 0.3}}))
    assert tune.main([QUAD, "--out", str(tmp_path / "o"), "--scenarios", str(sc), *SHORT]) == 2
    line = _one_error_line(capsys.readouterr().err)
    assert "'inertai'" in line and "quadcopter_sim" in line
    sc.write_text("count: 4\ndelays: [0.0, 0.01]\n")
    assert tune.main([QUAD, "--out", str(tmp_path / "o"), "--scenarios", str(sc), *SHORT]) == 2
    line = _one_error_line(capsys.readouterr().err)
    assert "delays" in line and "sc.yaml" in line
    sc.write_text("count: [\n")
    assert tune.main([QUAD, "--out", str(tmp_path / "o"), "--scenarios", str(sc), *SHORT]) == 2
    assert "not valid YAML" in _one_error_line(capsys.readouterr().err)


def test_default_space_is_derived_from_the_schema_and_scenarios_are_seeded():
    from escvs_ros.offline.sim import Experiment
    from escvs_ros.schemas.controller import CONTROLLER_SCHEMA
    from escvs_ros.tuning.scenarios import ScenarioSpec, build_scenarios
    from escvs_ros.tuning.space import DEFAULT_RULES, default_space

    exp = Experiment.from_files(QUAD)
    sp = default_space(exp.controller_values)
    assert set(sp.names()) == {n for n in DEFAULT_RULES if n in CONTROLLER_SCHEMA.names}
    k = next(d for d in sp.dims if d.name == "k")
    assert k.log and k.low < exp.controller.law.k < k.high
    a = [build_scenarios(ScenarioSpec(count=9), exp.plant_cls, exp.plant_values, 1.0) for _ in range(2)]
    assert a[0] == a[1]
    s = a[0]
    assert s[0].delay_s == 0.0 and s[0].noise_std == 0.0 and not s[0].plant
    # Latin hypercube: one delay per stratum of [0, 20 ms]
    strata = sorted(int(x.delay_s / 0.02 * 8) for x in s[1:])
    assert strata == list(range(8))
    for x in s[1:]:
        for name, f in x.factors.items():
            assert all(0.7 <= v <= 1.3 for v in f), name
        assert 0.0 <= x.noise_std <= 0.001 and math.isfinite(x.noise_std)


def test_multi_objective_reports_a_pareto_front(tmp_path):
    out = tmp_path / "multi"
    rc = tune.main([QUAD, "--out", str(out), "--trials", "5", "--objective", "multi",
                    "--space", str(_space(tmp_path)), *SHORT_WITH_PLOTS])
    assert rc == NOT_CONVERGED
    import optuna
    st = optuna.load_study(study_name="escvs-quad-multi", storage=f"sqlite:///{out / 'study.db'}")
    doc = json.loads((out / "best_metrics.json").read_text())
    done = [t for t in st.trials if t.state == optuna.trial.TrialState.COMPLETE]
    best = next(t for t in done if t.number == doc["best_trial"])
    assert len(best.values) == 2
    # the chosen set is not dominated by any completed trial
    assert not any(all(a <= b for a, b in zip(t.values, best.values)) and t.values != best.values for t in done)
    assert (out / "pareto.png").stat().st_size > 1000


def test_grid_and_common_factor_sweep_the_whole_inertia_from_end_to_end():
    from escvs_ros.offline.sim import Experiment
    from escvs_ros.tuning.scenarios import build_scenarios, spec_from_mapping

    exp = Experiment.from_files(QUAD)
    spec = spec_from_mapping({"count": 4, "method": "grid", "common_factor": True, "delay_s": [0.0, 0.0],
                              "noise_std_rel": [0.0, 0.0], "perturb": {"inertia": 0.3}})
    s = build_scenarios(spec, exp.plant_cls, exp.plant_values, 1.0)
    nominal = exp.plant_values["inertia"]
    assert not s[0].plant
    # 3 draws: x0.7, x1.0, x1.3, the same factor on Ixx, Iyy and Izz
    for sc, want in zip(s[1:], (0.7, 1.0, 1.3)):
        assert sc.factors["inertia"] == pytest.approx([want] * 3)
        assert sc.plant["inertia"] == pytest.approx([v * want for v in nominal])
        assert sc.delay_s == 0.0 and sc.noise_std == 0.0
    with pytest.raises(Exception, match="common_factor"):
        spec_from_mapping({"common_factor": 1})
    with pytest.raises(Exception, match="lhs, random or grid"):
        spec_from_mapping({"method": "sobol"})


def test_settle_objective_counts_a_re_rise_after_the_first_crossing(tmp_path):
    import numpy as np

    from escvs_ros.tuning.objective import ObjectiveSettings, run_score, settle_time

    t = np.arange(6, dtype=float)
    # below 1 % at t = 1, back above at t = 3, below again from t = 4
    J = np.array([1.0, 0.005, 0.005, 0.5, 0.001, 0.001])
    assert settle_time(t, J, 0.01) == 4.0
    assert settle_time(t, J * 0.001, 0.01) == 0.0
    assert settle_time(t, np.append(J, 0.02), 0.01) is None
    s = ObjectiveSettings(objective="settle")
    never = {"t_settle_1pct_s": None, "t_1pct_s": 1.0, "tail_over_J0": 0.1}
    assert run_score(never, s, 10.0) > 10.0
    assert run_score({"t_settle_1pct_s": 4.0, "t_1pct_s": 1.0, "tail_over_J0": 1e-4}, s, 10.0) == 4.0
    # a short real study with it: the value is the worst settling time of the batch
    out = tmp_path / "settle"
    assert tune.main([QUAD, "--out", str(out), "--trials", "2", "--objective", "settle",
                      "--space", str(_space(tmp_path)), *SHORT]) == NOT_CONVERGED
    import optuna
    st = optuna.load_study(study_name="escvs-quad-settle", storage=f"sqlite:///{out / 'study.db'}")
    done = [tr for tr in st.trials if tr.state == optuna.trial.TrialState.COMPLETE]
    assert done
    for tr in done:
        assert tr.value == pytest.approx(tr.user_attrs["t_settle_worst"])


# ----------------------------------------------------------------------------- honest outputs
def test_best_yaml_alone_runs_the_studys_length_and_reproduces_the_nominal_row(tuned, tmp_path):
    """best.yaml carries the study's --duration (4 s), not the config's 200 s: ``escvs-sim
    best.yaml`` alone is the nominal scenario (s00) of the report, figure for figure."""
    doc = json.loads((tuned / "best_metrics.json").read_text())
    plant = yaml.safe_load((tuned / "best.yaml").read_text())["quadcopter_sim"]["ros__parameters"]
    assert plant["duration_s"] == 4.0
    d = tmp_path / "alone"
    assert sim_cli.main([str(tuned / "best.yaml"), "--out", str(d), "--no-plots"]) == 0
    m = json.loads((d / "metrics.json").read_text())
    row = doc["metrics"]["tuned"][0]
    assert row["scenario_file"] == "scenarios/s00.yaml" and m["duration_s"] == 4.0
    for k in SIM_KEYS:
        assert m[k] == row[k], k
    rep = (tuned / "report.md").read_text()
    assert "| tuned | 00 | not converged | 0-4 | " in rep
    assert f"{row['J_tail_mean'] / row['J0']:.3g}" in rep


def test_console_counts_the_trials_run_says_never_and_what_the_exit_means(tmp_path, capsys):
    """A new study's first trial is the enqueued config values: --trials 3 runs 3 trials, and says
    so (it said "2 new"); a time never reached is "never" (it said "None")."""
    out = tmp_path / "c"
    assert tune.main([QUAD, "--out", str(out), "--trials", "3", "--space", str(_space(tmp_path)), *SHORT]) \
        == NOT_CONVERGED
    text = capsys.readouterr().out
    assert "3 trials (complete 3); 3 run now (of --trials 3)" in text, text
    assert "worst t_1pct = never" in text and "None" not in text
    assert "constraints: none (every completed trial is feasible)" in text
    assert "does not converge in every scenario" in text and f"exit {NOT_CONVERGED}" in text
    assert (out / "best.yaml").exists()
    # again: 3 more (the enqueued trial is not repeated)
    assert tune.main([QUAD, "--out", str(out), "--trials", "3", "--space", str(_space(tmp_path)), *SHORT]) \
        == NOT_CONVERGED
    assert "6 trials (complete 6); 3 run now" in capsys.readouterr().out


def test_help_documents_the_exit_codes(capsys):
    assert tune.main(["--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    for w in ("0 the best trial meets every constraint and converges", "4 no trial met the constraints",
              "5 feasible, but the best trial does not converge"):
        assert w in text, w


def test_a_converging_study_exits_0_and_says_what_that_means(tmp_path, capsys):
    """The nominal scenario alone, 8 s runs: the config's values end at J_tail_mean/J0 = 0.04."""
    out = tmp_path / "ok"
    assert tune.main([QUAD, "--out", str(out), "--trials", "2", "--space", str(_space(tmp_path)), "--duration", "8",
                      "--n-scenarios", "1", "--no-progress", "--no-plots"]) == tune.EXIT_OK
    text = capsys.readouterr().out
    assert ("exit 0: the best trial meets no constraint (none given) and converges in every scenario "
            "(J_tail_mean/J0 < 0.1)") in text
    doc = json.loads((out / "best_metrics.json").read_text())
    row = doc["metrics"]["tuned"][0]
    assert row["completed"] and not row["diverged"] and row["J_tail_mean"] / row["J0"] < 0.1


@pytest.mark.parametrize("flag, value, constraint", [
    ("--max-command", "1e-9", "command_peak"),
    ("--max-tail", "1e-9", "tail"),
])
def test_unmet_constraint_exits_4_with_the_least_violating_set(tmp_path, capsys, flag, value, constraint):
    out = tmp_path / "inf"
    rc = tune.main([QUAD, "--out", str(out), "--trials", "2", "--space", str(_space(tmp_path)), flag, value, *SHORT])
    assert rc == INFEASIBLE
    text = capsys.readouterr().out
    assert f"no trial met the constraints (exit {INFEASIBLE})" in text
    assert (out / "closest_infeasible.yaml").exists() and not (out / "best.yaml").exists()
    assert (out / "closest_infeasible.yaml").read_text().startswith("# NOT FEASIBLE")
    import csv
    rows = list(csv.DictReader((out / "trials.csv").open()))
    assert len(rows) == 2 and all(float(r[f"constraint_{constraint}"]) > 0 for r in rows)
    assert "**no feasible trial**" in (out / "report.md").read_text()


def test_met_constraints_are_feasible_and_recorded(tmp_path, capsys):
    out = tmp_path / "feas"
    rc = tune.main([QUAD, "--out", str(out), "--trials", "2", "--space", str(_space(tmp_path)),
                    "--max-tail", "1e6", "--max-command", "1e6", *SHORT])
    assert rc == NOT_CONVERGED                               # feasible, but 3 s runs do not converge
    assert "constraints: command_peak, tail" in capsys.readouterr().out
    import csv
    rows = list(csv.DictReader((out / "trials.csv").open()))
    assert all(float(r["constraint_tail"]) <= 0 and float(r["constraint_command_peak"]) <= 0 for r in rows)


def test_max_wheel_speed_constrains_the_satellite_and_is_refused_elsewhere(tmp_path, capsys):
    assert tune.main([QUAD, "--out", str(tmp_path / "q"), "--max-wheel-speed", "10", *SHORT]) == 2
    assert "no reaction wheels" in _one_error_line(capsys.readouterr().err)
    out = tmp_path / "sat"
    rc = tune.main([str(REPO / "config" / "satellite.yaml"), "--out", str(out), "--trials", "1",
                    "--max-wheel-speed", "1e-9", "--duration", "1", "--n-scenarios", "1", "--no-progress",
                    "--no-plots"])
    assert rc == INFEASIBLE
    import csv
    rows = list(csv.DictReader((out / "trials.csv").open()))
    assert float(rows[0]["constraint_wheel_speed_peak"]) > 0
    worst = float(rows[0]["wheel_speed_peak_worst"])
    assert worst == pytest.approx(float(rows[0]["constraint_wheel_speed_peak"]) + 1e-9)


def test_sampler_flags(tmp_path, capsys):
    import optuna

    from escvs_ros.tuning.study import make_sampler

    settings = {}
    for name, cls in (("tpe", optuna.samplers.TPESampler), ("random", optuna.samplers.RandomSampler),
                      ("nsga2", optuna.samplers.NSGAIISampler)):
        out = tmp_path / name
        argv = [QUAD, "--out", str(out), "--space", str(_space(tmp_path)), "--sampler", name, *SHORT]
        settings[name] = tune._settings(tune.build_parser().parse_args(argv))[0]
        assert isinstance(make_sampler(settings[name], 0), cls)
    # the random sampler, seeded through --seed: the same trials twice
    def params(tag: str, seed: str):
        out = tmp_path / tag
        assert tune.main([QUAD, "--out", str(out), "--trials", "3", "--space", str(_space(tmp_path)),
                          "--sampler", "random", "--seed", seed, "--duration", "1", "--n-scenarios", "1",
                          "--no-progress", "--no-plots"]) == NOT_CONVERGED
        st = optuna.load_study(study_name="escvs-quad-tail", storage=f"sqlite:///{out / 'study.db'}")
        return [t.params for t in st.trials]
    a, b = params("r1", "3"), params("r2", "3")
    assert a == b and len({tuple(sorted(p.items())) for p in a}) == 3
    assert tune.main([QUAD, "--out", str(tmp_path / "n"), "--sampler", "nsga2", "--objective", "multi",
                      "--trials", "2", "--space", str(_space(tmp_path)), "--duration", "1", "--n-scenarios", "1",
                      "--no-progress", "--no-plots"]) == NOT_CONVERGED
    capsys.readouterr()
    assert tune.main([QUAD, "--out", str(tmp_path / "x"), "--sampler", "cmaes", *SHORT]) == 2
    assert "cmaes" in capsys.readouterr().err


def test_report_labels_a_failed_run_failed_with_the_part_before_the_failure(tmp_path):
    """A set whose nominal run hits the Euler-angle singularity at 1.09 s (k = 5, omega = 20, e = 0
    in 3 s runs): the report's row says FAILED, its span 0-1.092 s and its tail over that span;
    the batch's worst tail says diverged (not a number that reads as a result)."""
    from escvs_ros.tuning.report import write_outputs
    from escvs_ros.tuning.study import open_study

    out = tmp_path / "f"
    argv = [QUAD, "--out", str(out), "--trials", "1", "--space", str(_space(tmp_path)), "--n-scenarios", "1",
            "--duration", "3", "--no-progress", "--no-plots"]
    assert tune.main(argv) == NOT_CONVERGED
    settings = tune._settings(tune.build_parser().parse_args(argv))[0]
    unstable = {"k": 5.0, "omega": 20.0, "e": 0.0}
    summary = write_outputs(out, open_study(settings), settings, command=["test"], wall_s=0.0, n_new=0,
                            variants={"unstable": unstable})
    doc = json.loads((out / "best_metrics.json").read_text())
    row = doc["metrics"]["unstable"][0]
    assert row["completed"] is False and row["diverged"] is True and row["failed_at_s"] == pytest.approx(1.092)
    assert row["metrics_span_s"] == [0.0, row["failed_at_s"]]
    rep = (out / "report.md").read_text()
    assert "| unstable | 00 | FAILED at 1.092 s | 0-1.092 | " in rep
    assert "| unstable | diverged (1 run) |" in rep
    assert summary["per_set"]["unstable"]["n_diverged"] == 1


# ----------------------------------------------------------------------------- PostgreSQL, several workers
#: Runs long enough that a trial is caught between its first and last scenario (3 runs of 30 s:
#: about 0.1-0.3 s each here), a heartbeat of 1 s and a grace of 2 s: a dead worker's trial is
#: failed and re-run within seconds.
PG_ARGS = ["--duration", "30", "--n-scenarios", "3", "--no-progress", "--no-plots", "--heartbeat", "1", "--grace", "2"]


def _tune_cmd(out: Path, url: str, *args: str) -> list[str]:
    return [sys.executable, "-m", "escvs_ros.cli.tune", QUAD, "--out", str(out), "--storage", url,
            "--study", "shared", "--space", str(_space(out.parent)), *PG_ARGS, *args]


_STORAGES: dict[str, object] = {}


def _storage(url: str):
    """One Optuna storage per server for the test's own queries (opening one costs ~0.1 s)."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    if url not in _STORAGES:
        # the workers create the tables (the test does not race them for it)
        _STORAGES[url] = optuna.storages.RDBStorage(url, engine_kwargs={"pool_pre_ping": True},
                                                    skip_table_creation=True)
    return _STORAGES[url]


def _pg_trials(url: str) -> list:
    import optuna

    return optuna.load_study(study_name="shared", storage=_storage(url)).get_trials(deepcopy=False)


def _wait_for(cond, what: str, procs=(), timeout_s: float = 120.0):
    """Poll ``cond()`` (a study query) until it returns something truthy; fail if a process died."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        got = cond()
        if got:
            return got
        for p in procs:
            assert p.poll() is None, f"exited ({p.returncode}) before {what}: {p.communicate()[1]}"
        time.sleep(0.05)
    raise AssertionError(f"timed out waiting for {what}")


def test_workers_on_postgresql_survive_a_worker_killed_mid_trial(tmp_path, postgres):
    """Two escvs-tune commands started independently on one PostgreSQL study, as on two machines,
    --until-complete 5: the first is SIGKILLed in the middle of a trial (after its first scenario).
    That trial is failed through its stale heartbeat and re-run once with the same parameters;
    the study ends with exactly 5 COMPLETE trials, all different, and the survivor's best.yaml
    is the best of them."""
    import optuna

    S = optuna.trial.TrialState
    url = postgres.url()
    n = 5
    procs = [subprocess.Popen(_tune_cmd(tmp_path / "a", url, "--until-complete", str(n)),
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)]
    procs.append(subprocess.Popen(_tune_cmd(tmp_path / "b", url, "--until-complete", str(n)),
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True))
    victim, survivor = procs
    try:
        me = f"{socket.gethostname()}:{victim.pid}"
        # the victim's trial once its first scenario is reported (the batch is under way)
        killed = _wait_for(lambda: next((t.number for t in _pg_trials(url) if t.state == S.RUNNING
                                         and t.user_attrs.get("worker") == me and t.intermediate_values), None)
                           if _study_exists(url) else None, "a running trial of the first worker", procs)
        os.kill(victim.pid, signal.SIGKILL)
        victim.wait(timeout=30)
        out, err = survivor.communicate(timeout=180)
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
                p.wait()
    assert survivor.returncode in (0, NOT_CONVERGED), err
    assert "Traceback" not in err, err
    trials = _pg_trials(url)
    by_number = {t.number: t for t in trials}
    assert by_number[killed].state == S.FAIL
    complete = [t for t in trials if t.state == S.COMPLETE]
    assert len(complete) == n, [(t.number, t.state.name) for t in trials]
    assert len({tuple(sorted(t.params.items())) for t in complete}) == n         # none ran twice
    retries = [t for t in trials if t.system_attrs.get("failed_trial") == killed]
    assert len(retries) == 1 and retries[0].state == S.COMPLETE
    assert retries[0].params == by_number[killed].params
    assert retries[0].user_attrs["worker"] != me
    # nothing left over: the others are surplus trials the last race pruned before they ran
    rest = [t for t in trials if t.state not in (S.COMPLETE, S.FAIL)]
    assert all(t.state == S.PRUNED and t.user_attrs["pruned_reason"].startswith("surplus") for t in rest), rest
    assert [t.number for t in trials if t.state == S.FAIL] == [killed]
    # best.yaml: the best of the complete trials, whoever ran them
    best = min(complete, key=lambda t: (t.values[0], t.number))
    doc = json.loads((tmp_path / "b" / "best_metrics.json").read_text())
    assert doc["best_trial"] == best.number
    written = yaml.safe_load((tmp_path / "b" / "best.yaml").read_text())["escvs_controller"]["ros__parameters"]
    for k, v in best.user_attrs["controller"].items():
        assert written[k] == v, k
    assert f"study 'shared': {len(trials)} trials" in out
    assert not (tmp_path / "a" / "best.yaml").exists()


def _study_exists(url: str) -> bool:
    import optuna

    try:
        return "shared" in {s.study_name for s in optuna.get_all_study_summaries(_storage(url))}
    except Exception:  # noqa: BLE001 - not created yet (tables missing)
        return False


def _stderr_lines(path: Path) -> list[str]:
    return [ln for ln in path.read_text().splitlines() if ln.strip()] if path.exists() else []


def test_a_worker_rides_out_a_server_restart_and_stops_with_one_line_when_it_is_gone(tmp_path, postgres):
    """The server stops mid-study: the worker says so in one line, retries, and continues when it
    is back (the study still ends with exactly --until-complete COMPLETE trials). Then a worker
    whose server stays away stops after --storage-patience with one line and exit 3."""
    import optuna

    S = optuna.trial.TrialState
    url = postgres.url()
    err_a = tmp_path / "a.err"
    with open(err_a, "w") as f:
        p = subprocess.Popen(_tune_cmd(tmp_path / "a", url, "--until-complete", "6", "--storage-patience", "60"),
                             stdout=subprocess.PIPE, stderr=f, text=True)
    try:
        _wait_for(lambda: _study_exists(url) and any(t.state == S.COMPLETE for t in _pg_trials(url)),
                  "a complete trial", [p])
        postgres.stop()
        _wait_for(lambda: any("unreachable" in ln for ln in _stderr_lines(err_a)), "the outage line", [p])
        postgres.start()
        out, _ = p.communicate(timeout=180)
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
    lines = _stderr_lines(err_a)
    assert p.returncode in (0, NOT_CONVERGED), lines
    assert "Traceback" not in err_a.read_text()
    assert len(lines) == 2, lines
    assert "unreachable" in lines[0] and "retrying for up to 60 s" in lines[0]
    assert "back after" in lines[1] and "continuing" in lines[1]
    assert sum(t.state == S.COMPLETE for t in _pg_trials(url)) == 6
    # gone for good: --storage-patience 2, then one line (and the outage's first line), exit 3
    err_b = tmp_path / "b.err"
    with open(err_b, "w") as f:
        p = subprocess.Popen(_tune_cmd(tmp_path / "b", url, "--until-complete", "1000", "--storage-patience", "2"),
                             stdout=subprocess.PIPE, stderr=f, text=True)
    try:
        _wait_for(lambda: sum(t.state == S.COMPLETE for t in _pg_trials(url)) > 6, "a new complete trial", [p])
        postgres.stop()
        p.communicate(timeout=120)
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
    lines = _stderr_lines(err_b)
    assert p.returncode == tune.EXIT_RUN, lines
    assert "Traceback" not in err_b.read_text()
    assert len(lines) == 2 and "unreachable" in lines[0], lines
    assert lines[1].startswith("escvs-tune: error: storage ") and re.search(r"unreachable for \d+ s", lines[1]), lines
    assert "--storage-patience 2" in lines[1] and "run the same command to continue" in lines[1]


def test_a_trial_waits_for_its_place_and_a_surplus_one_is_refused():
    """--until-complete's admission (real Optuna study, in memory): trial numbers decide, a place
    given up (pruned) is taken by the next, and once N are complete a later trial is surplus."""
    import threading

    import optuna

    from escvs_ros.tuning.study import admit

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.create_study()
    t = [study.ask() for _ in range(3)]
    study.tell(t[0], 1.0)
    # N = 2: below trial 2 are trial 0 (complete) and 1 (running): it waits until 1 is pruned
    timer = threading.Timer(0.2, lambda: study.tell(t[1], state=optuna.trial.TrialState.PRUNED))
    timer.start()
    try:
        assert admit(study, 2, 2, poll_s=0.01) is True
    finally:
        timer.join()
    assert study.trials[1].state == optuna.trial.TrialState.PRUNED
    study.tell(t[2], 2.0)
    assert admit(study, study.ask().number, 2, poll_s=0.01) is False      # 2 complete: surplus


def test_storage_guard_rides_out_an_outage_and_gives_up_with_one_line():
    from sqlalchemy.exc import OperationalError

    from escvs_ros.errors import EscVsError
    from escvs_ros.tuning.storage import StorageGuard

    lines: list[str] = []
    calls = [0]

    def flaky() -> str:
        calls[0] += 1
        if calls[0] <= 2:
            raise OperationalError("SELECT 1", {}, Exception("connection refused\nmore detail"))
        return "ok"

    g = StorageGuard("postgresql+psycopg://u:secret@db/x", 60.0, log=lines.append, sleep=lambda s: None)
    assert g.call(flaky) == "ok" and calls[0] == 3
    assert len(lines) == 2 and "unreachable" in lines[0] and "back after" in lines[1]
    assert "secret" not in "".join(lines) and "connection refused" in lines[0] and "more detail" not in lines[0]
    with pytest.raises(ValueError):                   # other errors are not the guard's business
        g.call(lambda: int("x"))
    calls[0] = 0
    with pytest.raises(EscVsError, match="unreachable for 0 s"):
        StorageGuard("sqlite:///x.db", 0.0, log=lines.append, sleep=lambda s: None).call(flaky)


@pytest.mark.parametrize("extra, words", [
    (["--trials", "3", "--until-complete", "3"], ["--trials and --until-complete"]),
    (["--until-complete", "0"], ["--until-complete = 0"]),
    (["--heartbeat", "5", "--grace", "5"], ["--grace = 5", "--heartbeat = 5"]),
    (["--storage-patience", "0"], ["--storage-patience = 0"]),
    # a server that cannot be reached at start-up: at once, password hidden
    (["--storage", "postgresql+psycopg://u:pw@127.0.0.1:1/x"], ["cannot open", "u:***@127.0.0.1:1", "refused"]),
])
def test_bad_distributed_options_are_one_clear_error(tmp_path, capsys, extra, words):
    assert tune.main([QUAD, "--out", str(tmp_path / "o"), *extra, *SHORT]) == 2
    line = _one_error_line(capsys.readouterr().err)
    assert "pw" not in line
    for w in words:
        assert w in line, line


def test_a_running_trial_without_a_heartbeat_is_failed_and_retried_after_the_grace(tmp_path):
    """A trial created (RUNNING) whose worker lost the server or died before its first heartbeat
    has no heartbeat row, so Optuna never finds it stale, and a worker with --until-complete
    waited for it without end (a fresh-clone run of the server-restart test: 180 s, killed).
    fail_stale fails such an orphan once it is older than the grace period and enqueues its
    retry (same parameters); a trial with a heartbeat, or younger than the grace, is left."""
    import datetime

    import optuna

    from escvs_ros.tuning.storage import fail_orphans, fail_stale, orphan_trial_ids, storage_for

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    storage = storage_for(f"sqlite:///{tmp_path / 'study.db'}", heartbeat_s=1, grace_s=2)
    study = optuna.create_study(storage=storage, study_name="orphans")
    orphan = study.ask({"x": optuna.distributions.FloatDistribution(0.0, 1.0)})   # RUNNING, no heartbeat
    beating = study.ask({"x": optuna.distributions.FloatDistribution(0.0, 1.0)})
    study._storage.record_heartbeat(beating._trial_id)
    now = datetime.datetime.now()
    assert orphan_trial_ids(study, now=now) == []                       # younger than the grace
    later = now + datetime.timedelta(seconds=3)
    assert orphan_trial_ids(study, now=later) == [orphan._trial_id]
    assert fail_orphans(study, now=later) == [orphan._trial_id]
    S = optuna.trial.TrialState
    trials = study.get_trials(deepcopy=False)
    assert [t.state for t in trials] == [S.FAIL, S.RUNNING, S.WAITING]
    assert trials[2].params == {"x": orphan.params["x"]}                 # the retry, same point
    assert trials[2].system_attrs["retry_history"] == [orphan.number]
    assert fail_orphans(study, now=later) == []                         # once
    fail_stale(study)                                                   # the beating trial stays
    assert study.get_trials(deepcopy=False)[1].state == S.RUNNING
