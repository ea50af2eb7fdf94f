# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The robust options of the ESC-VS law (proportional path, leak, demodulation phase, bias):
off they leave the paper's law bit for bit; on, the kernel matches the continuous law to
O(dt^2); validation names the parameter. ROS-free."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad, solve_ivp

from escvs_ros.core.law import MAX_LPF_STAGES, EscVsLaw, EscVsParams, advance_law, advance_leaky, law_step
from escvs_ros.errors import ConfigError
from escvs_ros.schemas.controller import ControllerConfig

K, OMEGA = 2.0, 30.0


def j_signal(t):
    """A smooth, slowly varying J(t) with some content near the dither frequency."""
    return 1.0 + 0.5 * np.sin(0.7 * t) + 0.05 * np.cos(OMEGA * t + 0.3)


def continuous_reference(t_end: float, *, e: float, leak: float, phase: float, n: int,
                         wl: float) -> np.ndarray:
    """[uhat, h, z_1..z_n] of the continuous law at t_end (DOP853, tight tolerances)."""

    def rhs(t, y):
        uhat, h = y[0], y[1]
        z = y[2:]
        g = K * (j_signal(t) - e * h) * OMEGA * math.cos(OMEGA * t + phase)
        out = [g - leak * uhat, (-e * h + j_signal(t)) if e > 0 else 0.0]
        prev = g
        for zi in z:
            out.append(wl * (prev - zi))
            prev = zi
        return out

    sol = solve_ivp(rhs, (0.0, t_end), np.zeros(2 + n), method="DOP853", rtol=1e-12, atol=1e-13)
    return sol.y[:, -1]


def run(params: EscVsParams, times: np.ndarray) -> EscVsLaw:
    law = EscVsLaw(params)
    for t in times:
        law.step(float(t), float(j_signal(t)))
    return law


def test_options_off_is_the_paper_kernel_bit_for_bit():
    """Options at their (off) defaults, or with only inert values set (stages, cutoff), give the
    same outputs as the paper's kernel ``law_step``, bit for bit, with jittery steps."""
    rng = np.random.default_rng(3)
    times = np.concatenate([[0.0], np.cumsum(rng.uniform(0.5e-3, 1.5e-3, 3000))])
    base = dict(C=[20.5, 31.6, 14.2], A=[6.7e-4, 1e-3, 6.5e-4], k=3.95, omega=25.0, e=4.0,
                scale=[0.0075, 0.0075, 0.013], hold_s=1e-3)
    p = EscVsParams(**base, lpf_stages=4, lpf_cutoff=7.0, bias=[0.0, 0.0, 0.0])
    assert not p.robust and not np.any(p.options)
    law = EscVsLaw(p)
    state = np.zeros_like(law.raw_state)
    u = np.zeros(3)
    cmd = np.zeros(3)
    for t in times:
        J = float(j_signal(t))
        law.step(float(t), J)
        law_step(state, float(t), J, p.k, p.omega, p.e, p.uhat_limit, p.C, p.A, p.scale, p.command_limit,
                 p.hold_s, u, cmd)
        assert np.array_equal(law.u, u) and np.array_equal(law.command, cmd)
    assert np.array_equal(law.raw_state, state)


@pytest.mark.parametrize("e", [0.0, 4.0])
@pytest.mark.parametrize("leak,phase", [(0.0, 0.7), (1.5, 0.0), (0.8, -2.5)])
def test_advance_leaky_matches_quadrature(e, leak, phase):
    """One step of the leaky, phase-shifted integral against numerical quadrature."""
    x0, h0, j0, j1, t0, dt, w = 0.3, 0.2, 1.1, 1.4, 0.37, 0.02, OMEGA

    def G(tau):
        s = (j1 - j0) / dt
        if e == 0.0:
            return j0 + s * tau
        return (j0 - e * h0) * math.exp(-e * tau) + s * (1.0 - math.exp(-e * tau)) / e

    val, _ = quad(lambda tau: math.exp(-leak * (dt - tau)) * G(tau) * math.cos(w * (t0 + tau) + phase),
                  0.0, dt, epsabs=1e-15, epsrel=1e-13)
    expect = math.exp(-leak * dt) * x0 + K * w * val
    got = advance_leaky(x0, h0, j0, j1, t0, dt, K, w, e, phase, leak)
    assert got == pytest.approx(expect, rel=1e-11, abs=1e-13)
    if leak == 0.0 and phase == 0.0:
        assert got == pytest.approx(advance_law(x0, h0, j0, j1, t0, dt, K, w, e)[0], abs=1e-13)


