# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The delay predictor option of the ESC-VS law (``delay_comp_s``, ``delay_comp_hessian``):
off it leaves the law bit for bit; its carrier is the demodulation phase -omega D_hat; its
window integral and its term match the continuous law; a known-delay quadcopter run with it
converges; validation names the parameter. ROS-free."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from escvs_ros.core.law import MAX_DELAY_COMP_S, O_DCOMP, O_DHESS, S_W, EscVsLaw, EscVsParams, advance_predictor
from escvs_ros.errors import ConfigError
from escvs_ros.schemas.controller import ControllerConfig

K, OMEGA = 2.0, 30.0
CONFIG = Path(__file__).resolve().parent.parent / "config"
#: the kp = 10 s robust set these tests were written on (was config/quad_robust.yaml; issue 17 moved it)
QUAD_KP10 = Path(__file__).resolve().parent.parent / "docs" / "tuning" / "quad_robust_kp10.yaml"
ROBUST = dict(kp=3.0, lpf_stages=3, lpf_cutoff=2.0, leak=0.2, demod_phase=0.3)


def j_signal(t):
    """A smooth, slowly varying J(t) with some content near the dither frequency."""
    return 1.0 + 0.5 * np.sin(0.7 * t) + 0.05 * np.cos(OMEGA * t + 0.3)


