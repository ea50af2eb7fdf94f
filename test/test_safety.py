# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Input guard, guarded law, safe output and health evaluation (ROS-free: escvs_ros.core.safety/health)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from support.params import QUAD_CONTROLLER

from escvs_ros.core.health import ERROR_LEVEL, OK_LEVEL, WARN_LEVEL, HealthMonitor, HealthThresholds, evaluate
from escvs_ros.core.law import (
    FLAG_NONFINITE_J,
    FLAG_NOT_STARTED,
    FLAG_SATURATED,
    FLAG_TIME_BACKWARDS,
    EscVsLaw,
    EscVsParams,
)
from escvs_ros.core.safety import (
    EV_CLOCK_RESET,
    EV_FIRST,
    EV_RESUMED,
    EV_STALE,
    FLAG_DISABLED,
    FLAG_STALE,
    GOOD,
    NONFINITE,
    OUT_OF_ORDER,
    STALE,
    WAITING,
    GuardedLaw,
    InputGuard,
    safe_output,
)
from escvs_ros.errors import ConfigError
from escvs_ros.schemas.controller import ControllerConfig

MS = 1_000_000
S = 1_000_000_000
PARAMS = EscVsParams(C=[20.0, -30.0], A=[1e-3, 2e-3], k=4.0, omega=25.0, e=4.0, uhat0=0.01, h0=0.2,
                     scale=[0.5, 2.0], command_limit=[0.3, 0.4], hold_s=1e-3)


def kinds(events):
    return [e.kind for e in events]


# ------------------------------------------------------------------------------ InputGuard
def test_guard_good_stale_resumed_once():
    g = InputGuard(0.5, now_ns=0)
    assert g.state == WAITING and not g.usable and not g.stale
    assert g.on_j(1.0, 10 * MS) == GOOD
    assert kinds(g.pop_events()) == [EV_FIRST]
    assert g.usable and g.age_ns == 0
    g.poll(510 * MS)
    assert g.age_ns == 500 * MS and not g.stale          # stale only when the age EXCEEDS the timeout
    g.poll(511 * MS)
    assert g.stale and g.state == STALE
    ev = g.pop_events()
    assert kinds(ev) == [EV_STALE] and ev[0].age_s == pytest.approx(0.501) and not ev[0].never
    for t in range(512, 2000, 10):                         # one event per episode, not per tick
        g.poll(t * MS)
    assert g.pop_events() == []
    assert g.on_j(2.0, 2 * S) == GOOD
    ev = g.pop_events()
    assert kinds(ev) == [EV_RESUMED] and ev[0].age_s == pytest.approx(1.99)
    assert g.take_resume() and not g.take_resume()
    assert g.usable and g.value == 2.0 and g.stale_episodes == 1


def test_guard_silent_only_while_no_j_arrives_at_all():
    """Stale from bad J alone is not silent (each J gets its own output); silent once no J at
    all arrived for more than the timeout (the measurement trigger's watchdog then publishes)."""
    g = InputGuard(0.5, 0)
    assert not g.silent(0)
    g.on_j(1.0, 0)
    for t in range(100, 1100, 100):                      # a NaN every 100 ms for 1 s
        g.on_j(math.nan, t * MS)
        assert not g.silent(t * MS)
    assert g.stale                                       # no good J for 1 s > 0.5 s
    assert not g.silent(1500 * MS)                       # the last (bad) J came 0.5 s ago
    g.poll(1501 * MS)
    assert g.silent(1501 * MS)
    g.on_j(math.inf, 1600 * MS)
    assert not g.silent(1600 * MS)
    g.on_j(2.0, 1700 * MS)                               # good: no longer stale
    assert not g.stale and not g.silent(3 * S)


def test_guard_no_j_at_all_goes_stale_with_never():
    g = InputGuard(0.2, now_ns=5 * S)
    g.poll(5 * S + 200 * MS)
    assert not g.stale
    g.poll(5 * S + 201 * MS)
    ev = g.pop_events()
    assert g.stale and kinds(ev) == [EV_STALE] and ev[0].never


