# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""J faults (dropouts, frozen J, outliers, late samples) from one seeded description
(:mod:`escvs_ros.core.faults`): the schedule itself (ROS-free), and the fault injector node in a
lockstep loop over DDS equal to the offline simulator bit for bit, also with a stalled node."""

from __future__ import annotations

import dataclasses
import re

import numpy as np
import pytest
from support.params import QUAD_YAML as QUAD

from escvs_ros.core.faults import (
    F_DROP,
    F_FREEZE,
    F_LATE,
    F_SPIKE,
    FaultLine,
    FaultModel,
    parse_episode,
)
from escvs_ros.errors import ConfigError
from escvs_ros.offline.sim import Experiment, simulate
from escvs_ros.schemas.injector import fault_model_from_values

FAULTS = {"seed": 3, "spike_prob": 0.002, "spike_size": 0.05, "spike_len_s": 0.002, "late_s": 0.02,
          "dropout_prob": 2e-4, "dropout_len_s": 0.05,
          "episodes": ["dropout@0.5+0.2", "dropout@1.2+0.7", "freeze@2.0+0.1", "late@2.5+0.1"]}


def test_schedule_is_blockwise_deterministic_and_has_each_kind():
    m = fault_model_from_values(FAULTS)
    code, val = m.schedule(10_000)
    again = fault_model_from_values(FAULTS)
    parts = [again.schedule(n)[0] for n in (100, 5000, 9000, 10_000)]      # extended in steps
    np.testing.assert_array_equal(parts[-1], code)
    assert np.all(code[500:700] == F_DROP) and np.all(code[1200:1900] == F_DROP)
    assert np.all(code[2000:2100] == F_FREEZE) and np.all(code[2500:2600] == F_LATE)
    spikes = code == F_SPIKE
    assert spikes.sum() > 10 and set(np.unique(val[spikes])) == {-0.05, 0.05}
    other = fault_model_from_values({**FAULTS, "seed": 4}).schedule(10_000)[0]
    assert not np.array_equal(other, code)
    assert not FaultModel().active and FaultModel().schedule(10)[0].size == 0


def test_fault_line_kinds():
    m = FaultModel(sample_period_s=0.001, late_s=0.003, spike_size=1.0,
                   episodes=[parse_episode("dropout@0.002+0.002"), parse_episode("freeze@0.005+0.002"),
                             parse_episode("spike@0.008+0.001"), parse_episode("late@0.010+0.002")])
    line = FaultLine(m)
    out = [line(k * 1e-3, float(k)) for k in range(13)]
    assert out[:2] == [0.0, 1.0]
    assert np.isnan(out[2]) and np.isnan(out[3])          # dropout
    assert out[4] == 4.0
    assert out[5] == 4.0 and out[6] == 4.0                 # frozen: the last output repeated
    assert out[7] == 7.0
    assert out[8] == 9.0                                    # spike +1
    assert out[10] == 7.0 and out[11] == 8.0                # late by 3 ms
    assert out[12] == 12.0


@pytest.mark.parametrize("bad, param", [({"dropout_prob": 1.5}, "dropout_prob"),
                                        ({"episodes": ["crash@1+1"]}, "episodes"),
                                        ({"episodes": ["dropout@1"]}, "episodes"),
                                        ({"freeze_len_s": -1.0}, "freeze_len_s")])
def test_fault_parameters_rejected_with_name(bad, param):
    with pytest.raises(ConfigError) as ei:
        fault_model_from_values({**FAULTS, **bad})
    assert ei.value.parameter == param


def faulty_experiment(duration_s: float = 3.0) -> Experiment:
    exp = Experiment.from_files([QUAD], duration_s=duration_s)
    return dataclasses.replace(exp, fault_values=dict(FAULTS))


def test_offline_replays_the_schedule():
    exp = faulty_experiment()
    off = simulate(exp)
    clean = simulate(Experiment.from_files([QUAD], duration_s=3.0))
    bad = np.isnan(off.J_measured)
    code = exp.faults().schedule(exp.n_steps)[0]
    np.testing.assert_array_equal(bad, code == F_DROP)
    assert bad[500:700].all() and bad[1200:1900].all()
    assert np.all(off.J_measured[2001:2100] == off.J_measured[2000])      # frozen
    assert not np.array_equal(off.J, clean.J)                             # the faults acted


rclpy = pytest.importorskip("rclpy")


def _held(jm: np.ndarray) -> np.ndarray:
    """The law's J_used: the measured J where finite, else the last finite one."""
    held = jm.copy()
    for k in np.flatnonzero(~np.isfinite(jm)):
        held[k] = held[k - 1]
    return held


