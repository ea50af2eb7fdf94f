# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""escvs-verify: a real verification (short runs) that is interrupted by SIGINT and resumed,
worst cases that rerun bit for bit in escvs-sim, verdicts, intervals and refused inputs."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from scipy import stats

from escvs_ros.analysis.results import read_timeseries_csv
from escvs_ros.cli import sim as sim_cli
from escvs_ros.cli import verify
from escvs_ros.verify.region import Criteria
from escvs_ros.verify.runs import envelope, verdict
from escvs_ros.verify.stats import clopper_pearson_interval, quantiles, wilson_interval

REPO = Path(__file__).resolve().parent.parent
SAT = str(REPO / "config" / "satellite.yaml")
QUAD = str(REPO / "config" / "quad.yaml")

#: A small satellite region: every rotation, short runs, a lax level so that some runs pass.
REGION = {"count": 6, "method": "random", "seed": 4, "include_nominal": False,
          "region": {"q0": {"rotation": "uniform"}, "omega0": {"ball": 0.05}},
          "duration_s": 6.0, "criteria": {"below": 0.3, "within_s": 6.0, "stay_to_end": False},
          "target_pass_rate": 0.5}


def _region(tmp_path: Path, doc: dict = REGION, name: str = "region.yaml") -> Path:
    p = tmp_path / name
    p.write_text(yaml.safe_dump(doc))
    return p


def _lines(path: Path) -> int:
    return len(path.read_text().splitlines()) if path.exists() else 0


def _default_sigint() -> None:
    """In the child before exec: SIGINT unblocked and at its default, as a user's Ctrl-C meets
    it. An ignored SIGINT is inherited through exec, and a suite started as a background job of
    a non-interactive shell (``make test &``, a CI runner's script) runs with SIGINT ignored
    (POSIX); two fresh-clone runs started so had the child run to its end through the SIGINT
    (exit 1, nothing on stderr). Reproduced: this test under a parent with SIGINT ignored fails
    so without this reset and passes with it."""
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _parent_sigint() -> str:
    """The test process's SIGINT state, for the failure message."""
    return (f"parent SIGINT handler {signal.getsignal(signal.SIGINT)!r}, "
            f"blocked: {signal.SIGINT in signal.pthread_sigmask(signal.SIG_BLOCK, [])}")


def _cli(args: list[str]) -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    return subprocess.Popen([sys.executable, "-m", "escvs_ros.cli.verify", *args, "--no-progress", "--no-plots"],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=_default_sigint)


#: The resume test's region: runs long enough (about 0.3 s each here) that a SIGINT sent once
#: the first run is stored lands while the others run; with REGION's 6 s runs all six took
#: 0.1 s, and a fresh-clone run with a busy loop sent it after the last (exit 1, not 130).
RESUME_REGION = {**REGION, "duration_s": 100.0, "criteria": {**REGION["criteria"], "within_s": 100.0}}


def test_interrupted_verification_resumes_to_the_same_results(tmp_path):
    region = _region(tmp_path, RESUME_REGION)
    args = [SAT, "--region", str(region)]
    # the uninterrupted reference (target 50 % missed: exit 1)
    ref = tmp_path / "ref"
    assert verify.main([*args, "--out", str(ref), "--no-progress", "--no-plots"]) == 1
    # interrupted by SIGINT once the first run is stored
    out = tmp_path / "out"
    p = _cli([*args, "--out", str(out)])
    deadline = time.monotonic() + 120
    while _lines(out / "results.jsonl") < 1 and p.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    at_signal = _lines(out / "results.jsonl")
    p.send_signal(signal.SIGINT)
    so, err = p.communicate(timeout=120)
    kept = _lines(out / "results.jsonl")
    assert p.returncode == 130, (err, so, f"{at_signal} stored when signalled", _parent_sigint())
    assert "interrupted" in err and 1 <= kept < REGION["count"]
    assert not (out / "results.json").exists()
    # a torn last line (a write cut short) is dropped, not fatal
    with open(out / "results.jsonl", "a") as f:
        f.write('{"index": 5, "kind": "pa')
    # same arguments: the stored runs are skipped, the rest run (in two worker processes)
    p = _cli([*args, "--out", str(out), "--jobs", "2"])
    stdout, err = p.communicate(timeout=300)
    assert p.returncode == 1, err
    assert f"{kept} done before, {REGION['count'] - kept} to run" in stdout
    assert _lines(out / "results.jsonl") == REGION["count"]
    assert json.loads((out / "results.json").read_text()) == json.loads((ref / "results.json").read_text())
    # other arguments in the same directory: refused with one line
    p = _cli([*args, "--out", str(out), "--seed", "9"])
    _, err = p.communicate(timeout=120)
    assert p.returncode == 2 and len(err.strip().splitlines()) == 1 and "other region" in err, err


