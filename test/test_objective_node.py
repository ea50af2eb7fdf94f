# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The ``objective`` node over DDS: J from Odometry / PoseStamped / PoseWithCovarianceStamped /
Imu, every term against values worked out by hand, its bad inputs (J = NaN with an error,
never a wrong number), run-time targets, the goal topic and start-up errors.

Hand values: a rotation by angle a about one axis has the quaternion (axis*sin(a/2), cos(a/2));
the error quaternion of two rotations about the same axis is the rotation by their difference,
so the orientation term is sin^2((a - a_d)/2); a rotation about z alone has the 3-2-1 angles
(psi, theta, phi) = (a, 0, 0), about x alone (0, 0, a).
"""

from __future__ import annotations

import math

import pytest
from conftest import REPO
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped
from nav_msgs.msg import Odometry
from sensor_msgs.msg import Imu
from std_msgs.msg import Float64

MODULE = "escvs_ros.nodes.objective"


def rot(axis: str, a: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of the rotation by ``a`` about ``axis``."""
    s, c = math.sin(0.5 * a), math.cos(0.5 * a)
    return {"x": (s, 0.0, 0.0, c), "y": (0.0, s, 0.0, c), "z": (0.0, 0.0, s, c)}[axis]


def fill(msg, probe, *, p=(0.0, 0.0, 0.0), q=(0.0, 0.0, 0.0, 1.0), frame="world", stamp_ns=None):
    """Set header, position and orientation of any of the four input messages."""
    msg.header.frame_id = frame
    now = probe.node.get_clock().now().nanoseconds if stamp_ns is None else stamp_ns
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(now, 1_000_000_000)
    if isinstance(msg, Imu):
        o = msg.orientation
    else:
        pose = msg.pose if isinstance(msg, PoseStamped) else msg.pose.pose
        pose.position.x, pose.position.y, pose.position.z = p
        o = pose.orientation
    o.x, o.y, o.z, o.w = q
    return msg


class Channel:
    """One objective node's input publisher and J subscription, with a blocking round trip."""

    def __init__(self, probe, msg_type, topic: str, out_topic: str) -> None:
        self.probe, self.msg_type = probe, msg_type
        self.pub = probe.publisher(msg_type, topic)
        self.out = probe.subscribe(Float64, out_topic)

    def wait(self) -> None:
        assert self.probe.wait_matched(self.pub, self.out, timeout=30.0), "objective node did not appear"

    def ask(self, **kw) -> float:
        n = len(self.out)
        self.pub.publish(fill(self.msg_type(), self.probe, **kw))
        assert self.probe.spin_until(lambda: len(self.out) > n, 5.0), "no J for the input"
        return self.out.last.data

    def send(self, msg) -> float:
        n = len(self.out)
        self.pub.publish(msg)
        assert self.probe.spin_until(lambda: len(self.out) > n, 5.0), "no J for the input"
        return self.out.last.data


def start(spawn, name: str, *params: str):
    args = ["-r", f"__node:={name}"]
    for p in params:
        args += ["-p", p]
    return spawn.node(MODULE, *args, clock=False)