@pytest.mark.parametrize("stall, phase", [(False, "last_step"), (True, "last_step"), (False, "last_j")])
def test_lockstep_with_faults_equals_offline(spawn, ros_probe, tmp_path, stall, phase):
    """The fault injector node in the lockstep chain: J(t), the state, uhat and the command equal
    the offline loop's bit for bit, through two dropouts (one shorter, one longer than
    j_timeout_s: stale, then resumed), a frozen J, late samples and random spikes; with
    ``stall`` the fault injector and the controller are also stopped (SIGSTOP) mid-run; with
    ``resume_phase`` last_j the stale dither's wind-down and the resume at the last J's phase
    too."""
    from support.lockstep import assert_same_as_offline, run_lockstep

    exp = faulty_experiment()
    if phase != "last_step":
        exp = dataclasses.replace(exp, controller_values={**exp.controller_values, "resume_phase": phase})
        assert not np.array_equal(simulate(exp).command, simulate(faulty_experiment()).command)
    off = simulate(exp)
    stalls = [("fault", 0.4, 0.2), ("controller", 1.0, 0.3)] if stall else []
    online = run_lockstep(spawn, ros_probe, tmp_path, exp, delay=False, noise=False, faults=True,
                          stalls=stalls)
    np.testing.assert_array_equal(online["J_used"], _held(off.J_measured))
    assert_same_as_offline({**online, "J_used": off.J_measured}, off)


# ------------------------------------------------------------------------------ analysis
def test_find_episodes_lengths_kinds_and_recovery():
    from escvs_ros.analysis.fault_episodes import COMMAND_GAP, J_DROPOUT, J_GAP, find_episodes

    t = np.arange(0, 20.0, 0.001)
    J = np.exp(-t)                                  # below 1 % of J0 from t = 4.6 s on
    J[(t >= 8.0) & (t < 9.0)] = 0.5                 # a fault kicks J up until 9 s
    j_times = t[~((t > 3.0) & (t < 3.5))]           # the plant stalled 0.5 s
    cmd_times = t[~((t > 8.0) & (t < 8.25))]        # the controller stalled 0.25 s
    meas_t = j_times
    meas_v = np.where((meas_t >= 12.0) & (meas_t < 12.2), np.nan, 1.0)   # a 0.2 s NaN dropout
    keep = ~((meas_t > 15.0) & (meas_t < 16.0))                             # 1 s nothing published
    eps = find_episodes(t, J, j_times_s=j_times, command_times_s=cmd_times, measured=(meas_t[keep], meas_v[keep]))
    got = [(e["kind"], round(e["start_s"], 3), round(e["length_s"], 3)) for e in eps]
    assert got == [(J_GAP, 3.0, 0.5), (COMMAND_GAP, 8.0, 0.25), (J_DROPOUT, 12.0, 0.2), (J_DROPOUT, 15.0, 1.0)]
    assert eps[0]["recover_s"] == pytest.approx(4.606 - 3.5, abs=2e-3)
    assert eps[1]["recover_s"] == pytest.approx(9.0 - 8.25, abs=2e-3)
    assert eps[1]["J_peak/J0"] == pytest.approx(0.5)
    assert eps[2]["recover_s"] == 0.0


def test_a_dropout_with_a_short_j_gap_inside_is_still_a_dropout():
    """Under load the plant can miss a few periods inside a dropout (seen on a fresh clone: a
    0.08 s J gap inside the injected 0.5 s dropout hid the dropout). The controller's input gap
    is J's own only when J's gaps cover at least half of it."""
    from escvs_ros.analysis.fault_episodes import J_DROPOUT, J_GAP, find_episodes

    t = np.arange(0, 10.0, 0.001)
    J = np.exp(-t)
    j_times = t[~((t > 2.2) & (t < 2.3)) & ~((t > 6.0) & (t < 6.4))]
    meas_t = j_times[~((j_times > 2.0) & (j_times < 2.5)) & ~((j_times > 5.95) & (j_times < 6.4))]
    eps = find_episodes(t, J, j_times_s=j_times, measured=(meas_t, np.ones_like(meas_t)))
    got = [(e["kind"], round(e["start_s"], 3), round(e["length_s"], 3)) for e in eps]
    # 2.0-2.5: 0.1 s of J's own gap inside 0.5 s without input, a dropout; 5.95-6.4: J's 0.4 s
    # gap covers 0.4 of the input's 0.45 s, J's own gap (a plant stall), not a dropout
    assert got == [(J_DROPOUT, 2.0, 0.5), (J_GAP, 2.2, 0.1), (J_GAP, 6.0, 0.4)], got


