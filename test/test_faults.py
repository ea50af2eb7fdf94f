# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Fault injection on the controller with real processes over real DDS.

Each test prints one ``FAULT ...`` line with its measured figures (``pytest -s`` shows them;
docs/faults.md tabulates them). Timing assertions carry slack for a loaded 2-core machine;
the figures printed are the measured ones.
"""

from __future__ import annotations

import math
import random
import signal
import time

import pytest
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64, String
from std_srvs.srv import SetBool
from support.feed import answer_j
from support.harness import RosProbe
from support.params import QUAD_PLANT
from support.safety import (
    CONTROLLER,
    LENIENT_DIAG,
    NODE,
    QUAD,
    Diag,
    Feeder,
    cmd_of,
    diag_remap,
    finite_within,
    log_lines,
    log_time_s,
    sd,
    spin_feeding,
    stamps,
    subscribe_controller,
)

from escvs_ros.core.law import FLAG_NONFINITE_J, FLAG_NOT_STARTED, FLAG_SATURATED, FLAG_TIME_BACKWARDS
from escvs_ros.errors import ConfigError
from escvs_ros.ros.clock import set_stamp, stamp_to_ns
from escvs_ros.ros.qos import CLOCK_QOS
from escvs_ros.schemas.controller import ControllerConfig
from plant_sims.nodes import EXIT_PLANT_ERROR

PLANT_NODE = "quadcopter_sim"
RATE = 250.0                 # controller timer [Hz]
TIMEOUT = 0.5                # j_timeout_s (the default)
TICK = 1.0 / RATE
ZERO = [0.0, 0.0, 0.0]


def report(name: str, **figures) -> None:
    print(f"\nFAULT {name}: " + ", ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}"
                                        for k, v in figures.items()))


def start_controller(spawn, params_file, name="ctrl.yaml", **params):
    pf = params_file(NODE, {**QUAD, **LENIENT_DIAG, "rate_hz": RATE, "j_timeout_s": TIMEOUT, **params},
                     name=name)
    return spawn.node(CONTROLLER, "--params-file", str(pf), *diag_remap(spawn))


def start_plant(spawn, params_file, **params):
    pf = params_file(PLANT_NODE, {**QUAD_PLANT, "mode": "realtime", "dt": 0.002, "j_topic": "J",
                                  "input_timeout_s": 0.5, "duration_s": 0.0, "telemetry_every": 0,
                                  **params}, name="plant.yaml")
    return spawn.plant("quadcopter", "--params-file", str(pf), name="plant")


def running(state, n: int = 20) -> bool:
    """The controller's last n states: not stale, started."""
    if len(state) < n:
        return False
    return all(sd(m)["stale"] == 0.0 and not int(sd(m)["flags"]) & FLAG_NOT_STARTED
               for m in state.msgs[-n:])


