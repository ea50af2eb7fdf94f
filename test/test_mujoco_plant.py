# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The MuJoCo plant (``mujoco_sim``): real MuJoCo, real nodes over DDS.

* Physics cross-check (ROS-free): the shipped MJCF models and the plant_sims models under the
  same open-loop torque sequence (10 s of the escvs-sim closed loop's commands, dither
  included) agree within the tolerance derived from the two RK4 integrators
  (:mod:`escvs_ros.offline.crosscheck`: step-halving error estimates at dt). A deliberately wrong
  model (the paper's satellite inertia against the MJCF's) is rejected by the same check.
* Objectives, xfrc_applied frames, bad input (one line naming it, exit 2 for the node).
* Over DDS: the node's topics at t = 0, and the closed loop (escvs-run, lockstep, recorded,
  escvs-analyze) on the MuJoCo quadcopter against the same experiment on ``quadcopter_sim``
  (offline, which a lockstep run equals exactly).
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from support.escvs import escvs_run, offline_metrics
from support.feed import feed_until_answered
from support.harness import REPO, make_ros_env
from support.params import mj_values

pytest.importorskip("mujoco")

from escvs_ros.errors import ConfigError  # noqa: E402
from escvs_ros.offline import crosscheck as cc  # noqa: E402
from escvs_ros.offline.sim import Experiment  # noqa: E402
from escvs_ros.schemas.files import load_params_files, node_params  # noqa: E402
from plant_sims import MujocoPlant, Quadcopter, Satellite  # noqa: E402
from plant_sims.mujoco_objectives import euler321, euler321_to_quat_wxyz  # noqa: E402

MJ_QUAD = REPO / "config" / "mujoco_quad.yaml"
MJ_SAT = REPO / "config" / "mujoco_satellite.yaml"
QUAD = REPO / "config" / "quad.yaml"
SAT = REPO / "config" / "satellite.yaml"
#: The satellite's I as realised by the MJCF (bus diag(1, 2, 3) + two thin-disc wheel
#: transverse inertias per axis; see plant_sims/models/satellite_rw.xml).
SAT_I_MJCF = [1.005, 2.005, 3.005]


# ------------------------------------------------------------------ physics cross-check
@pytest.mark.parametrize("system", ["quadcopter", "satellite"])
def test_open_loop_agrees_with_plant_sims_within_integrator_tolerance(system):
    if system == "quadcopter":
        c = cc.compare("quadcopter", str(QUAD), str(MJ_QUAD), 10.0)
    else:
        c = cc.compare("satellite", str(SAT), str(MJ_SAT), 10.0, {"inertia": SAT_I_MJCF})
    assert len(c.t) == 10001
    # both are 4th-order integrators of the same ODE (observed order from dt, dt/2, dt/4)
    assert 3.5 < c.order_ps < 4.5 and 3.5 < c.order_mj < 4.5, (c.order_ps, c.order_mj)
    assert c.diff <= c.tolerance, cc.summary(c)
    # refining both integrators brings them closer (same limit): no model difference left
    assert c.diff_fine <= c.diff
    assert float(np.max(np.abs(c.j_mj - c.j_ps))) <= c.tolerance
    # the input was not trivial: the closed loop's dither moved the state
    assert float(np.max(np.abs(c.x_ps[-1] - c.x_ps[0]))) > 1e-3


def test_cross_check_rejects_a_wrong_model():
    """plant_sims with the paper's I = diag(1, 2, 3) against the MJCF (I = diag(1.005, 2.005,
    3.005)): the check fails by orders of magnitude, so it can tell the models apart."""
    c = cc.compare("satellite", str(SAT), str(MJ_SAT), 10.0)
    assert c.diff > 100 * c.tolerance, cc.summary(c)