def test_guard_nonfinite_never_refreshes():
    g = InputGuard(0.5, 0)
    g.on_j(1.0, 0)
    for i, v in enumerate([math.nan, math.inf, -math.inf] * 100):
        assert g.on_j(v, (i + 1) * 2 * MS) == NONFINITE
    assert g.value == 1.0 and g.latest == -math.inf
    assert g.nonfinite == 300 and g.good == 1
    assert g.stale                                       # 600 ms of non-finite J > 0.5 s
    assert kinds(g.pop_events()) == [EV_FIRST, EV_STALE]


def test_guard_out_of_order_and_backward_clock_do_not_age_or_refresh():
    g = InputGuard(0.5, 0)
    g.on_j(1.0, 100 * MS)
    g.poll(300 * MS)
    assert g.age_ns == 200 * MS
    assert g.on_j(5.0, 250 * MS) == OUT_OF_ORDER          # clock went back 50 ms
    assert g.age_ns == 200 * MS and g.value == 1.0 and g.out_of_order == 1
    g.poll(200 * MS)                                       # further back: no ageing
    assert g.age_ns == 200 * MS
    g.poll(260 * MS)                                       # forward again: ages by the forward part
    assert g.age_ns == 260 * MS
    assert g.on_j(2.0, 290 * MS) == OUT_OF_ORDER          # still before the 300 ms already seen
    assert g.on_j(2.0, 300 * MS) == GOOD                  # caught up
    assert g.age_ns == 0 and g.backward_jumps == 2 and g.value == 2.0


def test_guard_clock_reset_starts_over():
    g = InputGuard(0.5, 0)
    g.on_j(1.0, 10 * S)
    g.pop_events()
    g.poll(2 * S)                                          # 8 s back: clock reset
    ev = g.pop_events()
    assert kinds(ev) == [EV_CLOCK_RESET] and ev[0].age_s == pytest.approx(8.0)
    assert g.state == WAITING and math.isnan(g.value) and g.clock_resets == 1
    assert g.on_j(3.0, 2 * S + MS) == GOOD                 # not "out of order" against the old timeline
    assert kinds(g.pop_events()) == [EV_FIRST]


def test_guard_long_gap_without_tick_goes_through_stale():
    g = InputGuard(0.5, 0)
    g.on_j(1.0, 0)
    g.pop_events()
    assert g.on_j(1.5, 3 * S) == GOOD                      # sim time jumped forward / process stalled
    assert kinds(g.pop_events()) == [EV_STALE, EV_RESUMED]
    assert g.take_resume()


def test_guard_superseded_counts_unused_samples():
    g = InputGuard(0.5, 0)
    for i in range(10):
        g.on_j(1.0, i * MS)
    g.consume()
    g.on_j(1.0, 11 * MS)
    g.consume()
    assert g.superseded == 9


def test_guard_rejects_bad_timeout():
    for bad in (0.0, -1.0, math.nan, math.inf):
        with pytest.raises(ConfigError) as ei:
            InputGuard(bad, 0)
        assert ei.value.parameter == "j_timeout_s"


# ------------------------------------------------------------------------------ GuardedLaw
def make(**kw) -> GuardedLaw:
    return GuardedLaw(PARAMS, j_timeout_s=kw.pop("j_timeout_s", 0.5), **kw)


def test_guarded_law_before_first_j_is_zero_not_started():
    c = make(now_ns=S)
    assert c.step(S) == FLAG_NOT_STARTED
    assert not c.cmd.any() and not c.u.any()
    assert c.step(S + 600 * MS) == FLAG_NOT_STARTED | FLAG_STALE
    assert not c.cmd.any()


def test_guarded_law_matches_plain_law_while_healthy():
    """With good J in time, GuardedLaw is EscVsLaw: same outputs bit for bit (lockstep relies on it)."""
    c = make()
    ref = EscVsLaw(PARAMS)
    for k in range(300):
        t = k * MS
        j = 1.0 + 0.3 * math.sin(0.01 * k) + (math.nan if k % 37 == 5 else 0.0)
        c.on_j(j, t)
        f = c.step(t)
        ref.step(t / 1e9, j)
        assert f == ref.last_flags
        np.testing.assert_array_equal(c.cmd, ref.command)
        np.testing.assert_array_equal(c.u, ref.u)
        assert c.law.uhat == ref.uhat and c.law.h == ref.h


