# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The law's J-scaling options (issue 17, item 3): gain schedule on J, normalised update on a
slow mean of J, bounded (Scheinker-type) update. Off they leave the law of commit b1d30cd bit
for bit (a series recorded with that commit's law); on, closed-form checks for a constant J,
O(dt^2) convergence to the continuous law, the bound, the averaged system, the schema and the
tuner's space. ROS-free."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from escvs_ros.core.law import (
    S_JBAR,
    S_PSI,
    EscVsLaw,
    EscVsParams,
    advance_bounded,
    advance_mean,
    bounded_phase,
    gain_factor,
)
from escvs_ros.errors import ConfigError
from escvs_ros.offline.averaging import (
    averaged_gains,
    channel_effective_gains,
    linearise_at_optimum,
    schedule_factor,
    simulate_averaged,
)
from escvs_ros.offline.sim import Experiment, simulate
from escvs_ros.schemas.controller import CONTROLLER_SCHEMA, ControllerConfig
from escvs_ros.tuning.space import default_space, make_dimension

DATA = Path(__file__).resolve().parent / "data" / "law_b1d30cd.npz"
ROOT = Path(__file__).resolve().parent.parent
QUAD = ROOT / "config" / "quad.yaml"
K, OMEGA = 2.0, 30.0


def recorded_j(t):
    """The J series the recorded law saw (see the recording's parameters below)."""
    return 1.0 + 0.5 * np.sin(0.7 * t) + 0.05 * np.cos(25.0 * t + 0.3)


RECORDED_BASE = dict(C=[20.5, 31.6, 14.2], A=[6.7e-4, 1e-3, 6.5e-4], k=3.95, omega=25.0, e=4.0,
                     scale=[0.0075, 0.0075, 0.013], hold_s=1e-3, uhat_limit=50.0)
RECORDED_SETS = {"paper": {}, "robust": dict(kp=5.0, lpf_stages=3, lpf_cutoff=2.0, leak=0.05, demod_phase=0.2,
                                             bias=[1e-3, 0.0, -1e-3], delay_comp_s=0.01,
                                             delay_comp_hessian=-0.3, channels=[0, 1, 2],
                                             channel_ratios=[1.0, 1.18, 1.73])}
#: Inert values of the new options (off: gain_ref = bounded_ref = 0).
INERT = dict(gain_ref=0.0, gain_power=0.5, gain_tau_s=3.0, bounded_ref=0.0, bounded_rate=0.0)


@pytest.mark.parametrize("name", sorted(RECORDED_SETS))
@pytest.mark.parametrize("inert", [False, True])
def test_new_options_off_give_the_recorded_law_bit_for_bit(name, inert):
    """The paper's law and the robust options (kp, leak, phase, bias, predictor, channels) with
    the new options off give, bit for bit, the outputs the law of commit b1d30cd recorded
    (every 5th step of 3000 jittery steps, and the final estimates)."""
    rec = np.load(DATA)
    rng = np.random.default_rng(3)
    times = np.concatenate([[0.0], np.cumsum(rng.uniform(0.5e-3, 1.5e-3, 3000))])
    assert np.array_equal(times[::5], rec["times"])
    p = EscVsParams(**RECORDED_BASE, **RECORDED_SETS[name], **(INERT if inert else {}))
    law = EscVsLaw(p)
    us, cs = [], []
    for t in times:
        law.step(float(t), float(recorded_j(t)))
        us.append(law.u)
        cs.append(law.command)
    assert np.array_equal(np.array(us)[::5], rec[f"{name}_u"])
    assert np.array_equal(np.array(cs)[::5], rec[f"{name}_cmd"])
    assert np.array_equal(law.uhat_channels, rec[f"{name}_uhat"])


@pytest.mark.parametrize("tau", [0.0, 2.0])
@pytest.mark.parametrize("power", [1.0, 0.5])
def test_gain_schedule_constant_j_is_the_closed_form(tau, power):
    """J constant, e = 0: uhat(t) = k g(J) J sin(omega t), g = (1 + J/J_ref)^-p, on the sample
    itself or on the mean (which stays at J, its seed), for any steps."""
    J, jref = 3.0, 0.5
    p = EscVsParams(C=[1.0], A=[0.1], k=K, omega=OMEGA, gain_ref=jref, gain_power=power, gain_tau_s=tau)
    assert p.robust
    law = EscVsLaw(p)
    rng = np.random.default_rng(1)
    t = 0.0
    g = (1.0 + J / jref) ** -power
    for _ in range(500):
        law.step(t, J)
        assert law.uhat == pytest.approx(K * g * J * math.sin(OMEGA * t), abs=1e-12)
        t += float(rng.uniform(0.5e-3, 3e-3))
    assert gain_factor(J, jref, power) == pytest.approx(g, rel=1e-15)