# ------------------------------------------------------------------ objectives and inputs
def test_objectives_equal_the_plant_sims_objectives():
    rng = np.random.default_rng(7)
    sat = Satellite(node_params(load_params_files([SAT]), "satellite_sim"))
    quad = Quadcopter(node_params(load_params_files([QUAD]), "quadcopter_sim"))
    ms = MujocoPlant(mj_values(MJ_SAT, target_quat=[0.1, -0.2, 0.3, 0.927]))
    mq = MujocoPlant(mj_values(MJ_QUAD, target_euler=[0.1, -0.2, 0.05]))
    qd = np.array([0.1, -0.2, 0.3, 0.927]) / np.linalg.norm([0.1, -0.2, 0.3, 0.927])
    sat.p[9:13] = qd
    quad.p[6:9] = [0.1, -0.2, 0.05]
    for _ in range(50):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        xs = np.concatenate([q, np.zeros(6)])
        xm = np.zeros(19)
        xm[3:7] = [q[3], q[0], q[1], q[2]]
        assert math.isclose(ms.objective(xm), sat.objective(xs), rel_tol=1e-12, abs_tol=1e-15)
        e = rng.uniform(-1.4, 1.4, size=3)
        xq = np.concatenate([e, np.zeros(3)])
        xm = np.zeros(13)
        xm[3:7] = euler321_to_quat_wxyz(*e)
        np.testing.assert_allclose(euler321(xm[3:7]), e, atol=1e-12)
        assert math.isclose(mq.objective(xm), quad.objective(xq), rel_tol=1e-10, abs_tol=1e-14)


def test_site_distance_and_weighted_sum():
    v = mj_values(MJ_QUAD, objective=["site_distance", "euler"], objective_weights=[2.0, 0.5],
                  objective_site="nose", target_point=[0.0, 0.2, 0.0])
    p = MujocoPlant(v)
    d = p.data
    nose = d.site_xpos[p.model.site("nose").id]
    e = euler321(d.xquat[p.model.body("quadcopter").id])
    want = 2.0 * float(np.sum((nose - [0.0, 0.2, 0.0]) ** 2)) + 0.5 * float(np.sum(np.square(e)))
    assert math.isclose(p.objective(), want, rel_tol=1e-14)
    assert p.STATE_NAMES[:7] == ("root.x", "root.y", "root.z", "root.qw", "root.qx", "root.qy", "root.qz")


@pytest.mark.parametrize("frame", ["world", "body"])
def test_xfrc_torque_about_a_principal_axis(frame):
    """A body at rest, torque tau about its z axis (= world z) through xfrc_applied: w_z = tau t / Izz
    in both frames (the axis does not turn); RK4 is exact for this linear motion."""
    v = mj_values(MJ_QUAD, input="body", body="quadcopter", xfrc_frame=frame,
                  input_axes=["torque.z"], qpos0=[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0], actuators=[])
    p = MujocoPlant(v)
    for _ in range(1000):
        p.step([0.013])
    # drag k_r = 0.15 on z: w' = (tau - 0.15 w) / 0.013 -> w = tau/0.15 (1 - exp(-0.15 t/0.013))
    want = 0.013 / 0.15 * (1.0 - math.exp(-0.15 / 0.013))
    assert math.isclose(p.x[12], want, rel_tol=1e-9)
    assert abs(p.x[10]) < 1e-15 and abs(p.x[11]) < 1e-15


def test_xfrc_world_frame_changes_world_angular_momentum_by_tau_t(tmp_path):
    """Tilted, spinning body, no drag: with a world-frame torque the world angular momentum grows
    by exactly tau*t (within RK4 error); the body-frame option turns the torque with the body."""
    import mujoco

    xml = (REPO / "plant_sims" / "models" / "quadcopter_attitude.xml").read_text()
    xml = xml.replace('biasprm="0 0 -0.1"', 'biasprm="0 0 0"').replace('biasprm="0 0 -0.15"', 'biasprm="0 0 0"')
    out = {}
    for frame in ("world", "body"):
        path = tmp_path / f"nodrag_{frame}.xml"
        path.write_text(xml)
        if True:
            q = euler321_to_quat_wxyz(0.3, 0.2, 0.1)
            p = MujocoPlant(mj_values(MJ_QUAD, model=str(path), input="body", body="quadcopter",
                                      xfrc_frame=frame, qpos0=[0.0, 0.0, 0.0, *q.tolist()],
                                      qvel0=[0.0, 0.0, 0.0, 0.5, -0.3, 0.8]))

        def h_world(p=p):
            R = p.data.xmat[1].reshape(3, 3)
            return R @ (np.array([0.0075, 0.0075, 0.013]) * p.x[10:13])

        h0 = h_world()
        tau = np.array([0.01, -0.02, 0.005])
        for _ in range(2000):
            p.step(tau)
        out[frame] = h_world() - h0
        assert mujoco.mj_name2id(p.model, mujoco.mjtObj.mjOBJ_BODY, "quadcopter") == 1
    np.testing.assert_allclose(out["world"], 2.0 * tau, rtol=0, atol=1e-9)
    assert float(np.max(np.abs(out["body"] - 2.0 * tau))) > 1e-3      # a body-frame torque turns


