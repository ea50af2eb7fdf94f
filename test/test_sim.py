# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Offline closed loop: reproduction facts, determinism, averaged system, config validation."""

from __future__ import annotations

import numpy as np
import pytest

from escvs_ros.errors import ConfigError
from escvs_ros.offline.averaging import effective_gains, linearise_at_optimum, simulate_averaged
from escvs_ros.offline.sim import Experiment, simulate, simulate_batch

CONFIGS = ["config/quad.yaml", "config/satellite.yaml", "config/unicycle.yaml"]


def test_quadcopter_paper_values_converge_within_100s():
    r = simulate(Experiment.from_files("config/quad.yaml", duration_s=100.0))
    m = r.metrics()
    assert r.completed
    assert m["J_tail_mean"] < 0.02 * m["J0"]
    assert m["t_10pct_s"] is not None and m["t_10pct_s"] < 20.0


@pytest.mark.parametrize("cfg", CONFIGS)
def test_each_case_runs_to_the_end_with_finite_values(cfg):
    r = simulate(Experiment.from_files(cfg, duration_s=20.0))
    assert r.completed
    assert len(r.t) == 20000
    for arr in (r.J, r.uhat, r.x, r.command):
        assert np.all(np.isfinite(arr))


def test_same_seed_same_result_twice_and_seed_matters():
    exp = Experiment.from_files("config/quad.yaml", duration_s=10.0, noise_std=0.01, seed=3)
    a, b = simulate(exp), simulate(exp)
    np.testing.assert_array_equal(a.J, b.J)
    assert a.metrics() == b.metrics()
    c = simulate(exp.with_overrides(seed=4))
    assert not np.array_equal(a.J, c.J)


def test_batch_equals_single_runs():
    exp = Experiment.from_files("config/unicycle.yaml", duration_s=5.0, noise_std=0.05)
    batch = simulate_batch(exp, [1, 2, 3])
    for i, s in enumerate((1, 2, 3)):
        single = simulate(exp.with_overrides(seed=s))
        np.testing.assert_array_equal(batch.J[i], single.J)


def test_batch_metrics_equal_single_run_metrics():
    """BatchResult.metrics has escvs-sim's J metrics for each seed, and flags a run its plant
    stopped (the quadcopter spun through the Euler singularity) as not completed and diverged,
    measured over the part before the failure as the single run is."""
    exp = Experiment.from_files("config/unicycle.yaml", duration_s=3.0, noise_std=0.05)
    batch = simulate_batch(exp, [1, 2])
    for s, bm in zip((1, 2), batch.metrics()):
        sm = simulate(exp.with_overrides(seed=s)).metrics()
        for k in ("J0", "t_10pct_s", "t_1pct_s", "J_tail_mean", "J_tail_max", "J_final", "duration_s",
                  "metrics_span_s", "failed_at_s", "diverged", "completed"):
            assert bm[k] == sm[k], (s, k)
    spin = Experiment.from_files("config/quad.yaml", duration_s=3.0, plant={"omega0": [0.0, 20.0, 0.0]},
                                 noise_std=1e-6)
    single = simulate(spin.with_overrides(seed=5))
    assert not single.completed
    (bm,) = simulate_batch(spin, [5]).metrics()
    sm = single.metrics()
    assert bm["completed"] is False and bm["status"] != 0 and bm["diverged"] is True
    for k in ("J0", "J_tail_mean", "J_tail_max", "J_final", "metrics_span_s", "failed_at_s"):
        assert bm[k] == sm[k], k


def test_delay_and_noise_enter_the_measurement_only():
    exp = Experiment.from_files("config/quad.yaml", duration_s=2.0, delay_s=0.05)
    r = simulate(exp)
    np.testing.assert_array_equal(r.J_measured[50:], r.J[:-50])
    exp = Experiment.from_files("config/quad.yaml", duration_s=2.0, noise_std=0.02, seed=1)
    r = simulate(exp)
    assert abs(np.std(r.J_measured - r.J) - 0.02) < 0.002


def test_config_errors_name_the_parameter():
    with pytest.raises(ConfigError, match="escvs_controller.k"):
        Experiment.from_files("config/quad.yaml").with_overrides(controller={"k": -1.0})
    with pytest.raises(ConfigError, match="same length"):
        Experiment.from_files("config/quad.yaml").with_overrides(controller={"A": [1.0e-3, 1.0e-3]})
    with pytest.raises(ConfigError, match="not an input of the quadcopter"):
        Experiment.from_files("config/quad.yaml").with_overrides(
            controller={"axes": ["torque.x", "torque.y", "force.z"]})
    with pytest.raises(ConfigError, match="samples per dither"):
        Experiment.from_files("config/quad.yaml").with_overrides(controller={"rate_hz": 30.0})
    with pytest.raises(ConfigError, match="rate_hz must be 1/dt"):
        simulate(Experiment.from_files("config/quad.yaml", duration_s=0.1).with_overrides(
            controller={"rate_hz": 500.0}))


