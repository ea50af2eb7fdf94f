# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""escvs-run end to end (real processes, real DDS) and its consistency with the launch files.

Each escvs-run gets the session's ROS_DOMAIN_ID and a namespace of its own (``--namespace``), so
it can never talk to another test's nodes.
"""

from __future__ import annotations

import ast
import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from conftest import REPO, SESSION_DOMAIN_ID, make_ros_env

from escvs_ros.analysis.results import flag_divergence
from escvs_ros.cli import run as escvs_run
from escvs_ros.offline.sim import Experiment, simulate

QUAD = REPO / "config" / "quad.yaml"
LAUNCH = REPO / "launch" / "escvs.launch.py"
RUN_TIMEOUT_S = 180


def escvs(args, ros_ns, *, timeout=RUN_TIMEOUT_S):
    cmd = [sys.executable, "-m", "escvs_ros.cli.run", *map(str, args),
           "--domain-id", str(SESSION_DOMAIN_ID), "--namespace", ros_ns, "--timeout", "120"]
    return subprocess.run(cmd, env=make_ros_env(), cwd=str(REPO), capture_output=True, text=True,
                          timeout=timeout)


def offline_metrics(exp: Experiment) -> dict:
    res = simulate(exp)
    m = res.metrics()
    flag_divergence(m, J=res.J)
    return m


COMPARED = ("J0", "J_final", "J_tail_mean", "J_tail_max", "t_10pct_s", "t_1pct_s", "uhat_peak",
            "command_peak", "final_state", "counters", "completed", "error", "experiment", "system",
            "diverged", "duration_s")


@pytest.mark.parametrize("extra,overrides", [
    ([], {}),
    (["--single-process"], {}),
    (["--delay", "0.02", "--noise-std", "0.002", "--seed", "5"],
     {"delay_s": 0.02, "noise_std": 0.002, "seed": 5}),
    (["--single-process", "--delay", "0.01", "--noise-std", "0.001", "--noise-dist", "gaussian"],
     {"delay_s": 0.01, "noise_std": 0.001, "noise_distribution": "gaussian"}),
], ids=["multi", "single", "multi-delay-noise", "single-delay-noise"])
def test_escvs_run_lockstep_metrics_equal_offline(tmp_path, ros_ns, extra, overrides):
    out = tmp_path / "out"
    p = escvs([QUAD, "--duration", "1.5", "--out", out, *extra], ros_ns)
    assert p.returncode == 0, p.stderr
    printed = json.loads(p.stdout)
    written = json.loads((out / "metrics.json").read_text())
    assert (out / "timeseries.csv").is_file() and (out / "params.yaml").is_file()
    want = json.loads(json.dumps(offline_metrics(Experiment.from_files([QUAD], duration_s=1.5, **overrides)),
                                 default=float))
    for key in COMPARED:
        assert printed[key] == want[key], key          # exact: the same J(t) samples
        assert written[key] == want[key], key
    run = printed["run"]
    assert printed["samples"] == 1500
    assert run["mode"] == "lockstep"
    assert run["missing_samples"] == {"plant": 0, "controller": 0}
    assert run["mismatched_duplicates"] == {"plant": 0, "controller": 0}
    assert run["processes"] == ("single" if "--single-process" in extra else "multi")
    chain = run["chain"]
    assert chain[-1] == "quadcopter_sim" and "escvs_controller" in chain
    assert ("delay_injector" in chain) == ("--delay" in extra)
    assert run["realtime_factor"] > 0


def test_escvs_run_names_the_failed_node(tmp_path, ros_ns):
    p = escvs([QUAD, "--duration", "1", "--set", "escvs_controller.k=-1.0", "--out", tmp_path / "out"], ros_ns)
    assert p.returncode == 1, p.stderr
    assert "node escvs_controller failed" in p.stderr
    assert "configuration error" in p.stderr
    assert "escvs_controller.k" in p.stderr          # the node's own one-line error is shown
    m = json.loads(p.stdout)
    assert m["completed"] is False and "escvs_controller" in m["error"]


def test_escvs_run_plant_error_exit_3(tmp_path, ros_ns):
    cfg = yaml.safe_load(QUAD.read_text())
    cfg["quadcopter_sim"]["ros__parameters"].update(euler0=[0.0, 1.5, 0.0], omega0=[0.0, 1.0, 0.0],
                                                   k_r=[0.0, 0.0, 0.0])
    path = tmp_path / "singular.yaml"
    path.write_text(yaml.safe_dump(cfg))
    p = escvs([path, "--duration", "2", "--out", tmp_path / "out"], ros_ns)
    assert p.returncode == 3, p.stderr
    assert "node quadcopter_sim failed: plant error: quadcopter:" in p.stderr
    m = json.loads(p.stdout)
    off = simulate(Experiment.from_files([path], duration_s=2.0))
    assert not off.completed
    assert m["completed"] is False and m["error"] == off.error     # same PlantError as offline
    assert m["samples"] == len(off.t)                              # at the same step
    assert m["J_final"] == float(off.J[-1])


def test_escvs_run_realtime(tmp_path, ros_ns):
    p = escvs([REPO / "config" / "unicycle.yaml", "--realtime", "--duration", "1.5"], ros_ns)
    assert p.returncode == 0, p.stderr
    m = json.loads(p.stdout)
    assert m["run"]["mode"] == "realtime"
    assert m["samples"] > 300                    # J and state published every timer tick
    assert m["completed"] is True and m["uhat_peak"] is not None


@pytest.mark.skipif(importlib.util.find_spec("escvs_ros.nodes.recorder") is not None,
                    reason="the recorder exists")
def test_escvs_run_record_without_recorder(tmp_path, ros_ns):
    p = escvs([QUAD, "--duration", "1", "--record", tmp_path / "bag"], ros_ns)
    assert p.returncode == 2
    assert "recording not available" in p.stderr


def test_escvs_run_config_error_is_one_line(ros_ns):
    p = escvs([QUAD, "--duration", "-1"], ros_ns)
    assert p.returncode == 2
    assert p.stderr.strip().count("\n") == 0 and "duration_s" in p.stderr


# ------------------------------------------------------------------------------ plans
@pytest.mark.parametrize("delay,std", [(0.0, 0.0), (0.05, 0.0), (0.0, 0.01), (0.05, 0.01)])
def test_plan_chain_and_gate(delay, std):
    exp = Experiment.from_files([QUAD], duration_s=2.0, delay_s=delay, noise_std=std)
    plan = escvs_run.make_plan(exp, namespace="abc")
    names = [n.name for n in plan.nodes]
    assert names[-1] == "quadcopter_sim"                     # the plant starts last
    assert ("delay_injector" in names) == (delay > 0) and ("noise_injector" in names) == (std > 0)
    remaps = escvs_run.chain_remaps(delay > 0, std > 0)
    for n in plan.nodes:
        key = "plant" if n.role == "plant" else n.name
        assert n.remaps == remaps.get(key, [])
    doc = yaml.safe_load(plan.params_yaml)
    assert set(doc) == {f"/abc/{n}" for n in names}          # namespaced section keys
    pv = doc["/abc/quadcopter_sim"]["ros__parameters"]
    assert pv["mode"] == "lockstep" and pv["duration_s"] == 2.0
    n_sim = sum(1 for n in plan.nodes if n.sim_time)
    assert pv["start_clock_subscribers"] == n_sim + 1        # + escvs-run's probe token
    ctrl = doc["/abc/escvs_controller"]["ros__parameters"]
    assert ctrl["trigger"] == "measurement" and ctrl["use_sim_time"] is True
    cmd = plan.plant.command(Path("p.yaml"), plan.namespace)
    assert cmd[1:4] == ["-m", "plant_sims.nodes", "quadcopter"]
    assert "/clock:=/abc/clock" in cmd and "__ns:=/abc" in cmd


def test_plan_realtime():
    exp = Experiment.from_files([QUAD], duration_s=2.0)
    plan = escvs_run.make_plan(exp, lockstep=False)
    doc = yaml.safe_load(plan.params_yaml)
    pv = doc["quadcopter_sim"]["ros__parameters"]
    assert pv["mode"] == "realtime" and pv["duration_s"] == 0.0
    # the plant holds its initial state until the controller (J) and the probe (~/state) match
    assert pv["start_j_subscribers"] == 1 and pv["start_state_subscribers"] == 1
    rec = escvs_run.make_plan(exp, lockstep=False, record_dir="bags")
    pv = yaml.safe_load(rec.params_yaml)["quadcopter_sim"]["ros__parameters"]
    assert pv["start_j_subscribers"] == 2 and pv["start_state_subscribers"] == 2   # + the recorder
    assert "use_sim_time" not in doc["escvs_controller"]["ros__parameters"]
    assert not any(n.sim_time for n in plan.nodes)


# ------------------------------------------------------------------------------ launch files
def _launch_tree():
    return ast.parse(LAUNCH.read_text(), filename=str(LAUNCH))


def test_launch_files_compile():
    for f in sorted((REPO / "launch").glob("*.launch.py")):
        src = f.read_text()
        compile(src, str(f), "exec")                 # syntax (no .pyc written)
        assert "generate_launch_description" in src, f


def test_launch_runs_escvs_run_plan():
    """The launch files start escvs-run's own plan (escvs_ros.cli.run_launch over make_plan), so
    nodes, merged params, remaps and start gate agree by construction (details: test_launch.py)."""
    text = LAUNCH.read_text()
    assert "from escvs_ros.cli.run_launch import" in text and "launch_setup(args)" in text
    assert "executable=spec.executable" in text and "remappings=spec.remappings" in text
