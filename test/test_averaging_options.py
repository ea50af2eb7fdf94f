# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The averaged system with the robust options: its linearisation at the optimum, held against
the simulation (ROS-free)."""

from __future__ import annotations

import numpy as np
from support.harness import REPO

from escvs_ros.offline.averaging import linearise_at_optimum
from escvs_ros.offline.sim import Experiment, simulate

QUAD = REPO / "config" / "quad.yaml"
QUAD_ROBUST = REPO / "docs" / "tuning" / "quad_robust_kp10.yaml"   # the kp = 10 s set (was config/quad_robust.yaml)


def _top(lin):
    """The nonzero eigenvalue with the largest real part."""
    ev = [c for c in lin.eigenvalues if abs(c) > lin.tol]
    return max(ev, key=lambda c: c.real)


def _quad_loop_top(exp: Experiment) -> complex:
    """The slow root of the quadcopter's averaged loop, in closed form.

    Near the optimum (Euler angles q = 0, rates W = 0) the 3-2-1 kinematics are a permutation
    (psi' = r, theta' = q, phi' = p) and J = |q|^2, so per axis i (input_scale = I: the command
    B u is the generalized acceleration u): ``q_i'' = -d_i q_i' + C_i ue``, d_i = k_r,i / I_i.
    The averaged law is ``uhat' = -(k/2) A . grad J = -k sum_i A_i q_i`` (the velocity dither A_i
    sin(omega t) moves q_i; its product with the demodulating cos averages to 1/2), the
    proportional path feeds ``ue = uhat + kp z_n`` with z_n the n-stage low-pass (1 + s/wl)^-n
    of uhat'. In Laplace terms, with f(s) = (1 + s/wl)^n and g_i = k A_i C_i::

        s^2 f(s) + (f(s) + kp s) sum_i g_i / (s + d_i) = 0

    (the paper's law: kp = 0, f = 1). Multiplied by prod_i (s + d_i) this is a polynomial.
    """
    from numpy.polynomial import polynomial as npp

    lp = exp.controller.law
    v = exp.plant_values
    d = np.array(v["k_r"]) / np.array(v["inertia"])
    g = lp.k * np.asarray(lp.A) * np.asarray(lp.C)
    f = np.array([1.0])
    if lp.kp != 0.0:
        for _ in range(lp.lpf_stages):
            f = npp.polymul(f, [1.0, 1.0 / lp.lpf_cutoff])
    prod = np.array([1.0])
    for di in d:
        prod = npp.polymul(prod, [di, 1.0])
    acc = np.array([0.0])
    for i in range(3):
        others = np.array([1.0])
        for j in range(3):
            if j != i:
                others = npp.polymul(others, [d[j], 1.0])
        acc = npp.polyadd(acc, g[i] * others)
    poly = npp.polyadd(npp.polymul(npp.polymul([0.0, 0.0, 1.0], f), prod),
                       npp.polymul(npp.polyadd(f, lp.kp * np.array([0.0, 1.0])), acc))
    return complex(max(npp.polyroots(poly), key=lambda c: c.real))


def _assert_top_is_the_loop_root(exp: Experiment) -> complex:
    top = _top(linearise_at_optimum(exp))
    want = _quad_loop_top(exp)
    assert abs(top.real - want.real) < 1e-6 and abs(abs(top.imag) - abs(want.imag)) < 1e-6, (top, want)
    return want


def test_paper_law_is_not_asymptotically_stable_and_kp_path_is():
    paper = linearise_at_optimum(Experiment.from_files([QUAD]))
    robust = linearise_at_optimum(Experiment.from_files([QUAD_ROBUST]))
    # paper: the pair of s^2 + sum g_i/(s + d_i) sits on (just right of) the imaginary axis
    # (s^2 (s + d) + g for equal d_i: real part +g/(2 d^2) to first order in g/d^3)
    want = _assert_top_is_the_loop_root(Experiment.from_files([QUAD]))
    assert want.real >= 0.0 and abs(want.imag) > 0.0
    # robust: three filter stages are extra coordinates; every nonzero eigenvalue is stable,
    # the slowest being the closed-form loop root (-0.069 +- 0.232j: time constant 14.5 s)
    assert robust.coordinates[-3:] == ["z1", "z2", "z3"]
    assert robust.jacobian.shape == (paper.jacobian.shape[0] + 3,) * 2
    assert _assert_top_is_the_loop_root(Experiment.from_files([QUAD_ROBUST])).real < 0.0
    # the remaining zero eigenvalues are the directions one scalar uhat cannot reach
    assert robust.n_zero == paper.n_zero == 2


def test_stable_linearisation_converges_in_simulation():
    exp = Experiment.from_files([QUAD_ROBUST], duration_s=60.0)
    assert _top(linearise_at_optimum(exp)).real < 0
    r = simulate(exp, record_every=10)
    m = r.metrics()
    assert m["t_1pct_s"] is not None and m["J_tail_max"] < 1e-2 * m["J0"]


def test_too_much_kp_for_the_filter_lag_is_unstable():
    """Kp is bounded above by the filter's lag: kp = 30 at 0.5 rad/s has an unstable pair."""
    exp = Experiment.from_files([QUAD_ROBUST], controller={"kp": 30.0, "lpf_cutoff": 0.5})
    assert _assert_top_is_the_loop_root(exp).real > 0


def test_bias_enters_the_averaged_field():
    exp = Experiment.from_files([QUAD_ROBUST], controller={"bias": [0.01, 0.0, 0.0]})
    lin = linearise_at_optimum(exp)
    # a constant torque is not an equilibrium at the optimum: the residual is the bias itself
    assert np.isclose(lin.residual, 0.01, rtol=1e-3)


def test_simulated_averaged_system_carries_the_options():
    """The nonlinear averaged system (used by escvs-sim --averaged and the bag analysis) with the
    proportional path decays where the paper's averaged system keeps oscillating."""
    from escvs_ros.offline.averaging import simulate_averaged

    t = np.linspace(0.0, 60.0, 61)
    paper = simulate_averaged(Experiment.from_files([QUAD]), t)
    inert = simulate_averaged(Experiment.from_files([QUAD], controller={"lpf_stages": 2, "lpf_cutoff": 3.0}), t)
    np.testing.assert_array_equal(paper["J"], inert["J"])        # options off: the same system
    robust = simulate_averaged(Experiment.from_files([QUAD_ROBUST]), t)
    j0 = paper["J"][0]
    assert robust["J"][-1] < 1e-2 * j0 and np.max(paper["J"][40:]) > 1e-2 * j0


SAT = REPO / "config" / "satellite.yaml"
#: the single-estimate robust set (kp = 7 s, leak 0.045) these tests are about; it was
#: config/satellite_robust.yaml until that file was certified over the satellite's region (issue 17)
SAT_ROBUST = REPO / "docs" / "tuning" / "satellite_robust_kp7.yaml"
#: the previous satellite_robust options on the paper's config: e = 0, k = 5, kp = 1 s, 3 stages at 0.5
SAT_KP1 = {"e": 0.0, "k": 5.0, "kp": 1.0, "lpf_stages": 3, "lpf_cutoff": 0.5}


def _loop_roots(g, d, kp, wl, n, leak):
    """Roots of s (s + d)(s + leak)(1 + s/wl)^n + g [(1 + s/wl)^n + kp (s + leak)] (module docstring)."""
    from numpy.polynomial import polynomial as npp

    f = np.array([1.0])
    for _ in range(n):
        f = npp.polymul(f, [1.0, 1.0 / wl])
    lhs = npp.polymul(npp.polymul([0.0, 1.0], [d, 1.0]), npp.polymul([leak, 1.0], f))
    return npp.polyroots(npp.polyadd(lhs, g * npp.polyadd(f, kp * np.array([leak, 1.0]))))


def test_satellite_slow_pair_is_the_scalar_loop_with_d_equal_damping_over_inertia():
    """The satellite's slow pair is the one-direction loop with d = D_i/I_i = 0.2 1/s (the same on
    every axis) and g = k (a.c)/4 over the body entries of the effective gains; it is damped
    only if kp > 1/d (filter lag permitting) or with a leak."""
    from escvs_ros.offline.averaging import effective_gains

    cases = [(SAT, SAT_KP1, False), (SAT, dict(SAT_KP1, kp=5.0), False),
             (SAT, dict(SAT_KP1, kp=10.0, lpf_cutoff=1.0), True), (SAT, dict(SAT_KP1, leak=0.05), True),
             (SAT, dict(SAT_KP1, k=10.0), False), (SAT_ROBUST, {}, True)]
    for cfg, ctrl, stable in cases:
        exp = Experiment.from_files([cfg], controller=ctrl)
        lp = exp.controller.law
        ceff, aeff = effective_gains(exp)
        g = lp.k * float(aeff[:3] @ ceff[:3]) / 4.0
        expected = max(_loop_roots(g, 0.2, lp.kp, lp.lpf_cutoff, lp.lpf_stages, lp.leak), key=lambda c: c.real)
        lin = linearise_at_optimum(exp)
        top = _top(lin)
        assert abs(top.real - expected.real) < 1e-4 and abs(abs(top.imag) - abs(expected.imag)) < 1e-4, ctrl
        assert (top.real < 0) == stable, ctrl
        # Q: two attitude directions the scalar gradient along the dither axis does not see; 3 wheels
        assert lin.n_zero == 5
    # the shipped config: clearly damped (time constant < 60 s)
    assert _top(linearise_at_optimum(Experiment.from_files([SAT_ROBUST]))).real < -1.0 / 60.0


def test_satellite_linearisation_at_stored_wheel_speeds():
    """Every wheel speed is an equilibrium (body at rest); the stored momentum adds the gyroscopic
    pair (precession) but moves the slow pair little: it is parallel to the one torque direction."""
    exp = Experiment.from_files([SAT], controller=SAT_KP1)
    rest = linearise_at_optimum(exp)
    qd0 = np.array([0.0, 0.0, 0.0, -106.0, -214.0, -217.0])   # the wheels at 300 s of that run
    spun = linearise_at_optimum(exp, qd0=qd0)
    assert spun.residual < 1e-12
    assert max(abs(c.imag) for c in spun.eigenvalues) > 0.9 > max(abs(c.imag) for c in rest.eigenvalues)
    assert abs(_top(spun).real - _top(rest).real) < 0.25 * abs(_top(rest).real)
    import pytest

    with pytest.raises(ValueError, match="6 generalized velocities"):
        linearise_at_optimum(exp, qd0=np.zeros(3))


def test_satellite_robust_stays_below_one_percent_once_there():
    """Held against simulation: with the pair damped, J stays below 1 % of J0 from its first
    crossing (before 100 s) to 300 s, wheels <= 500 rad/s; the previous options (kp = 1 s, pair
    weakly unstable) cross at 80 s and come back above (1-3 % of J0 up to 300 s)."""
    def run(exp):
        r = simulate(exp, record_every=10)
        assert r.completed, r.error
        j = r.J / r.J[0]
        first = int(np.argmax(j < 1e-2))
        assert j[first] < 1e-2
        return r.t[first], float(np.max(j[first + 1:])), float(np.max(np.abs(r.x[:, 7:10])))

    # one level for both: the 1 % of J0 that t_1pct_s is defined by. The damped pair stays below it
    # after its first crossing; the weakly unstable one (real part +0.0056 1/s, the scalar loop of
    # the test above) comes back above it -- the claim itself, not a number fitted to one run
    # (that run peaks at 3.2 % of J0 at 156 s)
    t1, after, wheels = run(Experiment.from_files([SAT_ROBUST], duration_s=300.0))
    assert t1 < 100.0 and after < 1e-2 and wheels <= 500.0
    t1_old, after_old, _ = run(Experiment.from_files([SAT], controller=SAT_KP1, duration_s=300.0))
    assert t1_old < 100.0 and after_old > 1e-2