def test_normalised_mean_is_the_exact_first_order_filter():
    """Jbar' = (J - Jbar)/tau for J linear (a ramp), seeded with the first sample: exact closed form."""
    a, b, tau = 2.0, 0.7, 1.5
    p = EscVsParams(C=[1.0], A=[0.1], k=K, omega=OMEGA, gain_ref=1.0, gain_tau_s=tau)
    law = EscVsLaw(p)
    rng = np.random.default_rng(2)
    t = 0.0
    for _ in range(300):
        law.step(t, a + b * t)
        expect = a + b * t - b * tau * (1.0 - math.exp(-t / tau))
        assert law.raw_state[S_JBAR] == pytest.approx(expect, rel=1e-12, abs=1e-12)
        t += float(rng.uniform(1e-3, 2e-2))
    assert advance_mean(1.0, 1.0, 1.0, tau, 0.3) == pytest.approx(1.0, rel=1e-15)


def j_signal(t):
    """A smooth J(t) with a slow swing and content near the dither frequency."""
    return 1.0 + 0.5 * np.sin(0.7 * t) + 0.05 * np.cos(OMEGA * t + 0.3)


def continuous(t_end: float, *, e: float, jref: float, power: float, tau: float, js: float,
               leak: float) -> np.ndarray:
    """[uhat, h] of the continuous law with the options (DOP853, tight tolerances)."""

    def rhs(t, y):
        uhat, h, jbar = y
        jt = float(j_signal(t))
        g = jt - e * h
        kk = K * ((1.0 + abs(jbar if tau > 0 else jt) / jref) ** -power if jref > 0 else 1.0)
        if js > 0:
            du = -kk * js * OMEGA * math.sin(OMEGA * t - g / js)
        else:
            du = kk * g * OMEGA * math.cos(OMEGA * t)
        return [du - leak * uhat, (-e * h + jt) if e > 0 else 0.0, (jt - jbar) / tau if tau > 0 else 0.0]

    sol = solve_ivp(rhs, (0.0, t_end), [0.0, 0.0, float(j_signal(0.0))], method="DOP853", rtol=1e-12,
                    atol=1e-13)
    return sol.y[:2, -1]


@pytest.mark.parametrize("opts", [
    dict(e=0.0, jref=0.5, power=1.0, tau=0.0, js=0.0, leak=0.0),
    dict(e=4.0, jref=0.3, power=0.5, tau=0.0, js=0.0, leak=0.0),
    dict(e=0.0, jref=0.5, power=1.0, tau=0.8, js=0.0, leak=0.2),
    dict(e=0.0, jref=0.0, power=1.0, tau=0.0, js=0.4, leak=0.0),
    dict(e=4.0, jref=0.0, power=1.0, tau=0.0, js=0.2, leak=0.5),
    dict(e=0.0, jref=0.5, power=1.0, tau=0.8, js=0.4, leak=0.0),
])
def test_options_converge_at_second_order_to_the_continuous_law(opts):
    """The kernel's uhat and h converge at O(dt^2) to the continuous law with the option on."""
    t_end = 2.0
    ref = continuous(t_end, **opts)
    errs = []
    for dt in (2e-3, 1e-3, 5e-4):
        p = EscVsParams(C=[1.0], A=[0.1], k=K, omega=OMEGA, e=opts["e"], leak=opts["leak"], gain_ref=opts["jref"],
                        gain_power=opts["power"], gain_tau_s=opts["tau"], bounded_ref=opts["js"])
        law = EscVsLaw(p)
        for t in np.arange(int(round(t_end / dt)) + 1) * dt:
            law.step(float(t), float(j_signal(t)))
        errs.append(np.abs(np.array([law.uhat, law.h]) - ref))
    for a, b in zip(errs, errs[1:]):
        assert np.all((b < a / 3.0) | (b < 1e-9)), errs
    assert np.max(errs[1]) < 1e-3


