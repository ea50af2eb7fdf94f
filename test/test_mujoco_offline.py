# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The offline closed loop on MuJoCo plants (escvs_ros.offline.mujoco_loop) and MJCF perturbations.

* Bit identity with the lockstep loop over DDS (real nodes, real processes): the plant's and the
  controller's ``~/state`` of a ``mujoco_sim`` run with delay and noise equal the offline loop's
  series exactly, for both shipped models; ``escvs-run`` writes the metrics of ``escvs-sim``.
* Batches: each run of a (threaded) batch equals the single run with its seed.
* The rotor quadcopter (plant_sims/models/quadcopter_rotors.xml: four lagged, bounded rotor
  thrusts through a mixer): its MuJoCo physics against an independent ODE within the RK4
  tolerance, its mixer, and its lockstep run over DDS (mixer and actuator states included).
* Perturbations by element name, read back from ``MjModel``; a bad name is one line that lists
  the valid ones.
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from support.harness import REPO, SESSION_DOMAIN_ID, make_ros_env
from support.params import mj_values

pytest.importorskip("mujoco")

from escvs_ros.errors import ConfigError  # noqa: E402
from escvs_ros.offline.sim import Experiment, simulate, simulate_batch  # noqa: E402
from plant_sims import MujocoPlant  # noqa: E402

MJ_QUAD = REPO / "config" / "mujoco_quad.yaml"
MJ_SAT = REPO / "config" / "mujoco_satellite.yaml"
MJ_ROTORS = REPO / "docs" / "tuning" / "mujoco_quad_rotors.yaml"
CONFIGS = {"quad": MJ_QUAD, "satellite": MJ_SAT, "rotors": MJ_ROTORS}


# ------------------------------------------------------------------ over DDS
@pytest.mark.parametrize("model", ["quad", "satellite", "rotors"])
def test_lockstep_mujoco_equals_offline_with_delay_and_noise(spawn, ros_probe, tmp_path, model):
    """Every sample of x, J, J_used, uhat, h and the command, bit for bit (a J processed at the
    wrong clock time, a different objective or a different MuJoCo step sequence would differ)."""
    from support.lockstep import assert_same_as_offline, run_lockstep

    exp = Experiment.from_files([CONFIGS[model]], duration_s=1.0, delay_s=0.004, noise_std=2e-4, seed=7)
    online = run_lockstep(spawn, ros_probe, tmp_path, exp, delay=True, noise=True)
    assert not np.array_equal(online["J_used"], online["J"])          # delay and noise were on
    assert_same_as_offline(online, simulate(exp))


COMPARED = ("J0", "J_final", "J_tail_mean", "J_tail_max", "t_10pct_s", "t_1pct_s", "uhat_peak",
            "command_peak", "final_state", "counters", "completed", "error", "experiment", "system",
            "duration_s", "samples")


def test_escvs_run_writes_the_metrics_of_escvs_sim(tmp_path, ros_ns):
    """escvs-run's metrics.json equals escvs-sim's key for key (the satellite: the quadcopter's
    escvs-run metrics are compared with the ODE plant's in test_mujoco_plant, and every model's
    lockstep samples with the offline loop's above)."""
    cfg = CONFIGS["satellite"]
    extra = ["--duration", "2", "--delay", "0.003", "--noise-std", "0.0005", "--seed", "4"]
    run = subprocess.run([sys.executable, "-m", "escvs_ros.cli.run", str(cfg), *extra, "--out", str(tmp_path / "run"),
                          "--domain-id", str(SESSION_DOMAIN_ID), "--namespace", ros_ns, "--timeout", "150"],
                         env=make_ros_env(), cwd=str(REPO), capture_output=True, text=True, timeout=240)
    assert run.returncode == 0, run.stderr
    sim = subprocess.run([sys.executable, "-m", "escvs_ros.cli.sim", str(cfg), *extra, "--no-plots",
                          "--out", str(tmp_path / "sim")],
                         env=make_ros_env(), cwd=str(REPO), capture_output=True, text=True, timeout=240)
    assert sim.returncode == 0, sim.stderr
    a = json.loads((tmp_path / "run" / "metrics.json").read_text())
    b = json.loads((tmp_path / "sim" / "metrics.json").read_text())
    assert a["run"]["missing_samples"] == {"plant": 0, "controller": 0}
    assert b["completed"] and b["samples"] == 2000
    for key in COMPARED:
        assert a[key] == b[key], key                       # exact: the same J(t) samples
    assert (tmp_path / "sim" / "timeseries.csv").is_file()


