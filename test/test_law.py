# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The ESC-VS law: exact dither integration, O(dt^2) against the continuous law, validation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from escvs_ros.core.law import (
    FLAG_NONFINITE_J,
    FLAG_NOT_STARTED,
    FLAG_SATURATED,
    FLAG_TIME_BACKWARDS,
    FLAG_UHAT_CLAMPED,
    EscVsLaw,
    EscVsParams,
    advance_law,
)
from escvs_ros.errors import ConfigError

K, OMEGA = 2.0, 30.0


def j_signal(t):
    """A smooth, slowly varying J(t) with some content near the dither frequency."""
    return 1.0 + 0.5 * np.sin(0.7 * t) + 0.05 * np.cos(OMEGA * t + 0.3)


def continuous_reference(e: float, t_end: float) -> tuple[float, float]:
    def rhs(t, y):
        uhat, h = y
        J = j_signal(t)
        return [K * (J - e * h) * OMEGA * math.cos(OMEGA * t), -e * h + J if e > 0 else 0.0]

    sol = solve_ivp(rhs, (0.0, t_end), [0.0, 0.0], method="DOP853", rtol=1e-12, atol=1e-13)
    return float(sol.y[0, -1]), float(sol.y[1, -1])


def run_law(e: float, times: np.ndarray) -> EscVsLaw:
    law = EscVsLaw(EscVsParams(C=[1.0], A=[0.1], k=K, omega=OMEGA, e=e))
    for t in times:
        law.step(float(t), float(j_signal(t)))
    return law


@pytest.mark.parametrize("e", [0.0, 4.0, 15.0])
def test_second_order_against_continuous_law(e):
    t_end = 2.0
    ref_uhat, ref_h = continuous_reference(e, t_end)
    errs = []
    for dt in (2e-3, 1e-3, 5e-4):
        n = int(round(t_end / dt))
        law = run_law(e, np.arange(n + 1) * dt)
        errs.append(abs(law.uhat - ref_uhat))
        if e > 0:
            assert abs(law.h - ref_h) < 1e-5
    # first-order hold of J: error shrinks ~4x when dt halves
    assert errs[1] < errs[0] / 3.0
    assert errs[2] < errs[1] / 3.0
    # relative to the size of uhat (~ k * max J ~ 3): 1e-4 at 1 kHz
    assert errs[1] < 1e-4 * K * 1.55


def test_jittery_and_missed_ticks_match_regular_ticks():
    """The law integrates with the measured step: 0.5-1.5 ms jitter with missed ticks (gaps up to
    4.5 ms) is no worse than a regular 2 ms grid."""
    rng = np.random.default_rng(1)
    t_end = 2.0
    ref_uhat, _ = continuous_reference(4.0, t_end)
    dts = rng.uniform(0.5e-3, 1.5e-3, 4000)
    dts[rng.integers(0, 4000, 200)] *= 3.0
    times = np.concatenate([[0.0], np.cumsum(dts)])
    times = times[times < t_end]
    times = np.append(times, t_end)
    err_jitter = abs(run_law(4.0, times).uhat - ref_uhat)
    err_2ms = abs(run_law(4.0, np.arange(1001) * 2e-3).uhat - ref_uhat)
    assert err_jitter < err_2ms
    assert err_jitter < 1e-3


def test_constant_j_exact_closed_form():
    """For constant J and no filter, uhat = k J (sin(omega t) - sin(0)) exactly, for any steps."""
    law = EscVsLaw(EscVsParams(C=[1.0], A=[0.0], k=K, omega=OMEGA))
    for t in [0.0, 0.013, 0.1, 0.1000001, 0.77, 1.5]:
        law.step(t, 2.0)
    assert law.uhat == pytest.approx(K * 2.0 * math.sin(OMEGA * 1.5), abs=1e-12)


def test_filter_kills_constant_bias():
    """With the high-pass filter a constant J stops driving uhat once h has converged."""
    law = EscVsLaw(EscVsParams(C=[1.0], A=[0.0], k=K, omega=OMEGA, e=15.0, h0=5.0 / 15.0))
    for i in range(2001):
        law.step(i * 1e-3, 5.0)
    assert abs(law.uhat) < 1e-10
    assert law.j_filtered == pytest.approx(0.0, abs=1e-12)


def test_output_is_c_uhat_plus_dither_point_value():
    p = EscVsParams(C=[2.0, -1.0], A=[0.1, 0.3], k=1.0, omega=10.0, scale=[0.5, 4.0])
    law = EscVsLaw(p)
    law.step(0.0, 1.0)
    u = law.step(0.05, 1.0)
    expect = p.C * law.uhat + p.A * 10.0 * math.cos(0.5)
    np.testing.assert_allclose(u, expect, rtol=0, atol=1e-14)
    np.testing.assert_allclose(law.command, p.scale * expect, atol=1e-14)


def test_hold_compensated_output_is_interval_average():
    """With hold_s = T the dither part is the exact average of A omega cos over [t, t+T]."""
    T = 1e-3
    p = EscVsParams(C=[0.0], A=[0.2], k=1.0, omega=40.0, hold_s=T)
    law = EscVsLaw(p)
    law.step(0.0, 1.0)
    u = law.step(0.321, 1.0)
    avg = 0.2 * (math.sin(40.0 * (0.321 + T)) - math.sin(40.0 * 0.321)) / T
    assert u[0] == pytest.approx(avg, abs=1e-12)