def test_bounded_constant_j_is_the_closed_form_and_the_dither_is_rephased():
    """J constant, e = 0: psi = J/J_s, uhat(t) = k J_s (cos(omega t - psi) - cos(psi)) and
    u = C uhat + A omega cos(omega t - psi) (no hold compensation)."""
    J, js, c, a = 2.0, 0.7, 1.5, 0.1
    psi = J / js
    law = EscVsLaw(EscVsParams(C=[c], A=[a], k=K, omega=OMEGA, bounded_ref=js))
    rng = np.random.default_rng(4)
    t = 0.0
    for _ in range(400):
        u = law.step(t, J)
        uh = K * js * (math.cos(OMEGA * t - psi) - math.cos(psi))
        assert law.uhat == pytest.approx(uh, abs=1e-12)
        assert u[0] == pytest.approx(c * uh + a * OMEGA * math.cos(OMEGA * t - psi), abs=1e-11)
        t += float(rng.uniform(0.5e-3, 3e-3))


def test_bounded_update_is_bounded_whatever_j():
    """With J of 1e6 the bounded update moves uhat by at most k J_s omega dt per step (the
    paper's law: k J omega dt); it stays finite and small."""
    js, dt = 0.5, 1e-3
    bounded = EscVsLaw(EscVsParams(C=[1.0], A=[0.1], k=K, omega=OMEGA, bounded_ref=js))
    paper = EscVsLaw(EscVsParams(C=[1.0], A=[0.1], k=K, omega=OMEGA))
    rng = np.random.default_rng(5)
    prev = 0.0
    for i in range(2000):
        J = float(rng.uniform(0.0, 1e6))
        bounded.step(i * dt, J)
        paper.step(i * dt, J)
        assert abs(bounded.uhat - prev) <= K * js * OMEGA * dt * (1.0 + 1e-12)
        prev = bounded.uhat
    assert abs(bounded.uhat) <= 2.0 * K * js + 1e-9
    assert abs(paper.uhat) > 1e3
    # one step against the closed form's bound with a fast-moving phase (the sinc case)
    x1 = advance_bounded(0.0, 0.0, OMEGA * js * dt, 0.0, dt, K, OMEGA, 0.0, 0.0, js)
    assert abs(x1) <= K * js * OMEGA * dt


def test_bounded_rate_is_inert_where_psi_is_slow():
    """Where |psi'| = |J'| / J_s stays below rho omega the phase-rate limit never acts: the law
    with it gives the bounded update's outputs (to rounding: psi enters as psi J_s)."""
    js, rho = 0.7, 0.5
    base = dict(C=[1.5, -0.4], A=[0.1, 0.2], k=K, omega=OMEGA, bounded_ref=js, kp=2.0, lpf_stages=2, leak=0.1)
    free, limited = EscVsLaw(EscVsParams(**base)), EscVsLaw(EscVsParams(**base, bounded_rate=rho))
    rng = np.random.default_rng(6)
    t = 0.0
    for _ in range(3000):
        J = 1.0 + 0.5 * math.sin(0.7 * t)           # |psi'| <= 0.35 / 0.7 = 0.5 rad/s << rho omega = 15
        uf, ul = free.step(t, J), limited.step(t, J)
        assert np.allclose(ul, uf, rtol=0.0, atol=1e-9)
        assert limited.raw_state[S_PSI] == pytest.approx(J / js, abs=1e-12)
        t += float(rng.uniform(0.5e-3, 1.5e-3))
    assert free.uhat == pytest.approx(limited.uhat, abs=1e-9) and free.uhat != 0.0


@pytest.mark.parametrize("resume", [False, True])
def test_bounded_rate_keeps_the_dither_advancing_across_a_j_step(resume):
    """J steps from 0.1 to 5 (a J back after a dropout, or a fast far-field transient): without
    the limit psi = J / J_s jumps by 9.8 rad in one step (the dither's phase omega t - psi runs
    backwards, a held push); with rho = 0.5 psi moves at most rho omega dt per step, so the
    phase always advances at (1 - rho) omega .. (1 + rho) omega, and reaches J / J_s after
    9.8 / (rho omega) s. A resume at the step (the guard's, after a timeout) keeps psi."""
    js, rho, dt = 0.5, 0.5, 1e-3
    base = dict(C=[1.0], A=[0.1], k=K, omega=OMEGA, bounded_ref=js)
    free, limited = EscVsLaw(EscVsParams(**base)), EscVsLaw(EscVsParams(**base, bounded_rate=rho))
    prev = None
    catch_up = (5.0 - 0.1) / js / (rho * OMEGA)
    for i in range(2000):
        t = i * dt
        J = 0.1 if t < 0.5 else 5.0
        if resume and i == 500:
            free.resume(t, J)
            limited.resume(t, J)
        free.step(t, J)
        limited.step(t, J)
        psi = limited.raw_state[S_PSI]
        if prev is not None:
            assert abs(psi - prev) <= rho * OMEGA * dt * (1.0 + 1e-9), (t, psi, prev)
        prev = psi
        if t < 0.5:
            assert psi == pytest.approx(0.1 / js)
        elif t > 0.5 + catch_up + 2 * dt:
            assert psi == pytest.approx(5.0 / js)
        elif 0.5 + dt < t < 0.5 + 0.9 * catch_up:
            assert psi < 5.0 / js - 0.5          # still on its way
    # the same J step without the limit: psi (J / J_s in the output's phase) jumped in one step
    assert free.raw_state[S_PSI] == pytest.approx(5.0 / js)
    assert bounded_phase(0.2, 5.0, js, 0.0, OMEGA, dt) == 5.0 / js
    assert bounded_phase(0.2, 5.0, js, rho, OMEGA, dt) == pytest.approx(0.2 + rho * OMEGA * dt)
    assert bounded_phase(9.0, 0.0, js, rho, OMEGA, dt) == pytest.approx(9.0 - rho * OMEGA * dt)