def test_realtime_stall_and_dropout_recover_and_are_found_in_the_bag(spawn, tmp_path):
    """Real time over DDS, recorded, on the certified quadcopter config
    (``config/quad_robust.yaml``) from a far start of its region (``bench/quad_start_far.yaml``,
    J0 = 2, where 1 % of J0 lies well above the dither's ripple floor of J): after convergence,
    the controller stopped (SIGSTOP) for 0.5 s and a 0.5 s J dropout (nothing published). The
    loop recovers below 1 % of J0 within issue 23's 10 s after each, and escvs-analyze's
    episodes hold both, with their lengths (among the scheduling gaps a loaded machine adds).

    History: on ``docs/tuning/quad_channels_paper/best.yaml`` (tuned from the paper's start only,
    j_timeout_s 0.5 s) this was an expected failure: under the suite's load the loop diverged
    after the dropout in 1 of 7 fresh-clone runs (Euler singularity). The certified set rides a
    J gap shorter than its j_timeout_s (2.5 s) on the last good J; bench/fault_matrix.py measured
    87 recorded real-time fault runs of it under a busy loop (stalls and dropouts of 0.2-2 s,
    during the transient and after convergence), all recovered and none diverged. Earlier
    analysis defects this test found: a starved recorder's reception times shortening the
    dropout (now timed by the plant's stamps of the J it forwards), a controller started 2.1 s
    after the plant (the start gate now holds the plant until the chain reads its inputs), and a
    scheduling gap longer than the stall taken for it (the injected episodes are those that
    overlap the stall's own window and the dropout's schedule)."""
    import json

    import yaml
    from support.escvs import escvs_run
    from support.harness import REPO

    from escvs_ros.analysis.bag_metrics import analyze_bag
    from escvs_ros.analysis.bags import BagReader, read_state_batches
    from escvs_ros.analysis.fault_episodes import COMMAND_GAP, J_DROPOUT
    from escvs_ros.cli.analyze import expand_bags
    from escvs_ros.tuning.report import best_params_doc

    # the config with the far start laid over it (the package's params-file rules) and the dropout
    cfg = best_params_doc([str(REPO / "config" / "quad_robust.yaml"), str(REPO / "bench" / "quad_start_far.yaml")],
                          {}, {"fault_injector": {"episodes": ["dropout@9+0.5"]}})
    assert cfg["quadcopter_sim"]["ros__parameters"]["euler0"] == [1.0, 0.6, -0.8]
    assert cfg["escvs_controller"]["ros__parameters"]["j_timeout_s"] > 0.5      # the dropout is ridden
    path = tmp_path / "faults.yaml"
    path.write_text(yaml.safe_dump(cfg))
    rec = tmp_path / "rec"
    p = escvs_run(spawn, [path, "--realtime", "--duration", "13", "--stall", "controller@6+0.5",
                          "--record", rec, "--out", tmp_path / "out"])
    assert p.returncode == 0, p.stderr
    m = json.loads(p.stdout)
    assert m["completed"] and not m["diverged"], m
    (stall,) = m["run"]["stalls"]
    assert stall["node"] == "escvs_controller" and 0.45 < stall["stopped_for_s"] < 0.7
    (bag,) = expand_bags([str(rec)])
    # the bag holds the states as ~/state_batch rows (no per-step ~/state, no telemetry): one row
    # per step with unique stamps, over the whole run (the last partial batches flushed at the end)
    names = {"/".join(t.split("/")[-2:]) for t in BagReader(bag).topics}
    assert {"escvs_controller/state_batch", "quadcopter_sim/state_batch"} <= names, names
    assert not {t.rsplit("/", 1)[-1] for t in names} & {"state", "odom", "euler", "clock"}, names
    reader = BagReader(bag)
    rows = read_state_batches(reader, [t for t in reader.topics if t.endswith("/state_batch")])
    count = {"/".join(t.split("/")[-1:]): ti.count for t, ti in reader.topics.items()}
    for name, td in rows.items():
        st = td.stamp_ns
        assert np.all(np.diff(st) > 0) and (st[-1] - st[0]) / 1e9 > 12.5, (name, st.size)
        # a row per published J (plant) and per command (controller; its final zero has none)
        n_pub = count["J"] if "quadcopter_sim" in name else count["command"] - 1
        assert st.size == n_pub, (name, st.size, count)
    eps = analyze_bag(bag, averaged=False).metrics["fault_episodes"]
    brief = [(e["kind"], round(e["start_s"], 3), round(e["length_s"], 3)) for e in eps]   # for messages

    def overlapping(kind: str, lo: float, hi: float) -> dict:
        """The longest episode of ``kind`` overlapping [lo, hi] s (a loaded machine adds
        scheduling gaps anywhere in the run, some longer than the injected ones)."""
        near = [e for e in eps if e["kind"] == kind and e["start_s"] < hi and e["start_s"] + e["length_s"] > lo]
        assert near, (kind, lo, hi, brief)
        return max(near, key=lambda e: e["length_s"])

    t_stop, t_for = stall["stopped_at_s"], stall["stopped_for_s"]
    cmd = overlapping(COMMAND_GAP, t_stop, t_stop + t_for)
    # the schedule, dropout@9+0.5, is on the injector's clock, which starts with its first J
    drop = overlapping(J_DROPOUT, 8.5, 10.5)
    # the command gap holds the stall and the controller's restart after SIGCONT: a resumed
    # process needs CPU to get its executor and timer going again (0.32 s extra with a busy loop
    # on the other core), so the gap is never shorter than the stall and at most 1 s longer
    assert stall["stopped_for_s"] - 0.1 < cmd["length_s"] < stall["stopped_for_s"] + 1.0, brief
    assert 5.5 < cmd["start_s"] < 7.5 and abs(cmd["start_s"] - t_stop) < 0.5, (t_stop, brief)
    assert abs(drop["length_s"] - 0.5) < 0.1, brief
    assert 8.5 < drop["start_s"] < 10.5, brief
    for e in (cmd, drop):
        assert e["recover_s"] is not None and e["recover_s"] < 10.0, brief     # issue 23's target


