# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Gaps in J and in the controller's own clock: the bounded integration step (max_step_s) and
the resume policies (keep / decay / reseed, re-phase of the dither), ROS-free
(:class:`escvs_ros.core.safety.GapPolicy`, :class:`escvs_ros.core.safety.GuardedLaw`)."""

from __future__ import annotations

import dataclasses
import math

import pytest
from support.params import QUAD_CONTROLLER

from escvs_ros.core.faults import Stall, check_stalls, parse_stall
from escvs_ros.core.law import EscVsParams
from escvs_ros.core.safety import EV_GAP, EV_J_GAP, EV_RESUMED, FLAG_J_GAP, FLAG_STALE, GapPolicy, GuardedLaw
from escvs_ros.errors import ConfigError
from escvs_ros.schemas.controller import ControllerConfig

MS = 1_000_000
PARAMS = EscVsParams(C=[20.0, -30.0], A=[1e-3, 2e-3], k=4.0, omega=25.0, e=4.0, uhat0=0.01, h0=0.2,
                     scale=[0.5, 2.0], command_limit=[0.3, 0.4], hold_s=1e-3)
TWO_PI = 2.0 * math.pi


def run_until(c: GuardedLaw, k_end: int, k_start: int = 0) -> None:
    """Good J and one output every 1 ms over [k_start, k_end)."""
    for k in range(k_start, k_end):
        c.on_j(2.0 + 0.5 * math.sin(0.013 * k), k * MS)
        c.step(k * MS)


def stall(c: GuardedLaw, k_last: int, gap_ms: int, j: float = 3.0) -> int:
    """The controller runs nothing for gap_ms after step k_last; then one J and one output."""
    k = k_last + gap_ms
    c.on_j(j, k * MS)
    c.step(k * MS)
    return k


def dphase(a: float, b: float) -> float:
    d = (a - b) % TWO_PI
    return min(d, TWO_PI - d)


def test_clock_gap_is_not_integrated_and_is_one_event():
    """A 300 ms stall of the controller (shorter than j_timeout_s, so J is never stale): the
    output after it restarts the law at the new sample; with the bound off (max_step_s huge)
    the same stall is integrated as one 300 ms step and moves uhat."""
    c = GuardedLaw(PARAMS, j_timeout_s=0.5, gap=GapPolicy(max_step_s=0.1))
    ref = GuardedLaw(PARAMS, j_timeout_s=0.5, gap=GapPolicy(max_step_s=100.0))
    for g in (c, ref):
        run_until(g, 200)
        g.pop_events()
    before = c.law.uhat
    assert ref.law.uhat == before
    for g in (c, ref):
        stall(g, 199, 300)
    assert [e.kind for e in c.pop_events()] == [EV_GAP]
    assert c.gaps == 1 and c.resumes == 1
    assert c.law.uhat == before                       # the gap added nothing
    assert c.law.t_prev_s == 0.499
    assert ref.pop_events() == [] and ref.gaps == 0
    assert abs(ref.law.uhat - before) > 1e-3          # the integrated gap moved uhat
    # normal steps after the gap are integrated again
    run_until(c, 520, 500)
    assert c.gaps == 1


def test_short_late_tick_below_max_step_is_integrated():
    c = GuardedLaw(PARAMS, j_timeout_s=0.5, gap=GapPolicy(max_step_s=0.1))
    run_until(c, 100)
    stall(c, 99, 60)                                  # 60 ms < 100 ms: integrated as usual
    assert c.gaps == 0 and c.resumes == 0


def test_decay_policy_scales_uhat_by_exp_of_the_gap():
    c = GuardedLaw(PARAMS, j_timeout_s=0.5, gap=GapPolicy(max_step_s=0.1, resume_policy="decay",
                                                           resume_decay_s=0.4))
    run_until(c, 200)
    before = c.law.uhat
    stall(c, 199, 300)
    assert c.law.uhat == pytest.approx(before * math.exp(-0.3 / 0.4), rel=1e-12)


def test_reseed_policy_restarts_the_law():
    c = GuardedLaw(PARAMS, j_timeout_s=0.5, gap=GapPolicy(max_step_s=0.1, resume_policy="reseed"))
    run_until(c, 200)
    assert c.law.uhat != PARAMS.uhat0
    stall(c, 199, 300)
    assert c.law.uhat == PARAMS.uhat0
    assert c.law.h == PARAMS.h0
    assert c.law.phase_rad == 0.0                     # the dither restarts at the resumed step


@pytest.mark.parametrize("rephase", [False, True])
def test_rephase_continues_the_dither_phase(rephase):
    """With re-phase the first output after the gap has the phase of the last one before it;
    without it the phase has advanced by omega * gap."""
    c = GuardedLaw(PARAMS, j_timeout_s=0.5, gap=GapPolicy(max_step_s=0.1, resume_rephase=rephase))
    run_until(c, 200)
    phi_before = c.law.phase_rad
    stall(c, 199, 333)
    jump = PARAMS.omega * 0.333
    if rephase:
        assert dphase(c.law.phase_rad, phi_before) < 1e-9
    else:
        assert dphase(c.law.phase_rad, (phi_before + jump) % TWO_PI) < 1e-9
        assert dphase(c.law.phase_rad, phi_before) > 0.1


def test_j_gap_uses_the_same_policy():
    """J stops for 1 s while the controller ticks: stale, then the good J resumes with the policy,
    the gap being the time since the law's last step."""
    c = GuardedLaw(PARAMS, j_timeout_s=0.5, gap=GapPolicy(max_step_s=0.1, resume_policy="decay",
                                                           resume_decay_s=1.0))
    run_until(c, 100)
    for k in range(100, 1100):
        c.step(k * MS)                                # no J: held until stale at 600 ms
    uhat_frozen, t_last = c.law.uhat, c.law.t_prev_s
    c.pop_events()
    c.on_j(2.0, 1100 * MS)
    c.step(1100 * MS)
    assert [e.kind for e in c.pop_events()] == [EV_RESUMED]
    assert c.law.uhat == pytest.approx(uhat_frozen * math.exp(-(1.1 - t_last)), rel=1e-12)
    assert c.gaps == 0 and c.resumes == 1