def test_worst_case_reruns_bit_for_bit_in_escvs_sim(tmp_path):
    out = tmp_path / "v"
    assert verify.main([SAT, "--region", str(_region(tmp_path)), "--out", str(out), "--no-progress"]) in (0, 1)
    res = json.loads((out / "results.json").read_text())
    runs = {r["index"]: r for r in map(json.loads, (out / "results.jsonl").read_text().splitlines())}
    assert len(res["worst"]) == 5 and (out / "basin.png").stat().st_size and (out / "worst_J.png").stat().st_size
    assert "![basin](basin.png)" in (out / "report.md").read_text()
    for w in res["worst"][:2]:
        sim_out = tmp_path / f"sim{w['index']}"
        assert sim_cli.main([SAT, str(out / w["file"]), "--out", str(sim_out), "--no-plots"]) == 0
        m = json.loads((sim_out / "metrics.json").read_text())
        r = runs[w["index"]]
        for key in ("J0", "J_tail_mean", "J_tail_max", "J_final", "t_1pct_s", "uhat_peak"):
            assert m[key] == r[key], key          # exact: the same run, not a similar one
        assert m["samples"] == r["samples"]
        # the J series too (at the CSV's 10 digits): the stored envelope of escvs-sim's J/J0
        cols = read_timeseries_csv(sim_out / "timeseries.csv")
        t_env, y_env = envelope(cols["t"], cols["J"] / r["J0"])
        assert t_env == pytest.approx(r["envelope"]["t"], abs=1e-9)
        assert y_env == pytest.approx(r["envelope"]["J_over_J0"], rel=1e-8)


def test_verdicts_name_the_failure():
    c = Criteria(below=0.01, within_s=5.0, stay_to_end=True, max_wheel_speed=600.0)
    ok = {"error": None, "finite": True, "diverged": False, "wheel_speed_peak": 10.0, "command_peak_max": 1.0,
          "t_settle_s": 4.0, "t_below_s": 3.0}
    assert verdict(ok, c, 60.0) == "pass"
    assert verdict({**ok, "t_settle_s": 6.0}, c, 60.0) == "not_settled"
    assert verdict({**ok, "t_settle_s": None}, c, 60.0) == "not_settled"
    assert verdict({**ok, "wheel_speed_peak": 601.0}, c, 60.0) == "wheel_limit"
    assert verdict({**ok, "diverged": True}, c, 60.0) == "diverged"
    assert verdict({**ok, "finite": False, "diverged": True}, c, 60.0) == "nonfinite"
    assert verdict({**ok, "error": "singular"}, c, 60.0) == "plant_error"
    loose = Criteria(below_abs=0.01, within_s=5.0, stay_to_end=False)
    assert verdict({**ok, "t_settle_s": None}, loose, 60.0) == "pass"
    assert verdict({**ok, "t_below_s": 5.5}, loose, 60.0) == "not_reached"