def test_every_input_type_and_term_against_hand_values(spawn, ros_probe):
    start(spawn, "obj_odom", "input_type:=odometry", "input_topic:=odom", "output_topic:=J_odom",
          "terms:=[position, euler]", "weights:=[2.0, 0.5]", "target_position:=[1.0, 0.0, -1.0]")
    start(spawn, "obj_pose", "input_type:=pose", "input_topic:=pose", "output_topic:=J_pose",
          "terms:=[orientation]", f"target_quat:={list(rot('z', 0.5))}")
    start(spawn, "obj_pwc", "input_type:=pose_with_covariance", "input_topic:=pwc", "output_topic:=J_pwc",
          "terms:=[position, orientation]", "weights:=[1.0, 4.0]")
    start(spawn, "obj_imu", "input_type:=imu", "input_topic:=imu", "output_topic:=J_imu",
          "terms:=[euler]", "target_euler:=[0.0, 0.0, 0.2]")
    odom = Channel(ros_probe, Odometry, "odom", "J_odom")
    pose = Channel(ros_probe, PoseStamped, "pose", "J_pose")
    pwc = Channel(ros_probe, PoseWithCovarianceStamped, "pwc", "J_pwc")
    imu = Channel(ros_probe, Imu, "imu", "J_imu")
    for c in (odom, pose, pwc, imu):
        c.wait()

    # odometry, 2 |p - (1, 0, -1)|^2 + 0.5 (psi^2 + theta^2 + phi^2)
    assert odom.ask(p=(1.0, 0.0, -1.0)) == 0.0
    assert odom.ask(p=(2.0, 2.0, 1.0)) == pytest.approx(2.0 * (1 + 4 + 4), rel=1e-12)
    assert odom.ask(p=(1.0, 0.0, -1.0), q=rot("z", 0.3)) == pytest.approx(0.5 * 0.09, rel=1e-12)
    assert odom.ask(p=(1.0, 1.0, -1.0), q=rot("x", -0.4)) == pytest.approx(2.0 + 0.5 * 0.16, rel=1e-12)
    # pose, |vec(Qe)|^2 to Qd = rot z 0.5
    assert pose.ask(q=rot("z", 0.5)) == pytest.approx(0.0, abs=1e-15)
    assert pose.ask(q=rot("z", 0.2)) == pytest.approx(math.sin(0.15) ** 2, rel=1e-12)
    assert pose.ask(p=(5.0, 5.0, 5.0), q=rot("z", 0.5 - 2 * math.pi)) == pytest.approx(0.0, abs=1e-15)  # -Qd
    # pose with covariance, |p|^2 + 4 |vec(Q)|^2
    assert pwc.ask(p=(0.0, 3.0, 4.0), q=rot("y", 1.0)) == pytest.approx(25.0 + 4.0 * math.sin(0.5) ** 2,
                                                                        rel=1e-12)
    # imu, 3-2-1 angles to (0, 0, 0.2)
    assert imu.ask(q=rot("x", 0.2)) == pytest.approx(0.0, abs=1e-15)
    assert imu.ask(q=rot("x", -0.3)) == pytest.approx(0.25, rel=1e-12)
    assert imu.ask(q=rot("z", 0.1)) == pytest.approx(0.01 + 0.04, rel=1e-12)
    no_orientation = fill(Imu(), ros_probe, q=rot("z", 0.1))
    no_orientation.orientation_covariance[0] = -1.0
    assert math.isnan(imu.send(no_orientation))


def test_bad_inputs_give_nan_with_an_error(spawn, ros_probe):
    node = start(spawn, "obj_bad", "input_type:=odometry", "terms:=[position, orientation]",
                 "frame_id:=world", "max_age_s:=0.5", "quat_tolerance:=0.001")
    odom = Channel(ros_probe, Odometry, "odom", "J_true")
    odom.wait()
    now = ros_probe.node.get_clock().now().nanoseconds
    assert odom.ask(p=(1.0, 0.0, 0.0)) == 1.0
    # within the tolerance the quaternion is normalised: the same J as the unit one
    f = 1.0 + 5e-4
    q = rot("z", 0.6)
    assert odom.ask(q=tuple(f * c for c in q)) == pytest.approx(math.sin(0.3) ** 2, rel=1e-12)
    cases = {
        "frame": dict(frame="odom"),
        "non-finite position": dict(p=(math.nan, 0.0, 0.0)),
        "infinite orientation": dict(q=(0.0, 0.0, math.inf, 1.0)),
        "unnormalised": dict(q=tuple(1.1 * c for c in q)),
        "zero quaternion": dict(q=(0.0, 0.0, 0.0, 0.0)),
        "stale": dict(stamp_ns=now - 2_000_000_000),
        "future": dict(stamp_ns=now + 60_000_000_000),
        "no stamp": dict(stamp_ns=0),
    }
    for what, kw in cases.items():
        assert math.isnan(odom.ask(**kw)), what
    # a good input after the bad ones is exact again
    assert odom.ask(p=(0.0, 2.0, 0.0)) == 4.0
    err = spawn.stderr(node)
    for words in ("frame 'odom', expected 'world'", "non-finite position", "non-finite orientation",
                  "norm 1.1", "s old (max_age_s = 0.5)", "in the future", "without a stamp"):
        assert words in err, words
    assert "J = NaN" in err