# ------------------------------------------------------------------------------------------
def test_plant_killed_then_restarted_realtime(spawn, ros_probe, params_file):
    ctrl = start_controller(spawn, params_file)
    cmd, state = subscribe_controller(ros_probe)
    plant = start_plant(spawn, params_file)
    assert ros_probe.spin_until(lambda: running(state, 100), 30.0), spawn.stderr(ctrl) + spawn.stderr(plant)
    assert ros_probe.spin_until(lambda: any(cmd_of(m) != ZERO for m in cmd.msgs[-50:]), 10.0)

    # SIGKILL the plant: no goodbye, J just stops
    n0 = len(cmd)
    t_kill_wall = time.time_ns()
    t_kill_mono = time.monotonic_ns()
    plant.send_signal(signal.SIGKILL)
    plant.wait(timeout=5)
    assert ros_probe.spin_until(lambda: len(state) > 0 and sd(state.last)["stale"] == 1.0, 5.0)
    # and some safe outputs after the first one (they must all be zero)
    assert ros_probe.spin_until(lambda: sum(cmd_of(m) == ZERO for m in cmd.msgs[n0:]) >= 10, 5.0)
    i_zero = next(i for i in range(n0, len(cmd)) if cmd_of(cmd.msgs[i]) == ZERO)
    reaction_stamp = (stamp_to_ns(cmd.msgs[i_zero].header.stamp) - t_kill_wall) / 1e9
    reaction_probe = (cmd.arrival_ns[i_zero] - t_kill_mono) / 1e9
    assert all(cmd_of(m) == ZERO for m in cmd.msgs[i_zero:]), "non-zero command after the timeout"
    # In the controller's own terms (no wall-time bound: its ticks may be late on a loaded
    # machine, and the J age counts from the last J's *arrival*, which may follow the kill): the
    # first zero command comes at the first tick whose J age exceeds the timeout -- the tick
    # before it was still within the timeout.
    t_zero = stamp_to_ns(cmd.msgs[i_zero].header.stamp)
    i_s = next(i for i, m in enumerate(state.msgs) if stamp_to_ns(m.header.stamp) == t_zero)
    st, prev = sd(state.msgs[i_s]), sd(state.msgs[i_s - 1])
    # the probe saw every tick around it (deep readers on both streams): the command before the
    # first zero one is the previous state's tick, else the comparison below is not one tick
    assert stamp_to_ns(cmd.msgs[i_zero - 1].header.stamp) == stamp_to_ns(state.msgs[i_s - 1].header.stamp), \
        "the probe lost a command or a state near the timeout"
    assert st["stale"] == 1.0 and st["j_age_s"] > TIMEOUT, st
    assert prev["stale"] == 0.0 and prev["j_age_s"] <= TIMEOUT, prev

    # the plant comes back: control resumes (one "J back" line), no stale output any more
    t_restart = time.monotonic_ns()
    plant2 = start_plant(spawn, params_file)
    assert ros_probe.spin_until(lambda: running(state, 50), 30.0), spawn.stderr(plant2)
    t_zero = stamp_to_ns(cmd.msgs[i_zero].header.stamp)
    i_st = next(i for i, m in enumerate(state.msgs) if stamp_to_ns(m.header.stamp) == t_zero)
    i_back = next(i for i in range(i_st, len(state)) if sd(state.msgs[i])["stale"] == 0.0)
    assert state.arrival_ns[i_back] > t_restart
    resume_s = (state.arrival_ns[i_back] - t_restart) / 1e9
    assert ros_probe.spin_until(lambda: any(cmd_of(m) != ZERO for m in cmd.msgs[-50:]), 10.0)
    err = spawn.stderr(ctrl)
    # (the plant's start-up -- numba cache load on its first step -- may already have caused one
    # short episode; count the lines since the kill)
    since = lambda needle: [ln for ln in log_lines(err, needle) if log_time_s(ln) >= t_kill_wall / 1e9]  # noqa: E731
    assert len(since("J stale")) == 1, err
    assert len(since("J back after")) == 1, err
    assert finite_within(cmd.msgs, 1e3)
    report("plant_killed", kill_to_zero_stamp_s=reaction_stamp, kill_to_zero_at_probe_s=reaction_probe,
           j_age_at_first_zero_s=st["j_age_s"], restart_to_control_s=resume_s)
    # The restarted plant runs the paper's quadcopter loop (delay-sensitive, no command limit)
    # from its initial state under whatever load the machine has: once, on a fresh clone with
    # two test processes and a busy loop, it reached the Euler singularity 0.3 s after the
    # restart (q = 144 rad/s). The loop's stability under load is bench/fault_matrix.py's
    # measure, not this test's subject (the controller's reaction to the kill and the restart),
    # so a plant-error exit is accepted only as that singularity, named in the plant's log.
    rc2, err2 = spawn.stop(plant2), spawn.stderr(plant2)
    assert rc2 == 0 or (rc2 == EXIT_PLANT_ERROR and "Euler-angle singularity" in err2), (rc2, err2)
    assert spawn.stop(ctrl) == 0, spawn.stderr(ctrl)