def test_gap_policy_and_config_validation():
    cfg = ControllerConfig.from_values(QUAD_CONTROLLER)
    assert cfg.gap == GapPolicy() and cfg.gap.max_step_s == 0.1 and cfg.gap.resume_policy == "keep"
    for change, param in [({"max_step_s": 1e-3}, "max_step_s"),             # < 2 steps at 1 kHz
                          ({"resume_policy": "forget"}, "resume_policy"),
                          ({"resume_decay_s": 0.0}, "resume_decay_s")]:
        with pytest.raises(ConfigError) as ei:
            ControllerConfig.from_values({**QUAD_CONTROLLER, **change})
        assert ei.value.parameter == param
    with pytest.raises(ConfigError):
        GapPolicy(max_step_s=math.nan)
    cfg = ControllerConfig.from_values({**QUAD_CONTROLLER, "resume_policy": "decay", "resume_rephase": True,
                                        "max_step_s": 0.05})
    assert cfg.gap == GapPolicy(max_step_s=0.05, resume_policy="decay", resume_rephase=True)


def test_stall_spec_parse_and_overlap():
    assert parse_stall("controller@5+1") == Stall("controller", 5.0, 1.0)
    assert parse_stall(" quadcopter_sim @ 0.5 + 0.25 ") == Stall("quadcopter_sim", 0.5, 0.25)
    for bad in ("controller", "controller@5", "@5+1", "controller@x+1", "controller@5+0", "controller@-1+1"):
        with pytest.raises(ConfigError):
            parse_stall(bad)
    check_stalls([parse_stall("plant@1+1"), parse_stall("plant@2+1"), parse_stall("controller@1.5+1")])
    with pytest.raises(ConfigError, match="overlapping"):
        check_stalls([parse_stall("plant@1+1"), parse_stall("plant@1.5+1")])


