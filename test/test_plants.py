# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Plant physics: quaternion norm, conservation laws, unicycle closed form, singularity."""

from __future__ import annotations

import math

import numpy as np
import pytest

from escvs_ros.errors import ConfigError, SingularityError
from escvs_ros.schemas.files import load_params_files, node_params
from plant_sims import Quadcopter, Satellite, Unicycle


def section(path, node):
    return node_params(load_params_files([path]), node)


def test_satellite_quaternion_norm_preserved_under_torque():
    sat = Satellite(section("config/satellite.yaml", "satellite_sim"))
    rng = np.random.default_rng(0)
    for _ in range(5000):
        sat.step(rng.normal(0, 0.5, 3))
        assert abs(np.linalg.norm(sat.x[0:4]) - 1.0) < 1e-12


def test_satellite_quaternion_without_a_norm_is_a_failure_not_a_converged_attitude():
    """A quaternion whose norm overflows (x / inf would make it zero, J = 0: "converged") or is
    zero stops the step with an error; the plant keeps its last state and time."""
    from escvs_ros.errors import NonFiniteStateError

    for q in ([1e200, -1e200, 1e200, 0.0], [0.0, 0.0, 0.0, 0.0]):
        sat = Satellite(section("config/satellite.yaml", "satellite_sim"))
        sat.x[0:4] = q
        with pytest.raises(NonFiniteStateError):
            sat.step(np.zeros(3))
        assert sat.x[0:4].tolist() == q and sat.t_s == 0.0


def test_warm_up_leaves_the_plant_where_it_was():
    for cls, path, node in ((Satellite, "config/satellite.yaml", "satellite_sim"),
                            (Quadcopter, "config/quad.yaml", "quadcopter_sim"),
                            (Unicycle, "config/unicycle.yaml", "unicycle_sim")):
        plant = cls(section(path, node))
        x0 = plant.x.copy()
        plant.warm_up()
        assert np.array_equal(plant.x, x0) and plant.t_s == 0.0, cls.NAME


def test_satellite_torque_free_undamped_conserves_momentum_and_energy():
    vals = section("config/satellite.yaml", "satellite_sim")
    vals.update(damping=[0.0, 0.0, 0.0], omega0=[0.3, -0.2, 0.5], wheel_speed0=[10.0, -20.0, 5.0])
    sat = Satellite(vals)
    H0 = sat.angular_momentum_inertial()
    E0 = sat.kinetic_energy()
    for _ in range(20000):                 # 20 s
        sat.step(np.zeros(3))
    H1 = sat.angular_momentum_inertial()
    assert np.linalg.norm(H1 - H0) / np.linalg.norm(H0) < 1e-8
    assert abs(sat.kinetic_energy() - E0) / E0 < 1e-9


def test_satellite_internal_torque_conserves_momentum_without_damping():
    """Wheel torques are internal: total momentum is conserved even when they act."""
    vals = section("config/satellite.yaml", "satellite_sim")
    vals.update(damping=[0.0, 0.0, 0.0])
    sat = Satellite(vals)
    H0 = sat.angular_momentum_inertial()
    for i in range(5000):
        sat.step(np.array([0.01 * math.sin(0.01 * i), 0.02, -0.01]))
    assert np.linalg.norm(sat.angular_momentum_inertial() - H0) < 1e-10


def test_quadcopter_torque_free_undamped_conserves_momentum_and_energy():
    vals = section("config/quad.yaml", "quadcopter_sim")
    vals.update(k_r=[0.0, 0.0, 0.0], euler0=[0.1, 0.2, 0.3], omega0=[0.4, -0.3, 0.2])
    q = Quadcopter(vals)
    I_body = q.p[0:3]

    def momentum(x):
        psi, th, ph = x[0:3]
        cps, sps, cth, sth, cph, sph = map(lambda f: f, (math.cos(psi), math.sin(psi), math.cos(th),
                                                           math.sin(th), math.cos(ph), math.sin(ph)))
        # body -> inertial for 3-2-1 (yaw psi, pitch theta, roll phi)
        R = np.array([[cth * cps, sph * sth * cps - cph * sps, cph * sth * cps + sph * sps],
                      [cth * sps, sph * sth * sps + cph * cps, cph * sth * sps - sph * cps],
                      [-sth, sph * cth, cph * cth]])
        return R @ (I_body * x[3:6])

    H0 = momentum(q.x)
    E0 = 0.5 * np.sum(I_body * q.x[3:6] ** 2)
    for _ in range(10000):
        q.step(np.zeros(3))
    assert np.linalg.norm(momentum(q.x) - H0) / np.linalg.norm(H0) < 1e-8
    assert abs(0.5 * np.sum(I_body * q.x[3:6] ** 2) - E0) / E0 < 1e-9


