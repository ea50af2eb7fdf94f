# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Objective node ``objective``: J (std_msgs/Float64) from a robot's own pose messages.

A real robot does not publish J; it publishes odometry, poses and IMU data. This node turns one
such input into the objective the controller minimises, so the controller composes with an
existing stack (``objective -> [delay_injector -> noise_injector ->] controller``; the injectors
sit after it unchanged).

Parameters: :data:`escvs_ros.schemas.objective.OBJECTIVE_SCHEMA` (declared with descriptors and
ranges; the targets, weights, ``frame_id``, ``max_age_s`` and ``quat_tolerance`` may change at
run time, validated as a whole, a refused request keeps the old values).

Topics (relative names, remappable)
    ``input_topic`` (in, default ``odom``): ``input_type`` = ``odometry`` (nav_msgs/Odometry,
        ``pose.pose``), ``pose`` (geometry_msgs/PoseStamped), ``pose_with_covariance``
        (geometry_msgs/PoseWithCovarianceStamped, ``pose.pose``) or ``imu`` (sensor_msgs/Imu,
        ``orientation`` only).
    ``output_topic`` (out, default ``J_true``): one J per input message, computed at once.
        ``J = sum_i weights[i] * term_i`` over ``terms`` (``position``: ``|p - target_position|^2``;
        ``orientation``: ``|vec(conj(Qd) (x) Q)|^2``, Qd = ``target_quat``; ``euler``: squared
        3-2-1 Euler-angle error to ``target_euler``), the formulas of
        :mod:`plant_sims.mujoco_objectives` (one implementation).
    ``goal_topic`` (in, default ``goal_pose``, geometry_msgs/PoseStamped): a goal sets
        ``target_position``, ``target_quat`` and ``target_euler`` (the goal orientation's 3-2-1
        angles) through the parameter interface (so ``ros2 param get`` shows them). A goal in
        another frame than ``frame_id`` (when set), or with a non-finite value or a non-unit
        quaternion, is refused with a warning.

Bad input never gives a wrong number: J = NaN (which the controller's input guard rejects:
the law holds its last good J, then the safe output after ``j_timeout_s``) and one error line
per kind every 5 s, for: a non-finite field, a quaternion whose norm is off by more than
``quat_tolerance`` (within it the quaternion is normalised), an Imu without orientation
(``orientation_covariance[0] == -1``), a ``header.frame_id`` other than ``frame_id`` (when
set), and a stale stamp (``max_age_s`` > 0: a stamp of zero, older than ``max_age_s`` on the
node clock, or that far in the future). Counts are in the node's ``~/rejected`` log lines.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Sequence
from typing import Any

from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import Imu
from std_msgs.msg import Float64

from escvs_ros.ros.node_params import add_validated_param_callback, declare_schema
from escvs_ros.ros.qos import J_QOS, TELEMETRY_QOS, reliable_volatile
from escvs_ros.ros.spin import run_node
from escvs_ros.schemas.objective import NODE_NAME, OBJECTIVE_SCHEMA, ObjectiveConfig
from plant_sims.mujoco_objectives import euler321, quat_error_vec_sq

MSG_TYPES = {"odometry": Odometry, "pose": PoseStamped, "pose_with_covariance": PoseWithCovarianceStamped,
             "imu": Imu}
#: Input QoS: reliable, keep_last(5): a node that falls behind drops the oldest poses instead of
#: working through a backlog (a J computed from an old pose is the wrong number; max_age_s flags it).
INPUT_QOS = reliable_volatile(5)
#: Each kind of bad input is logged at most once per this long [s, steady clock].
LOG_EVERY_S = 5.0


class BadInputError(ValueError):
    """An input that gives no J (the message says why)."""

    def __init__(self, kind: str, message: str) -> None:
        super().__init__(message)
        self.kind = kind


