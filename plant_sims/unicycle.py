# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Acceleration-controlled unicycle with dissipation (paper section 3.3, Table 3).

    W' = -d_W W + tau,   v' = -d_v v + F,   x' = v cos(heading),  y' = v sin(heading),  heading' = W

``tau`` [rad/s^2] and ``F`` [m/s^2] are acceleration commands (unit inertia and mass), applied
as the wrench components torque.z and force.x. J is the squared distance to (x_d, y_d).
The paper gives no initial heading; the default 0 rad is this package's reading.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from escvs_ros.schemas.params import ParamSpec, Schema
from plant_sims import kernels
from plant_sims.base import COMMON_SPECS, Plant, finite

SCHEMA = Schema(
    node="unicycle_sim",
    specs=(
        ParamSpec("d_omega", "double", None, "angular dissipation d_W [1/s]", min=0.0),
        ParamSpec("d_v", "double", None, "linear dissipation d_v [1/s]", min=0.0),
        ParamSpec("position0", "double_array", None, "initial position [x, y] [m]", length=2, check=finite),
        ParamSpec("heading0", "double", 0.0, "initial heading [rad] (not given in the paper)",
                  check=finite),
        ParamSpec("target", "double_array", None, "source position [x_d, y_d] [m]", length=2, check=finite),
        ParamSpec("omega0", "double", 0.0, "initial angular velocity W(0) [rad/s]", check=finite),
        ParamSpec("v0", "double", 0.0, "initial linear velocity v(0) [m/s]", check=finite),
        *COMMON_SPECS,
    ),
)


class Unicycle(Plant):
    """Acceleration-controlled unicycle."""

    NAME = "unicycle"
    NODE_NAME = "unicycle_sim"
    PLANT_ID = kernels.UNICYCLE
    STATE_NAMES = ("x", "y", "heading", "W", "v")
    STATE_UNITS = ("m", "m", "rad", "rad/s", "m/s")
    INPUT_AXES = ("torque.z", "force.x")
    SCHEMA = SCHEMA

    def _build(self, v: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray]:
        p = np.array([v["d_omega"], v["d_v"], *v["target"]], dtype=np.float64)
        x0 = np.array([*v["position0"], v["heading0"], v["omega0"], v["v0"]], dtype=np.float64)
        return p, x0

    def optimum_config(self) -> np.ndarray:
        # any heading is optimal; report the initial heading
        return np.array([self.p[2], self.p[3], self.x0[2]])