def test_controller_killed_and_restarted(spawn, ros_probe, params_file):
    plant = start_plant(spawn, params_file)
    ctrl = start_controller(spawn, params_file, uhat0=0.002, h0=0.1)
    cmd, state = subscribe_controller(ros_probe)
    assert ros_probe.spin_until(lambda: running(state, 100), 30.0), spawn.stderr(ctrl) + spawn.stderr(plant)
    assert ros_probe.spin_until(lambda: any(cmd_of(m) != ZERO for m in cmd.msgs[-50:]), 10.0)

    # SIGKILL: no final zero command; the plant must zero its held input by itself
    t_last_cmd = stamp_to_ns(cmd.last.header.stamp)
    t_kill = time.time_ns()
    ctrl.send_signal(signal.SIGKILL)
    ctrl.wait(timeout=5)
    needle = "no command for 0.5 s: applying zero input"
    assert spawn.wait_stderr(plant, needle, 5.0), spawn.stderr(plant)
    plant_zero_s = log_time_s(log_lines(spawn.stderr(plant), needle)[-1]) - t_kill / 1e9
    # never before input_timeout_s after the last command the plant can have received (its stamp
    # is a lower bound of its arrival); "not never" is the wait above (the plant's own timer may be
    # starved on a loaded machine, so no wall-time upper bound)
    assert plant_zero_s >= 0.5 - (t_kill - t_last_cmd) / 1e9 - 0.01, (plant_zero_s, (t_kill - t_last_cmd) / 1e9)

    # restart: the new controller starts from its initial state and only publishes fresh commands
    ros_probe.spin_for(0.3)          # take what the killed controller had sent (0.5 s ago, see the plant)
    cmd.clear()
    state.clear()
    t_restart = time.time_ns()
    # started disabled: the law does not step until ~/enable, so its first step comes after the
    # probe has seen a ~/state of the new controller (~/state is published only once the
    # controller sees a subscriber) -- the probe is sure to observe the restart's first step
    ctrl2 = start_controller(spawn, params_file, name="ctrl2.yaml", uhat0=0.002, h0=0.1, start_enabled=False)
    assert ros_probe.spin_until(lambda: len(state) > 0, 30.0), spawn.stderr(ctrl2)
    assert all(sd(m)["enabled"] == 0.0 for m in state.msgs)
    # idempotent: a lost answer is asked again, and "already enabled" is a success too
    assert ros_probe.call(SetBool, f"{NODE}/enable", SetBool.Request(data=True), idempotent=True).success
    assert ros_probe.spin_until(lambda: running(state, 50), 30.0), spawn.stderr(ctrl2)
    assert all(stamp_to_ns(m.header.stamp) > t_restart for m in cmd.msgs), "a stale command was replayed"
    first = [sd(m) for m in state.msgs]
    assert all(s[c] == 0.0 for s in first[:5] for c in
               ("n_nonfinite_j", "n_saturated", "n_uhat_clamped", "n_time_backwards"))
    # the law's first step (dither phase 0) starts from uhat0/h0
    started = [s for s in first if not int(s["flags"]) & FLAG_NOT_STARTED and s["enabled"] == 1.0]
    assert started, first[:3]
    assert started[0]["phase"] == 0.0 and started[0]["uhat"] == 0.002 and started[0]["h"] == 0.1, started[0]
    # the plant applies the new controller's commands again (logged after its zero-input line)
    assert spawn.wait_stderr(plant, "commands received again", 5.0), spawn.stderr(plant)
    again = log_lines(spawn.stderr(plant), "commands received again")
    assert log_time_s(again[-1]) > log_time_s(log_lines(spawn.stderr(plant), needle)[-1])
    report("controller_killed", kill_to_plant_zero_input_s=plant_zero_s)
    assert spawn.stop(ctrl2) == 0 and spawn.stop(plant) == 0


def test_nan_flood(spawn, ros_probe, params_file):
    lim = 0.05
    ctrl = start_controller(spawn, params_file, command_limit=[lim] * 3, diagnostics_period_s=0.25)
    cmd, state = subscribe_controller(ros_probe)
    diag = Diag(ros_probe)
    feed = Feeder(ros_probe, rate_hz=500.0, value=2.0)
    assert ros_probe.wait_matched(feed.pub)
    assert ros_probe.spin_until(lambda: running(state, 50), 20.0, poll=feed.poll), spawn.stderr(ctrl)

    # 1.5 s of NaN/inf at 1 kHz
    bad = [math.nan, math.inf, -math.inf]
    feed.value = lambda i: bad[i % 3]
    feed.period = 1e-3
    sent0 = feed.sent
    n0 = len(state)
    t0 = time.time_ns()
    spin_feeding(ros_probe, feed, 1.5)
    n_bad = feed.sent - sent0
    during = state.msgs[n0:]
    held = [sd(m) for m in during if stamp_to_ns(m.header.stamp) < t0 + int((TIMEOUT - 0.05) * 1e9)]
    assert held and all(s["J_used"] == 2.0 and s["stale"] == 0.0 for s in held)   # last good J held
    late = [sd(m) for m in during if stamp_to_ns(m.header.stamp) > t0 + int((TIMEOUT + 0.1) * 1e9)]
    assert late and all(s["stale"] == 1.0 for s in late)
    assert all(cmd_of(m) == ZERO for m in cmd.msgs if stamp_to_ns(m.header.stamp) > t0 + int(0.6e9))
    assert finite_within(cmd.msgs, lim)
    assert all(math.isfinite(v) for m in state.msgs for v in m.position)
    st = sd(state.last)
    # n_nonfinite_j is documented as "steps so far at which the latest J was non-finite": over the
    # flood it grows by exactly the number of controller steps the probe saw with flag bit 1
    # (held J, then the safe output once stale), and from the first rejected J to the end of the
    # flood every step has the bit. (Expectation from the steps observed, not from a rate.)
    n_before = sd(state.msgs[n0 - 1])["n_nonfinite_j"]
    sts = [sd(m) for m in during]
    bad_steps = [s for s in sts if int(s["flags"]) & FLAG_NONFINITE_J]
    i0 = next(i for i, s in enumerate(sts) if int(s["flags"]) & FLAG_NONFINITE_J)
    assert all(int(s["flags"]) & FLAG_NONFINITE_J for s in sts[i0:])
    assert st["n_nonfinite_j"] - n_before == len(bad_steps), (st["n_nonfinite_j"], n_before, len(bad_steps))
    assert st["n_stale"] >= len(late)              # the stale steps are counted as both

    # good J again: resumes
    feed.value = 2.5
    feed.period = 1 / 500.0
    assert ros_probe.spin_until(lambda: running(state, 20), 5.0, poll=feed.poll)
    spin_feeding(ros_probe, feed, 0.6)
    d = [x for x in diag.all()]
    total = int(d[-1]["j_nonfinite_total"])
    received = int(d[-1]["j_received_total"])
    # every non-finite J the controller received is counted: the J it did not receive (if any,
    # from the feeder's count) are the only ones that may be missing from the count
    assert received <= feed.sent
    assert n_bad - (feed.sent - received) <= total <= n_bad, (total, n_bad, received, feed.sent)
    assert total == received - int(d[-1]["j_good_total"]) - int(d[-1]["j_out_of_order_total"])
    assert any("non-finite J rejected" in x["message"] for x in d)
    err = spawn.stderr(ctrl)
    since = lambda needle: [ln for ln in log_lines(err, needle) if log_time_s(ln) >= t0 / 1e9]  # noqa: E731
    assert len(since("J stale")) == 1 and len(since("J back after")) == 1, err
    assert 1 <= len(log_lines(err, "non-finite J")) <= 2, err      # throttled, not one per message
    report("nan_flood", nan_sent=n_bad, nan_counted=total, nonfinite_steps=len(bad_steps),
           log_lines_nonfinite=len(log_lines(err, "non-finite J")))
    assert spawn.stop(ctrl) == 0


