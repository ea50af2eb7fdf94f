# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Quadcopter attitude (paper section 3.2, Table 2).

Dynamics (body frame, diagonal inertia, linear rotational drag; the paper's later line with
``- k_r W`` inside the bracket has a sign slip -- drag damps)::

    I W' = -(W x I W) - k_r W + tau
    [psi' theta' phi'] = 1/cos(theta) [[0, s(phi), c(phi)],
                                        [0, c(phi) c(theta), -s(phi) c(theta)],
                                        [c(theta), s(phi) s(theta), c(phi) s(theta)]] W

3-2-1 Euler angles (psi yaw, theta pitch, phi roll). The kinematics are singular at
theta = +-90 deg: the simulation stops with :class:`escvs_ros.errors.SingularityError`
(cos theta < 1e-3, also when a step jumps across), never with NaN.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from escvs_ros.schemas.params import ParamSpec, Schema
from plant_sims import kernels
from plant_sims.base import COMMON_SPECS, Plant, finite, nonneg, positive, vec


def _not_singular(v: list[float]) -> str | None:
    if not all(math.isfinite(x) for x in v):
        return "must be finite"
    if math.cos(v[1]) < kernels.COS_THETA_MIN:
        return "theta must lie in (-90, 90) deg: the 3-2-1 kinematics are singular at +-90 deg"
    return None


SCHEMA = Schema(
    node="quadcopter_sim",
    specs=(
        ParamSpec("inertia", "double_array", None, "inertia diag [Ixx, Iyy, Izz] [kg m^2]",
                  length=3, check=positive),
        ParamSpec("k_r", "double_array", None, "rotational drag diag [kr1, kr2, kr3] [N m s/rad]",
                  length=3, check=nonneg),
        ParamSpec("euler0", "double_array", None, "initial 3-2-1 Euler angles [psi, theta, phi] [rad]",
                  length=3, check=_not_singular),
        ParamSpec("euler_desired", "double_array", [0.0, 0.0, 0.0],
                  "desired Euler angles [psi_d, theta_d, phi_d] [rad]", length=3, check=finite),
        ParamSpec("omega0", "double_array", [0.0, 0.0, 0.0], "initial body rates [p, q, r] [rad/s]",
                  length=3, check=finite),
        *COMMON_SPECS,
    ),
)


class Quadcopter(Plant):
    """Quadcopter attitude dynamics with rotational drag."""

    NAME = "quadcopter"
    NODE_NAME = "quadcopter_sim"
    PLANT_ID = kernels.QUADCOPTER
    STATE_NAMES = ("psi", "theta", "phi", "p", "q", "r")
    STATE_UNITS = ("rad", "rad", "rad", "rad/s", "rad/s", "rad/s")
    INPUT_AXES = ("torque.x", "torque.y", "torque.z")
    SCHEMA = SCHEMA

    def _build(self, v: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray]:
        p = np.concatenate([vec(v, "inertia"), vec(v, "k_r"), vec(v, "euler_desired")])
        x0 = np.concatenate([vec(v, "euler0"), vec(v, "omega0")])
        return p, x0

    def singularity_message(self, x: np.ndarray, t_s: float) -> str:
        return (f"quadcopter: the pitch angle theta reached the 3-2-1 Euler-angle singularity at +-90 deg "
                f"(cos theta < {kernels.COS_THETA_MIN}) within the RK4 step starting at t = {t_s:.6f} s "
                f"(at the start of that step theta = {math.degrees(x[1]):.3f} deg, q = {x[4]:.4g} rad/s); "
                "the attitude cannot be propagated in these coordinates")

    def optimum_config(self) -> np.ndarray:
        return self.p[6:9].copy()