def test_stale_zero_then_resume_without_integrating_the_gap():
    c = make()
    for k in range(100):
        c.on_j(2.0 + 0.01 * k, k * MS)
        c.step(k * MS)
    # J stops; ticks continue at 1 kHz: the law holds the last J until the timeout ...
    k = 100
    while not c.step(k * MS) & FLAG_STALE:
        k += 1
    assert k == 600                                # last J at 99 ms, age 501 ms > 0.5 s
    assert not c.cmd.any() and not c.u.any()
    uhat_before, t_prev = c.law.uhat, c.law.t_prev_s
    assert t_prev == 0.599
    for k in range(601, 700):                      # ... then is frozen
        f = c.step(k * MS)
    assert f == FLAG_STALE and not c.cmd.any() and not c.u.any()
    assert c.law.uhat == uhat_before and c.law.t_prev_s == t_prev      # law not stepped while stale
    assert kinds(c.pop_events()) == [EV_FIRST, EV_STALE]
    # J returns with a very different value
    c.on_j(50.0, 700 * MS)
    f = c.step(700 * MS)
    assert kinds(c.pop_events()) == [EV_RESUMED]
    assert f & FLAG_STALE == 0
    assert c.law.t_prev_s == 0.7                                         # hold restarted at the new sample
    assert c.law.uhat == uhat_before                                     # dt = 0: the gap added nothing
    assert c.law.j_filtered == 0.0                                       # filter re-seeded: h = J / e
    # and the next step integrates only 1 ms
    c.on_j(50.0, 701 * MS)
    c.step(701 * MS)
    assert abs(c.law.uhat - uhat_before) < PARAMS.k * 50.0 * 1e-3 * PARAMS.omega


def test_hold_estimate_safe_output():
    c = make(timeout_action="hold_estimate")
    for k in range(50):
        c.on_j(3.0, k * MS)
        c.step(k * MS)
    uhat = c.law.uhat
    f = c.step(800 * MS)
    assert f & FLAG_STALE
    expect = np.clip(PARAMS.scale * PARAMS.C * uhat, -PARAMS.command_limit, PARAMS.command_limit)
    np.testing.assert_array_equal(c.cmd, expect)
    np.testing.assert_array_equal(c.u, PARAMS.C * uhat)
    assert bool(f & FLAG_SATURATED) == bool(np.any(np.abs(PARAMS.scale * PARAMS.C * uhat) > PARAMS.command_limit))


def test_safe_output_hold_estimate_saturates_and_zero():
    u, cmd = np.zeros(2), np.zeros(2)
    assert safe_output("hold_estimate", PARAMS, 1.0, u, cmd)                 # 0.5*20 = 10 > 0.3
    np.testing.assert_array_equal(cmd, [0.3, -0.4])
    assert not safe_output("zero", PARAMS, 1.0, u, cmd)
    assert not cmd.any() and not u.any()
    with pytest.raises(ConfigError):
        safe_output("coast", PARAMS, 1.0, u, cmd)


def test_disable_zero_law_frozen_enable_resumes():
    c = make()
    for k in range(20):
        c.on_j(1.0, k * MS)
        c.step(k * MS)
    uhat, tp = c.law.uhat, c.law.t_prev_s
    assert c.set_enabled(False) and not c.set_enabled(False)
    for k in range(20, 300):
        c.on_j(1.0, k * MS)
        assert c.step(k * MS) == FLAG_DISABLED
        assert not c.cmd.any()
    assert c.law.uhat == uhat and c.law.t_prev_s == tp
    assert c.set_enabled(True)
    c.on_j(1.0, 300 * MS)
    f = c.step(300 * MS)
    assert f & (FLAG_DISABLED | FLAG_STALE) == 0
    assert c.law.t_prev_s == 0.3 and c.law.uhat == uhat


def test_disabled_and_stale_flags_combine():
    c = make(enabled=False, now_ns=S)
    assert c.step(S) == FLAG_DISABLED
    assert c.step(S + 600 * MS) == FLAG_DISABLED | FLAG_STALE