@pytest.mark.parametrize("policy,episode", [
    ({}, "dropout@0.3+0.7"), ({"resume_rephase": False}, "dropout@0.3+0.7"),
    ({"resume_policy": "decay", "resume_decay_s": 0.3}, "dropout@0.3+0.7"),
    ({"resume_policy": "reseed"}, "dropout@0.3+0.7"), ({"resume_phase": "last_j"}, "dropout@0.3+0.7"),
    ({"resume_phase": "last_j"}, "dropout@0.3+0.25"),
    ({"resume_phase": "last_j", "max_step_s": 0.04, "resume_policy": "decay", "resume_decay_s": 0.3},
     "dropout@0.3+0.25"),
])
def test_offline_loop_applies_the_resume_policy_as_the_guarded_law(policy, episode):
    """The offline loop's J-gap resume (escvs_ros.offline.loop_step.resume_law) is the node's
    (GuardedLaw._resume): a 0.7 s dropout (stale after j_timeout_s = 0.5 s, then resumed) replayed
    step by step through GuardedLaw and the plant gives the offline commands bit for bit, for each
    policy (the default re-phases the dither); the policies give different runs. With
    resume_phase last_j a 0.25 s dropout, inside the hold, is a J gap (wound down after
    max_step_s, resumed at the next J) and is the same offline and step by step too."""
    import dataclasses

    import numpy as np
    from support.params import QUAD_YAML

    from escvs_ros.core.faults import FaultLine
    from escvs_ros.offline.sim import Experiment, simulate
    from escvs_ros.util.timeconv import s_to_ns

    base = Experiment.from_files([QUAD_YAML], duration_s=1.5)
    exp = dataclasses.replace(base, controller_values={**base.controller_values, **policy},
                              fault_values={"episodes": [episode]})
    off = simulate(exp)
    cfg = exp.controller
    plant = exp.plant()
    line = FaultLine(exp.faults())
    core = GuardedLaw(cfg.law, j_timeout_s=cfg.j_timeout_s, timeout_action=cfg.timeout_action, now_ns=0,
                      gap=cfg.gap)
    imap = exp.input_map
    dt_ns = s_to_ns(exp.dt_s)
    cmds = np.empty((exp.n_steps, cfg.n))
    for kk in range(exp.n_steps):
        t_ns = kk * dt_ns
        core.on_j(line(t_ns / 1e9, plant.objective()), t_ns)
        core.step(t_ns)
        cmds[kk] = core.cmd
        plant.step(np.array([core.cmd[i] if i >= 0 else 0.0 for i in imap]), exp.dt_s)
    kinds = [e.kind for e in core.pop_events() if e.kind in (EV_RESUMED, EV_J_GAP)]
    long_gap = episode.endswith("0.7")
    if policy.get("resume_phase") == "last_j":
        assert kinds == ([EV_J_GAP, EV_RESUMED] if long_gap else [EV_J_GAP])
        assert core.j_gaps == 1 and core.resumes == 1 and core.gaps == 0
    else:
        assert kinds == [EV_RESUMED]
    np.testing.assert_array_equal(cmds, off.command)
    if policy:
        default = simulate(dataclasses.replace(exp, controller_values=base.controller_values))
        assert not np.array_equal(default.command, off.command)


def test_realtime_input_queue_and_chain_gate_parameters():
    """j_queue_depth (controller) and realtime_queue_depth / start_output_subscribers (fault
    injector): safe defaults, refused out of range with the parameter's name."""
    from escvs_ros.schemas.injector import FAULT_SCHEMA

    assert ControllerConfig.from_values(QUAD_CONTROLLER).j_queue_depth == 10
    assert ControllerConfig.from_values({**QUAD_CONTROLLER, "j_queue_depth": 1}).j_queue_depth == 1
    with pytest.raises(ConfigError) as ei:
        ControllerConfig.from_values({**QUAD_CONTROLLER, "j_queue_depth": 0})
    assert ei.value.parameter == "j_queue_depth"
    v = FAULT_SCHEMA.resolve({})
    assert v["realtime_queue_depth"] == 10 and v["start_output_subscribers"] == 0
    for bad in ({"realtime_queue_depth": 0}, {"start_output_subscribers": -1}):
        with pytest.raises(ConfigError) as ei:
            FAULT_SCHEMA.resolve(bad)
        assert ei.value.parameter == next(iter(bad))