def test_plant_error_is_a_named_failure_and_the_exit_code_tells_the_target(tmp_path):
    # the quadcopter started at pitch 89.5 deg, pitching up: the Euler singularity at once
    doc = {"count": 2, "method": "random", "include_nominal": False, "duration_s": 2.0,
           "region": {"euler0": {"range": [[0.0, 0.1], [1.562, 1.5625], [0.0, 0.1]]},
                      "omega0": {"range": [[0.0, 0.0], [2.0, 2.5], [0.0, 0.0]]}},
           "criteria": {"below": 0.5}, "target_pass_rate": 0.5}
    out = tmp_path / "q"
    assert verify.main([QUAD, "--region", str(_region(tmp_path, doc)), "--out", str(out), "--no-progress",
                        "--no-plots"]) == verify.EXIT_TARGET_MISSED
    res = json.loads((out / "results.json").read_text())
    assert res["kinds"]["plant_error"] == 2 and res["passed"] == 0 and not res["target_met"]
    assert "singularity" in res["worst"][0]["error"]
    # a lax criterion that the paper's satellite meets from every start: target met, exit 0
    lax = {**REGION, "count": 2, "duration_s": 3.0, "criteria": {"below": 5.0}, "target_pass_rate": 1.0}
    assert verify.main([SAT, "--region", str(_region(tmp_path, lax, "lax.yaml")), "--out", str(tmp_path / "s"),
                        "--no-progress", "--no-plots"]) == verify.EXIT_OK