def test_j_slower_than_the_timeout(spawn, ros_probe, params_file):
    """J every 0.8 s (> j_timeout_s = 0.5 s): each J resumes the law for 0.5 s, then the
    safe output again; one log line per episode, no integration across the gaps."""
    ctrl = start_controller(spawn, params_file, rate_hz=100.0)
    cmd, state = subscribe_controller(ros_probe)
    feed = Feeder(ros_probe, rate_hz=200.0, value=2.0)
    assert ros_probe.wait_matched(feed.pub)
    assert ros_probe.spin_until(lambda: running(state, 20), 20.0, poll=feed.poll), spawn.stderr(ctrl)
    feed.period = 0.8
    feed.next = time.monotonic() + 0.8
    n0 = len(state)
    sent0 = feed.sent
    spin_feeding(ros_probe, feed, 4.1)
    n_j = feed.sent - sent0
    sts = [sd(m) for m in state.msgs[n0:]]
    flips = sum(1 for a, b in zip(sts, sts[1:]) if a["stale"] != b["stale"])
    stale_frac = sum(s["stale"] for s in sts) / len(sts)
    # each J sent (>= 0.8 s apart: the feeder never bursts) resumes the law and the timeout ends
    # it again: two flips per J, except possibly for the first and the last of the window
    assert n_j >= 3 and flips >= 2 * n_j - 3, (flips, n_j)
    # stale exactly when the J age exceeds the timeout (the controller's own clock, not wall bounds)
    assert all((s["stale"] == 1.0) == (s["j_age_s"] > TIMEOUT) for s in sts), \
        [(s["stale"], s["j_age_s"]) for s in sts if (s["stale"] == 1.0) != (s["j_age_s"] > TIMEOUT)][:5]
    # every resume restarts the hold: uhat never jumps by more than one normal step's worth
    uh = [s["uhat"] for s in sts]
    assert max(abs(b - a) for a, b in zip(uh, uh[1:])) < 3.95 * 2.0 * 25.0 * 0.02
    err = spawn.stderr(ctrl)
    n_stale, n_back = len(log_lines(err, "J stale")), len(log_lines(err, "J back after"))
    assert abs(n_stale - n_back) <= 1 and n_stale >= n_j - 1, err
    assert finite_within(cmd.msgs, 1e3)
    report("j_slow", j_period_s=0.8, stale_fraction=stale_frac, stale_episodes=n_stale, resumes=n_back)
    assert spawn.stop(ctrl) == 0