def test_reset_returns_to_initial_state():
    c = make()
    for k in range(200):
        c.on_j(5.0, k * MS)
        c.step(k * MS)
    assert c.law.uhat != PARAMS.uhat0
    c.reset()
    assert c.law.uhat == PARAMS.uhat0 and c.law.h == PARAMS.h0 and not c.law.started
    c.on_j(5.0, 200 * MS)
    c.step(200 * MS)
    assert c.law.started and c.law.uhat == PARAMS.uhat0 and c.law.phase_rad == 0.0


def test_clock_reset_resets_the_law():
    c = make()
    for k in range(100):
        c.on_j(5.0, 10 * S + k * MS)
        c.step(10 * S + k * MS)
    assert c.law.uhat != PARAMS.uhat0
    f = c.step(0)                                      # clock back by 10 s
    assert kinds(c.pop_events())[-1] == EV_CLOCK_RESET
    assert f == FLAG_NOT_STARTED and not c.cmd.any()
    assert c.law.uhat == PARAMS.uhat0 and not c.law.started


def test_small_backward_jump_repeats_last_output():
    c = make()
    for k in range(100):
        c.on_j(5.0, k * MS)
        c.step(k * MS)
    last = c.cmd.copy()
    c.on_j(5.0, 80 * MS)                               # 19 ms back: out of order
    f = c.step(80 * MS)
    assert f & FLAG_TIME_BACKWARDS
    np.testing.assert_array_equal(c.cmd, last)


def test_nonfinite_j_is_held_within_timeout():
    c = make()
    c.on_j(1.0, 0)
    c.step(0)
    c.on_j(math.nan, MS)
    f = c.step(MS)
    assert f & FLAG_NONFINITE_J and c.law.j_used == 1.0 and np.all(np.isfinite(c.cmd))


def test_set_params_validates_first():
    c = make()
    with pytest.raises(ConfigError):
        c.set_params(PARAMS, j_timeout_s=0.0)
    with pytest.raises(ConfigError):
        c.set_params(PARAMS, timeout_action="brake")
    assert c.guard.timeout_ns == 500 * MS and c.timeout_action == "zero"
    c.set_params(PARAMS, j_timeout_s=0.1, timeout_action="hold_estimate")
    assert c.guard.timeout_ns == 100 * MS and c.timeout_action == "hold_estimate"


# ------------------------------------------------------------------------------ health
def run_monitor(period_ns: int, n: int, *, rate_hz=1000.0, flags=0, jitter_every=0, jitter_ns=0):
    c = make()
    m = HealthMonitor(rate_hz, 0, 0)
    t = 0
    for k in range(n):
        t += period_ns + (jitter_ns if jitter_every and k % jitter_every == 0 else 0)
        c.on_j(1.0, t)
        m.on_j(GOOD, t)
        c.step(t)
        m.on_output(t, flags)
    return c, m, t


def test_health_ok_at_nominal_rate():
    c, m, t = run_monitor(MS, 1000)
    snap = m.snapshot(t, t, c)
    assert snap["achieved_rate_hz"] == pytest.approx(1000.0, rel=1e-3)
    assert snap["j_rate_hz"] == pytest.approx(1000.0, rel=1e-3)
    assert snap["period_jitter_p99_s"] == 0.0
    level, msg = evaluate(snap, HealthThresholds())
    assert level == OK_LEVEL and msg == "running"


def test_health_rate_and_jitter_levels():
    th = HealthThresholds()
    c, m, t = run_monitor(int(1.5 * MS), 700)                  # 667 Hz: < 0.8 x 1000
    level, msg = evaluate(m.snapshot(t, t, c), th)
    assert level == WARN_LEVEL and "rate" in msg
    c, m, t = run_monitor(3 * MS, 300)                          # 333 Hz: < 0.5 x 1000
    level, msg = evaluate(m.snapshot(t, t, c), th)
    assert level == ERROR_LEVEL and "rate" in msg
    c, m, t = run_monitor(MS, 1000, jitter_every=50, jitter_ns=10 * MS)   # 2% of periods 11 ms
    snap = m.snapshot(t, t, c)
    assert snap["period_jitter_p99_s"] == pytest.approx(0.010, rel=1e-6)
    level, msg = evaluate(snap, th)
    assert level == WARN_LEVEL and "jitter" in msg