def test_quadcopter_drag_damps():
    vals = section("config/quad.yaml", "quadcopter_sim")
    vals.update(omega0=[1.0, 1.0, 1.0])
    q = Quadcopter(vals)
    for _ in range(2000):
        q.step(np.zeros(3))
    assert np.all(np.abs(q.x[3:6]) < 1e-8)       # time constants I/k_r < 0.1 s


def test_quadcopter_singularity_is_a_clear_error_not_nan():
    vals = section("config/quad.yaml", "quadcopter_sim")
    vals.update(euler0=[0.0, 1.5, 0.0], omega0=[0.0, 2.0, 0.0], k_r=[0.0, 0.0, 0.0])
    q = Quadcopter(vals)
    with pytest.raises(SingularityError) as ei:
        for _ in range(10000):
            q.step(np.zeros(3))
    assert "singularity" in str(ei.value) and "theta" in str(ei.value)
    assert np.all(np.isfinite(q.x))


def test_quadcopter_initial_singular_attitude_rejected():
    vals = section("config/quad.yaml", "quadcopter_sim")
    vals.update(euler0=[0.0, math.pi / 2, 0.0])
    with pytest.raises(ConfigError) as ei:
        Quadcopter(vals)
    assert "euler0" in str(ei.value)


def test_unicycle_constant_v_and_w_give_a_circle():
    vals = section("config/unicycle.yaml", "unicycle_sim")
    vals.update(d_v=0.0, d_omega=0.0, v0=0.5, omega0=0.25, heading0=0.3, position0=[1.0, -2.0])
    u = Unicycle(vals)
    v, w, th0 = 0.5, 0.25, 0.3
    for i in range(1, 8001):
        u.step(np.zeros(2))
        t = i * u.dt_s
        x = 1.0 + v / w * (math.sin(th0 + w * t) - math.sin(th0))
        y = -2.0 - v / w * (math.cos(th0 + w * t) - math.cos(th0))
        if i % 1000 == 0:
            assert abs(u.x[0] - x) < 1e-10 and abs(u.x[1] - y) < 1e-10
    assert u.x[2] == pytest.approx(th0 + w * 8.0, abs=1e-12)


def test_objectives_match_paper_definitions():
    sat = Satellite(section("config/satellite.yaml", "satellite_sim"))
    q = sat.x[0:4]
    assert sat.objective() == pytest.approx(float(q[0] ** 2 + q[1] ** 2 + q[2] ** 2), rel=1e-14)
    vals = section("config/satellite.yaml", "satellite_sim")
    s = math.sin(0.4)
    vals.update(q_desired=[0.0, 0.0, s, math.cos(0.4)], q0=[0.0, 0.0, s, math.cos(0.4)])
    assert Satellite(vals).objective() == pytest.approx(0.0, abs=1e-15)
    quad = Quadcopter(section("config/quad.yaml", "quadcopter_sim"))
    assert quad.objective() == pytest.approx(0.1745 ** 2 + 0.2618 ** 2 + 0.2094 ** 2)
    uni = Unicycle(section("config/unicycle.yaml", "unicycle_sim"))
    assert uni.objective() == pytest.approx(2.0)


def test_plant_params_validated():
    vals = section("config/quad.yaml", "quadcopter_sim")
    vals["inertia"] = [0.0075, 0.0075]
    with pytest.raises(ConfigError) as ei:
        Quadcopter(vals)
    assert "inertia" in str(ei.value) and "length" in str(ei.value)
    vals = section("config/quad.yaml", "quadcopter_sim")
    vals["dt"] = 1
    with pytest.raises(ConfigError, match="decimal point"):
        Quadcopter(vals)


def test_quadcopter_step_jumping_across_90_deg_is_a_singularity_error():
    """A pitch rate that carries theta across +-90 deg within one RK4 stage is still caught."""
    vals = section("config/quad.yaml", "quadcopter_sim")
    vals.update(euler0=[0.0, 1.55, 0.0], omega0=[0.0, 60.0, 0.0], k_r=[0.0, 0.0, 0.0])
    q = Quadcopter(vals)
    with pytest.raises(SingularityError):
        for _ in range(100):
            q.step(np.zeros(3))
    assert np.all(np.isfinite(q.x))