# ------------------------------------------------------------------ bad input
BAD_XML = "<mujoco><worldbody><body><geom type='sphere' size='0.1'/></body></worldbody>"
BAD = {
    "mjcf_does_not_load": ({"model": "@BAD@"}, ["model", "does not load"]),
    "mjcf_missing": ({"model": "no_such_model.xml"}, ["model", "no_such_model.xml", "not found"]),
    "missing_body": ({"objective_body": "fuselage"}, ["objective_body", "'fuselage'", "does not exist"]),
    "missing_site": ({"objective": ["site_distance"], "objective_site": "tail"},
                     ["objective_site", "'tail'", "does not exist"]),
    "missing_actuator": ({"actuators": ["tau_x", "tau_y", "rotor_9"]}, ["actuators", "'rotor_9'", "does not exist"]),
    "objective_on_static_body": ({"objective_body": "world"}, ["objective_body", "'world'", "cannot rotate"]),
    "weights_do_not_fit": ({"objective_weights": [1.0, 2.0]}, ["objective_weights", "2 weights"]),
    "qpos_does_not_fit": ({"qpos0": [0.0, 0.0, 1.0]}, ["qpos0", "3 entries", "has 7"]),
}


def _bad_values(tmp_path: Path, over: dict) -> dict:
    over = dict(over)
    if over.get("model") == "@BAD@":
        bad = tmp_path / "broken.xml"
        bad.write_text(BAD_XML)
        over["model"] = str(bad)
    return mj_values(MJ_QUAD, **over)


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_input_is_one_config_error(tmp_path, case):
    over, words = BAD[case]
    with pytest.raises(ConfigError) as ei:
        MujocoPlant(_bad_values(tmp_path, over))
    msg = str(ei.value)
    assert "\n" not in msg
    for w in words:
        assert w in msg, msg


@pytest.mark.parametrize("case", ["mjcf_does_not_load", "missing_body", "missing_actuator",
                                  "objective_on_static_body"])
def test_node_bad_input_exits_2_with_one_line(spawn, tmp_path, case):
    over, words = BAD[case]
    values = _bad_values(tmp_path, over)
    pf = tmp_path / "bad.yaml"
    pf.write_text(yaml.safe_dump({"/**/mujoco_sim": {"ros__parameters": values}}))
    p = spawn.plant("mujoco", "--params-file", str(pf), clock=False, name=case)
    spawn.assert_config_error(p, words)