def test_realtime_plan_command_timeout_is_a_quarter_dither_period_and_the_injector_waits():
    """escvs-run in real time: the plant's command_timeout_s is a quarter of the fastest dither
    period (a held dither sample is an impulse), unless the config sets it; the fault injector
    subscribes its input once the controller and the recorder read its output."""
    from support.harness import REPO

    from escvs_ros.cli.run_plan import FAULT, make_plan, realtime_command_timeout_s
    from escvs_ros.offline.sim import Experiment

    best = Experiment.from_files([REPO / "docs" / "tuning" / "quad_channels_paper" / "best.yaml"])
    robust = Experiment.from_files([REPO / "config" / "quad_robust.yaml"])
    assert realtime_command_timeout_s(best.controller) == pytest.approx(0.25 * TWO_PI / (36.87349331952042 * 1.73))
    assert realtime_command_timeout_s(robust.controller) == pytest.approx(0.25 * TWO_PI / (46.77962280768162 * 1.73))
    plan = make_plan(best, lockstep=False)
    assert plan.params["quadcopter_sim"]["command_timeout_s"] == realtime_command_timeout_s(best.controller)
    faulty = dataclasses.replace(best, fault_values={"episodes": ["dropout@1+0.5"]})
    recorded = make_plan(faulty, lockstep=False, record_dir="/nonexistent/rec")
    assert recorded.params[FAULT]["start_output_subscribers"] == 2
    assert make_plan(faulty, lockstep=False).params[FAULT]["start_output_subscribers"] == 1
    assert "start_output_subscribers" not in make_plan(faulty, lockstep=True).params[FAULT]
    # the controller's start gate: command read by the plant (+ the recorder), ~/state by the
    # probe (+ the recorder); none in lockstep (the plant's /clock gate orders the start there)
    ctrl = "escvs_controller"
    gate = ("start_command_subscribers", "start_state_subscribers")
    assert [recorded.params[ctrl][k] for k in gate] == [2, 2]
    assert [plan.params[ctrl][k] for k in gate] == [1, 1]
    assert [make_plan(best, lockstep=False, probe=False).params[ctrl][k] for k in gate] == [1, 0]
    assert not set(gate) & set(make_plan(best, lockstep=True, record_dir="/nonexistent/rec").params[ctrl])
    set_ = dataclasses.replace(best, plant_values={**best.plant_values, "command_timeout_s": 0.05})
    assert make_plan(set_, lockstep=False).params["quadcopter_sim"]["command_timeout_s"] == 0.05