def test_switching_the_mean_on_seeds_it_with_the_latest_j():
    base = dict(C=[1.0], A=[0.1], k=K, omega=OMEGA)
    law = EscVsLaw(EscVsParams(**base))
    for i in range(50):
        law.step(i * 1e-3, 5.0 + i)
    law.set_params(EscVsParams(**base, gain_ref=1.0, gain_tau_s=2.0))
    assert law.raw_state[S_JBAR] == 54.0
    law.step(0.05, 54.0)
    assert law.raw_state[S_JBAR] == pytest.approx(54.0)


@pytest.mark.parametrize("kwargs,name", [
    (dict(gain_ref=-1.0), "gain_ref"), (dict(gain_ref=math.inf), "gain_ref"),
    (dict(gain_power=0.0), "gain_power"), (dict(gain_power=2.5), "gain_power"),
    (dict(gain_tau_s=math.nan), "gain_tau_s"), (dict(gain_tau_s=-1.0), "gain_tau_s"),
    (dict(bounded_ref=-0.1), "bounded_ref"), (dict(bounded_ref=math.nan), "bounded_ref"),
    (dict(bounded_ref=0.1, bounded_rate=-0.1), "bounded_rate"),
    (dict(bounded_ref=0.1, bounded_rate=0.96), "bounded_rate"),
    (dict(bounded_ref=0.1, bounded_rate=math.nan), "bounded_rate"),
    (dict(bounded_rate=0.5), "bounded_rate"),            # limits a phase that is off (bounded_ref = 0)
])
def test_invalid_scaling_options_fail_with_the_parameter_named(kwargs, name):
    with pytest.raises(ConfigError) as ei:
        EscVsParams(C=[1.0], A=[0.1], k=K, omega=OMEGA, **kwargs)
    assert ei.value.parameter == name


def test_schema_carries_the_options_with_ranges_and_run_time_rules():
    specs = {s.name: s for s in CONTROLLER_SCHEMA.specs}
    for name in ("gain_ref", "gain_power", "gain_tau_s"):
        assert specs[name].dynamic and specs[name].min is not None and specs[name].max is not None
    assert not specs["bounded_ref"].dynamic      # it re-phases the dither: fixed after start-up
    assert specs["bounded_rate"].dynamic and (specs["bounded_rate"].min, specs["bounded_rate"].max) == (0.0, 0.95)
    vals = {"C": [1.0], "A": [0.1], "k": 1.0, "omega": 30.0, "axes": ["torque.x"]}
    assert not ControllerConfig.from_values(vals).law.robust
    law = ControllerConfig.from_values({**vals, "gain_ref": 0.2, "gain_power": 0.5, "gain_tau_s": 3.0,
                                        "bounded_ref": 0.4}).law
    assert (law.gain_ref, law.gain_power, law.gain_tau_s, law.bounded_ref) == (0.2, 0.5, 3.0, 0.4)
    with pytest.raises(ConfigError, match="gain_power"):
        ControllerConfig.from_values({**vals, "gain_power": 0.0})