@pytest.mark.parametrize("opts", [
    dict(e=0.0, leak=0.5, phase=0.0, n=1, wl=1.0, kp=0.0),
    dict(e=4.0, leak=0.0, phase=1.2, n=1, wl=1.0, kp=0.0),
    dict(e=4.0, leak=0.3, phase=-0.4, n=3, wl=2.0, kp=2.0),
    dict(e=0.0, leak=0.0, phase=0.0, n=2, wl=5.0, kp=1.0),
])
def test_options_second_order_against_continuous_law(opts):
    """Uhat and every low-pass stage converge at O(dt^2) to the continuous law (first-order hold of J)."""
    t_end = 2.0
    n = opts["n"] if opts["kp"] > 0 else 0
    ref = continuous_reference(t_end, e=opts["e"], leak=opts["leak"], phase=opts["phase"], n=n, wl=opts["wl"])
    errs = []
    for dt in (2e-3, 1e-3, 5e-4):
        steps = int(round(t_end / dt))
        p = EscVsParams(C=[1.0], A=[0.1], k=K, omega=OMEGA, e=opts["e"], leak=opts["leak"],
                        demod_phase=opts["phase"], kp=opts["kp"], lpf_stages=opts["n"], lpf_cutoff=opts["wl"])
        law = run(p, np.arange(steps + 1) * dt)
        st = np.array(law.raw_state)
        got = np.concatenate([[law.uhat, law.h], st[11:11 + n]])
        errs.append(np.abs(got - ref))
    for a, b in zip(errs, errs[1:]):
        assert np.all((b < a / 3.0) | (b < 1e-9)), errs
    assert np.max(errs[1]) < 3e-4


def test_demodulation_phase_pi_reverses_the_estimate():
    """cos(x + pi) = -cos(x): with no filter the estimate is exactly the paper's with its sign reversed."""
    times = np.arange(1001) * 1e-3
    a = run(EscVsParams(C=[1.0], A=[0.1], k=K, omega=OMEGA), times)
    b = run(EscVsParams(C=[1.0], A=[0.1], k=K, omega=OMEGA, demod_phase=math.pi), times)
    assert b.uhat == pytest.approx(-a.uhat, rel=1e-9, abs=1e-12)


def test_leak_forgets_a_constant_input_estimate():
    """With uhat0 != 0 and J = 0 the leak decays uhat exactly as exp(-leak t)."""
    law = EscVsLaw(EscVsParams(C=[1.0], A=[0.0], k=K, omega=OMEGA, leak=0.5, uhat0=2.0))
    for i in range(3001):
        law.step(i * 1e-3, 0.0)
    assert law.uhat == pytest.approx(2.0 * math.exp(-0.5 * 3.0), rel=1e-10)


def test_bias_adds_a_constant_generalized_input():
    p0 = EscVsParams(C=[2.0, -1.0], A=[0.1, 0.3], k=1.0, omega=10.0, scale=[0.5, 4.0])
    p1 = EscVsParams(C=[2.0, -1.0], A=[0.1, 0.3], k=1.0, omega=10.0, scale=[0.5, 4.0], bias=[0.3, -0.7])
    a, b = EscVsLaw(p0), EscVsLaw(p1)
    for t in (0.0, 0.05, 0.1):
        ua, ub = a.step(t, 1.0 + t), b.step(t, 1.0 + t)
    assert a.uhat == b.uhat
    np.testing.assert_allclose(ub - ua, [0.3, -0.7], atol=1e-14)
    np.testing.assert_allclose(b.command, p1.scale * ub, atol=1e-14)