def test_resume_phase_last_j_winds_a_j_gap_down_to_whole_periods_and_resumes_at_the_last_j():
    """resume_phase last_j (GuardedLaw, the satellite's three channels): after the last J at t_j
    = 1 s, once no new J came for max_step_s (0.1 s; the guard still holds J until j_timeout_s =
    0.5 s) each axis keeps the law's output until its channel has run a whole number of dither
    periods since t_j, then it is zero (flag 128 in the hold, 32 once stale); the next J resumes
    with the dither's phase reference moved by (t - t_j), so the dither continues from t_j's
    phase. A 0.2 s gap, inside the hold, is resumed the same way. last_step: the hold steps on
    until stale, then zero; the phase moves by the time since the last step before the gap, and
    a gap inside the hold is no gap at all."""
    import numpy as np
    from support.harness import REPO

    from escvs_ros.core.law import S_T0, STATE_SIZE
    from escvs_ros.offline.sim import Experiment

    exp = Experiment.from_files([REPO / "config" / "satellite_robust.yaml"], duration_s=3.0)
    cfg = exp.controller
    p = cfg.law
    periods = 2.0 * math.pi / np.asarray(p.omegas)
    dt_ns = 1_000_000
    out = {}
    for phase in ("last_step", "last_j"):
        for back in (1800, 1200):                  # J every ms until 1 s, none to 1.8 (1.2) s, then J again
            gap = dataclasses.replace(cfg.gap, resume_phase=phase, max_step_s=0.1)
            core = GuardedLaw(p, j_timeout_s=0.5, timeout_action="zero", now_ns=0, gap=gap)
            cmds, flags, t0_before, shift = [], [], None, None
            for kk in range(2001):
                t_ns = kk * dt_ns
                if kk <= 1000 or kk >= back:
                    core.on_j(0.3 + 0.1 * math.sin(kk * 1e-3), t_ns)
                if kk == back:
                    t0_before = core.law._state[S_T0::STATE_SIZE].copy()
                flags.append(core.step(t_ns))
                if kk == back:
                    shift = core.law._state[S_T0::STATE_SIZE] - t0_before
                cmds.append(core.cmd.copy())
            events = [e.kind for e in core.pop_events() if e.kind in (EV_J_GAP, EV_GAP, EV_RESUMED)]
            out[phase, back] = (np.array(cmds), np.array(flags), shift, events, core)
    t = np.arange(2001) * 1e-3
    stale = t > 1.0 + 0.5                        # the first stale step is at 1.501 s
    j_gap = (t > 1.1 + 1e-9) & ~stale            # the first J-gap step is at 1.101 s
    cmds, flags, shift, events, core = out["last_step", 1800]
    assert np.all(cmds[stale & (t < 1.8)] == 0.0)
    assert events == [EV_RESUMED] and np.all(flags[j_gap] & FLAG_J_GAP == 0)
    # the law's last step before the gap is the hold's last one (1.5 s): phase moved by 0.3 s
    np.testing.assert_allclose(shift, 0.3, atol=1e-12)
    cmds, flags, shift, events, core = out["last_step", 1200]
    np.testing.assert_array_equal(shift, 0.0)                       # the hold rides it: no resume
    assert events == [] and core.resumes == 0
    cmds, flags, shift, events, core = out["last_j", 1800]
    np.testing.assert_allclose(shift, 0.8, atol=1e-12)             # 1.8 - 1.0: from t_j's phase
    assert events == [EV_J_GAP, EV_RESUMED] and core.j_gaps == 1 and core.gaps == 0
    assert np.all(flags[j_gap] & FLAG_J_GAP) and np.all(flags[j_gap] & FLAG_STALE == 0)
    assert np.all(flags[stale & (t < 1.8)] & FLAG_STALE) and np.all(flags[t >= 1.8] & (FLAG_J_GAP | FLAG_STALE) == 0)
    for a, c in enumerate(p.channel_index):
        end = 1.0 + math.ceil((1.101 - 1.0) / periods[c]) * periods[c]
        assert 1.101 < end <= 1.101 + periods[c]
        wind = j_gap & (t <= end)
        after = (t > end) & (t < 1.8)
        assert np.all(cmds[after, a] == 0.0), a
        if np.any(out["last_step", 1800][0][t <= 1.0, a] != 0.0):  # an axis with a dither
            assert np.count_nonzero(cmds[wind, a]) > 0.8 * np.count_nonzero(wind), a
    # before the gap both are the same law
    np.testing.assert_array_equal(out["last_j", 1800][0][t <= 1.1], out["last_step", 1800][0][t <= 1.1])
    cmds, flags, shift, events, core = out["last_j", 1200]
    np.testing.assert_allclose(shift, 0.2, atol=1e-12)             # 1.2 - 1.0, inside the hold
    assert events == [EV_J_GAP] and core.resumes == 1 and core.gaps == 0
    assert np.all(flags[(t > 1.1 + 1e-9) & (t < 1.2)] & FLAG_J_GAP)
