# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Parameter schema of the ``objective`` node (ROS-free): J from a robot's pose messages.

The node (:mod:`escvs_ros.nodes.objective`) reads one input (nav_msgs/Odometry,
geometry_msgs/PoseStamped, geometry_msgs/PoseWithCovarianceStamped or sensor_msgs/Imu) and
publishes ``J = sum_i w_i * term_i`` (std_msgs/Float64) with the terms

``position``     ``|p - p_d|^2`` [m^2] (not with an Imu input: it carries no position);
``orientation``  ``|vec(conj(Qd) (x) Q)|^2``, the satellite's J (the squared vector part of the
                 error quaternion; 0 at Q = +-Qd);
``euler``        ``(psi - psi_d)^2 + (theta - theta_d)^2 + (phi - phi_d)^2`` with the 3-2-1 Euler
                 angles of Q, the quadcopter's J.

The formulas are those of the MuJoCo plant's objective (:mod:`plant_sims.mujoco_objectives`),
so the same pose gives the same J here and in ``mujoco_sim``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from escvs_ros.errors import ConfigError
from escvs_ros.schemas.params import ParamSpec, Schema, topic_check
from escvs_ros.schemas.process import PROCESS_SPECS

NODE_NAME = "objective"

#: input_type -> message type name (the node maps these to the rclpy classes).
INPUT_TYPES = ("odometry", "pose", "pose_with_covariance", "imu")
#: Objective terms.
TERMS = ("position", "orientation", "euler")
#: Largest accepted | |q| - 1 | of a quaternion given as a parameter.
PARAM_QUAT_TOLERANCE = 1e-6


def _unit_quat(v: list[float]) -> str | None:
    n = math.sqrt(sum(x * x for x in v))
    if not all(math.isfinite(x) for x in v) or abs(n - 1.0) > PARAM_QUAT_TOLERANCE:
        return f"must be a unit quaternion (x, y, z, w) (norm {n:.9g})"
    return None


def _terms_check(v: list[str]) -> str | None:
    return "repeated term" if len(set(v)) != len(v) else None


OBJECTIVE_SCHEMA = Schema(
    node=NODE_NAME,
    specs=(
        ParamSpec("input_type", "string", "odometry",
                  "type of the input: odometry (nav_msgs/Odometry), pose (geometry_msgs/PoseStamped), "
                  "pose_with_covariance (geometry_msgs/PoseWithCovarianceStamped) or imu "
                  "(sensor_msgs/Imu, orientation only)", choices=INPUT_TYPES),
        ParamSpec("input_topic", "string", "odom", "input topic", check=topic_check),
        ParamSpec("output_topic", "string", "J_true", "output J topic (std_msgs/Float64)", check=topic_check),
        ParamSpec("goal_topic", "string", "goal_pose",
                  "geometry_msgs/PoseStamped goal (as nav2's goal_pose): sets target_position and "
                  "target_quat/target_euler; '' = none", check=lambda v: None if not v else topic_check(v)),
        ParamSpec("terms", "string_array", ["orientation"], "objective terms, summed with `weights`: "
                  "position, orientation, euler", choices=TERMS, check=_terms_check),
        ParamSpec("weights", "double_array", [], "weight of each term (empty = 1 each) [-]",
                  allow_empty=True, min=0.0, max=1e12, dynamic=True),
        ParamSpec("target_position", "double_array", [0.0, 0.0, 0.0], "position target p_d [m] "
                  "(in frame_id)", length=3, min=-1e9, max=1e9, dynamic=True),
        ParamSpec("target_quat", "double_array", [0.0, 0.0, 0.0, 1.0], "orientation target Qd "
                  "(x, y, z, w), unit norm", length=4, dynamic=True, check=_unit_quat),
        ParamSpec("target_euler", "double_array", [0.0, 0.0, 0.0], "euler target (psi_d, theta_d, "
                  "phi_d) [rad], 3-2-1 yaw-pitch-roll", length=3, min=-10.0, max=10.0, dynamic=True),
        ParamSpec("frame_id", "string", "", "required header.frame_id of the input and of the goal "
                  "('' = any); a mismatch gives J = NaN and an error", dynamic=True),
        ParamSpec("max_age_s", "double", 0.5, "an input whose header.stamp is older than this on the "
                  "node clock (or unset, or in the future by more than it) gives J = NaN; 0 = no "
                  "check [s]", min=0.0, max=3600.0, dynamic=True),
        ParamSpec("quat_tolerance", "double", 1e-3, "largest accepted | |q| - 1 | of the input "
                  "quaternion (within it q is normalised; beyond it J = NaN) [-]", min=0.0, max=0.5,
                  dynamic=True),
        *PROCESS_SPECS,
    ),
)


@dataclass(frozen=True)
class ObjectiveConfig:
    """Validated configuration of the objective node."""

    values: dict[str, Any]
    terms: tuple[str, ...]
    weights: tuple[float, ...]

    @classmethod
    def from_values(cls, values: Mapping[str, Any]) -> ObjectiveConfig:
        """Validate a section (schema and cross-checks).

        Raises:
            ConfigError: naming the parameter and the reason.
        """
        v = OBJECTIVE_SCHEMA.resolve(values)
        terms = tuple(v["terms"])
        weights = tuple(v["weights"]) or (1.0,) * len(terms)
        if len(weights) != len(terms):
            raise ConfigError(f"parameter '{NODE_NAME}.weights' has {len(weights)} entries for "
                              f"{len(terms)} terms {list(terms)}", parameter="weights")
        if v["input_type"] == "imu" and "position" in terms:
            raise ConfigError(f"parameter '{NODE_NAME}.terms': 'position' needs a pose input; "
                              "sensor_msgs/Imu carries no position (input_type: imu)", parameter="terms")
        return cls(values=v, terms=terms, weights=weights)