def test_run_time_targets_goal_topic_and_refusals(spawn, ros_probe):
    start(spawn, "obj_goal", "input_type:=pose", "input_topic:=pose", "terms:=[position, euler]",
          "frame_id:=map", "max_age_s:=0.0")
    pose = Channel(ros_probe, PoseStamped, "pose", "J_true")
    goal = ros_probe.publisher(PoseStamped, "goal_pose")
    pose.wait()
    assert pose.ask(p=(1.0, 0.0, 0.0), frame="map") == 1.0
    res = ros_probe.set_parameters("obj_goal", {"target_position": [1.0, 0.0, 0.0]})
    assert res[0].successful
    assert pose.ask(p=(1.0, 0.0, 0.0), frame="map") == 0.0
    # refused: a non-unit quaternion, a weight count that does not match the terms
    res = ros_probe.set_parameters("obj_goal", {"target_quat": [0.0, 0.0, 0.0, 2.0]})
    assert not res[0].successful and "unit quaternion" in res[0].reason
    res = ros_probe.set_parameters("obj_goal", {"weights": [1.0, 2.0, 3.0]})
    assert not res[0].successful and "3 entries for 2 terms" in res[0].reason
    res = ros_probe.set_parameters("obj_goal", {"terms": ["position"]})
    assert not res[0].successful and "cannot be changed at run time" in res[0].reason

    # a goal in the node's frame moves both targets; the euler target is the goal's 3-2-1 angles
    assert ros_probe.wait_matched(goal)
    g = fill(PoseStamped(), ros_probe, p=(0.0, 0.0, 2.0), q=rot("z", 0.4), frame="map")
    goal.publish(g)
    assert ros_probe.spin_until(
        lambda: ros_probe.get_parameters("obj_goal", ["target_position"])["target_position"] == [0.0, 0.0, 2.0],
        10.0)
    vals = ros_probe.get_parameters("obj_goal", ["target_euler", "target_quat"])
    assert vals["target_euler"] == pytest.approx([0.4, 0.0, 0.0], abs=1e-12)
    assert vals["target_quat"] == pytest.approx(list(rot("z", 0.4)), abs=1e-15)
    assert pose.ask(p=(0.0, 0.0, 2.0), q=rot("z", 0.4), frame="map") == pytest.approx(0.0, abs=1e-15)
    assert pose.ask(p=(0.0, 0.0, 0.0), q=rot("z", 0.1), frame="map") == pytest.approx(4.0 + 0.09, rel=1e-12)
    # a goal in another frame is refused: the targets stay
    goal.publish(fill(PoseStamped(), ros_probe, p=(9.0, 9.0, 9.0), frame="odom"))
    ros_probe.spin_for(0.5)
    assert ros_probe.get_parameters("obj_goal", ["target_position"])["target_position"] == [0.0, 0.0, 2.0]


@pytest.mark.parametrize("params, words", [
    (["input_type:=imu", "terms:=[position]"], ["'position' needs a pose input"]),
    (["terms:=[euler, euler]"], ["objective.terms", "repeated term"]),
    (["input_type:=laser"], ["objective.input_type", "'laser'"]),
])
def test_start_up_errors(spawn, params, words):
    args = []
    for p in params:
        args += ["-p", p]
    spawn.assert_config_error(spawn.node(MODULE, *args, clock=False), words)