def test_j_at_ten_times_the_expected_rate(spawn, ros_probe, params_file):
    ctrl = start_controller(spawn, params_file, rate_hz=100.0, diagnostics_period_s=0.5)
    cmd, state = subscribe_controller(ros_probe)
    diag = Diag(ros_probe)
    feed = Feeder(ros_probe, rate_hz=1000.0, value=lambda i: 2.0 + 0.2 * math.sin(0.01 * i))
    assert ros_probe.wait_matched(feed.pub)
    assert ros_probe.spin_until(lambda: running(state, 20), 20.0, poll=feed.poll), spawn.stderr(ctrl)
    diag.clear()
    cmd.clear()
    spin_feeding(ros_probe, feed, 2.2)
    d = diag.all()[-3:]
    rates = [float(x["achieved_rate_hz"]) for x in d]
    jrates = [float(x["j_rate_hz"]) for x in d]
    # the controller keeps its timer grid (median command period 10 ms; rcl timers skip ticks
    # under load, they never speed up) whatever the J rate ...
    st_ = sorted(b - a for a, b in zip(stamps(cmd.msgs), stamps(cmd.msgs)[1:]))
    assert st_[len(st_) // 2] == pytest.approx(10_000_000, rel=0.2), st_[len(st_) // 2]
    assert all(r <= 1.05 * 100.0 for r in rates), rates
    # ... and sees J faster than it steps (as fast as it got them): the surplus is superseded
    assert all(j > r for j, r in zip(jrates, rates)), (jrates, rates)
    sup, rec = int(d[-1]["j_superseded_total"]), int(d[-1]["j_received_total"])
    assert 0 < sup <= rec and rec <= feed.sent, (sup, rec, feed.sent)    # only the latest J is used
    assert all(x["stale"] == "false" for x in d)
    assert finite_within(cmd.msgs, 1e3) and any(cmd_of(m) != ZERO for m in cmd.msgs)
    report("j_10x", controller_rate_hz=sum(rates) / len(rates), j_rate_hz=sum(jrates) / len(jrates),
           superseded_fraction=sup / rec)
    assert spawn.stop(ctrl) == 0


def test_j_before_its_clock_is_handled_at_its_own_time(spawn, ros_probe, params_file):
    """Sim time, measurement trigger: J_k arrives while the controller's clock still reads
    t_{k-1} (its Clock sample late, as under load on rclpy's best-effort /clock reader). The J
    is held and stepped at t_k when Clock(t_k) arrives: one output per step, stamped t_k, with
    J_k used; never a second output at t_{k-1} (which would replace step k-1's sample). A
    repeat of the previous J at t_{k-1} (a lockstep re-send) is still answered at once."""
    pf = params_file(NODE, {**QUAD, "trigger": "measurement", "use_sim_time": True, "rate_hz": 1000.0})
    ctrl = spawn.node(CONTROLLER, "--params-file", str(pf), *diag_remap(spawn))
    cmd, state = subscribe_controller(ros_probe)
    clock = ros_probe.node.create_publisher(Clock, f"{spawn.namespace}/clock", CLOCK_QOS)
    jpub = ros_probe.publisher(Float64, "J")
    assert ros_probe.wait_matched(jpub, cmd, state, clock), spawn.stderr(ctrl)
    cm = Clock()
    base = 1_000_000_000

    def stamps() -> list[int]:
        return [stamp_to_ns(m.header.stamp) for m in state.msgs]

    def law_answer_at_base() -> bool:
        # an output of the law for a J at t = base (not the watchdog's safe output, also stamped
        # base when the clock's first jump made the start stale)
        return any(stamp_to_ns(m.header.stamp) == base and sd(m)["stale"] == 0.0 and sd(m)["J_used"] == 2.0
                   for m in state.msgs)

    def clock_at_base() -> None:
        set_stamp(cm.clock, base)
        clock.publish(cm)
        ros_probe.spin_for(0.01)

    # warm-up: clock and J readers matched at t = base
    answer_j(ros_probe, jpub, law_answer_at_base, value=2.0, before=clock_at_base, wait=0.3)
    n_base = stamps().count(base)
    held_ok = 0
    for k in range(1, 41):
        t_k, j_k = base + k * 1_000_000, 2.0 + 0.01 * k
        n0 = len(state)
        jpub.publish(Float64(data=j_k))     # J first ...
        ros_probe.spin_for(0.05)
        early = [sd(m) for m in state.msgs[n0:]]
        assert not early, f"step {k}: answered before its clock: {early}"
        held_ok += 1
        set_stamp(cm.clock, t_k)            # ... then its clock
        clock.publish(cm)
        assert ros_probe.spin_until(lambda n0=n0, t_k=t_k: any(s == t_k for s in stamps()[n0:]), 5.0), \
            f"no answer at {t_k}"
        got = [sd(m) for m in state.msgs[n0:] if stamp_to_ns(m.header.stamp) == t_k]
        assert len(got) == 1 and got[0]["J_used"] == j_k, got
    # every step answered exactly once, at its own time
    st = stamps()
    assert st.count(base) == n_base
    assert all(st.count(base + k * 1_000_000) == 1 for k in range(1, 41))
    # a re-send (same J at the same time) is still answered at once: the drain rule counts it
    n0 = len(state)
    jpub.publish(Float64(data=2.0 + 0.01 * 40))
    assert ros_probe.spin_until(lambda: len(state) > n0, 5.0)
    assert stamp_to_ns(state.msgs[n0].header.stamp) == base + 40 * 1_000_000
    report("j_before_clock", steps=held_ok, answered_once=True)
    assert spawn.stop(ctrl) == 0


def test_out_of_order_clock_burst_and_clock_reset(spawn, ros_probe, params_file):
    """Sim time, measurement trigger: /clock goes back 30 ms in a burst (the law repeats its last
    output, counts, and carries on), then jumps back 1.2 s (> j_timeout_s: clock reset)."""
    lim = 0.05
    pf = params_file(NODE, {**QUAD, "trigger": "measurement", "use_sim_time": True, "rate_hz": 1000.0,
                            "command_limit": [lim] * 3, "uhat0": 0.001})
    ctrl = spawn.node(CONTROLLER, "--params-file", str(pf), *diag_remap(spawn))
    cmd, state = subscribe_controller(ros_probe)
    clock = ros_probe.node.create_publisher(Clock, f"{spawn.namespace}/clock", CLOCK_QOS)
    jpub = ros_probe.publisher(Float64, "J")
    assert ros_probe.wait_matched(jpub, cmd, state, clock), spawn.stderr(ctrl)
    cm = Clock()

    def step(t_ns: int, j: float = 2.0) -> tuple[dict, list[float]]:
        """Clock(t), then J: the answer (state, command) stamped t (other samples ignored)."""
        ns, nc = len(state), len(cmd)
        set_stamp(cm.clock, t_ns)
        clock.publish(cm)
        ros_probe.spin_for(0.002)
        jpub.publish(Float64(data=j))

        def answer():
            s_ = [m for m in state.msgs[ns:] if stamp_to_ns(m.header.stamp) == t_ns]
            c_ = [m for m in cmd.msgs[nc:] if stamp_to_ns(m.header.stamp) == t_ns]
            return (sd(s_[0]), cmd_of(c_[0])) if s_ and c_ else None
        assert ros_probe.spin_until(lambda: answer() is not None, 5.0), f"no answer at {t_ns}"
        return answer()

    base = 1_000_000_000
    def clock_at_base() -> None:
        set_stamp(cm.clock, base)
        clock.publish(cm)
        ros_probe.spin_for(0.01)

    # warm-up until the controller's clock and J reader are matched (answers at t = base)
    answer_j(ros_probe, jpub, lambda: len(state) > 0 and stamp_to_ns(state.last.header.stamp) == base,
             value=2.0, before=clock_at_base, wait=0.3)
    forward = [step(base + k * 1_000_000) for k in range(1, 201)]
    assert all(not int(s["flags"]) & FLAG_TIME_BACKWARDS for s, _ in forward)
    last_cmd = forward[-1][1]
    t_top = base + 200 * 1_000_000
    burst = [step(t_top - k * 1_000_000) for k in range(1, 31)]
    assert all(int(s["flags"]) & FLAG_TIME_BACKWARDS for s, _ in burst), [s["flags"] for s, _ in burst]
    assert all(c == last_cmd for _, c in burst)            # the last output, repeated
    assert all(s["stale"] == 0.0 for s, _ in burst)
    after = [step(t_top + k * 1_000_000)[0] for k in range(1, 101)]
    assert all(not int(s["flags"]) & FLAG_TIME_BACKWARDS and s["stale"] == 0.0 for s in after)
    assert after[-1]["n_time_backwards"] == 30.0
    # a jump back by more than j_timeout_s: clock reset, the law restarts from its initial state
    t_reset = 100_000_000                   # 1.2 s back from t_top + 100 ms
    s0, _ = step(t_reset)
    assert spawn.wait_stderr(ctrl, "clock reset", 5.0), spawn.stderr(ctrl)
    assert s0["uhat"] == 0.001 and s0["phase"] == 0.0 and s0["h"] == 0.0   # the law starts over
    assert int(s0["flags"]) & FLAG_TIME_BACKWARDS == 0
    more = [step(t_reset + k * 1_000_000)[0] for k in range(2, 50)]
    assert all(s["stale"] == 0.0 and not int(s["flags"]) & FLAG_TIME_BACKWARDS for s in more)
    assert finite_within(cmd.msgs, lim)
    assert p_alive(ctrl)
    report("clock_burst", backward_steps=int(after[-1]["n_time_backwards"]),
           repeated_output=all(c == last_cmd for _, c in burst), clock_resets=1)
    assert spawn.stop(ctrl) == 0


def p_alive(p) -> bool:
    return p.poll() is None


def test_wrong_message_type_on_j(spawn, ros_probe, params_file):
    ctrl = start_controller(spawn, params_file, rate_hz=100.0, diagnostics_period_s=0.25)
    cmd, state = subscribe_controller(ros_probe)
    diag = Diag(ros_probe)
    spub = ros_probe.publisher(String, "J")                   # std_msgs/String on 'J'
    assert ros_probe.spin_until(lambda: len(state) > 0, 20.0), spawn.stderr(ctrl)
    # String samples over two diagnostics periods (0.25 s): never matched, never taken for J
    diag.clear()
    assert ros_probe.spin_until(lambda: len(diag.all()) >= 2, 10.0, poll=lambda: spub.publish(String(data="1.0")))
    assert spub.get_subscription_count() == 0                 # DDS did not match the types
    assert p_alive(ctrl)
    st = sd(state.last)
    assert st["stale"] == 1.0 and int(st["flags"]) == FLAG_NOT_STARTED | 32
    d = diag.last
    assert d["level"] == "ERROR" and "no J received" in d["message"] and d["j_received_total"] == "0"
    assert all(cmd_of(m) == ZERO for m in cmd.msgs)
    # a correct publisher (another node: rclpy refuses two types on one topic in one node) works
    n_matched = spub.get_subscription_count()
    other = RosProbe(spawn.namespace)
    try:
        feed = Feeder(other, rate_hz=200.0, value=2.0)

        def poll():
            feed.poll()
            other.executor.spin_once(timeout_sec=0.0)
        assert ros_probe.spin_until(lambda: running(state, 20), 10.0, poll=poll)
    finally:
        other.close()
    report("wrong_type", matched_subscriptions=n_matched, level_before=d["level"])
    assert spawn.stop(ctrl) == 0


# ------------------------------------------------------------------------------------------
def storm_requests(rng: random.Random, n: int):
    """(params, expected_valid_or_None) requests: valid and invalid values, mixed."""
    valid = [
        lambda: {"k": rng.uniform(1.0, 10.0)},
        lambda: {"C": [rng.uniform(5, 40) * s for s in (1, 1, 1)]},
        lambda: {"A": [rng.uniform(1e-4, 2e-3) for _ in range(3)]},
        lambda: {"e": rng.choice([0.0, 1.0, 4.0, 10.0])},
        lambda: {"uhat_limit": rng.uniform(0.01, 10.0)},
        lambda: {"command_limit": [rng.uniform(0.002, 0.02) for _ in range(3)]},
        lambda: {"rate_hz": rng.choice([100.0, 200.0, 250.0])},
        lambda: {"j_timeout_s": rng.uniform(0.2, 1.0)},
        lambda: {"timeout_action": rng.choice(["zero", "hold_estimate"])},
        lambda: {"hold_compensation": rng.choice([True, False])},
        lambda: {"diagnostics_period_s": rng.choice([0.2, 0.5, 1.0])},
    ]
    invalid = [
        {"k": -1.0}, {"k": 0.0}, {"k": math.nan}, {"k": math.inf}, {"C": [1.0, 2.0]},
        {"A": [1e-3, math.nan, 1e-3]}, {"command_limit": [-0.01, 0.01, 0.01]},
        {"command_limit": [0.01, 0.01]}, {"rate_hz": 5.0}, {"rate_hz": 0.5}, {"j_timeout_s": 0.0},
        {"j_timeout_s": 0.005}, {"timeout_action": "brake"}, {"axes": ["torque.x", "torque.y", "none"]},
        {"trigger": "measurement"}, {"j_topic": "J2"}, {"omega": 30.0}, {"e": 1e-4},
        {"uhat0": 100.0, "uhat_limit": 1.0}, {"diag_rate_error_fraction": 0.95},
        {"k": 2.0, "C": [1.0]},                                  # atomic: one bad entry spoils it
    ]
    out = []
    for _ in range(n):
        if rng.random() < 0.5:
            out.append((rng.choice(valid)(), True))
        else:
            out.append((dict(rng.choice(invalid)), False))
    return out


def test_parameter_change_storm(spawn, ros_probe, params_file):
    lim_max = 0.02
    ctrl = start_controller(spawn, params_file, rate_hz=200.0, command_limit=[lim_max] * 3,
                            uhat_limit=10.0)
    cmd, state = subscribe_controller(ros_probe)
    feed = Feeder(ros_probe, rate_hz=300.0, value=lambda i: 5.0 + math.sin(0.02 * i))
    assert ros_probe.wait_matched(feed.pub)
    assert ros_probe.spin_until(lambda: running(state, 20), 20.0, poll=feed.poll), spawn.stderr(ctrl)

    from rcl_interfaces.srv import SetParameters, SetParametersAtomically
    from rclpy.parameter import Parameter

    current = {**QUAD, **LENIENT_DIAG, "rate_hz": 200.0, "j_timeout_s": TIMEOUT,
               "command_limit": [lim_max] * 3, "uhat_limit": 10.0}
    rng = random.Random(1234)
    n_refused = n_ok = 0
    t0 = time.monotonic()
    reqs = storm_requests(rng, 120)
    for params, expect in reqs:
        # prediction from the core (dynamic-ness is checked by the node: invalid list has both kinds)
        try:
            ControllerConfig.from_values({**current, **params})
            core_ok = True
        except ConfigError:
            core_ok = False
        msgs = [Parameter(k, value=v).to_parameter_msg() for k, v in params.items()]
        if len(params) > 1:
            res = ros_probe.call(SetParametersAtomically, f"{NODE}/set_parameters_atomically",
                       SetParametersAtomically.Request(parameters=msgs), poll=feed.poll, idempotent=True).result
            results = [res]
        else:
            results = list(ros_probe.call(SetParameters, f"{NODE}/set_parameters",
                                SetParameters.Request(parameters=msgs), poll=feed.poll,
                                idempotent=True).results)
        ok = all(r.successful for r in results)
        assert ok == expect, (params, [r.reason for r in results])
        if expect:
            assert core_ok
            current.update(params)
            n_ok += 1
        else:
            reason = " ".join(r.reason for r in results)
            assert reason and any(k in reason for k in params), (params, reason)
            n_refused += 1
        feed.poll()
    storm_s = time.monotonic() - t0
    # the node's parameters are exactly the accepted ones
    got = ros_probe.get_parameters(NODE, ["k", "rate_hz", "j_timeout_s", "timeout_action", "command_limit"])
    assert got["k"] == current["k"] and got["rate_hz"] == current["rate_hz"]
    assert got["j_timeout_s"] == current["j_timeout_s"] and got["timeout_action"] == current["timeout_action"]
    assert list(got["command_limit"]) == current["command_limit"]
    assert p_alive(ctrl)
    assert finite_within(cmd.msgs, lim_max)
    assert all(math.isfinite(v) for m in state.msgs for v in m.position)
    # a final tight limit is applied between ticks: every later command respects it
    assert ros_probe.set_parameters(NODE, {"command_limit": [0.001] * 3, "j_timeout_s": 1.0},
                                    atomic=True)[0].successful
    t_set = time.time_ns()
    spin_feeding(ros_probe, feed, 0.5)
    later = [m for m in cmd.msgs if stamp_to_ns(m.header.stamp) > t_set]
    assert later and finite_within(later, 0.001)
    sat = [sd(m) for m in state.msgs if stamp_to_ns(m.header.stamp) > t_set]
    assert any(int(s["flags"]) & FLAG_SATURATED for s in sat) and sat[-1]["n_saturated"] > 0
    refused_logged = len(log_lines(spawn.stderr(ctrl), "parameter change refused"))
    # refusals by the schema/cross-check are logged; out-of-range ones are refused by rclpy's own
    # descriptor check first (reason in the response, no log line)
    assert 1 <= refused_logged <= n_refused, (refused_logged, n_refused)
    report("param_storm", requests=len(reqs), accepted=n_ok, refused=n_refused, storm_s=storm_s,
           max_abs_cmd=max(abs(c) for m in cmd.msgs for c in cmd_of(m)))
    assert spawn.stop(ctrl) == 0


pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")


def test_sigusr1_writes_every_thread_stack_of_a_node(spawn, ros_probe, params_file):
    """A node that will not stop can be asked where it is: SIGUSR1 (escvs-run sends it before
    SIGKILL) writes the Python stack of every thread to the node's stderr and the node runs on."""
    p = start_controller(spawn, params_file, "usr1.yaml")
    assert ros_probe.spin_until(lambda: NODE in ros_probe.node.get_node_names(), timeout=30.0)
    p.send_signal(signal.SIGUSR1)
    spawn.wait_stderr(p, "most recent call first", 10.0)
    err = spawn.stderr(p)
    # the dump (faulthandler: at most 100 frames per thread, so a deep import during a cold numba
    # compile can hide the outer frames)
    assert "most recent call first" in err and 'File "' in err, err[-2000:]
    assert p.poll() is None                       # still running
    p.send_signal(signal.SIGINT)
    assert p.wait(timeout=30) == 0