# ------------------------------------------------------------------ offline
def test_batch_runs_equal_single_runs():
    exp = Experiment.from_files([MJ_QUAD], duration_s=0.5, delay_s=0.002, noise_std=1e-3)
    b = simulate_batch(exp, [3, 4, 5])
    assert list(b.status) == [0, 0, 0]
    for i, s in enumerate(b.seeds):
        np.testing.assert_array_equal(b.J[i], simulate(exp.with_overrides(seed=s)).J)
    assert not np.array_equal(b.J[0], b.J[1])


def test_plant_failure_ends_the_run_with_the_node_error(tmp_path, monkeypatch):
    """A bad velocity (MuJoCo's mjWARN_BADQVEL at the first step) ends the run with the plant
    node's error text and keeps the last good state."""
    monkeypatch.chdir(tmp_path)                     # MuJoCo writes its warning to MUJOCO_LOG.TXT
    exp = Experiment.from_files([MJ_QUAD], duration_s=1.0, plant={"qvel0": [0.0, 0.0, 0.0, 1e11, 0.0, 0.0]})
    r = simulate(exp)
    assert not r.completed
    assert r.error.startswith("mujoco: the state became non-finite") and "t = 0.000000 s" in r.error
    assert len(r.t) == 1 and r.x[0, 10] == 1e11
    plant = exp.plant()
    with pytest.raises(Exception, match="state became non-finite"):
        plant.step(np.zeros(3))


# ------------------------------------------------------------------ perturbations
def _quad_plant(**over):

    return MujocoPlant(mj_values(MJ_QUAD, **over))


def test_perturbations_are_read_back_from_mjmodel():
    p = _quad_plant(bodies=["quadcopter"], body_mass=[0.7], body_inertia=[0.008, 0.009, 0.012],
                    damping_joints=["root"], joint_damping=[0.0, 0.0, 0.0, 0.01, 0.02, 0.03],
                    gain_actuators=["tau_y"], actuator_gain=[1.25],
                    initial_joints=["root"], initial_qvel=[0.0, 0.0, 0.0, 0.1, -0.2, 0.3])
    m, d = p.model, p.data
    b = p._id("body", "quadcopter", "bodies")
    assert m.body_mass[b] == 0.7
    np.testing.assert_array_equal(m.body_inertia[b], [0.008, 0.009, 0.012])
    np.testing.assert_array_equal(m.dof_damping[0:6], [0.0, 0.0, 0.0, 0.01, 0.02, 0.03])
    assert m.actuator_gainprm[p._id("actuator", "tau_y", "gain_actuators"), 0] == 1.25
    assert m.actuator_gainprm[p._id("actuator", "tau_x", "gain_actuators"), 0] == 1.0
    np.testing.assert_array_equal(d.qvel[3:6], [0.1, -0.2, 0.3])
    np.testing.assert_array_equal(p.x0[7 + 3:7 + 6], [0.1, -0.2, 0.3])
    # and they act: a stronger tau_y gain gives a larger pitch acceleration for the same command
    nominal = _quad_plant()
    for q in (p, nominal):
        q.data.qvel[:] = 0.0
        q.step(np.array([0.0, 0.01, 0.0]))
    assert p.data.qvel[4] > nominal.data.qvel[4] > 0


def test_perturbations_reach_the_offline_loop_as_plant_overrides():
    exp = Experiment.from_files([MJ_QUAD], duration_s=0.3)
    heavy = exp.with_overrides(plant={"bodies": ["quadcopter"], "body_inertia": [0.015, 0.015, 0.026]})
    a, b = simulate(exp), simulate(heavy)
    assert a.completed and b.completed and not np.array_equal(a.x, b.x)
    assert a.J[0] == b.J[0]


def test_random_orientation_is_seeded_and_uniform():
    from plant_sims.mujoco_perturb import random_quats_wxyz

    p1 = _quad_plant(random_orientation_joints=["root"], random_orientation_seed=3)
    p2 = _quad_plant(random_orientation_joints=["root"], random_orientation_seed=3)
    p3 = _quad_plant(random_orientation_joints=["root"], random_orientation_seed=4)
    np.testing.assert_array_equal(p1.x0, p2.x0)
    assert not np.array_equal(p1.x0, p3.x0)
    q = random_quats_wxyz(0, 20000)
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-12)
    # uniform over SO(3): E[q q^T] = I/4, and the rotation angle has density (1 - cos a)/pi
    np.testing.assert_allclose(q.T @ q / len(q), np.eye(4) / 4, atol=0.01)
    ang = 2 * np.arccos(np.abs(q[:, 0]))
    assert np.mean(ang) == pytest.approx(np.pi / 2 + 2 / np.pi, abs=0.02)