def test_composed_mujoco_plant_publishes_odom_and_imu_and_the_objective_rebuilds_its_j(spawn, ros_probe):
    """config/mujoco_quad_composed.yaml's plant: no J output at all, odom + imu; the objective
    node turns each into the plant's own J (the 3-2-1 Euler error of euler0 while the free body
    holds still: J0 = 0.1745^2 + 0.2618^2 + 0.2094^2), and a Float64MultiArray on the
    forward_command_controller topic turns the body (imu rates grow with the torque's sign)."""
    import sys

    from std_msgs.msg import Float64MultiArray

    from escvs_ros.ros.qos import TELEMETRY_QOS

    params = spawn.ns_params(REPO / "config" / "mujoco_quad_composed.yaml")
    spawn([sys.executable, "-m", "plant_sims.nodes", "mujoco", "--ros-args", "-r", f"__ns:={spawn.namespace}",
           "--params-file", str(params), "-p", "duration_s:=0.0"], name="mujoco_sim")
    spawn.node(MODULE, "--params-file", str(params), "-p", "output_topic:=J_odom", clock=False)
    spawn.node(MODULE, "--params-file", str(params), "-r", "__node:=obj_imu", "-p", "input_type:=imu",
               "-p", "input_topic:=imu", "-p", "output_topic:=J_imu", "-p", "frame_id:=base_link",
               "-p", "terms:=[euler]", clock=False)
    j_odom = ros_probe.subscribe(Float64, "J_odom")
    j_imu = ros_probe.subscribe(Float64, "J_imu")
    imu = ros_probe.subscribe(Imu, "imu", TELEMETRY_QOS)
    cmd = ros_probe.publisher(Float64MultiArray, "forward_torque_controller/commands")
    assert ros_probe.wait_matched(j_odom, j_imu, imu, cmd, timeout=60.0)
    assert ros_probe.spin_until(lambda: len(j_odom) > 20 and len(j_imu) > 20, 30.0)
    j0 = 0.1745 ** 2 + 0.2618 ** 2 + 0.2094 ** 2
    assert j_odom.last.data == pytest.approx(j0, abs=1e-12)
    assert j_imu.last.data == pytest.approx(j0, abs=1e-12)
    assert ros_probe.node.count_publishers(f"{spawn.namespace}/J_true") == 0     # no plant J at all
    m = imu.last
    assert m.header.frame_id == "base_link"
    assert (m.angular_velocity.x, m.linear_acceleration.z) == (0.0, 0.0)         # at rest, no gravity
    # a torque about x as a forward_command_controller delivers it: the body's x rate grows
    n = len(imu)
    assert ros_probe.spin_until(lambda: len(imu) > n + 50 and imu.last.angular_velocity.x > 0.1, 20.0,
                                poll=lambda: cmd.publish(Float64MultiArray(data=[0.05, 0.0, 0.0])))
    assert abs(imu.last.angular_velocity.y) < imu.last.angular_velocity.x
    assert j_odom.last.data != pytest.approx(j0, abs=1e-6)                       # and J follows


def test_escvs_run_plan_starts_the_objective_node_for_a_composed_config(tmp_path):
    """ROS-free: the run plan of config/mujoco_quad_composed.yaml (escvs-run and the launch files)."""
    import yaml

    from escvs_ros.cli.run_plan import make_plan
    from escvs_ros.errors import ConfigError
    from escvs_ros.offline.sim import Experiment

    exp = Experiment.from_files([REPO / "config" / "mujoco_quad_composed.yaml"], duration_s=5.0)
    plan = make_plan(exp, lockstep=False, record_dir=str(tmp_path))
    names = [n.name for n in plan.nodes]
    assert names == ["recorder", "objective", "escvs_controller", "mujoco_sim"]
    obj = next(n for n in plan.nodes if n.name == "objective")
    assert obj.remaps == [("J_true", "J")] and obj.executable == "objective" and plan.plant.remaps == []
    doc = yaml.safe_load(plan.params_yaml)
    assert doc["objective"]["ros__parameters"]["terms"] == ["euler"]
    assert doc["mujoco_sim"]["ros__parameters"]["publish_j"] is False
    # the plant holds its initial state until the chain's head (objective) and the recorder read it
    assert doc["mujoco_sim"]["ros__parameters"]["start_j_subscribers"] == 2
    topics = doc["recorder"]["ros__parameters"]["topics"]
    assert "forward_torque_controller/commands" in topics and "imu" in topics and "J" in topics
    with pytest.raises(ConfigError, match="real time only"):
        make_plan(exp, lockstep=True)
    with pytest.raises(ConfigError, match="objective.weights"):
        bad = tmp_path / "bad.yaml"
        d = yaml.safe_load((REPO / "config" / "mujoco_quad_composed.yaml").read_text())
        d["objective"]["ros__parameters"]["weights"] = [1.0, 2.0]
        bad.write_text(yaml.safe_dump(d))
        make_plan(Experiment.from_files([bad], duration_s=5.0), lockstep=False)
