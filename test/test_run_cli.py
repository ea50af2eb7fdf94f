# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""escvs-run end to end (real processes, real DDS) and its consistency with the launch files.

Each escvs-run gets the session's ROS_DOMAIN_ID and a namespace of its own (``--namespace``), so
it can never talk to another test's nodes.
"""

from __future__ import annotations

import ast
import json
import os
import resource
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from support.escvs import escvs_run, offline_metrics
from support.harness import REPO

from escvs_ros.cli import run as run_cli
from escvs_ros.cli.run_plan import REALTIME_STATE_BATCH
from escvs_ros.offline.sim import Experiment, simulate

QUAD = REPO / "config" / "quad.yaml"
LAUNCH = REPO / "launch" / "escvs.launch.py"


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
def test_escvs_run_lockstep_metrics_equal_offline(spawn, tmp_path, extra, overrides):
    out = tmp_path / "out"
    p = escvs_run(spawn, [QUAD, "--duration", "1.5", "--out", out, *extra])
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


def test_escvs_run_names_the_failed_node(spawn, tmp_path):
    p = escvs_run(spawn, [QUAD, "--duration", "1", "--set", "escvs_controller.k=-1.0", "--out", tmp_path / "out"])
    assert p.returncode == 1, p.stderr
    assert "node escvs_controller failed" in p.stderr
    assert "configuration error" in p.stderr
    assert "escvs_controller.k" in p.stderr          # the node's own one-line error is shown
    m = json.loads(p.stdout)
    assert m["completed"] is False and "escvs_controller" in m["error"]


def test_escvs_run_plant_error_exit_3(spawn, tmp_path):
    cfg = yaml.safe_load(QUAD.read_text())
    cfg["quadcopter_sim"]["ros__parameters"].update(euler0=[0.0, 1.5, 0.0], omega0=[0.0, 1.0, 0.0],
                                                   k_r=[0.0, 0.0, 0.0])
    path = tmp_path / "singular.yaml"
    path.write_text(yaml.safe_dump(cfg))
    p = escvs_run(spawn, [path, "--duration", "2", "--out", tmp_path / "out"])
    assert p.returncode == 3, p.stderr
    assert "node quadcopter_sim failed: plant error: quadcopter:" in p.stderr
    m = json.loads(p.stdout)
    off = simulate(Experiment.from_files([path], duration_s=2.0))
    assert not off.completed
    assert m["completed"] is False and m["error"] == off.error     # same PlantError as offline
    assert m["samples"] == len(off.t)                              # at the same step
    assert m["J_final"] == float(off.J[-1])


def test_escvs_run_realtime(spawn, tmp_path):
    # --sched-priority 1: every node's process on SCHED_FIFO, or a warning from each node that
    # the OS refused it (no CAP_SYS_NICE / RLIMIT_RTPRIO); the run is the same either way
    p = escvs_run(spawn, [REPO / "config" / "unicycle.yaml", "--realtime", "--duration", "1.5",
                          "--sched-priority", "1", "--out", tmp_path / "out"])
    assert p.returncode == 0, p.stderr
    allowed = os.geteuid() == 0 or resource.getrlimit(resource.RLIMIT_RTPRIO)[0] >= 1
    for node in ("escvs_controller", "unicycle_sim"):
        log = (tmp_path / "out" / "logs" / f"{node}.stderr").read_text()
        assert (("threads on SCHED_FIFO priority 1" in log) if allowed else
                ("SCHED_FIFO priority 1 refused" in log and "default policy" in log)), log
    m = json.loads(p.stdout)
    assert m["run"]["mode"] == "realtime"
    assert m["samples"] > 300                    # a state row for every timer tick (in batches)
    assert m["completed"] is True and m["uhat_peak"] is not None
    # the run's span: 1.5 s from the plant's first state (at most one row per 1 ms step), the
    # probe's read-on for the last batches (run_supervise.REALTIME_DRAIN_S) not included
    assert m["samples"] <= 1501, m["samples"]
    # ... and its wall time the same span: from the plant's first state (the probe's start is
    # backdated to it from the first batch's stamps) to the end of the duration
    assert 1.45 <= m["run"]["wall_time_s"] <= 1.75, m["run"]


def _escvs_run_with_recorder_module(spawn, module: str, args) -> subprocess.CompletedProcess:
    """escvs-run (in a child process) whose recorder module is ``module`` instead of
    escvs_ros.nodes.recorder: what a user without the recorder (or with one that has no node
    class) gets."""
    code = ("import sys; import escvs_ros.cli.run as r, escvs_ros.cli.run_supervise as s; "
            f"r.RECORDER_MODULE = s.RECORDER_MODULE = {module!r}; sys.exit(r.main(sys.argv[1:]))")
    p = spawn([sys.executable, "-c", code, *map(str, args), "--namespace", spawn.namespace, "--timeout", "60"],
              name="escvs_run_rec")
    rc = p.wait(timeout=120)
    return subprocess.CompletedProcess(args, rc, spawn.stdout(p), spawn.stderr(p))


def test_escvs_run_record_without_recorder_is_refused(spawn, tmp_path):
    """--record when the recorder module is not installed: exit 2, one line, nothing started."""
    p = _escvs_run_with_recorder_module(spawn, "escvs_ros.nodes.no_such_recorder",
                                        [QUAD, "--duration", "1", "--record", tmp_path / "bag"])
    assert p.returncode == 2, p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "recording not available" in lines[0] and "no_such_recorder" in lines[0], p.stderr
    assert not (tmp_path / "bag").exists() and p.stdout == ""


def test_escvs_run_single_process_record_without_recorder_node_is_refused(spawn, tmp_path):
    """--single-process --record when the recorder module has no RecorderNode class (it cannot be
    built in-process): the recorder, first of the chain, fails with the configuration error and
    the reason, the run ends at once as failed (exit 1: a node failed), no traceback."""
    p = _escvs_run_with_recorder_module(spawn, "escvs_ros.errors",
                                        [QUAD, "--duration", "1", "--single-process", "--record", tmp_path / "bag"])
    assert p.returncode == 1, p.stderr
    assert "recording not available in --single-process (escvs_ros.errors has no RecorderNode class)" in p.stderr
    assert "node recorder failed: exit code 2 (configuration error)" in p.stderr, p.stderr
    assert "Traceback" not in p.stderr
    m = json.loads(p.stdout)
    assert m["completed"] is False and "recorder" in m["error"] and m["samples"] == 0, m


def test_escvs_run_timeout_stops_the_run_and_reports_it(spawn, tmp_path):
    """--timeout: a lockstep run that needs far longer (60 s simulated) is stopped after 4 s of
    wall time: exit 1, the timeout named on stderr and in the metrics, every node stopped."""
    import os

    p = escvs_run(spawn, [QUAD, "--duration", "60", "--out", tmp_path / "out"], timeout_s=4.0)
    assert p.returncode == 1, p.stderr
    assert "timeout: the run did not finish within 4 s of wall time" in p.stderr, p.stderr
    m = json.loads(p.stdout)
    assert m["completed"] is False and "timeout" in m["error"], m["error"]
    assert json.loads((tmp_path / "out" / "metrics.json").read_text())["completed"] is False
    assert m["samples"] < 60000
    nodes = m["run"]["nodes"]
    assert set(nodes) == {"escvs_controller", "quadcopter_sim"}, nodes
    for name, info in nodes.items():
        assert info["exit_code"] is not None, name               # stopped by escvs-run, not left running
        with pytest.raises(ProcessLookupError):
            os.kill(info["pid"], 0)


def test_escvs_run_config_error_is_one_line(spawn):
    p = escvs_run(spawn, [QUAD, "--duration", "-1"])
    assert p.returncode == 2
    assert p.stderr.strip().count("\n") == 0 and "duration_s" in p.stderr


# ------------------------------------------------------------------------------ plans
@pytest.mark.parametrize("delay,std", [(0.0, 0.0), (0.05, 0.0), (0.0, 0.01), (0.05, 0.01)])
def test_plan_chain_and_gate(delay, std):
    exp = Experiment.from_files([QUAD], duration_s=2.0, delay_s=delay, noise_std=std)
    plan = run_cli.make_plan(exp, namespace="abc")
    names = [n.name for n in plan.nodes]
    assert names[-1] == "quadcopter_sim"                     # the plant starts last
    assert ("delay_injector" in names) == (delay > 0) and ("noise_injector" in names) == (std > 0)
    remaps = run_cli.chain_remaps(delay > 0, std > 0)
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
    plan = run_cli.make_plan(exp, lockstep=False)
    doc = yaml.safe_load(plan.params_yaml)
    pv = doc["quadcopter_sim"]["ros__parameters"]
    assert pv["mode"] == "realtime" and pv["duration_s"] == 0.0
    # the plant holds its initial state until the controller (J) and the probe (~/state) match
    assert pv["start_j_subscribers"] == 1 and pv["start_state_subscribers"] == 1
    rec = run_cli.make_plan(exp, lockstep=False, record_dir="bags")
    pv = yaml.safe_load(rec.params_yaml)["quadcopter_sim"]["ros__parameters"]
    assert pv["start_j_subscribers"] == 2 and pv["start_state_subscribers"] == 2   # + the recorder
    assert "use_sim_time" not in doc["escvs_controller"]["ros__parameters"]
    # the probe reads both nodes' states in batches (one DDS sample per 50 steps, not per step);
    # without the probe's state readers (--single-process: in-process hooks) there are none
    assert pv["state_batch"] == REALTIME_STATE_BATCH == 50
    assert doc["escvs_controller"]["ros__parameters"]["state_batch"] == 50
    single = run_cli.make_plan(exp, lockstep=False, probe_state_topic=False).params
    assert single["quadcopter_sim"]["state_batch"] == 0 and "state_batch" not in single["escvs_controller"]
    assert not any(n.sim_time for n in plan.nodes)
    # a recorded real-time run records the batches too: the J chain and the command each step,
    # the states as rows, no /clock, no per-step ~/state, no telemetry; the controller's start gate
    # counts the recorder among its state readers (the probe and the recorder: 2)
    rp = rec.params
    assert rp["recorder"]["topics"] == ["J", "command", "escvs_controller/state_batch", "quadcopter_sim/state_batch"]
    assert rp["escvs_controller"]["state_batch"] == 50
    assert rp["escvs_controller"]["start_state_subscribers"] == 2
    assert rp["escvs_controller"]["start_command_subscribers"] == 2           # the plant, the recorder
    # with the recorder alone (--single-process: the probe reads in process) the batches are there
    solo = run_cli.make_plan(exp, lockstep=False, record_dir="bags", probe_state_topic=False).params
    assert solo["quadcopter_sim"]["state_batch"] == 50 and solo["escvs_controller"]["state_batch"] == 50
    assert solo["escvs_controller"]["start_state_subscribers"] == 1
    # a topic list set on the command line is the recorder's, and not gated for
    own = run_cli.make_plan(exp, lockstep=False, record_dir="bags", sets=["recorder.topics=[J]"])
    assert "topics" not in own.params["recorder"]
    assert [n.params for n in own.nodes if n.name == "recorder"] == [["topics:=[J]"]]
    assert own.params["quadcopter_sim"]["start_state_subscribers"] == 1      # the probe only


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