@pytest.mark.parametrize("over,listed", [
    ({"bodies": ["rotor9"], "body_mass": [1.0]}, "bodies: world, quadcopter"),
    ({"damping_joints": ["hinge"], "joint_damping": [0.1]}, "joints: root"),
    ({"gain_actuators": ["tau_w"], "actuator_gain": [2.0]}, "actuators: tau_x, tau_y, tau_z, drag_x"),
    ({"initial_joints": ["rooot"], "initial_qvel": [0.0] * 6}, "joints: root"),
])
def test_bad_element_name_is_one_line_listing_the_valid_ones(over, listed):
    with pytest.raises(ConfigError) as ei:
        _quad_plant(**over)
    msg = str(ei.value)
    assert "\n" not in msg and "does not exist" in msg and listed in msg, msg


@pytest.mark.parametrize("over,text", [
    ({"bodies": ["quadcopter"], "body_mass": [1.0, 2.0]}, "2 entries"),
    ({"bodies": ["quadcopter"], "body_inertia": [1.0, 0.0, 3.0]}, "must be > 0"),
    ({"body_mass": [1.0]}, "'mujoco_sim.bodies' is empty"),
    ({"random_orientation_joints": ["nope"]}, "joints: root"),
])
def test_bad_perturbation_values_are_refused(over, text):
    with pytest.raises(ConfigError, match=text):
        _quad_plant(**over)


# ------------------------------------------------------------------ the rotor quadcopter
def test_rotor_quadcopter_physics_agrees_with_its_ode_within_integrator_tolerance():
    """MuJoCo's rotor model against the ODE written out (escvs_ros.offline.crosscheck.RotorQuadReference)
    under the closed loop's torque sequence: a wrong sign in the mixer, the lag or the rotor
    geometry is far outside the tolerance (a rotor position 1 % off: checked below)."""
    from escvs_ros.offline import crosscheck as cc

    c = cc.compare_rotor_quad(str(MJ_ROTORS), 0.3)
    assert 3.5 < c.order_ps < 4.5 and 3.5 < c.order_mj < 4.5, (c.order_ps, c.order_mj)
    assert c.diff <= c.tolerance, (c.diff, c.tolerance)
    assert c.diff_fine < c.diff
    # the same check rejects a reference with one rotor 1 % farther out
    tau, dt = cc.torque_sequence(str(MJ_ROTORS), 0.3)

    ref = cc.RotorQuadReference(MujocoPlant(mj_values(MJ_ROTORS)))
    ref.r[0] *= 1.01
    wrong = cc.run_open_loop(ref, tau, dt, 1)
    assert np.max(np.abs(wrong - c.x_ps)) > 100 * c.tolerance


def test_mixer_maps_torques_to_rotor_thrusts():

    p = MujocoPlant(mj_values(MJ_ROTORS))
    p.apply_input(np.array([0.01, 0.0, 0.0]))
    np.testing.assert_allclose(p.data.ctrl[:4], [1.24625, 1.20625, 1.24625, 1.20625], rtol=0, atol=1e-15)
    p.apply_input(np.array([0.0, 0.0, 0.01]))
    np.testing.assert_allclose(p.data.ctrl[:4], [1.38625, 1.06625, 1.06625, 1.38625], rtol=0, atol=1e-15)
    with pytest.raises(ConfigError, match="12 entries, 4 actuators x 2 input_axes need 8"):
        MujocoPlant(mj_values(MJ_ROTORS, input_axes=["torque.x", "torque.y"]))
    with pytest.raises(ConfigError, match="mixer_offset' is set without a mixer"):
        MujocoPlant(mj_values(MJ_QUAD, mixer_offset=[1.0]))


def test_scenario_file_perturbations_reach_mjmodel():
    """escvs-tune's scenario batch (perturb: relative factors on plant parameters) on a MuJoCo
    config that lists the nominal values: every drawn plant carries them into MjModel."""
    from escvs_ros.tuning.scenarios import build_scenarios, spec_from_mapping

    nominal = {"bodies": ["quadcopter"], "body_inertia": [0.0075, 0.0075, 0.013],
               "gain_actuators": ["rotor_fl", "rotor_fr", "rotor_rl", "rotor_rr"], "actuator_gain": [1.0] * 4}
    exp = Experiment.from_files([MJ_ROTORS], duration_s=0.2, plant=nominal)
    spec = spec_from_mapping({"count": 4, "perturb": {"body_inertia": 0.3, "actuator_gain": 0.1}})
    scenarios = build_scenarios(spec, exp.plant_cls, exp.plant_values, 0.14)
    assert len(scenarios) == 4
    for sc in scenarios[1:]:
        e = exp.with_overrides(plant=sc.plant)
        m = e.plant().model
        np.testing.assert_array_equal(m.body_inertia[1], sc.plant["body_inertia"])
        np.testing.assert_array_equal(m.actuator_gainprm[:4, 0], sc.plant["actuator_gain"])
        assert not np.array_equal(m.body_inertia[1], nominal["body_inertia"])
        assert simulate(e).completed