# ------------------------------------------------------------------ over DDS
def test_mujoco_node_topics_at_t0(spawn, ros_probe, tmp_path):
    from nav_msgs.msg import Odometry
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64

    plant = MujocoPlant(mj_values(MJ_QUAD))
    j = ros_probe.subscribe(Float64, "J_true")
    st = ros_probe.subscribe(JointState, "mujoco_sim/state")
    od = ros_probe.subscribe(Odometry, "odom")
    clock = ros_probe.subscribe(Clock, f"{ros_probe.namespace}/clock",
                                QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT))
    p = spawn([str(Path(sys.executable).parent / "mujoco_sim"), "--ros-args", "-r", f"__ns:={spawn.namespace}",
               "-r", f"/clock:={spawn.namespace}/clock", "--params-file", str(spawn.ns_params(MJ_QUAD)),
               "-p", "lockstep_resend_s:=0.02"], name="mujoco_sim")
    cols = [j, st, od, clock]
    assert ros_probe.spin_until(lambda: all(len(c) for c in cols), 30.0), spawn.stderr(p)
    assert clock.last.clock.sec == 0 and clock.last.clock.nanosec == 0
    assert j.last.data == plant.objective()
    assert list(st.last.name) == list(plant.STATE_NAMES)
    assert list(st.last.position) == plant.x0.tolist()
    o = od.last.pose.pose.orientation
    qw, qx, qy, qz = plant.x0[3:7]
    assert (o.x, o.y, o.z, o.w) == (qx, qy, qz, qw)
    assert spawn.stop(p) == 0


#: Closed-loop tolerance (mujoco_quad vs quad over DDS): the open-loop states agree to
#: ~1e-11 (test above, tolerance 7e-10); through the loop J's metrics differ by ~4e-9 relative
#: after 20 s (measured; the test runs 6 s, through the first tenth of J0), so 1e-6 relative
#: leaves a factor > 200; the threshold times are on
#: the dt grid and must be equal (within one step if J passes a threshold within the tolerance).
CLOSED_LOOP_RTOL = 1e-6


def test_closed_loop_over_dds_same_metrics_as_quadcopter_sim_and_bag_analysis(spawn, tmp_path, ros_ns):
    rec = tmp_path / "bags"
    pm = escvs_run(spawn, [MJ_QUAD, "--duration", "6", "--record", rec, "--out", tmp_path / "mj"],
                   namespace=ros_ns + "_mj", timeout_s=150.0)
    assert pm.returncode == 0, pm.stderr
    # the quadcopter_sim side offline: a lockstep escvs-run prints escvs-sim's metrics exactly
    # (test_run_cli.py), so a second run over DDS would check nothing more
    q = json.loads(json.dumps(offline_metrics(Experiment.from_files([QUAD], duration_s=6.0)), default=float))
    m = json.loads(pm.stdout)
    assert m["system"] == "mujoco" and m["run"]["chain"][-1] == "mujoco_sim"
    assert m["completed"] and q["completed"] and m["samples"] == 6000
    assert m["run"]["missing_samples"] == {"plant": 0, "controller": 0}
    assert m["J0"] == pytest.approx(q["J0"], rel=1e-14)
    for key in ("J_final", "J_tail_mean", "J_tail_max", "uhat_peak"):
        assert m[key] == pytest.approx(q[key], rel=CLOSED_LOOP_RTOL), key
    assert q["t_10pct_s"] is not None and q["t_1pct_s"] is None     # 6 s: past J0/10, not J0/100
    assert abs(m["t_10pct_s"] - q["t_10pct_s"]) <= 0.001 + 1e-12 and m["t_1pct_s"] is None
    for ax, v in q["command_peak"].items():
        assert m["command_peak"][ax] == pytest.approx(v, rel=CLOSED_LOOP_RTOL)
    fs = m["final_state"]
    e = euler321([fs["root.qw"], fs["root.qx"], fs["root.qy"], fs["root.qz"]])
    np.testing.assert_allclose(e, [q["final_state"][k] for k in ("psi", "theta", "phi")], atol=1e-8)
    np.testing.assert_allclose([fs["root.wx"], fs["root.wy"], fs["root.wz"]],
                               [q["final_state"][k] for k in ("p", "q", "r")], atol=1e-8)
    # the recorded bag is read by escvs-analyze
    bags = [d for d in rec.iterdir() if d.is_dir()]
    assert len(bags) == 1
    a = subprocess.run([sys.executable, "-m", "escvs_ros.cli.analyze", str(bags[0]), "--out", str(tmp_path / "an")],
                       env=make_ros_env(), cwd=str(REPO), capture_output=True, text=True, timeout=120)
    assert a.returncode == 0, a.stderr
    rows = json.loads((tmp_path / "an" / "summary.json").read_text())["rows"]
    assert rows[0]["system"] == "mujoco"
    assert rows[0]["J0"] == m["J0"]
    # the bag's J series may miss samples under load (recorder), the metrics agree loosely
    assert rows[0]["J_tail_mean"] == pytest.approx(m["J_tail_mean"], rel=0.05)


