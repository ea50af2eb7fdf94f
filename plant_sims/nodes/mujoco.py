# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The ``mujoco_sim`` node: :class:`plant_sims.nodes.node.PlantNode` driving a
:class:`~plant_sims.mujoco_plant.MujocoPlant`.

Everything but the odometry is the generic plant node (lockstep protocol owning ``/clock``,
realtime mode, ``J_true``, ``~/state``, ``~/state_batch``, start gate, re-send/drain: see
:mod:`plant_sims.nodes`). This subclass only publishes ``odom`` for one body of the model:

``odom`` (nav_msgs/Odometry): header.frame_id = ``frame_id`` (world), child_frame_id =
    ``child_frame_id``; pose = the body frame's position and orientation (``xpos``, ``xquat``
    as x, y, z, w); twist = the body's linear and angular velocity in the body frame. The body
    is ``odom_body`` (default: ``objective_body``, else the input ``body``, else the first body
    with a free joint; none: no odometry).

``imu`` (sensor_msgs/Imu, same body): header.frame_id = ``child_frame_id`` (the body frame);
    orientation = the body's orientation in ``frame_id`` (x, y, z, w), angular_velocity = body
    rates, linear_acceleration = specific force in the body frame ``R^T (a - g)`` [m/s^2] (a the
    body's linear acceleration, g the model's gravity); covariances 0 (exact). Published with
    odom, only while it has subscribers.

``publish_j: false`` (realtime only): no J is published -- the node publishes what a robot
would (odom, imu; ``~/state`` for the analysis), and J is built from them downstream (the
``objective`` node, config/mujoco_quad_composed.yaml); the realtime start gate then waits for
``start_j_subscribers`` readers of odom + imu instead of J. With ``actuator_array_topic`` the
node takes std_msgs/Float64MultiArray commands as a ros2_control forward_command_controller
delivers them (``/<controller>/commands``, one entry per input).

Run: ``mujoco_sim --ros-args --params-file config/mujoco_quad.yaml`` or
``python -m plant_sims.nodes mujoco --ros-args ...``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from escvs_ros.errors import ConfigError
from plant_sims.nodes.node import PlantNode