def test_nonfinite_j_is_held_and_counted():
    law = EscVsLaw(EscVsParams(C=[1.0], A=[0.1], k=1.0, omega=10.0))
    law.step(0.0, math.nan)
    assert law.last_flags & FLAG_NOT_STARTED and not law.started
    assert np.all(law.command == 0.0)
    law.step(0.001, 1.0)
    law.step(0.002, 1.0)
    ref = EscVsLaw(EscVsParams(C=[1.0], A=[0.1], k=1.0, omega=10.0))
    ref.step(0.001, 1.0)
    ref.step(0.002, 1.0)
    for v in (math.nan, math.inf, -math.inf):
        law.step(0.003, v)
        assert law.last_flags & FLAG_NONFINITE_J
        assert np.all(np.isfinite(law.command))
    ref.step(0.003, 1.0)
    assert law.uhat == ref.uhat
    assert law.counters["nonfinite_j"] == 4


def test_time_backwards_is_ignored():
    law = EscVsLaw(EscVsParams(C=[1.0], A=[0.1], k=1.0, omega=10.0))
    law.step(0.0, 1.0)
    law.step(0.01, 2.0)
    u_before = law.uhat
    law.step(0.005, 100.0)
    assert law.last_flags & FLAG_TIME_BACKWARDS
    assert law.uhat == u_before


def test_limits_anti_windup_and_saturation():
    p = EscVsParams(C=[1.0], A=[1.0], k=50.0, omega=10.0, uhat_limit=0.2, command_limit=[0.5])
    law = EscVsLaw(p)
    flags = 0
    for i in range(1000):
        law.step(i * 1e-3, 10.0)
        flags |= law.last_flags
        assert abs(law.uhat) <= 0.2
        assert abs(law.command[0]) <= 0.5
    assert flags & FLAG_UHAT_CLAMPED and flags & FLAG_SATURATED


def test_reset_restores_initial_state_and_phase():
    p = EscVsParams(C=[1.0], A=[0.1], k=1.0, omega=10.0, e=1.0, h0=0.3, uhat0=0.05)
    law = EscVsLaw(p)
    first = [law.step(t, 1.0 + t).copy() for t in (0.0, 0.01, 0.02)]
    law.reset()
    assert law.uhat == 0.05 and law.h == 0.3
    again = [law.step(t + 5.0, 1.0 + t).copy() for t in (0.0, 0.01, 0.02)]
    np.testing.assert_allclose(again, first, atol=1e-12)


@pytest.mark.parametrize("kwargs, name", [
    (dict(C=[1.0], A=[0.1, 0.2], k=1.0, omega=1.0), "A"),
    (dict(C=[1.0], A=[0.1], k=0.0, omega=1.0), "k"),
    (dict(C=[1.0], A=[0.1], k=1.0, omega=-2.0), "omega"),
    (dict(C=[1.0], A=[0.1], k=1.0, omega=1.0, e=-1.0), "e"),
    (dict(C=[math.nan], A=[0.1], k=1.0, omega=1.0), "C"),
    (dict(C=[], A=[], k=1.0, omega=1.0), "C"),
    (dict(C=[1.0], A=[0.1], k=1.0, omega=1.0, uhat_limit=0.1, uhat0=1.0), "uhat0"),
    (dict(C=[1.0], A=[0.1], k=1.0, omega=1.0, command_limit=[0.0]), "command_limit"),
])
def test_invalid_params_fail_with_named_parameter(kwargs, name):
    with pytest.raises(ConfigError) as ei:
        EscVsParams(**kwargs)
    assert ei.value.parameter == name


@pytest.mark.parametrize("e", [0.0, 1e-3, 4.0, 15.0])
def test_advance_law_closed_form_matches_quadrature(e):
    """One step of the closed form equals numerical quadrature of the same integrals."""
    from scipy.integrate import quad

    uhat0, h0, j0, j1, t0, dt, k, w = 0.1, 0.2, 1.0, 1.3, 0.4, 2e-3, 2.0, 30.0
    s = (j1 - j0) / dt

    def h(tau):
        if e == 0.0:
            return h0
        return quad(lambda x: math.exp(-e * (tau - x)) * (j0 + s * x), 0.0, tau)[0] + h0 * math.exp(-e * tau)

    g = lambda tau: (j0 + s * tau) - e * h(tau)
    du = quad(lambda tau: k * g(tau) * w * math.cos(w * (t0 + tau)), 0.0, dt, epsabs=1e-14)[0]
    u1, h1 = advance_law(uhat0, h0, j0, j1, t0, dt, k, w, e)
    # (I_c - I_e) / e cancels as e*dt -> 0: ~1e-16 / (e dt) relative; 3e-12 at e = 1e-3, dt = 2 ms
    assert u1 == pytest.approx(uhat0 + du, abs=1e-12 if e == 0.0 or e > 1.0 else 1e-11)
    assert h1 == pytest.approx(h(dt), abs=1e-12)


def test_tiny_filter_gain_rejected():
    with pytest.raises(ConfigError) as ei:
        EscVsParams(C=[1.0], A=[0.1], k=1.0, omega=1.0, e=1e-6)
    assert ei.value.parameter == "e"
