# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The averaged system with the robust options: its linearisation at the optimum, held against
the simulation (ROS-free)."""

from __future__ import annotations

import numpy as np
from conftest import REPO

from escvs_ros.offline.averaging import linearise_at_optimum
from escvs_ros.offline.sim import Experiment, simulate

QUAD = REPO / "config" / "quad.yaml"
QUAD_ROBUST = REPO / "config" / "quad_robust.yaml"


def _top(lin):
    """The nonzero eigenvalue with the largest real part."""
    ev = [c for c in lin.eigenvalues if abs(c) > lin.tol]
    return max(ev, key=lambda c: c.real)


def test_paper_law_is_not_asymptotically_stable_and_kp_path_is():
    paper = linearise_at_optimum(Experiment.from_files([QUAD]))
    robust = linearise_at_optimum(Experiment.from_files([QUAD_ROBUST]))
    # paper: the pair from s^2 (s + d) + g sits on (just right of) the imaginary axis
    assert _top(paper).real > -1e-6 and abs(_top(paper).imag) > 0.05
    # robust: three filter stages are extra coordinates; every nonzero eigenvalue is stable
    assert robust.coordinates[-3:] == ["z1", "z2", "z3"]
    assert robust.jacobian.shape == (paper.jacobian.shape[0] + 3,) * 2
    assert _top(robust).real < -0.02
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
    lin = linearise_at_optimum(Experiment.from_files([QUAD_ROBUST], controller={"kp": 30.0, "lpf_cutoff": 0.5}))
    assert _top(lin).real > 0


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