class MujocoPlantNode(PlantNode):
    """Plant node for a MuJoCo model (odometry of one body; optional Float64MultiArray input)."""

    def _setup_lockstep(self, values: dict[str, Any], cmd_type: type) -> None:
        if not values["publish_j"]:
            raise ConfigError("parameter 'mujoco_sim.publish_j' is false in lockstep mode: a lockstep "
                              "step is answered by a command to its J (use mode: realtime)",
                              parameter="publish_j")
        if values["actuator_array_topic"]:
            raise ConfigError("parameter 'mujoco_sim.actuator_array_topic' is set in lockstep mode: a "
                              "Float64MultiArray carries no stamp, lockstep matches commands by stamp "
                              "(use mode: realtime, or leave it empty)", parameter="actuator_array_topic")
        super()._setup_lockstep(values, cmd_type)

    def _setup_realtime(self, values: dict[str, Any], cmd_type: type) -> None:
        super()._setup_realtime(values, cmd_type)
        topic = values["actuator_array_topic"]
        self.rejected_arrays = 0
        if topic:
            from std_msgs.msg import Float64MultiArray

            from escvs_ros.ros.qos import J_QOS

            self._array_sub = self.create_subscription(Float64MultiArray, topic, self._on_array, J_QOS)

    def _on_array(self, msg) -> None:
        """A per-input vector (realtime): applied like a wrench command, or rejected with the reason."""
        data = list(msg.data)
        n = len(self.plant.INPUT_AXES)
        if len(data) != n or not all(np.isfinite(data)):
            self.rejected_arrays += 1
            why = (f"{len(data)} entries, expected {n} ({', '.join(self.plant.input_names)})"
                   if len(data) != n else "non-finite entry")
            self.get_logger().warning(f"actuator array rejected: {why}", throttle_duration_sec=2.0)
            return
        self._command_realtime(data)

    def _setup_telemetry(self, frame_id: str, child: str) -> None:
        self._setup_odom(frame_id, child)
        plant = self.plant
        mj, m = plant._mj, plant.model
        v = plant.values
        name = v["odom_body"] or v["objective_body"] or v["body"]
        self._odom_body = -1
        self._odom_free_dof = -1
        if name:
            b = mj.mj_name2id(m, mj.mjtObj.mjOBJ_BODY, name)
            if b < 0:
                raise ConfigError(f"parameter 'mujoco_sim.odom_body': body {name!r} does not exist",
                                  parameter="odom_body")
            self._odom_body = b
        else:
            for j in range(m.njnt):
                if int(m.jnt_type[j]) == mj.mjtJoint.mjJNT_FREE:
                    self._odom_body = int(m.jnt_bodyid[j])
                    break
        if self._odom_body >= 0:
            b = self._odom_body
            for j in range(m.body_jntadr[b], m.body_jntadr[b] + m.body_jntnum[b]):
                if int(m.jnt_type[j]) == mj.mjtJoint.mjJNT_FREE:
                    self._odom_free_dof = int(m.jnt_dofadr[j])
        self._vel6 = np.zeros(6)
        from sensor_msgs.msg import Imu

        from escvs_ros.ros.qos import TELEMETRY_QOS

        self._imu_msg = Imu()
        self._imu_msg.header.frame_id = child
        self._imu_pub = self.create_publisher(Imu, "imu", TELEMETRY_QOS)
        self._listen_imu = False

    def _refresh_listeners(self) -> None:
        super()._refresh_listeners()
        imu = getattr(self, "_imu_pub", None)
        self._listen_imu = imu is not None and imu.get_subscription_count() > 0
        self._listen_telemetry = self._listen_telemetry or self._listen_imu

    def _robot_readers(self) -> int:
        """Readers of the robot's outputs for the start gate: those of the busier of odom and imu.

        The chain's head (the objective node) reads one of them and a recorder both; a sum would
        let the recorder's two subscriptions open the gate before the objective node is matched
        (the run then starts seconds before its first J)."""
        return max(self._odom_pub.get_subscription_count(), self._imu_pub.get_subscription_count())

    def _readers_status(self, need_j: int, need_state: int) -> str:
        if self._publish_j:
            return super()._readers_status(need_j, need_state)
        return (f"odom or imu subscribers {self._robot_readers()}/{need_j} (publish_j: false), "
                f"~/state(+_batch) subscribers {self._state_subscribers()}/{need_state}")

    def _readers_matched(self, need_j: int, need_state: int) -> bool:
        if self._publish_j:
            return super()._readers_matched(need_j, need_state)
        return self._robot_readers() >= need_j and self._state_subscribers() >= need_state

    def _publish_telemetry(self, sec: int, nsec: int, x: list[float]) -> None:
        if self._odom_body < 0 or not (self._listen_odom or self._listen_imu):
            return
        plant = self.plant
        mj, m, d = plant._mj, plant.model, plant.data
        b = self._odom_body
        od = self._odom_msg
        od.header.stamp.sec, od.header.stamp.nanosec = sec, nsec
        pose = od.pose.pose
        p = d.xpos[b]
        pose.position.x, pose.position.y, pose.position.z = float(p[0]), float(p[1]), float(p[2])
        qw, qx, qy, qz = d.xquat[b]
        o = pose.orientation
        o.x, o.y, o.z, o.w = float(qx), float(qy), float(qz), float(qw)
        tw = od.twist.twist
        if self._odom_free_dof >= 0:                 # free body: qvel = [v world, w body]
            i = self._odom_free_dof
            w = d.qvel[i + 3:i + 6]
            lin = d.xmat[b].reshape(3, 3).T @ d.qvel[i:i + 3]
        else:
            mj.mj_comPos(m, d)
            mj.mj_comVel(m, d)
            mj.mj_objectVelocity(m, d, mj.mjtObj.mjOBJ_BODY, b, self._vel6, 1)
            w, lin = self._vel6[0:3], self._vel6[3:6]
        tw.linear.x, tw.linear.y, tw.linear.z = float(lin[0]), float(lin[1]), float(lin[2])
        tw.angular.x, tw.angular.y, tw.angular.z = float(w[0]), float(w[1]), float(w[2])
        if self._listen_odom:
            self._odom_pub.publish(od)
        if self._listen_imu:
            self._publish_imu(sec, nsec, o, w)

    def _publish_imu(self, sec: int, nsec: int, orientation: Any, w: Any) -> None:
        """sensor_msgs/Imu of the odometry body: orientation, body rates, specific force."""
        plant = self.plant
        m, d = plant.model, plant.data
        b = self._odom_body
        im = self._imu_msg
        im.header.stamp.sec, im.header.stamp.nanosec = sec, nsec
        q = im.orientation
        q.x, q.y, q.z, q.w = orientation.x, orientation.y, orientation.z, orientation.w
        av = im.angular_velocity
        av.x, av.y, av.z = float(w[0]), float(w[1]), float(w[2])
        if self._odom_free_dof >= 0:
            i = self._odom_free_dof
            acc = d.qacc[i:i + 3] - m.opt.gravity
            f = d.xmat[b].reshape(3, 3).T @ acc
        else:
            f = d.xmat[b].reshape(3, 3).T @ (-m.opt.gravity)
        la = im.linear_acceleration
        la.x, la.y, la.z = float(f[0]), float(f[1]), float(f[2])
        self._imu_pub.publish(im)


def describe(node: Any) -> str:  # pragma: no cover - debugging aid
    """One line: model, inputs, objective."""
    p = node.plant
    kinds = [t.kind for t in p.objective_fn.terms]
    return f"{p.model_path.name}: inputs {list(p.input_names)}, objective {kinds}"