def unit_quaternion(q_xyzw: Sequence[float], tolerance: float) -> tuple[float, float, float, float]:
    """``q`` normalised, if finite and its norm is within ``tolerance`` of 1.

    Raises:
        BadInputError: non-finite, or the norm is off by more than ``tolerance``.
    """
    if not all(math.isfinite(c) for c in q_xyzw):
        raise BadInputError("nonfinite_orientation", f"non-finite orientation {tuple(q_xyzw)}")
    n = math.sqrt(sum(c * c for c in q_xyzw))
    if abs(n - 1.0) > tolerance:
        raise BadInputError("quaternion", f"orientation quaternion of norm {n:.6g} (tolerance {tolerance:g}): "
                       "not a rotation")
    x, y, z, w = q_xyzw
    return (x / n, y / n, z / n, w / n)


class PoseObjective:
    """J of a pose: the weighted sum of the configured terms (ROS-free)."""

    def __init__(self, cfg: ObjectiveConfig) -> None:
        v = cfg.values
        self.terms = cfg.terms
        self.weights = cfg.weights
        self.target_position = tuple(v["target_position"])
        self.target_quat = tuple(v["target_quat"])
        self.target_euler = tuple(v["target_euler"])
        self.needs_position = "position" in self.terms

    def term(self, kind: str, p: Sequence[float] | None, q_xyzw: Sequence[float]) -> float:
        """One term's value at position ``p`` (or None) and unit quaternion ``q`` (x, y, z, w)."""
        x, y, z, w = q_xyzw
        if kind == "orientation":
            return quat_error_vec_sq((w, x, y, z), self.target_quat)
        if kind == "euler":
            psi, theta, phi = euler321((w, x, y, z))
            a, b, c = (psi - self.target_euler[0], theta - self.target_euler[1], phi - self.target_euler[2])
            return a * a + b * b + c * c
        assert p is not None
        d = [p[i] - self.target_position[i] for i in range(3)]
        return d[0] * d[0] + d[1] * d[1] + d[2] * d[2]

    def __call__(self, p: Sequence[float] | None, q_xyzw: Sequence[float]) -> float:
        """J at position ``p`` (None for an orientation-only input) and unit quaternion ``q``."""
        if len(self.terms) == 1 and self.weights[0] == 1.0:   # no product: same rounding as the plant
            return self.term(self.terms[0], p, q_xyzw)
        return float(sum(wt * self.term(k, p, q_xyzw) for k, wt in zip(self.terms, self.weights)))