def test_satellite_effective_gains_follow_the_wheel_physics():
    """With three wheel torques, the generalized gains on the wheel speeds are -I/I_RW times the
    body ones: equal to the table for C, not for A (a5, a6 differ by 10x)."""
    exp = Experiment.from_files("config/satellite.yaml")
    ceff, aeff = effective_gains(exp)
    cfg = exp.controller
    np.testing.assert_allclose(ceff, cfg.law.C, rtol=2e-4)
    assert aeff[4] == pytest.approx(-400 * 6.25e-5)
    assert cfg.law.A[4] / aeff[4] == pytest.approx(0.1)


@pytest.mark.parametrize("cfg, names, tol", [("config/unicycle.yaml", ["x", "y"], 0.12),
                                             ("config/quad.yaml", ["psi", "theta", "phi"], None)])
def test_full_system_is_o_one_over_omega_close_to_averaged(cfg, names, tol):
    """Doubling omega roughly halves the distance between full and averaged configuration (or better)."""
    base = Experiment.from_files(cfg)
    dists = []
    for w in (800.0, 1600.0, 3200.0):
        exp = base.with_overrides(duration_s=3.0, dt_s=1e-5, controller={"omega": w, "rate_hz": 1e5})
        r = simulate(exp, record_every=10)
        av = simulate_averaged(exp, r.t, dt_s=1e-3, duration_s=3.0)
        idx = [r.state_names.index(n) for n in names]
        dists.append(np.max(np.sqrt(sum((r.x[:, i] - av[n]) ** 2 for i, n in zip(idx, names)))))
    ratios = [dists[1] / dists[0], dists[2] / dists[1]]
    for q in ratios:
        assert q < 0.62
        if tol is not None:
            assert abs(q - 0.5) < tol


def test_linearised_averaged_system_is_not_asymptotically_stable():
    """One scalar uhat cannot regulate an n-dimensional configuration: directions with
    grad J . A = 0 are neutral (zero eigenvalues), and uhat-integrator + damped inertia gives a
    characteristic polynomial s^2 (s + d) + k A.C without an s term (a weakly unstable pair)."""
    lin = linearise_at_optimum(Experiment.from_files("config/quad.yaml"))
    assert lin.n_zero == 2
    assert lin.n_unstable == 2
    ev = lin.eigenvalues[lin.eigenvalues.real > lin.tol]
    assert np.all(ev.real < 1e-3)


def _diverging_unicycle(tmp_path, action: str) -> Experiment:
    """Unicycle, 10x the paper's k, 50 ms delay: J becomes infinite at 4.97 s and stays so; with
    j_timeout_s 0.1 the controller is stale from 5.07 s to the end (6 s)."""
    import yaml

    f = tmp_path / f"diverge_{action}.yaml"
    f.write_text(yaml.safe_dump({"escvs_controller": {"ros__parameters": {
        "k": 125.0, "j_timeout_s": 0.1, "timeout_action": action}}}))
    return Experiment.from_files(["config/unicycle.yaml", str(f)], duration_s=6.0, delay_s=0.05)


@pytest.mark.parametrize("action", ["zero", "hold_estimate"])
def test_offline_loop_applies_the_controller_input_guard_bit_for_bit(tmp_path, action):
    """The compiled loop's J timeout is the node's GuardedLaw: driven with the same measured J,
    the Python guard gives the same command and uhat at every step, through the stale episode
    (law frozen, safe output) that a non-finite J causes after j_timeout_s."""
    from escvs_ros.core.safety import FLAG_STALE, GuardedLaw

    exp = _diverging_unicycle(tmp_path, action)
    r = simulate(exp)
    assert r.completed, r.error
    bad = ~np.isfinite(r.J_measured)
    assert bad.any() and bad[-1]                                   # J became infinite and stayed so
    cfg = exp.controller
    g = GuardedLaw(cfg.law, j_timeout_s=cfg.j_timeout_s, timeout_action=cfg.timeout_action, now_ns=0)
    stale = []
    for i in range(len(r.t)):
        t_ns = i * exp.dt_ns
        g.on_j(float(r.J_measured[i]), t_ns)
        stale.append(bool(g.step(t_ns) & FLAG_STALE))
        assert g.law.uhat == r.uhat[i], (i, g.law.uhat, r.uhat[i])
        np.testing.assert_array_equal(g.cmd, r.command[i], err_msg=f"step {i}")
    stale = np.asarray(stale)
    first_bad = int(np.argmax(bad))
    assert not stale[:first_bad].any() and stale[-1]
    # stale exactly after j_timeout_s without a finite J; the law frozen from then on
    i_stale = int(np.argmax(stale))
    assert (i_stale - first_bad + 1) * exp.dt_s > cfg.j_timeout_s
    assert np.all(r.uhat[i_stale:] == r.uhat[i_stale])
    if action == "zero":
        assert np.all(r.command[i_stale:] == 0.0)
    else:
        assert np.any(r.command[i_stale:] != 0.0)