def test_realtime_plant_command_timeout_treats_old_commands_as_absent(spawn, ros_probe, tmp_path):
    """A realtime plant with command_timeout_s = 0.1 (input_timeout_s 5 s, so only the new
    timeout can act): fresh commands spin it up; commands stamped 1 s in the past, arriving at
    the same rate, are absent (the rate only decays, one logged episode); commands stopping
    give the safe input after 0.1 s, not after input_timeout_s."""
    import time

    from geometry_msgs.msg import Vector3Stamped
    from rclpy.time import Duration
    from sensor_msgs.msg import JointState
    from support.lockstep import DEEP
    from support.params import write_params

    node = "quadcopter_sim"
    params = {"inertia": [0.0075, 0.0075, 0.013], "k_r": [0.00375, 0.1, 0.15], "euler0": [0.0, 0.0, 0.0],
              "omega0": [0.0, 0.0, 0.0], "mode": "realtime", "input_timeout_s": 5.0, "command_timeout_s": 0.1,
              "command_type": "vector3", "dt": 0.001}
    pf = write_params(tmp_path / "rt.yaml", {node: params})
    state = ros_probe.subscribe(JointState, f"{node}/state", DEEP)
    pub = ros_probe.publisher(Vector3Stamped, "command")
    plant = spawn.plant("quadcopter", "--params-file", str(pf), name="rt_cmd_timeout")
    assert ros_probe.spin_until(lambda: len(state) > 20, 30.0), spawn.stderr(plant)
    m = Vector3Stamped()
    m.vector.x = 0.5 * 0.0075                           # p' = 0.5 rad/s^2 at p = 0

    def publish_for(seconds, age_s):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            m.header.stamp = (ros_probe.node.get_clock().now() - Duration(seconds=age_s)).to_msg()
            pub.publish(m)
            ros_probe.spin_for(0.01)

    def p_now():
        return state.msgs[-1].position[3]

    def episodes():
        return spawn.stderr(plant).count("command older than command_timeout_s")

    # Under load the probe's own publishing can pause for more than 0.1 s while it sends fresh
    # commands (seen on a loaded 2-core machine: one extra episode 0.16 s into the first phase),
    # so the episodes are counted per phase: the old commands make exactly one, the stop one more.
    publish_for(0.8, 0.0)
    p_fresh = p_now()
    assert p_fresh > 0.1, p_fresh                       # fresh commands act
    n_fresh = episodes()
    publish_for(0.8, 1.0)
    p_old = p_now()
    assert p_old < p_fresh, (p_fresh, p_old)            # old ones do not: only the decay p' = -0.5 p
    assert episodes() == n_fresh + 1, spawn.stderr(plant)
    publish_for(0.5, 0.0)
    p_back = p_now()
    assert p_back > p_old                               # fresh again: acting
    assert "fresh commands again" in spawn.stderr(plant)
    ros_probe.spin_for(0.6)                             # commands stop: absent after 0.1 s
    # the stop's episode is the last line of its kind, after the last fresh commands (counting
    # before the stop raced it: a loaded probe read the count 0.1 s after its last command)
    err = spawn.stderr(plant)
    assert err.rfind("command older than command_timeout_s") > err.rfind("fresh commands again"), err
    assert p_now() < p_back
    assert spawn.stop(plant) == 0
    # the last line counts the episodes logged and the steps integrated with the safe input
    err = spawn.stderr(plant)
    last = re.search(r"realtime: stopped; \d+ steps; command_timeout_s episodes (\d+) \((\d+) steps", err)
    assert last is not None, err[-2000:]
    assert int(last.group(1)) == episodes() >= 2 and int(last.group(2)) >= 500, last.group(0)