class ObjectiveNode(Node):
    """J from Odometry / PoseStamped / PoseWithCovarianceStamped / Imu (see the module docstring)."""

    def __init__(self, node_name: str = NODE_NAME, **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        try:
            values = declare_schema(self, OBJECTIVE_SCHEMA)
            self._apply(ObjectiveConfig.from_values(values))
            self._clock = self.get_clock()
            self._out = Float64()
            self.rejected: dict[str, int] = {}
            self._log_last: dict[str, float] = {}
            kind = values["input_type"]
            self._input = kind
            self._pub = self.create_publisher(Float64, values["output_topic"], J_QOS)
            self._sub = self.create_subscription(MSG_TYPES[kind], values["input_topic"], self._on_input,
                                                 INPUT_QOS)
            self._goal_sub = (self.create_subscription(PoseStamped, values["goal_topic"], self._on_goal,
                                                       TELEMETRY_QOS) if values["goal_topic"] else None)
            self._params = add_validated_param_callback(
                self, OBJECTIVE_SCHEMA, lambda upd: self._apply(upd.checked), ObjectiveConfig.from_values,
                values=values)
            self.get_logger().info(
                f"objective: {values['input_topic']} ({kind}) -> {values['output_topic']}, J = "
                + " + ".join(f"{w:g}*{t}" for t, w in zip(self.config.terms, self.config.weights))
                + (f", goals on {values['goal_topic']}" if values["goal_topic"] else ""))
        except BaseException:
            self.destroy_node()
            raise

    def _apply(self, cfg: ObjectiveConfig) -> None:
        self.config = cfg
        self.objective = PoseObjective(cfg)

    # ------------------------------------------------------------------ input
    def _pose_of(self, msg: Any) -> tuple[Any, Any | None, Any]:
        """(header, position or None, orientation) of an input message."""
        if self._input == "imu":
            if msg.orientation_covariance[0] == -1.0:
                raise BadInputError("no_orientation", "sensor_msgs/Imu without orientation "
                               "(orientation_covariance[0] = -1)")
            return msg.header, None, msg.orientation
        pose = msg.pose if self._input == "pose" else msg.pose.pose
        return msg.header, pose.position, pose.orientation

    def _check_header(self, header: Any) -> None:
        v = self.config.values
        want = v["frame_id"]
        if want and header.frame_id != want:
            raise BadInputError("frame", f"input in frame {header.frame_id!r}, expected {want!r} (frame_id)")
        max_age = v["max_age_s"]
        if max_age > 0.0:
            stamp = header.stamp.sec * 1_000_000_000 + header.stamp.nanosec
            if stamp == 0:
                raise BadInputError("no_stamp", "input without a stamp (header.stamp = 0)")
            age = (self._clock.now().nanoseconds - stamp) / 1e9
            if abs(age) > max_age:
                what = "old" if age > 0 else "in the future"
                raise BadInputError("stale" if age > 0 else "future",
                               f"input stamp {abs(age):.3f} s {what} (max_age_s = {max_age:g})")

    def evaluate(self, msg: Any) -> float:
        """J of one input message.

        Raises:
            BadInputError: the message gives no J (reason in the message).
        """
        header, position, o = self._pose_of(msg)
        self._check_header(header)
        q = unit_quaternion((o.x, o.y, o.z, o.w), self.config.values["quat_tolerance"])
        p = None
        if self.objective.needs_position:
            p = (position.x, position.y, position.z)
            if not all(math.isfinite(c) for c in p):
                raise BadInputError("nonfinite_position", f"non-finite position {p}")
        return self.objective(p, q)

    def _on_input(self, msg: Any) -> None:
        try:
            j = self.evaluate(msg)
        except BadInputError as exc:
            j = math.nan
            n = self.rejected[exc.kind] = self.rejected.get(exc.kind, 0) + 1
            if self._log_due(exc.kind):
                self.get_logger().error(f"{exc}: publishing J = NaN ({n} such input(s) so far)")
        self._out.data = j
        self._pub.publish(self._out)

    def _log_due(self, key: str) -> bool:
        now = time.monotonic()
        if now - self._log_last.get(key, -math.inf) < LOG_EVERY_S:
            return False
        self._log_last[key] = now
        return True

    # ------------------------------------------------------------------ goal
    def _on_goal(self, msg: PoseStamped) -> None:
        v = self.config.values
        p, o = msg.pose.position, msg.pose.orientation
        try:
            if v["frame_id"] and msg.header.frame_id != v["frame_id"]:
                raise BadInputError("frame", f"goal in frame {msg.header.frame_id!r}, expected {v['frame_id']!r}")
            pos = [float(p.x), float(p.y), float(p.z)]
            if not all(math.isfinite(c) for c in pos):
                raise BadInputError("nonfinite", f"non-finite goal position {pos}")
            q = unit_quaternion((o.x, o.y, o.z, o.w), v["quat_tolerance"])
        except BadInputError as exc:
            self.get_logger().warning(f"goal refused: {exc}")
            return
        x, y, z, w = q
        euler = list(euler321((w, x, y, z)))
        res = self.set_parameters_atomically([
            Parameter("target_position", Parameter.Type.DOUBLE_ARRAY, pos),
            Parameter("target_quat", Parameter.Type.DOUBLE_ARRAY, list(q)),
            Parameter("target_euler", Parameter.Type.DOUBLE_ARRAY, euler)])
        if not res.successful:
            self.get_logger().warning(f"goal refused: {res.reason}")
        else:
            self.get_logger().info(f"goal: position {pos}, orientation (x, y, z, w) {list(q)}")


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point: ``objective --ros-args -p input_type:=odometry -p terms:=[euler]``."""
    return run_node(ObjectiveNode, argv=argv, schema=OBJECTIVE_SCHEMA)


if __name__ == "__main__":
    sys.exit(main())