@pytest.mark.parametrize("n", [1, 7, 20, 200])
def test_intervals_match_scipy(n):
    for k in sorted({0, 1, n // 2, n - 1, n}):
        ref = stats.binomtest(k, n).proportion_ci(0.95, method="wilson")
        assert wilson_interval(k, n) == pytest.approx((ref.low, ref.high), abs=1e-12)
        ref = stats.binomtest(k, n).proportion_ci(0.95, method="exact")
        assert clopper_pearson_interval(k, n) == pytest.approx((ref.low, ref.high), abs=1e-12)


def test_quantiles_count_missing_values_as_never():
    q = quantiles([1.0, 2.0, None, 3.0], (0.5, 1.0))
    assert q["p50"] == pytest.approx(2.5) and q["max"] is None


BAD = [
    ({**REGION, "criteria": {"below": 0.01, "below_abs": 0.1}}, "below"),
    ({**REGION, "criteria": {"within_s": 3.0}}, "below"),
    ({**REGION, "criteria": {"below": 0.01, "settle": 1}}, "settle"),
    ({**REGION, "criteria": {"below": -1}}, "below"),
    ({**REGION, "criteria": {"below": 0.01, "within_s": 50.0}}, "within_s"),
    ({k: v for k, v in REGION.items() if k != "criteria"}, "criteria"),
    ({**REGION, "target_pass_rate": 1.5}, "target_pass_rate"),
    ({**REGION, "region": {"q0": {"rotation": "gaussian"}}}, "q0"),
    ({**REGION, "regoin": {}}, "regoin"),
]


@pytest.mark.parametrize("doc,key", BAD)
def test_bad_region_files_are_refused_with_one_line(tmp_path, capsys, doc, key):
    rc = verify.main([SAT, "--region", str(_region(tmp_path, doc)), "--out", str(tmp_path / "o"), "--no-progress"])
    err = capsys.readouterr().err
    assert rc == verify.EXIT_CONFIG
    assert len(err.strip().splitlines()) == 1 and key in err, err


def test_ros_mode_runs_each_scenario_in_real_time_over_dds(tmp_path):
    # two quadcopter starts near the paper's, 2 s each, real time over DDS (escvs-run's nodes)
    doc = {"count": 2, "method": "random", "seed": 1, "include_nominal": False, "duration_s": 2.0,
           "delay_s": [0.0, 0.0], "noise_std_rel": [0.0, 0.0], "perturb": {},
           "region": {"euler0": {"range": [-0.2, 0.2]}}, "criteria": {"below": 0.5}, "target_pass_rate": 0.5}
    region = _region(tmp_path, doc)
    out = tmp_path / "ros"
    p = _cli([QUAD, "--region", str(region), "--out", str(out), "--ros"])
    stdout, err = p.communicate(timeout=300)
    assert p.returncode in (0, 1), err
    assert "real-time runs over DDS" in stdout
    assert json.loads((out / "verify.json").read_text())["mode"] == "ros"
    runs = [json.loads(x) for x in (out / "results.jsonl").read_text().splitlines()]
    assert len(runs) == 2 and all(r["kind"] != "run_error" for r in runs), runs
    for r in runs:
        assert r["samples"] > 1000 and r["J0"] > 0          # 2 s of the 1 kHz plant's states
        assert (out / "ros" / f"s{r['index']:04d}" / "params.yaml").is_file()
    assert json.loads((out / "results.json").read_text())["mode"] == "ros"
    # the offline verification of the same scenarios is another store: refused in this one
    p = _cli([QUAD, "--region", str(region), "--out", str(out)])
    _, err = p.communicate(timeout=120)
    assert p.returncode == 2 and "other mode" in err, err
    p = _cli([QUAD, "--region", str(region), "--out", str(tmp_path / "x"), "--ros", "--jobs", "2"])
    _, err = p.communicate(timeout=120)
    assert p.returncode == 2 and "--jobs" in err, err


#: 32 satellite starts of 10 s (about 0.1-0.3 s of computing each here): long enough to kill a dask
#: worker in the middle of a run.
DASK_REGION = {**REGION, "count": 32, "duration_s": 10.0,
               "criteria": {"below": 0.3, "within_s": 10.0, "stay_to_end": False}}


def _records(path: Path) -> list[dict]:
    return [json.loads(x) for x in path.read_text().splitlines()]


def _without_wall(rec: dict) -> dict:
    return {k: v for k, v in rec.items() if k != "wall_s"}


def test_verification_on_a_dask_cluster_survives_a_killed_worker(tmp_path, dask_cluster):
    """escvs-verify --scheduler on a real scheduler with two worker processes; one worker is
    SIGKILLed while it runs a scenario, once some results are in. Its scenario is re-run on the
    other worker: every index is stored exactly once, and every record (wall time aside) and
    results.json equal a local run's, bit for bit."""
    from distributed import Client

    args = [SAT, "--region", str(_region(tmp_path, DASK_REGION))]
    ref = tmp_path / "ref"
    assert verify.main([*args, "--out", str(ref), "--no-progress", "--no-plots"]) in (0, 1)
    out = tmp_path / "dask"
    p = _cli([*args, "--out", str(out), "--scheduler", dask_cluster.address])
    try:
        with Client(dask_cluster.address, timeout=60, set_as_default=False) as c:
            addr = next(a for a, w in c.scheduler_info()["workers"].items() if w["name"] == "w0")
            deadline = time.monotonic() + 120
            running: list = []
            while not running:
                assert p.poll() is None, p.communicate()
                assert time.monotonic() < deadline, "no run caught on worker w0"
                if _lines(out / "results.jsonl") >= 4:
                    running = [k for k in c.processing([addr]).get(addr, []) if "escvs-verify-" in str(k)]
                time.sleep(0.01)
            dask_cluster.kill("w0")
            assert _lines(out / "results.jsonl") < DASK_REGION["count"]        # killed mid-way
        stdout, err = p.communicate(timeout=300)
    finally:
        if p.poll() is None:
            p.kill()
            p.communicate()
    assert p.returncode in (0, 1), err
    assert f"{DASK_REGION['count']} to run, on the dask scheduler {dask_cluster.address}" in stdout
    recs = _records(out / "results.jsonl")
    assert sorted(r["index"] for r in recs) == list(range(DASK_REGION["count"]))     # none lost, none twice
    local = {r["index"]: r for r in _records(ref / "results.jsonl")}
    for r in recs:
        assert _without_wall(r) == _without_wall(local[r["index"]]), r["index"]
    assert json.loads((out / "results.json").read_text()) == json.loads((ref / "results.json").read_text())


def test_scheduler_option_is_refused_with_ros_or_jobs_and_an_unreachable_one_is_one_line(tmp_path, capsys,
                                                                                      monkeypatch):
    from escvs_ros.verify import runs

    args = [SAT, "--region", str(_region(tmp_path)), "--out", str(tmp_path / "o"), "--no-progress"]
    assert verify.main([*args, "--scheduler", "tcp://127.0.0.1:1", "--jobs", "2"]) == verify.EXIT_CONFIG
    assert "--jobs" in capsys.readouterr().err
    assert verify.main([*args, "--scheduler", "tcp://127.0.0.1:1", "--ros"]) == verify.EXIT_CONFIG
    assert "--ros" in capsys.readouterr().err
    monkeypatch.setattr(runs, "SCHEDULER_CONNECT_S", 0.5)
    assert verify.main([*args, "--scheduler", "tcp://127.0.0.1:1"]) == verify.EXIT_CONFIG
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "--scheduler 'tcp://127.0.0.1:1': cannot connect" in err, err