def test_proportional_path_output_and_hold_average():
    """U = C (uhat + kp z_n) + dither + bias; with hold compensation uhat and z_n are taken at the
    hold-interval midpoint (J held), compared with the law stepped there."""
    T = 1e-3
    kw = dict(C=[1.5], A=[0.2], k=K, omega=OMEGA, e=4.0, kp=3.0, lpf_stages=3, lpf_cutoff=2.0, bias=[0.1])
    held = EscVsLaw(EscVsParams(**kw, hold_s=T))
    point = EscVsLaw(EscVsParams(**kw))
    times = np.arange(500) * T
    for t in times:
        u_h = held.step(float(t), float(j_signal(t)))
        point.step(float(t), float(j_signal(t)))
    t_last = float(times[-1])
    u_point = point.u[0] - 0.2 * OMEGA * math.cos(OMEGA * t_last)
    assert u_point == pytest.approx(1.5 * (point.uhat + 3.0 * point.z) + 0.1, abs=1e-13)
    # the midpoint: step a copy of the point law half a hold further with J held
    mid = EscVsLaw(EscVsParams(**kw))
    for t in times:
        mid.step(float(t), float(j_signal(t)))
    mid.step(t_last + T / 2, float(j_signal(t_last)))
    dither_avg = 0.2 * (math.sin(OMEGA * (t_last + T)) - math.sin(OMEGA * t_last)) / T
    assert u_h[0] == pytest.approx(1.5 * (mid.uhat + 3.0 * mid.z) + dither_avg + 0.1, abs=1e-12)
    assert held.z == point.z


def test_switching_kp_on_restarts_the_filter():
    law = EscVsLaw(EscVsParams(C=[1.0], A=[0.1], k=K, omega=OMEGA, kp=2.0))
    for i in range(200):
        law.step(i * 1e-3, float(j_signal(i * 1e-3)))
    assert law.z != 0.0
    law.set_params(EscVsParams(C=[1.0], A=[0.1], k=K, omega=OMEGA, kp=0.0))
    assert law.z == 0.0
    law.set_params(EscVsParams(C=[1.0], A=[0.1], k=K, omega=OMEGA, kp=2.0))
    assert law.z == 0.0


@pytest.mark.parametrize("kwargs,name", [
    (dict(kp=-1.0), "kp"), (dict(kp=math.inf), "kp"), (dict(lpf_stages=0), "lpf_stages"),
    (dict(lpf_stages=MAX_LPF_STAGES + 1), "lpf_stages"), (dict(lpf_stages=1.5), "lpf_stages"),
    (dict(lpf_cutoff=0.0), "lpf_cutoff"), (dict(leak=-0.1), "leak"), (dict(leak=math.nan), "leak"),
    (dict(demod_phase=4.0), "demod_phase"), (dict(bias=[1.0, 2.0]), "bias"), (dict(bias=[math.nan]), "bias"),
])
def test_invalid_options_fail_with_named_parameter(kwargs, name):
    with pytest.raises(ConfigError) as ei:
        EscVsParams(C=[1.0], A=[0.1], k=1.0, omega=10.0, **kwargs)
    assert ei.value.parameter == name and name in str(ei.value)


def test_schema_carries_the_options_with_ranges():
    base = {"C": [1.0, 2.0], "A": [0.1, 0.2], "k": 1.0, "omega": 10.0, "axes": ["torque.z", "force.x"]}
    cfg = ControllerConfig.from_values(base)
    assert not cfg.law.robust
    cfg = ControllerConfig.from_values({**base, "kp": 10.0, "lpf_stages": 2, "lpf_cutoff": 0.5, "leak": 0.01,
                                        "demod_phase": 3.0, "bias": [0.3, 0.0]})
    lp = cfg.law
    assert (lp.kp, lp.lpf_stages, lp.lpf_cutoff, lp.leak, lp.demod_phase) == (10.0, 2, 0.5, 0.01, 3.0)
    assert lp.bias.tolist() == [0.3, 0.0] and lp.robust
    for bad, name in (({"lpf_stages": 5}, "lpf_stages"), ({"demod_phase": -3.5}, "demod_phase"),
                      ({"bias": [1.0]}, "bias"), ({"kp": 3}, "kp")):
        with pytest.raises(ConfigError) as ei:
            ControllerConfig.from_values({**base, **bad})
        assert ei.value.parameter == name
