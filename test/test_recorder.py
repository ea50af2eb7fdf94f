# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The recorder node with real nodes and real bags on disk.

* a recorded lockstep run (escvs-run --record) analysed from its bag gives escvs-sim's metrics
  for the same config, exactly (MCAP and sqlite3);
* SIGINT / SIGTERM: the bag is complete (metadata, index) and holds every acknowledged message;
* SIGKILL: ``escvs-analyze --repair`` rebuilds the bag, losing at most ~1 s;
* escvs-sweep with two short cases writes its comparison figure and table, and resumes.

Every process runs on the session's ROS_DOMAIN_ID in a namespace of its own (test/conftest.py).
"""

from __future__ import annotations

import json
import signal
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from support.bags import SIM_KEYS, sim_metrics
from support.escvs import escvs_run
from support.harness import REPO, SESSION_DOMAIN_ID

from escvs_ros.analysis import bag_analysis as ba
from escvs_ros.offline.sim import Experiment, simulate

QUAD = REPO / "config" / "quad.yaml"
SATELLITE = REPO / "config" / "satellite.yaml"
RECORDER = "escvs_ros.nodes.recorder"


def _one_bag(d: Path) -> Path:
    bags = sorted(p.parent for p in d.glob("*/metadata.yaml"))
    assert len(bags) == 1, f"expected one bag in {d}: {list(d.iterdir()) if d.exists() else 'missing'}"
    return bags[0]


def _escvs_run(spawn, tmp_path: Path, name: str, *extra: str, config: Path = QUAD) -> Path:
    """A recorded escvs-run; the one bag it wrote."""
    rec = tmp_path / f"{name}_bags"
    p = escvs_run(spawn, [config, "--record", rec, "--out", tmp_path / f"{name}_run", "--quiet", *extra],
                  timeout_s=240.0, name=name)
    assert p.returncode == 0, f"escvs-run exit {p.returncode}:\n{p.stderr[-3000:]}"
    return _one_bag(rec)


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_recorded_lockstep_run_gives_escvs_sim_metrics(spawn, ros_ns, tmp_path, storage):
    exp = Experiment.from_files([QUAD], duration_s=1.0, delay_s=0.01, noise_std=1e-4, seed=5)
    sim = sim_metrics(simulate(exp))
    args = ("--duration", "1", "--delay", "0.01", "--noise-std", "1e-4", "--seed", "5",
            "--set", f"recorder.storage={storage}")
    # lossless by construction (the plant waits for the recorder's acknowledgements): no retry
    bag = _escvs_run(spawn, tmp_path, storage, *args)
    run = ba.analyze_bag(bag)
    m = run.metrics
    assert m["completed"] is True and m["error"] is None and m["plant_error"] is None
    assert m["run_end"]["plant_exit_code"] == 0 and "lockstep: done" in m["run_end"]["plant_summary"]
    assert all(v == 0 for v in m["missing_samples"].values()), m["missing_samples"]
    meta = ba.read_metadata(bag)
    assert meta["version"] == 9 and meta["storage_identifier"] == storage
    assert meta["relative_file_paths"][0].endswith(".mcap" if storage == "mcap" else ".db3")
    for k in SIM_KEYS:
        assert m[k] == sim[k], f"{k}: bag {m[k]!r} != escvs-sim {sim[k]!r}"
    assert m["experiment"] == exp.describe()           # from escvs_run.json written by the recorder
    assert (bag / "escvs_run.json").exists()
    assert m["measured_delay_s"] == pytest.approx(0.01, abs=1e-12)
    assert m["measured_noise_std"] == pytest.approx(1e-4, rel=0.1)
    assert m["controller_rate_hz"] == pytest.approx(1000.0)
    assert m["recorder_lost"] == {}
    # the controller's J carries noise here: no output uses a plant float, none is matched
    assert m["loop_latency"]["matched"] == 0 and m["loop_latency"]["p50_s"] is None
    topics = set(meta_topics(meta))
    want = {f"{ros_ns}/{t}" for t in ("J_true", "J_delayed", "J", "command", "escvs_controller/state_batch",
                                      "quadcopter_sim/state_batch", "clock")}
    assert want == topics, (want - topics, topics - want)   # states as batches, no per-step ~/state
    assert m["bag"]["roles"]["plant_state"] == f"{ros_ns}/quadcopter_sim/state_batch"
    # offered QoS recorded as the publishers offer it (this project's topics: reliable, volatile)
    qos = {t["topic_metadata"]["name"]: t["topic_metadata"]["offered_qos_profiles"]
           for t in meta["topics_with_message_count"]}
    assert qos[f"{ros_ns}/J_true"][0]["reliability"] == "reliable"
    assert qos[f"{ros_ns}/J_true"][0]["durability"] == "volatile"


def _distinct_steps(bag: Path) -> dict[str, int]:
    """Distinct steps per recorded topic: header stamps, /clock values, else bag times (J)."""
    out = {}
    reader = ba.BagReader(bag)
    batches = [t for t, ti in reader.topics.items() if ti.msgtype == "std_msgs/msg/Float64MultiArray"]
    tds = ba.read_topics(reader, [t for t in reader.topics if t not in batches])
    tds.update(ba.read_state_batches(reader, batches))
    for name, td in tds.items():
        if "clock" in td.cols:
            t = td.cols["clock"]
        elif td.stamp_ns is not None:
            t = td.stamp_ns
        else:
            t = td.log_ns
        out[name] = int(np.unique(t).size)
    return out


def test_lockstep_recording_under_cpu_hog_has_every_step(spawn, ros_ns, tmp_path):
    """A busy loop holds a core while a full-chain lockstep run is recorded: every recorded topic
    has every step (distinct stamps == the steps the plant says it ran), nothing lost. With a
    credit window of 100 steps (below the state batches' 200) the plant waits for the recorder
    again and again: each wait ends through the plant's hold clock and batch flush, and still
    every step of every topic is there. (The default window is the path of every other recorded
    lockstep run in the suite, which are lossless too; one run under the hog is with the
    demanding window.)"""
    import subprocess

    window = 100
    extra = ("--set", f"quadcopter_sim.record_window={window}")
    hog = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        bag = _escvs_run(spawn, tmp_path, "hog", "--duration", "2", "--full-chain", *extra)
    finally:
        hog.kill()
        hog.wait()
    end = json.loads((bag / "escvs_run_end.json").read_text())
    assert end["completed"] is True and end["plant_error"] is None, end
    # the plant's own summary line: "lockstep: done, N steps = ..."
    steps = int(end["plant_summary"].split("lockstep: done, ", 1)[1].split(" steps", 1)[0])
    assert steps == end["steps_expected"] == 2000
    waits = int(end["plant_summary"].split("waits for the recorder ", 1)[1].split(";", 1)[0])
    assert waits > 0, end["plant_summary"]
    have = _distinct_steps(bag)
    want = [f"{ros_ns}/{t}" for t in ("clock", "J_true", "J_delayed", "J", "command",
                                      "escvs_controller/state_batch", "quadcopter_sim/state_batch")]
    assert set(want) <= set(have), set(want) - set(have)
    assert {t: have[t] for t in want} == {t: steps for t in want}
    meta = ba.read_metadata(bag)
    custom = meta.get("custom_data") or {}
    assert json.loads(custom.get("escvs_recorder_lost", "{}")) == {}
    m = ba.analyze_bag(bag).metrics
    assert m["completed"] is True and all(v == 0 for v in m["missing_samples"].values()), m["missing_samples"]


def test_realtime_recording_at_1khz_loses_nothing_under_cpu_hog(spawn, ros_ns, tmp_path):
    """Real time, 1 kHz, a busy loop holding a core: the bag has every sample the plant and the
    controller published on J, command and both ~/state_batch topics. Expectation from the
    publishers themselves: their publication sequence numbers have no gap in the bag
    (recorder_lost), so the per-topic missing count (realtime: from those numbers) is 0; and each
    published J and command has its state row (the plant and the controller add the row in the
    same call that publishes it; the controller's final zero has none).

    The satellite, not the quadcopter: this test is about the recording, and a real-time run of
    the paper's quadcopter law on an overloaded machine can end early at the Euler singularity
    (a fresh-clone suite run with a second busy loop: theta reached 90 deg at 2.2 s), which is
    the loop's delay at work, not the recorder's. The satellite's quaternion has no singular
    attitude, so the run always completes and every sample is accounted for."""
    import subprocess

    hog = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        bag = _escvs_run(spawn, tmp_path, "rt", "--realtime", "--duration", "3", config=SATELLITE)
    finally:
        hog.kill()
        hog.wait()
    m = ba.analyze_bag(bag).metrics
    key = [f"{ros_ns}/{t}" for t in ("J", "command", "escvs_controller/state_batch", "satellite_sim/state_batch")]
    counts = {t: m["bag"]["topics"][t]["count"] for t in key}
    assert all(n > 30 for n in counts.values()), counts            # it did record the run
    assert not any(t.endswith("/state") for t in m["bag"]["topics"]), m["bag"]["topics"]
    rows = ba.read_state_batches(bag, key[2:])
    assert rows[key[3]].n == counts[key[0]], (rows[key[3]].n, counts)        # a row per plant J
    assert 0 <= counts[key[1]] - rows[key[2]].n <= 1, (rows[key[2]].n, counts)  # ... per command
    lost = m["recorder_lost"]
    assert isinstance(lost, dict) and not any(lost.get(t) for t in key), lost
    # the recorder's first publication sequence numbers: every topic from its first message. The
    # plant holds its start until its readers (the recorder among them) are matched, and the
    # controller subscribes J only once its command and ~/state have theirs (escvs-run's start
    # gate): before that gate, the recorder (which subscribes a topic when it discovers its
    # publisher) missed the controller's first 30-48 outputs under the hog
    first = json.loads((ba.read_metadata(bag).get("custom_data") or {}).get("escvs_recorder_first_seq", "{}"))
    assert {t: first.get(t) for t in key} == {t: 1 for t in key}, first
    assert {t: m["missing_samples"][t] for t in key} == {t: 0 for t in key}, m["missing_samples"]
    assert m["completed"] is True, m["error"]
    # real loop latency (plant J stamp -> the command that used it): positive, and every output
    # that used a J is matched (no injector: the controller uses the plant's own floats). The
    # outputs before the controller's first J (flag 16) used none and are left out: under a CPU
    # hog that first J once arrived 38 ms after the plant's first sample, and 31 of those outputs'
    # placeholder J_used (0.0) were counted as unmatched before the analysis read the flags
    lat = m["loop_latency"]
    assert lat["matched"] > 100 and lat["unmatched"] == 0, lat
    assert 0.0 < lat["p50_s"] <= lat["p99_s"] <= lat["max_s"], lat


def meta_topics(meta):
    return [t["topic_metadata"]["name"] for t in meta["topics_with_message_count"]]


def _recorder(spawn, out: Path, *params: str):
    args = ["-p", f"output_dir:={out}", "-p", "bag_name:=bag", *sum((["-p", p] for p in params), [])]
    return spawn.node(RECORDER, *args, clock=False)


def _publish(probe, pub, start: int, n: int, rate_hz: float) -> None:
    from std_msgs.msg import Float64

    m = Float64()
    t0 = time.monotonic()
    for k in range(start, start + n):
        m.data = float(k)
        pub.publish(m)
        d = t0 + (k - start + 1) / rate_hz - time.monotonic()
        if d > 0:
            time.sleep(d)


def _deep_qos():
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    return QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_interrupted_bag_is_complete(spawn, ros_probe, tmp_path, sig):
    from rclpy.duration import Duration
    from rosbags.highlevel import AnyReader
    from std_msgs.msg import Float64

    p = _recorder(spawn, tmp_path, "topics:=[J_true, J]")
    pub = ros_probe.publisher(Float64, "J_true", _deep_qos())
    assert ros_probe.spin_until(lambda: pub.get_subscription_count() >= 1, 30.0), spawn.stderr(p)
    n = 1500
    _publish(ros_probe, pub, 0, n, 1000.0)
    assert pub.wait_for_all_acked(Duration(seconds=5.0))
    p.send_signal(sig)
    _publish(ros_probe, pub, n, 200, 1000.0)          # still publishing while it shuts down
    assert p.wait(timeout=20) == 0, spawn.stderr(p)
    bag = tmp_path / "bag"
    meta = ba.read_metadata(bag)                        # metadata.yaml written
    td = ba.read_topics(bag)[f"{ros_probe.namespace}/J_true"]
    vals = td.cols["data"]
    assert np.array_equal(vals[:n], np.arange(n, dtype=float)), "acknowledged messages missing"
    assert np.array_equal(vals, np.arange(vals.size, dtype=float))      # contiguous, in order
    assert meta["message_count"] == vals.size
    with AnyReader([bag]) as r:                          # index/summary readable by rosbags
        assert sum(c.msgcount for c in r.connections) == vals.size
    assert np.all(np.diff(td.log_ns) >= 0)
    assert "bag closed" in spawn.stderr(p)


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_sigkilled_recorder_bag_can_be_repaired(spawn, ros_probe, tmp_path, storage):
    from std_msgs.msg import Float64

    from escvs_ros.cli.analyze import main as analyze_main

    p = _recorder(spawn, tmp_path, "topics:=[J_true]", f"storage:={storage}")
    pub = ros_probe.publisher(Float64, "J_true", _deep_qos())
    assert ros_probe.spin_until(lambda: pub.get_subscription_count() >= 1, 30.0), spawn.stderr(p)
    _publish(ros_probe, pub, 0, 3000, 1000.0)
    # 1 s without publishing before the kill: a recorder starved by the other test process
    # takes its input late, so the data it could have flushed by the kill is all that was
    # published up to 1 s before it, two flush periods
    ros_probe.spin_for(1.0)
    t_kill = time.time_ns()
    p.send_signal(signal.SIGKILL)
    p.wait(timeout=10)
    bag = tmp_path / "bag"
    assert not (bag / "metadata.yaml").exists()
    assert analyze_main(["--repair", str(bag), "--quiet"]) == 0
    td = ba.read_topics(bag)[f"{ros_probe.namespace}/J_true"]
    vals = td.cols["data"]
    assert vals.size > 1000
    assert np.array_equal(vals, np.arange(vals.size, dtype=float)), "repaired bag is not a clean prefix"
    lost_s = (t_kill - int(td.log_ns[-1])) / 1e9
    assert lost_s <= 2.0, f"{lost_s:.3f} s before the kill lost ({vals.size} of 3000 kept; flush period 0.5 s)"
    assert (bag / "metadata.yaml").exists()


def test_recorder_refuses_existing_bag_and_bad_storage(spawn, tmp_path):
    (tmp_path / "bag").mkdir()
    p = _recorder(spawn, tmp_path)
    assert p.wait(timeout=60) == 2
    err = spawn.stderr(p).strip().splitlines()
    assert err[-1].startswith("error:") and "exists already" in err[-1]
    p = spawn.node(RECORDER, "-p", f"output_dir:={tmp_path}", "-p", "storage:=rosbag1", clock=False)
    assert p.wait(timeout=60) == 2
    assert "storage" in spawn.stderr(p).strip().splitlines()[-1]


def test_sweep_two_cases_figure_table_and_resume(spawn, ros_ns, tmp_path):
    out = tmp_path / "sweep"
    cmd = [sys.executable, "-m", "escvs_ros.cli.sweep", str(QUAD), "--delay", "0,0.01", "--duration", "0.5",
           "--jobs", "1", "--domain-base", str(SESSION_DOMAIN_ID), "--namespace", ros_ns,
           "--no-case-plots", "--out", str(out)]
    p = spawn(cmd, name="sweep")
    assert p.wait(timeout=600) == 0, spawn.stderr(p)[-3000:]
    assert (out / "J_comparison.png").stat().st_size > 10_000
    summary = json.loads((out / "summary.json").read_text())
    rows = {r["bag"]: r for r in summary["cases"]}
    assert set(rows) == {"delay0_noise0_seed0", "delay0.01_noise0_seed0"}
    assert all(r["status"] == "done" and r["completed"] for r in rows.values())
    assert rows["delay0.01_noise0_seed0"]["measured_delay_s"] == pytest.approx(0.01, abs=1e-12)
    table = (out / "summary.md").read_text()
    assert "delay0.01_noise0_seed0" in table and "J_tail_mean" in table
    for c in rows:
        m = json.loads((out / "cases" / c / "analysis" / "metrics.json").read_text())
        assert m["samples"] == 500
    # resumable: a second sweep finds both cases done and only redoes the comparison
    t0 = time.monotonic()
    p2 = spawn(cmd, name="sweep2")
    assert p2.wait(timeout=120) == 0, spawn.stderr(p2)
    assert "already done" in spawn.stderr(p2)
    assert time.monotonic() - t0 < 60


def test_sim_time_assignment_survives_lost_clocks():
    """Lockstep message order with /clock samples lost: every message still gets its step."""
    from escvs_ros.analysis.recorder_timing import assign_sim_times

    dt = 1_000_000
    lost = {5, 6, 12}
    ck, cv, cs, pending, expect = [], [], [], [], {}
    for k in range(20):
        base = 100 * k
        if k not in lost:
            ck.append(base)
            cv.append(k * dt)
            cs.append(k + 1)                       # the writer's sequence numbers count every clock
        for off, name, stamped in ((1, "J_true", False), (2, "state", True), (5, "J", False),
                                   (6, "command", True)):
            if k == 12 and name == "state":
                continue                            # a lost state too: the command anchors step 12
            item = (base + off, name, f"{name}{k}", k * dt if stamped else None, 1)
            pending.append(item)
            expect[item[2]] = k * dt
    out, keep = assign_sim_times(pending, ck, cv, cs, poll_no=2)
    assert [o[3] for o in keep] == [] or all(o[2].endswith("19") for o in keep)
    out2, keep2 = assign_sim_times(keep, ck, cv, cs, poll_no=3, final=True)
    assert keep2 == []
    got = {raw: t for t, _src, _tp, raw in out + out2}
    assert got == expect
    assert [t for t, *_ in out + out2] == sorted(t for t, *_ in out + out2)


def test_sim_time_assignment_waits_for_a_lagging_clock():
    """A /clock reader that lags behind the J topic must not make the recorder guess: while
    /clock is live, J waits (past PENDING_MAX_POLLS) for the clock after it and gets its own step.
    Without the wait (clock silent) the old fallback times it at the last known step."""
    from escvs_ros.analysis.recorder_timing import PENDING_MAX_POLLS, assign_sim_times

    dt = 1_000_000
    ck, cv, cs = [100 * k for k in range(5)], [k * dt for k in range(5)], [k + 1 for k in range(5)]
    pending = [(100 * k + 5, "J", f"J{k}", None, 1) for k in range(3, 9)]
    late = 1 + 10 * PENDING_MAX_POLLS
    out, keep = assign_sim_times(pending, ck, cv, cs, poll_no=late, clocks_live=True)
    assert [o[3] for o in out] == ["J3"]                # J4 has no later clock yet: waits
    assert [o[2] for o in keep] == [f"J{k}" for k in range(4, 9)]
    # the lagging clocks arrive (the plant's hold clock ends the last step): every J at its step
    ck2, cv2, cs2 = ck + [100 * k for k in range(5, 10)], cv + [k * dt for k in range(5, 9)] + [8 * dt], \
        cs + [k + 1 for k in range(5, 10)]
    out2, keep2 = assign_sim_times(keep, ck2, cv2, cs2, poll_no=late + 1, clocks_live=True)
    assert keep2 == [] and {o[3]: o[0] for o in out2} == {f"J{k}": k * dt for k in range(4, 9)}
    # the fallback once /clock is silent: no later clock, so the last known step (a guess)
    out3, keep3 = assign_sim_times(keep, ck, cv, cs, poll_no=late, clocks_live=False)
    assert keep3 == [] and {o[0] for o in out3} == {4 * dt}


def test_acknowledgement_follows_stamps_and_batch_rows_not_bag_times(spawn, ros_probe, tmp_path):
    """The recorder acknowledges a stamped topic up to its latest header stamp and a state batch
    up to its last row, not up to their bag times. A batch sent by an age timer after
    Clock(t_2) holds rows up to t_1 only, and a late duplicate command stamped t_1 sent after
    Clock(t_2) is timed t_2: acknowledging t_2 for them let a plant that failed at step 2 end
    before the recorder held its command and controller row (one CI run lost both)."""
    from geometry_msgs.msg import WrenchStamped
    from rosgraph_msgs.msg import Clock

    from escvs_ros.nodes.recorder import ACK_QOS
    from escvs_ros.ros.clock import set_stamp
    from escvs_ros.ros.state_batch import StateBatch

    topics = "[/clock, command, escvs_controller/state_batch]"
    p = spawn.node(RECORDER, "-p", f"output_dir:={tmp_path}", "-p", "bag_name:=bag", "-p", "use_sim_time:=true",
                   "-p", f"topics:={topics}", "-p", f"ack_topics:={topics}", "-p", "ack_topic:=record_ack")
    cmd = ros_probe.publisher(WrenchStamped, "command", _deep_qos())
    batch = StateBatch(ros_probe.node, 100, ["x"], topic="escvs_controller/state_batch")
    clock = ros_probe.clock_publisher
    acks = ros_probe.subscribe(Clock, "record_ack", ACK_QOS)
    assert ros_probe.wait_matched(cmd, batch.publisher, clock, acks, timeout=60.0), spawn.stderr(p)[-2000:]
    dt = 1_000_000
    m = WrenchStamped()

    def command(k: int) -> None:
        set_stamp(m.header.stamp, k * dt)
        cmd.publish(m)

    def tick(k: int) -> None:
        ros_probe.publish_clock(k * dt)
        ros_probe.spin_for(0.01)

    def acked() -> int:
        return max((c.clock.sec * 1_000_000_000 + c.clock.nanosec for c in acks.msgs), default=-1)

    for k in (0, 1):
        tick(k)
        command(k)
        batch.add(k * dt, 0, k * dt, [float(k)])
        ros_probe.spin_for(0.01)
    tick(2)
    command(1)                          # a late duplicate of step 1's command, after Clock(t_2)
    batch.flush()                       # the age timer: rows t_0, t_1, sent after Clock(t_2)
    for _ in range(40):                 # the plant's hold clock
        tick(2)
    assert acked() == dt, (acked(), spawn.stderr(p)[-2000:])
    command(2)
    batch.add(2 * dt, 0, 2 * dt, [2.0])
    batch.flush()
    assert ros_probe.spin_until(lambda: acked() == 2 * dt, 30.0, poll=lambda: tick(2)), acked()
    assert spawn.stop(p) == 0, spawn.stderr(p)[-2000:]


def test_recorded_plant_error_run_holds_every_step_up_to_the_error(spawn, ros_ns, tmp_path):
    """A plant error ends a recorded lockstep run early: the plant waits for the recorder's
    acknowledgement of its last published step before it exits 3, so the bag holds every step
    up to the error, the same steps as escvs-sim, and the analysis says plant error."""
    import yaml

    cfg = yaml.safe_load(QUAD.read_text())
    cfg["quadcopter_sim"]["ros__parameters"].update(euler0=[0.0, 1.5, 0.0], omega0=[0.0, 1.0, 0.0],
                                                   k_r=[0.0, 0.0, 0.0])
    path = tmp_path / "singular.yaml"
    path.write_text(yaml.safe_dump(cfg))
    off = simulate(Experiment.from_files([path], duration_s=2.0))
    assert not off.completed and len(off.t) > 100
    rec = tmp_path / "bags"
    p = escvs_run(spawn, [path, "--duration", "2", "--record", rec, "--quiet"], timeout_s=240.0, name="perr")
    assert p.returncode == 3, p.stderr[-3000:]
    m = ba.analyze_bag(_one_bag(rec)).metrics
    assert m["plant_error"] and m["completed"] is False
    assert m["steps_expected"] == len(off.t)
    assert all(v == 0 for v in m["missing_samples"].values()), m["missing_samples"]
    assert m["samples"] == len(off.t) and m["J_final"] == float(off.J[-1])