def test_realtime_mode_over_dds(spawn):
    """mujoco_sim in realtime mode (wall clock, fixed dt substeps), driven by the controller."""
    p = escvs_run(spawn, [MJ_QUAD, "--realtime", "--duration", "2"], timeout_s=150.0)
    assert p.returncode == 0, p.stderr
    m = json.loads(p.stdout)
    assert m["run"]["mode"] == "realtime" and m["system"] == "mujoco"
    assert m["completed"] is True and m["samples"] > 300       # J and state every timer tick
    assert m["uhat_peak"] is not None and m["uhat_peak"] > 0.0
    assert m["J0"] == pytest.approx(MujocoPlant(mj_values(MJ_QUAD)).objective(), rel=1e-12)


def test_ros2_control_shaped_loop_in_realtime(spawn, ros_probe, tmp_path):
    """Controller with command_type float64_multi_array -> mujoco_sim (realtime) reading the
    Float64MultiArray on actuator_array_topic: the body moves only through those commands; an
    array of the wrong length is rejected with the reason."""
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    doc = yaml.safe_load(MJ_QUAD.read_text())
    ctrl = dict(doc["escvs_controller"]["ros__parameters"], command_type="float64_multi_array",
                joints=["tau_x", "tau_y", "tau_z"], command_topic="effort_controller/commands",
                j_topic="J_true")
    plant = dict(doc["mujoco_sim"]["ros__parameters"], mode="realtime", duration_s=0.0,
                 actuator_array_topic="effort_controller/commands")
    pf = tmp_path / "rt.yaml"
    pf.write_text(yaml.safe_dump({"/**/escvs_controller": {"ros__parameters": ctrl},
                                  "/**/mujoco_sim": {"ros__parameters": plant}}))
    st = ros_probe.subscribe(JointState, "mujoco_sim/state")
    cmd = ros_probe.subscribe(Float64MultiArray, "effort_controller/commands")
    pm = spawn.plant("mujoco", "--params-file", str(pf), clock=False, name="mujoco_rt")
    assert ros_probe.spin_until(lambda: len(st) > 0, 30.0), spawn.stderr(pm)
    names = list(st.last.name)
    iw = [names.index(n) for n in ("root.wx", "root.wy", "root.wz")]
    assert all(st.last.position[i] == 0.0 for i in iw)           # no command yet: at rest
    pc = spawn.node("escvs_ros.nodes.controller", "--params-file", str(pf), clock=False)
    assert ros_probe.spin_until(lambda: len(cmd) > 50, 30.0), spawn.stderr(pc)
    assert len(cmd.last.data) == 3
    assert ros_probe.spin_until(lambda: any(st.last.position[i] != 0.0 for i in iw), 10.0), spawn.stderr(pm)
    bad = ros_probe.publisher(Float64MultiArray, "effort_controller/commands")
    assert ros_probe.wait_matched(bad), spawn.stderr(pm)
    # volatile: a sample sent before the plant has matched this writer is lost, so send until it answers
    rejected = "actuator array rejected: 2 entries, expected 3"
    feed_until_answered(ros_probe, lambda: bad.publish(Float64MultiArray(data=[1.0, 2.0])),
                        lambda: rejected in spawn.stderr(pm), what="the plant never rejected the array")
    assert spawn.stop(pc) == 0 and spawn.stop(pm) == 0


def test_actuator_array_topic_refused_in_lockstep(spawn, tmp_path):
    values = mj_values(MJ_QUAD, actuator_array_topic="effort_controller/commands")
    pf = tmp_path / "ls.yaml"
    pf.write_text(yaml.safe_dump({"/**/mujoco_sim": {"ros__parameters": values}}))
    p = spawn.plant("mujoco", "--params-file", str(pf), clock=False, name="ls")
    spawn.assert_config_error(p, ["actuator_array_topic", "lockstep"])