def test_tuner_space_searches_the_options():
    """A --space entry names them; the default space searches each (with an 'off' choice) over
    six decades, or around the config's value when the config switches it on (the references are
    in units of J, which only the config knows)."""
    base = {"C": [1.0], "A": [0.1], "k": 1.0, "omega": 30.0, "axes": ["torque.x"]}
    off = {dim.name: dim for dim in default_space(base).dims}
    assert off["gain_ref"].off == 0.0 and off["bounded_ref"].off == 0.0 and off["gain_tau_s"].off == 0.0
    assert (off["gain_ref"].low, off["gain_ref"].high) == (1e-3, 1e3)
    d = make_dimension("gain_ref", {"low": 0.01, "high": 10.0, "log": True, "off": 0.0}, base, where="t")
    assert d.kind == "float" and d.off == 0.0
    on = {**base, "gain_ref": 0.2, "gain_tau_s": 3.0, "bounded_ref": 0.5}
    sp = {dim.name: dim for dim in default_space(on).dims}
    assert sp["bounded_rate"].off == 0.0 and 0.0 < sp["bounded_rate"].low < sp["bounded_rate"].high < 0.95
    assert sp["gain_ref"].low < 0.2 < sp["gain_ref"].high and sp["gain_ref"].off == 0.0
    assert sp["gain_tau_s"].low < 3.0 < sp["gain_tau_s"].high
    assert sp["bounded_ref"].low < 0.5 < sp["bounded_ref"].high and sp["bounded_ref"].off == 0.0
    assert "gain_power" in sp
    paper = {dim.name: dim for dim in default_space(on, paper_law=True).dims}
    assert paper["gain_ref"].choices == (0.0,) and paper["bounded_ref"].choices == (0.0,)


def test_averaged_schedule_factor_and_linearisation():
    """The averaged factor is g (mean, or J with the filter) or d(J g)/dJ (J itself, no filter);
    at the quadcopter's optimum (J* = 0) the schedule leaves the linearisation's eigenvalues as
    they are, and the mean adds its own, -1/tau."""
    y = 3.0
    assert schedule_factor(y, 1.0, 1.0, False) == pytest.approx(1.0 / (1.0 + y))
    assert schedule_factor(y, 1.0, 1.0, True) == pytest.approx(1.0 / (1.0 + y) ** 2)
    h = 1e-6
    jg = lambda x: x * (1.0 + x / 0.5) ** -0.5  # noqa: E731
    assert schedule_factor(y, 0.5, 0.5, True) == pytest.approx((jg(y + h) - jg(y - h)) / (2 * h), rel=1e-6)
    exp = Experiment.from_files(QUAD, controller={"kp": 10.0, "lpf_stages": 1, "lpf_cutoff": 2.0})
    ev0 = np.sort_complex(linearise_at_optimum(exp).eigenvalues)
    for ov in ({"gain_ref": 0.1}, {"gain_ref": 0.1, "gain_tau_s": 4.0}):
        lin = linearise_at_optimum(exp.with_overrides(controller=ov))
        ev = np.sort_complex(lin.eigenvalues)
        if "gain_tau_s" in ov:
            assert lin.coordinates[-1] == "Jbar"
            i = int(np.argmin(np.abs(ev + 0.25)))
            assert abs(ev[i] + 0.25) < 1e-6
            ev = np.delete(ev, i)
        assert np.allclose(ev, ev0, atol=1e-6)


def test_averaged_system_carries_the_schedule_and_the_bounded_update():
    """The averaged system with the schedule follows the gradient scaled by g (uhat grows more
    slowly from the same far start); the bounded update's averaged dither is A + k J_s C / omega
    (its ripple, in phase with the dither), and where that extra term dominates (the paper's
    quadcopter: k J_s |C| / (omega |A|) ~ 1e3) the full run follows its averaged system away
    from the optimum, as the averaged system says, while the paper's law converges."""
    exp = Experiment.from_files(QUAD, duration_s=3.0)
    t = np.linspace(0.0, 3.0, 31)
    paper = simulate_averaged(exp, t)
    sched = simulate_averaged(exp.with_overrides(controller={"gain_ref": 0.05, "gain_tau_s": 0.5}), t)
    assert np.all(np.isfinite(sched["J"]))
    assert abs(sched["uhat"][5]) < abs(paper["uhat"][5])
    js = 0.5
    bexp = exp.with_overrides(controller={"bounded_ref": js})
    c0, a0 = channel_effective_gains(exp)
    cb, ab = averaged_gains(bexp)
    lp = exp.controller.law
    assert np.array_equal(cb, c0)
    assert np.allclose(ab, a0 + lp.k * js / lp.omega * c0, rtol=1e-15, atol=0.0)
    assert np.array_equal(averaged_gains(exp)[1], a0)
    avg = simulate_averaged(bexp, t)
    full = simulate(bexp)
    jf = np.interp(t, full.t, full.J)
    assert np.nanmax(avg["J"]) > 10.0 * avg["J"][0] and np.max(jf) > 10.0 * jf[0]
    assert simulate(exp).J[-1] < 0.5 * jf[0]