def test_health_stale_disabled_saturation():
    th = HealthThresholds()
    c, m, t = run_monitor(MS, 100, flags=FLAG_SATURATED)
    snap = m.snapshot(t, t, c)
    assert snap["saturated_steps"] == 100 and snap["saturated_fraction"] == 1.0
    level, msg = evaluate(snap, th)
    assert level == WARN_LEVEL and "saturated" in msg
    c.set_enabled(False)
    t2 = t + 100 * MS
    for k in range(100):
        m.on_output(t + (k + 1) * MS, c.step(t + (k + 1) * MS))
    level, msg = evaluate(m.snapshot(t2, t2, c), th)
    assert level == WARN_LEVEL and "disabled" in msg
    t3 = t2 + S
    c.step(t3)
    m.on_output(t3, c.flags)
    snap = m.snapshot(t3, t3, c)
    assert snap["stale"]
    level, msg = evaluate(snap, th)
    assert level == ERROR_LEVEL and msg.startswith("J stale")


def test_health_no_j_and_clock_not_advancing():
    c = make(now_ns=S)
    m = HealthMonitor(1000.0, S, 0)
    c.step(S)
    snap = m.snapshot(S, S, c)
    level, msg = evaluate(snap, HealthThresholds())
    assert level == WARN_LEVEL and "not advancing" in msg and "waiting" in msg
    c.step(2 * S)
    level, msg = evaluate(m.snapshot(2 * S, 2 * S, c), HealthThresholds())
    assert level == ERROR_LEVEL and "no J received" in msg


def test_health_duplicates_counted_once():
    m = HealthMonitor(1000.0, 0, 0)
    for t in (MS, MS, MS, 2 * MS, 2 * MS):
        m.on_output(t, FLAG_SATURATED | FLAG_NONFINITE_J)
    assert m.totals["saturated"] == 2 and m.totals["nonfinite_j"] == 2 and m.outputs_total == 5


# ------------------------------------------------------------------------------ config
QUAD = QUAD_CONTROLLER


def test_config_defaults_of_safety_parameters():
    cfg = ControllerConfig.from_values(QUAD)
    assert cfg.j_timeout_s == 0.5 and cfg.timeout_action == "zero" and cfg.start_enabled is True
    assert cfg.diagnostics_period_s == 1.0 and cfg.health == HealthThresholds()


@pytest.mark.parametrize("change, param", [
    ({"j_timeout_s": 0.0}, "j_timeout_s"),
    ({"j_timeout_s": 1e-3, "rate_hz": 1000.0}, "j_timeout_s"),       # < 2 steps
    ({"timeout_action": "coast"}, "timeout_action"),
    ({"diag_rate_error_fraction": 0.9}, "diag_rate_error_fraction"),  # > warn fraction 0.8
    ({"diag_jitter_error_s": 0.001}, "diag_jitter_error_s"),          # < warn 0.005
    ({"diagnostics_period_s": 0.0}, "diagnostics_period_s"),
    ({"start_enabled": 1}, "start_enabled"),
    ({"j_topic": "2J"}, "j_topic"),
    ({"j_topic": "a/~b"}, "j_topic"),
    ({"command_topic": "cmd//x"}, "command_topic"),
    ({"command_topic": "a/3b"}, "command_topic"),
    ({"rate_hz": 30.0}, "rate_hz"),                                   # 7.5 samples per dither period
])
def test_config_rejects_with_parameter_name(change, param):
    with pytest.raises(ConfigError) as ei:
        ControllerConfig.from_values({**QUAD, **change})
    assert ei.value.parameter == param
    assert param in str(ei.value)


@pytest.mark.parametrize("topic", ["J", "/J", "~/J", "ns/J_2", "/a/b/c"])
def test_config_accepts_valid_topics(topic):
    assert ControllerConfig.from_values({**QUAD, "j_topic": topic}).j_topic == topic


def test_guard_sim_time_start_is_not_elapsed_time():
    """A sim-time node reads 0 until the first /clock: the jump to the start time does not age J."""
    g = InputGuard(0.5, now_ns=0)
    g.poll(1000 * S)
    assert g.age_ns == 0 and not g.stale
    g.poll(1000 * S + 100 * MS)
    assert g.age_ns == 100 * MS
    assert g.on_j(1.0, 1000 * S + 100 * MS) == GOOD
    assert kinds(g.pop_events()) == [EV_FIRST]