MJ_COMPOSED = REPO / "config" / "mujoco_quad_composed.yaml"


def _composed_plant_file(tmp_path: Path, **over) -> Path:
    doc = yaml.safe_load(MJ_COMPOSED.read_text())
    plant = dict(doc["mujoco_sim"]["ros__parameters"], mode="realtime", duration_s=0.0, **over)
    pf = tmp_path / "composed_plant.yaml"
    pf.write_text(yaml.safe_dump({"/**/mujoco_sim": {"ros__parameters": plant}}))
    return pf


def test_realtime_gate_counts_one_robot_output_not_odom_plus_imu(spawn, ros_probe, tmp_path):
    """publish_j false: the start gate counts the readers of the busier of odom and imu. One
    reader holding both (a recorder) is one, not two: the run must not start before the chain's
    head (the objective node on odom) is matched (it started seconds before its first J)."""
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import Imu, JointState

    pf = _composed_plant_file(tmp_path, start_on_command=False, start_j_subscribers=2,
                              start_state_subscribers=1)
    st = ros_probe.subscribe(JointState, "mujoco_sim/state")
    ros_probe.subscribe(Odometry, "odom")
    ros_probe.subscribe(Imu, "imu")
    pm = spawn.plant("mujoco", "--params-file", str(pf), clock=False, name="gate")
    assert spawn.wait_stderr(pm, "waiting to start (odom or imu subscribers 1/2", 30.0), spawn.stderr(pm)
    assert "realtime: started" not in spawn.stderr(pm) and len(st) == 0
    ros_probe.subscribe(Odometry, "odom")                     # the chain's head
    assert spawn.wait_stderr(pm, "realtime: started", 30.0), spawn.stderr(pm)
    assert ros_probe.spin_until(lambda: len(st) > 0, 30.0)
    assert spawn.stop(pm) == 0


def test_start_on_command_holds_publishing_telemetry_until_the_first_command(spawn, ros_probe, tmp_path):
    """start_on_command: matched, the plant holds the initial state publishing odom (stamped now,
    the initial attitude) and no ~/state; the first command starts the run."""
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    pf = _composed_plant_file(tmp_path, start_j_subscribers=1, start_state_subscribers=1)
    assert yaml.safe_load(pf.read_text())["/**/mujoco_sim"]["ros__parameters"]["start_on_command"] is True
    st = ros_probe.subscribe(JointState, "mujoco_sim/state")
    od = ros_probe.subscribe(Odometry, "odom")
    pm = spawn.plant("mujoco", "--params-file", str(pf), clock=False, name="hold")
    assert ros_probe.spin_until(lambda: len(od) > 20, 30.0), spawn.stderr(pm)
    assert "until the first command (start_on_command)" in spawn.stderr(pm)
    assert len(st) == 0 and "realtime: started" not in spawn.stderr(pm)
    qw, qx, qy, qz = yaml.safe_load(MJ_COMPOSED.read_text())["mujoco_sim"]["ros__parameters"]["qpos0"][3:7]
    o = od.last.pose.pose.orientation
    assert (o.w, o.x, o.y, o.z) == pytest.approx((qw, qx, qy, qz), abs=1e-12)   # held
    s = [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in list(od.msgs)[-20:]]
    assert all(b > a for a, b in zip(s, s[1:]))                                 # stamped now
    cmd = ros_probe.publisher(Float64MultiArray, "forward_torque_controller/commands")
    assert ros_probe.wait_matched(cmd), spawn.stderr(pm)
    feed_until_answered(ros_probe, lambda: cmd.publish(Float64MultiArray(data=[0.0, 0.0, 0.0])),
                        lambda: "realtime: started" in spawn.stderr(pm), what="the plant never started")
    assert ros_probe.spin_until(lambda: len(st) > 0, 30.0), spawn.stderr(pm)
    assert spawn.stop(pm) == 0