def _outputs(params: EscVsParams, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    law = EscVsLaw(params)
    u = np.array([law.step(float(t), float(j_signal(t))) for t in times])
    return u, np.array(law.raw_state)


@pytest.mark.parametrize("robust", [False, True])
def test_predictor_off_leaves_the_law_bit_for_bit(robust):
    """delay_comp_s = 0 switches the predictor off whatever delay_comp_hessian says: the options
    vector, every output and the whole state equal the law without the predictor's fields."""
    rng = np.random.default_rng(7)
    times = np.concatenate([[0.0], np.cumsum(rng.uniform(0.5e-3, 1.5e-3, 3000))])
    base = dict(C=[20.5, 31.6, 14.2], A=[6.7e-4, 1e-3, 6.5e-4], k=3.95, omega=25.0, e=4.0,
                scale=[0.0075, 0.0075, 0.013], hold_s=1e-3, **(ROBUST if robust else {}))
    ref = EscVsParams(**base)
    off = EscVsParams(**base, delay_comp_s=0.0, delay_comp_hessian=-5.0)
    assert np.array_equal(ref.options, off.options) and off.robust == robust
    u0, s0 = _outputs(ref, times)
    u1, s1 = _outputs(off, times)
    assert np.array_equal(u0, u1) and np.array_equal(s0, s1)


def test_predictor_carrier_is_the_demodulation_phase_minus_omega_dhat():
    """With H_hat = 0 the predictor only delays the carrier: bit for bit the law with
    demod_phase = -omega D_hat (omega D_hat < pi)."""
    times = np.arange(2001) * 1e-3
    kw = dict(C=[1.5], A=[0.2], k=K, omega=OMEGA, e=4.0, kp=2.0, hold_s=1e-3)
    d_hat = 0.05
    u_pred, _ = _outputs(EscVsParams(**kw, delay_comp_s=d_hat), times)
    u_phase, _ = _outputs(EscVsParams(**kw, demod_phase=-OMEGA * d_hat), times)
    assert np.array_equal(u_pred, u_phase)


def test_window_integral_approximates_the_moving_integral():
    """The window integral w' = (2/D)(D ue - w) tracks int_{t-D}^{t} ue for a slow ue (first-order Pade: error
    O((s D)^2) relative), and is exact at steady state for a constant ue."""
    d_hat, dt = 0.1, 1e-3
    w = 0.0
    for _ in range(20000):
        w = advance_predictor(w, 2.5, 2.5, d_hat, dt)
    assert w == pytest.approx(2.5 * d_hat, rel=1e-12)
    s = 0.5
    w, t = 0.0, 0.0
    for _ in range(40000):
        w = advance_predictor(w, math.sin(s * t), math.sin(s * (t + dt)), d_hat, dt)
        t += dt
    exact = (math.cos(s * (t - d_hat)) - math.cos(s * t)) / s
    assert abs(w - exact) < 1e-3 * d_hat


def test_predictor_matches_the_continuous_law():
    """uhat, h, z_1..z_n and w converge at O(dt^2) to the continuous law with the predictor
    (DOP853; the predictor's term is held at its midpoint value over each step)."""
    e, kp, n, wl, leak, d_hat, h_hat = 4.0, 2.0, 2, 3.0, 0.3, 0.08, -4.0
    phase = 0.2 - OMEGA * d_hat

    def rhs(t, y):
        uhat, hh, z, w = y[0], y[1], y[2:2 + n], y[2 + n]
        g = K * (j_signal(t) - e * hh) * OMEGA * math.cos(OMEGA * t + phase) + h_hat * w
        out = [g - leak * uhat, -e * hh + j_signal(t)]
        prev = g
        for zi in z:
            out.append(wl * (prev - zi))
            prev = zi
        out.append(2.0 / d_hat * (d_hat * (uhat + kp * z[-1]) - w))
        return out

    t_end = 2.0
    ref = solve_ivp(rhs, (0.0, t_end), np.zeros(3 + n), method="DOP853", rtol=1e-12, atol=1e-13).y[:, -1]
    errs = []
    for dt in (2e-3, 1e-3, 5e-4):
        law = EscVsLaw(EscVsParams(C=[1.0], A=[0.1], k=K, omega=OMEGA, e=e, kp=kp, lpf_stages=n, lpf_cutoff=wl,
                                   leak=leak, demod_phase=0.2, delay_comp_s=d_hat, delay_comp_hessian=h_hat))
        for t in np.arange(int(round(t_end / dt)) + 1) * dt:
            law.step(float(t), float(j_signal(t)))
        st = np.array(law.raw_state)
        got = np.concatenate([[law.uhat, law.h], st[11:11 + n], [st[S_W]]])
        errs.append(np.abs(got - ref))
    for a, b in zip(errs, errs[1:]):
        assert np.all((b < a / 3.0) | (b < 1e-9)), errs
    assert np.max(errs[1]) < 3e-4


def test_predictor_term_changes_the_estimate():
    """H_hat != 0 acts (the estimate differs from the carrier-only law) and its sign matters."""
    times = np.arange(3001) * 1e-3
    kw = dict(C=[1.0], A=[0.1], k=K, omega=OMEGA, e=4.0, delay_comp_s=0.05)
    laws = {}
    for h in (0.0, -3.0, 3.0):
        law = EscVsLaw(EscVsParams(**kw, delay_comp_hessian=h))
        for t in times:
            law.step(float(t), float(j_signal(t)))
        laws[h] = law.uhat
    assert laws[-3.0] != laws[0.0] and laws[3.0] != laws[0.0]
    assert (laws[-3.0] - laws[0.0]) * (laws[3.0] - laws[0.0]) < 0


def test_switching_the_predictor_on_seeds_the_window_and_rescales_it():
    kw = dict(C=[1.0], A=[0.1], k=K, omega=OMEGA, kp=2.0)
    law = EscVsLaw(EscVsParams(**kw))
    for i in range(300):
        law.step(i * 1e-3, float(j_signal(i * 1e-3)))
    assert law.raw_state[S_W] == 0.0
    law.set_params(EscVsParams(**kw, delay_comp_s=0.1, delay_comp_hessian=-1.0))
    assert law.raw_state[S_W] == pytest.approx(0.1 * (law.uhat + 2.0 * law.z), rel=1e-14)
    w = float(law.raw_state[S_W])
    law.set_params(EscVsParams(**kw, delay_comp_s=0.05, delay_comp_hessian=-1.0))
    assert law.raw_state[S_W] == pytest.approx(0.5 * w, rel=1e-14)


@pytest.mark.parametrize("kwargs,name", [
    (dict(delay_comp_s=-0.01), "delay_comp_s"), (dict(delay_comp_s=math.nan), "delay_comp_s"),
    (dict(delay_comp_s=MAX_DELAY_COMP_S * 2), "delay_comp_s"), (dict(delay_comp_s=math.inf), "delay_comp_s"),
    (dict(delay_comp_s=0.1, delay_comp_hessian=math.nan), "delay_comp_hessian"),
    (dict(delay_comp_hessian=math.inf), "delay_comp_hessian"),
])
def test_invalid_predictor_values_fail_with_named_parameter(kwargs, name):
    with pytest.raises(ConfigError) as ei:
        EscVsParams(C=[1.0], A=[0.1], k=1.0, omega=10.0, **kwargs)
    assert ei.value.parameter == name and name in str(ei.value)


def test_schema_carries_the_predictor():
    base = {"C": [1.0, 2.0], "A": [0.1, 0.2], "k": 1.0, "omega": 10.0, "axes": ["torque.z", "force.x"]}
    lp = ControllerConfig.from_values(base).law
    assert (lp.delay_comp_s, lp.delay_comp_hessian, lp.robust) == (0.0, 0.0, False)
    lp = ControllerConfig.from_values({**base, "delay_comp_s": 0.1, "delay_comp_hessian": -0.02}).law
    assert lp.robust and (lp.options[O_DCOMP], lp.options[O_DHESS]) == (0.1, -0.02)
    for bad in ({"delay_comp_s": -1.0}, {"delay_comp_s": 11.0}, {"delay_comp_s": 1}):
        with pytest.raises(ConfigError) as ei:
            ControllerConfig.from_values({**base, **bad})
        assert ei.value.parameter == "delay_comp_s"


def test_known_delay_quadcopter_run_with_the_predictor_converges():
    """Quadcopter robust kp = 10 s set, measurement delay 0.05 s, dither-period rule omega = 2 pi / D
    and the predictor with the model's H_hat: J_tail <= 1 % J0 at 60 s (escvs-sim kernels)."""
    from escvs_ros.offline.averaging import predictor_hessian
    from escvs_ros.offline.sim import Experiment, simulate

    exp = Experiment.from_files([QUAD_KP10], duration_s=60.0, delay_s=0.05)
    h_hat = predictor_hessian(exp)
    # Closed form: at the optimum the averaged gradient is G = -(k/2) sum_i A_i dJ/dq_i with
    # J = |q|^2 (hess J = 2 I) and the 3-2-1 kinematics a permutation (dq_i/dt = W_i up to the
    # order), so a_g = dG/dq = -k A. Quasi-statically the rates settle at W_i = C_i ue / d_i
    # (W_i' = -d_i W_i + C_i ue, d_i = k_r,i / I_i; input_scale = I makes u the acceleration), so
    # H_hat = a_g (-F)^-1 C = -k sum_i A_i C_i I_i / k_r,i  (= -0.01660 for Table 2).
    lp, v = exp.controller.law, exp.plant_values
    closed = -lp.k * sum(a * c * i / kr for a, c, i, kr in zip(lp.A, lp.C, v["inertia"], v["k_r"]))
    assert h_hat == pytest.approx(closed, rel=1e-9)
    exp = exp.with_overrides(controller={"omega": 2 * math.pi / 0.05, "delay_comp_s": 0.05,
                                         "delay_comp_hessian": h_hat})
    res = simulate(exp, record_every=10)
    m = res.metrics()
    assert res.completed and m["J_tail_mean"] <= 0.01 * m["J0"], m


def test_averaged_system_carries_the_predictor():
    """Linearised averaged system (no measurement delay in it): with H_hat = 0 and omega D_hat = 2 pi
    the predictor only adds the window integral's own pole -2/D_hat; with H_hat != 0 it couples."""
    from escvs_ros.offline.averaging import linearise_at_optimum, simulate_averaged
    from escvs_ros.offline.sim import Experiment

    quad = QUAD_KP10
    d_hat = 0.05
    omega = 2 * math.pi / d_hat
    ref = linearise_at_optimum(Experiment.from_files([quad], controller={"omega": omega}))
    lin = linearise_at_optimum(Experiment.from_files([quad], controller={"omega": omega, "delay_comp_s": d_hat}))
    assert lin.coordinates == ref.coordinates + ["w"]
    got = np.sort_complex(lin.eigenvalues)
    expect = np.sort_complex(np.concatenate([ref.eigenvalues, [-2.0 / d_hat]]))
    np.testing.assert_allclose(got, expect, atol=1e-6)
    coupled = linearise_at_optimum(Experiment.from_files(
        [quad], controller={"omega": omega, "delay_comp_s": d_hat, "delay_comp_hessian": -0.0166}))
    assert not np.allclose(np.sort_complex(coupled.eigenvalues), expect, atol=1e-6)
    cols = simulate_averaged(Experiment.from_files(
        [quad], duration_s=5.0, controller={"omega": omega, "delay_comp_s": d_hat, "delay_comp_hessian": -0.0166}))
    assert np.all(np.isfinite(cols["J"])) and cols["J"][-1] < cols["J"][0]
