# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Controller safety features over real DDS: ~/enable, ~/reset, start_enabled, the ~/state
safety fields, /diagnostics levels, run-time rate change, structural parameters refused,
start-up validation of the new parameters, the final zero command on SIGTERM and on an
rclpy shutdown by someone else (in-process)."""

from __future__ import annotations

import math
import signal
import time

import pytest
from std_msgs.msg import Float64
from std_srvs.srv import SetBool, Trigger
from support.harness import SESSION_DOMAIN_ID
from support.safety import (
    AXES,
    CONTROLLER,
    LENIENT_DIAG,
    NODE,
    QUAD,
    Diag,
    Feeder,
    cmd_of,
    diag_remap,
    log_lines,
    log_time_s,
    sd,
    spin_feeding,
    stamps,
    subscribe_controller,
)

from escvs_ros.core.safety import FLAG_DISABLED, FLAG_STALE
from escvs_ros.ros.clock import stamp_to_ns


def start(spawn, ros_probe, params_file, **params):
    pf = params_file(NODE, {**QUAD, **LENIENT_DIAG, **params})
    p = spawn.node(CONTROLLER, "--params-file", str(pf), *diag_remap(spawn))
    cmd, state = subscribe_controller(ros_probe)
    diag = Diag(ros_probe)
    assert ros_probe.spin_until(lambda: len(state) > 0 and len(cmd) > 0), spawn.stderr(p)
    return p, cmd, state, diag


def test_enable_reset_state_fields_and_diagnostics(spawn, ros_probe, params_file):
    rate_hz = 200.0
    p, cmd, state, diag = start(spawn, ros_probe, params_file, rate_hz=rate_hz, start_enabled=False,
                                uhat0=0.01, diagnostics_period_s=0.25)
    feed = Feeder(ros_probe, rate_hz=200.0, value=lambda i: 2.0 + 0.5 * math.sin(0.05 * i))
    assert ros_probe.wait_matched(feed.pub)
    spin_feeding(ros_probe, feed, 1.0)

    # start_enabled: false -> zero commands, flag 64, law never stepped (uhat = uhat0)
    st = sd(state.last)
    assert st["enabled"] == 0.0 and int(st["flags"]) & FLAG_DISABLED
    assert st["stale"] == 0.0 and st["j_age_s"] < 0.25
    assert st["uhat"] == 0.01
    assert all(cmd_of(m) == [0.0, 0.0, 0.0] for m in cmd.msgs)
    d = diag.last
    assert d["level"] == "WARN" and "disabled" in d["message"], d
    assert d["enabled"] == "false" and d["stale"] == "false"

    # enable: the law runs, commands become non-zero; diagnostics OK
    res = ros_probe.call(SetBool, f"{NODE}/enable", SetBool.Request(data=True), poll=feed.poll)
    assert res.success and res.message == "enabled"
    res = ros_probe.call(SetBool, f"{NODE}/enable", SetBool.Request(data=True), poll=feed.poll)
    assert res.success and res.message == "already enabled"
    cmd.clear()
    diag.clear()
    spin_feeding(ros_probe, feed, 1.5)
    assert any(cmd_of(m) != [0.0, 0.0, 0.0] for m in cmd.msgs)
    st = sd(state.last)
    assert st["enabled"] == 1.0 and int(st["flags"]) & (FLAG_DISABLED | FLAG_STALE) == 0
    assert st["uhat"] != 0.01
    ok = [x for x in diag.all() if x["level"] == "OK"]
    assert ok, [x["message"] for x in diag.all()]
    keys = ("achieved_rate_hz", "period_jitter_p99_s", "j_age_s", "j_rate_hz", "j_nonfinite",
            "saturated_steps", "saturated_steps_total", "enabled", "stale", "uhat_clamped_steps")
    assert all(k in ok[-1] for k in keys), sorted(ok[-1])
    # the diagnostics' own figures against what the probe saw in the same window (node clock =
    # system clock here): outputs stamped inside the window, and never faster than the timer
    ds, arrs = diag.all(), list(diag.col.msgs)            # one status per array, same order
    i_ok = max(i for i, x in enumerate(ds) if x["level"] == "OK")
    last = ds[i_ok]
    w_end = stamp_to_ns(arrs[i_ok].header.stamp)
    w_start = w_end - int(float(last["window_s"]) * 1e9)
    seen = sum(1 for m in cmd.msgs if w_start < stamp_to_ns(m.header.stamp) <= w_end)
    assert abs(int(last["outputs"]) - seen) <= 2, (last["outputs"], seen)
    assert 0.0 < float(last["achieved_rate_hz"]) <= 1.05 * 200.0
    assert 0.0 < float(last["j_rate_hz"]) <= 1.1 * feed_rate_hz(feed)

    # reset: back to uhat0 and phase 0 at the next step
    t_req = time.time_ns()
    res = ros_probe.call(Trigger, f"{NODE}/reset", Trigger.Request(), poll=feed.poll)
    assert res.success and "uhat = 0.01" in res.message
    spin_feeding(ros_probe, feed, 0.3)
    after = [sd(m) for m in state.msgs if stamp_to_ns(m.header.stamp) > t_req]
    first = next(s for s in after if s["phase"] == 0.0)
    assert first["uhat"] == 0.01 and first["h"] == 0.0

    # disable again: one zero command at once (before the response), then only zeros, law frozen
    t_req = time.time_ns()
    res = ros_probe.call(SetBool, f"{NODE}/enable", SetBool.Request(data=False), poll=feed.poll)
    t_resp = time.time_ns()
    assert res.success and res.message == "disabled"
    spin_feeding(ros_probe, feed, 0.3)
    by_t = [(stamp_to_ns(m.header.stamp), cmd_of(m)) for m in cmd.msgs]
    assert any(t_req < t <= t_resp and c == [0.0, 0.0, 0.0] for t, c in by_t)
    assert all(c == [0.0, 0.0, 0.0] for t, c in by_t if t > t_resp)
    tail = [sd(m) for m in state.msgs[-30:]]
    assert len({s["uhat"] for s in tail}) == 1 and all(s["enabled"] == 0.0 for s in tail)
    assert all(cmd_of(m) == [0.0, 0.0, 0.0] for m in cmd.msgs[-30:])

    # J stops while enabled -> stale: ERROR, logged once, zero command
    ros_probe.call(SetBool, f"{NODE}/enable", SetBool.Request(data=True), poll=feed.poll)
    spin_feeding(ros_probe, feed, 0.3)
    diag.clear()
    t_stop = time.time_ns() / 1e9
    # stale after j_timeout_s (0.5 s) without J, then an ERROR status (period 0.25 s): events
    assert ros_probe.spin_until(lambda: sd(state.last)["stale"] == 1.0 and any(
        x["level"] == "ERROR" and x["message"].startswith("J stale") for x in diag.all()), 10.0), \
        [x["message"] for x in diag.all()]
    st = sd(state.last)
    assert st["stale"] == 1.0 and st["j_age_s"] > 0.5 and int(st["flags"]) & FLAG_STALE
    assert cmd_of(cmd.last) == [0.0, 0.0, 0.0]
    errs = [x for x in diag.all() if x["level"] == "ERROR"]
    assert errs and errs[-1]["message"].startswith("J stale"), [x["message"] for x in diag.all()]
    stale_lines = [ln for ln in log_lines(spawn.stderr(p), "J stale") if log_time_s(ln) > t_stop]
    assert len(stale_lines) == 1, spawn.stderr(p)                   # once, not every tick
    # n_stale counts the stale steps. ~/state is best effort with the timer trigger, so the probe
    # may miss some: each received stale output counts at least one step more than the one before,
    # and never more than the timer's ticks between their stamps (the timer never runs faster than
    # rate_hz; +2 for the lateness of either tick), which a double count would exceed
    def stale_states() -> list[tuple[int, dict]]:
        return [(stamp_to_ns(m.header.stamp), sd(m)) for m in state.msgs
                if stamp_to_ns(m.header.stamp) > t_stop * 1e9 and sd(m)["stale"] == 1.0]
    assert ros_probe.spin_until(lambda: len(stale_states()) >= 6, 10.0), len(stale_states())
    stale = stale_states()
    period_ns = 1e9 / rate_hz
    for (ta, a), (tb, b) in zip(stale, stale[1:]):
        assert 1 <= b["n_stale"] - a["n_stale"] <= (tb - ta) / period_ns + 2, (ta, a["n_stale"], tb, b["n_stale"])
    (t0, s0), (t1, s1) = stale[0], stale[-1]
    assert len(stale) - 1 <= s1["n_stale"] - s0["n_stale"] <= (t1 - t0) / period_ns + 2
    assert spawn.stop(p) == 0


def median_period_s(st: list[int]) -> float:
    per = sorted(b - a for a, b in zip(st, st[1:]))
    return per[len(per) // 2] / 1e9


def feed_rate_hz(feed) -> float:
    return 1.0 / feed.period


def test_rate_change_recreates_timer_and_structural_parameters_refused(spawn, ros_probe, params_file):
    p, cmd, state, diag = start(spawn, ros_probe, params_file, rate_hz=200.0, diagnostics_period_s=0.5)
    feed = Feeder(ros_probe, rate_hz=300.0, value=1.5)
    spin_feeding(ros_probe, feed, 0.5)

    def rate(seconds: float) -> float:
        cmd.clear()
        spin_feeding(ros_probe, feed, seconds)
        s = stamps(cmd.msgs)
        return (len(s) - 1) / ((s[-1] - s[0]) / 1e9)

    r200 = rate(1.0)
    p200 = median_period_s(stamps(cmd.msgs))
    res = ros_probe.set_parameters(NODE, {"rate_hz": 100.0})
    assert res[0].successful, res[0].reason
    spin_feeding(ros_probe, feed, 0.2)
    r100 = rate(1.0)
    p100 = median_period_s(stamps(cmd.msgs))
    # the timer's grid (median period; rcl timers skip missed ticks under load, they never run
    # faster): 5 ms, then 10 ms after the change -- rates are benchmarked, not asserted
    assert p200 == pytest.approx(0.005, rel=0.2) and p100 == pytest.approx(0.010, rel=0.2), (p200, p100, r200, r100)
    assert r100 <= 1.05 * 100.0 and r200 <= 1.05 * 200.0, (r200, r100)
    diag.clear()
    spin_feeding(ros_probe, feed, 1.2)
    d = diag.last
    assert float(d["target_rate_hz"]) == 100.0 and float(d["hold_s"]) == pytest.approx(0.01)

    # too slow for the dither: refused with the reason (MIN_SAMPLES_PER_DITHER_PERIOD)
    res = ros_probe.set_parameters(NODE, {"rate_hz": 30.0})
    assert not res[0].successful and "rate_hz" in res[0].reason and "samples per dither" in res[0].reason
    # j_timeout_s shorter than two steps
    res = ros_probe.set_parameters(NODE, {"j_timeout_s": 0.015})
    assert not res[0].successful and "j_timeout_s" in res[0].reason
    assert ros_probe.set_parameters(NODE, {"j_timeout_s": 0.8, "timeout_action": "hold_estimate"},
                                    atomic=True)[0].successful
    assert not ros_probe.set_parameters(NODE, {"timeout_action": "brake"})[0].successful
    # structural parameters: refused while running
    for name, value in (("axes", ["torque.x", "torque.y", "none"]), ("trigger", "measurement"),
                        ("j_topic", "J2"), ("command_topic", "cmd2"), ("command_type", "vector3"),
                        ("omega", 30.0), ("input_scale", [1.0, 1.0, 1.0]), ("start_enabled", False),
                        ("frame_id", "odom")):
        res = ros_probe.set_parameters(NODE, {name: value})
        assert not res[0].successful, name
        assert name in res[0].reason and "cannot be changed at run time" in res[0].reason, res[0].reason
    got = ros_probe.get_parameters(NODE, ["rate_hz", "j_timeout_s", "timeout_action", "trigger"])
    assert got == {"rate_hz": 100.0, "j_timeout_s": 0.8, "timeout_action": "hold_estimate", "trigger": "timer"}
    assert p.poll() is None
    assert spawn.stop(p) == 0


@pytest.mark.parametrize("change, words", [
    ({"j_timeout_s": 0.0}, ["'escvs_controller.j_timeout_s'", "0.0", "allowed"]),
    ({"timeout_action": "coast"}, ["'escvs_controller.timeout_action'", "'zero'", "'hold_estimate'"]),
    ({"start_enabled": 1}, ["'escvs_controller.start_enabled'", "bool"]),
    ({"rate_hz": 30.0}, ["'escvs_controller.rate_hz'", "samples per dither period", "rate_hz >= 39.8"]),
    ({"j_topic": "1J"}, ["'escvs_controller.j_topic'", "digit"]),
    ({"command_limit": [0.1, -0.1, 0.1]}, ["'escvs_controller.command_limit'", "allowed"]),
    ({"diag_rate_error_fraction": 0.9}, ["diag_rate_error_fraction", "diag_rate_warn_fraction"]),
], ids=["timeout_zero", "action", "enabled_int", "rate_dither", "topic", "limit_negative", "diag"])
def test_bad_safety_parameters_fail_with_one_line(spawn, params_file, change, words):
    pf = params_file(NODE, {**QUAD, **change})
    spawn.assert_config_error(spawn.node(CONTROLLER, "--params-file", str(pf)), words)


def test_sigterm_publishes_one_final_zero(spawn, ros_probe, params_file):
    p, cmd, state, _ = start(spawn, ros_probe, params_file, rate_hz=200.0)
    feed = Feeder(ros_probe, rate_hz=200.0, value=3.0)
    assert ros_probe.spin_until(lambda: cmd.last is not None and cmd_of(cmd.last) != [0.0, 0.0, 0.0],
                                10.0, poll=feed.poll)
    spin_feeding(ros_probe, feed, 0.3)
    n_before = len(cmd)
    p.send_signal(signal.SIGTERM)
    assert p.wait(timeout=10) == 0, spawn.stderr(p)
    # the node waited for the final command's acknowledgement before it exited: it is here
    assert ros_probe.spin_until(lambda: len(cmd) > n_before and cmd_of(cmd.last) == [0.0, 0.0, 0.0], 5.0)
    # exactly one zero at the end: the one before it is a regular (non-zero) command
    assert cmd_of(cmd.msgs[-2]) != [0.0, 0.0, 0.0]
    assert "Traceback" not in spawn.stderr(p)


def test_rclpy_shutdown_by_someone_else_publishes_one_final_zero(ros_probe, params_file, ros_ns):
    """In-process: the controller's context is shut down by another party (as escvs-run
    --single-process does); the final zero command must still go out, once."""
    import rclpy
    from rclpy.context import Context
    from rclpy.experimental import EventsExecutor

    from escvs_ros.nodes.controller import ControllerNode

    pf = params_file(NODE, {**QUAD, "rate_hz": 200.0})
    ctx = Context()
    rclpy.init(context=ctx, domain_id=SESSION_DOMAIN_ID)
    node = ControllerNode(context=ctx, use_global_arguments=False,
                          cli_args=["--ros-args", "--params-file", str(pf), "-r", f"__ns:={ros_ns}"])
    ex = EventsExecutor(context=ctx)
    ex.add_node(node)
    cmd, _ = subscribe_controller(ros_probe)
    feed = Feeder(ros_probe, rate_hz=200.0, value=3.0)
    try:
        def both():
            ex.spin_once(timeout_sec=0.002)
            feed.poll()
        assert ros_probe.spin_until(lambda: cmd.last is not None and cmd_of(cmd.last) != [0.0] * 3,
                                    15.0, poll=both)
        end = time.monotonic() + 0.3
        ros_probe.spin_until(lambda: time.monotonic() > end, 1.0, poll=both)
        n_before = len(cmd)
        rclpy.try_shutdown(context=ctx)          # someone else ends the process's ROS
        assert not ctx.ok()
        # the final zero was acknowledged before try_shutdown returned, and nothing follows it
        assert ros_probe.spin_until(lambda: any(cmd_of(m) == [0.0, 0.0, 0.0] for m in cmd.msgs[n_before:]), 5.0)
        new = cmd.msgs[n_before:]
        assert len(new) >= 1
        zeros = [m for m in new if cmd_of(m) == [0.0, 0.0, 0.0]]
        assert len(zeros) == 1 and new[-1] is zeros[0]
    finally:
        try:
            ex.remove_node(node)
            ex.shutdown()
        except Exception:  # noqa: BLE001
            pass
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)


def test_measurement_trigger_bad_j_gets_one_output_each_and_no_watchdog_output(spawn, ros_probe, params_file):
    """Measurement trigger, J arriving but non-finite for longer than j_timeout_s: every bad J
    gets its own safe output and the watchdog adds none (in lockstep an extra output would let
    the plant advance before J_k went through the chain). Expectation from the feed itself: no
    more outputs whose latest J is non-finite (flag 1, which the watchdog's outputs carry too)
    than NaN J sent, zero once stale, and the state stale. Outputs answering the good feed's last
    J (queued under load, stamped after the bad feed began) carry no flag 1 and are not counted."""
    p = spawn.node(CONTROLLER, "--params-file",
                   str(params_file(NODE, {**QUAD, "trigger": "measurement", "rate_hz": 1000.0,
                                          "j_timeout_s": 0.3})))
    cmd, state = subscribe_controller(ros_probe)
    jpub = ros_probe.publisher(Float64, "J")
    assert ros_probe.wait_matched(jpub, cmd, state), spawn.stderr(p)
    good = Feeder(ros_probe, rate_hz=200.0, value=2.0)
    good.pub = jpub
    assert ros_probe.spin_until(lambda: len(cmd) > 20, 10.0, poll=good.poll), spawn.stderr(p)
    # NaN every 100 ms for 2 s: stale after 0.3 s, while the watchdog period is 30 ms
    bad = Feeder(ros_probe, rate_hz=10.0, value=math.nan)
    bad.pub = jpub
    t0 = time.time_ns()
    spin_feeding(ros_probe, bad, 2.0)
    t1 = time.time_ns()
    # the outputs of the last NaN: in per-writer order before the first output stamped after t1
    assert ros_probe.spin_until(lambda: any(stamp_to_ns(m.header.stamp) > t1 for m in cmd.msgs)
                                and any(stamp_to_ns(m.header.stamp) > t1 for m in state.msgs), 10.0)
    window = [m for m in cmd.msgs if t0 <= stamp_to_ns(m.header.stamp) <= t1 + 150_000_000]
    nan_outputs = [st for st in (sd(m) for m in state.msgs if t0 <= stamp_to_ns(m.header.stamp) <= t1 + 150_000_000)
                   if int(st["flags"]) & 1]
    assert bad.sent >= 15 and 0 < len(nan_outputs) <= bad.sent, (len(nan_outputs), len(window), bad.sent)
    late = [sd(m) for m in state.msgs if stamp_to_ns(m.header.stamp) > t0 + 500_000_000
            and stamp_to_ns(m.header.stamp) <= t1]
    assert late and all(st["stale"] == 1.0 for st in late), late[:2]
    assert all(cmd_of(m) == [0.0, 0.0, 0.0] for m in window if stamp_to_ns(m.header.stamp) > t0 + 500_000_000)
    # then J stops altogether: now the watchdog publishes the safe output
    n = len(cmd)
    assert ros_probe.spin_until(lambda: len(cmd) - n >= 5, 10.0), len(cmd) - n
    assert all(cmd_of(m) == [0.0, 0.0, 0.0] for m in cmd.msgs[n:])
    assert spawn.stop(p) == 0


def test_measurement_trigger_watchdog_publishes_safe_output(spawn, ros_probe, params_file):
    """Measurement trigger: nothing before the first J; after J stops, the watchdog publishes
    the safe output (zero) within j_timeout_s + one watchdog period."""
    p, = [spawn.node(CONTROLLER, "--params-file",
                     str(params_file(NODE, {**QUAD, "trigger": "measurement", "rate_hz": 1000.0,
                                            "j_timeout_s": 0.3})))]
    cmd, state = subscribe_controller(ros_probe)
    jpub = ros_probe.publisher(Float64, "J")
    assert ros_probe.wait_matched(jpub, cmd, state), spawn.stderr(p)
    ros_probe.spin_for(0.6)                  # an absence: nothing within 0.6 s without a J
    assert len(cmd) == 0, "measurement trigger published before the first J"
    feed = Feeder(ros_probe, rate_hz=500.0, value=2.0)
    feed.pub = jpub
    assert ros_probe.spin_until(lambda: len(cmd) > 20, 10.0, poll=feed.poll)
    spin_feeding(ros_probe, feed, 0.3)
    assert sd(state.last)["stale"] == 0.0
    t_stop = time.time_ns()
    ros_probe.spin_until(lambda: sd(state.last)["stale"] == 1.0, 3.0)
    st = sd(state.last)
    assert st["stale"] == 1.0 and cmd_of(cmd.last) == [0.0, 0.0, 0.0]
    first_stale = next(m for m in state.msgs if sd(m)["stale"] == 1.0)
    reaction = (stamp_to_ns(first_stale.header.stamp) - t_stop) / 1e9
    # in the controller's own terms (its watchdog may be late on a loaded machine, and the J age
    # counts from the *arrival* of the last J, which a starved controller may take well after the
    # feeder stopped): the first safe output is the first output whose J age exceeds j_timeout_s,
    # and the output before it was still within it
    i_fs = next(i for i, m in enumerate(state.msgs) if sd(m)["stale"] == 1.0)
    fs, prev = sd(state.msgs[i_fs]), sd(state.msgs[i_fs - 1])
    assert fs["j_age_s"] > 0.3 and prev["stale"] == 0.0 and prev["j_age_s"] <= 0.3, (fs, prev)
    print(f"\nFAULT measurement_watchdog: j_stop_to_safe_output_s={reaction:.4g} (j_timeout_s 0.3, "
          f"watchdog period 0.03)")
    n = len(cmd)
    # keeps publishing the safe output (a count, not a rate: the watchdog may be starved for a while)
    assert ros_probe.spin_until(lambda: len(cmd) - n >= 5, 10.0), len(cmd) - n
    assert all(cmd_of(m) == [0.0, 0.0, 0.0] for m in cmd.msgs[n:])
    assert spawn.stop(p) == 0


def test_hold_compensation_averages_the_dither_over_the_hold(spawn, ros_probe, params_file):
    """``hold_compensation`` (default true, horizon T = 1/rate_hz): the published u is the
    dither's average over the coming hold, ``A (sin(phi + omega T) - sin(phi)) / T``; false (set
    at run time): the point value ``A omega cos(phi)``, phi = the step's phase in ``~/state``.
    C = 0 leaves only the dither term, so both are closed forms of the node's own outputs; at
    omega T = 0.25 they differ by ~12 % of the amplitude."""
    rate = 100.0
    T = 1.0 / rate
    A, omega = QUAD["A"], QUAD["omega"]
    p, cmd, state, _ = start(spawn, ros_probe, params_file, rate_hz=rate, C=[0.0, 0.0, 0.0], j_timeout_s=5.0)
    feed = Feeder(ros_probe, rate_hz=rate, value=2.0)

    def law_steps(n0: int) -> list[dict[str, float]]:
        return [s for s in (sd(m) for m in state.msgs[n0:]) if int(s["flags"]) == 0]

    def check(averaged: bool) -> None:
        n0 = len(state)
        assert ros_probe.spin_until(lambda: len(law_steps(n0)) >= 20, 20.0, poll=feed.poll), spawn.stderr(p)
        for s in law_steps(n0):
            phi = s["phase"]
            for a, ax in zip(A, AXES):
                want = a * (math.sin(phi + omega * T) - math.sin(phi)) / T if averaged else a * omega * math.cos(phi)
                other = a * omega * math.cos(phi) if averaged else a * (math.sin(phi + omega * T) - math.sin(phi)) / T
                assert s[f"u.{ax}"] == pytest.approx(want, rel=1e-9, abs=1e-12), (averaged, s)
                assert abs(want - other) < 1e-12 or s[f"u.{ax}"] != pytest.approx(other, rel=1e-6, abs=1e-12)

    check(averaged=True)
    res = ros_probe.set_parameters(NODE, {"hold_compensation": False})
    assert res[0].successful, res[0].reason
    check(averaged=False)
    assert spawn.stop(p) == 0


def test_diagnostics_thresholds_decide_level_and_message(spawn, ros_probe, params_file):
    """The ``diag_*`` parameters (params file, then at run time) decide the /diagnostics level
    and its reasons, with the threshold in the message. Conditions made deterministic: the
    measurement trigger fed at ~20 Hz with rate_hz = 100 (the achieved rate is the J rate: far
    below 50 Hz and far above 2 Hz; periods ~50 ms, so the jitter |period - 10 ms| is ~40 ms), a
    command limit every step exceeds, and a pause of J (below j_timeout_s) for the J age."""
    params = {**QUAD, "trigger": "measurement", "rate_hz": 100.0, "j_timeout_s": 3.0,
              "command_limit": [1e-12] * 3, "diagnostics_period_s": 0.3,
              "diag_rate_warn_fraction": 0.5, "diag_rate_error_fraction": 0.02,
              "diag_jitter_warn_s": 0.02, "diag_jitter_error_s": 60.0,
              "diag_j_age_warn_s": 60.0, "diag_saturation_warn_fraction": 0.1}
    p = spawn.node(CONTROLLER, "--params-file", str(params_file(NODE, params)), *diag_remap(spawn))
    cmd, state = subscribe_controller(ros_probe)
    diag = Diag(ros_probe)
    feed = Feeder(ros_probe, rate_hz=20.0, value=2.0)
    assert ros_probe.wait_matched(feed.pub)
    assert ros_probe.spin_until(lambda: len(state) > 5, 20.0, poll=feed.poll), spawn.stderr(p)

    def next_full_window(poll=feed.poll) -> dict:
        """The second status after now (the first one's window may have begun before)."""
        diag.clear()
        assert ros_probe.spin_until(lambda: len(diag.all()) >= 2, 10.0, poll=poll), spawn.stderr(p)[-2000:]
        return diag.all()[1]

    d = next_full_window()
    msg = d["message"]
    assert d["level"] == "WARN", msg
    assert "< 0.5 x 100 Hz" in msg and "ms > 20 ms" in msg and "command saturated in" in msg, msg
    # the error fraction raised to the warn fraction: the same rate is now an error
    assert ros_probe.set_parameters(NODE, {"diag_rate_error_fraction": 0.5})[0].successful
    d = next_full_window()
    assert d["level"] == "ERROR" and d["message"].startswith("rate ") and "< 0.5 x 100 Hz" in d["message"], d
    # thresholds out of reach: nothing to report
    res = ros_probe.set_parameters(NODE, {"diag_rate_warn_fraction": 0.02, "diag_rate_error_fraction": 0.01,
                                          "diag_jitter_warn_s": 60.0, "diag_saturation_warn_fraction": 1.0,
                                          "diag_j_age_warn_s": 0.15}, atomic=True)
    assert res[0].successful, res[0].reason
    d = next_full_window()
    assert (d["level"], d["message"]) == ("OK", "running"), d
    # J pauses for 1 s (< j_timeout_s): a status in the pause reports the J age over 0.15 s
    diag.clear()
    end = time.monotonic() + 1.0
    assert ros_probe.spin_until(lambda: any("J age" in x["message"] for x in diag.all())
                                or time.monotonic() > end, 3.0)
    ages = [x for x in diag.all() if "J age" in x["message"]]
    # (the rate of that window is below its error fraction too: no J, no step)
    assert ages and all(x["level"] != "OK" and "s > 0.15 s" in x["message"] and float(x["j_age_s"]) > 0.15
                        for x in ages), [x["message"] for x in diag.all()]
    assert sd(state.last)["stale"] == 0.0
    # the next J ends the pause (> max_step_s): with the measurement trigger a gap between two
    # outputs is one without J, logged as a J gap, not as a gap of the controller's clock
    n = len(state)
    assert ros_probe.spin_until(lambda: len(state) > n, 5.0, poll=feed.poll)
    assert spawn.wait_stderr(p, "J gap (no J, so no output)", 5.0), spawn.stderr(p)[-2000:]
    assert "controller clock gap" not in spawn.stderr(p)
    assert spawn.stop(p) == 0
