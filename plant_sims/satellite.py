# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Satellite attitude with three body-axis reaction wheels (paper section 3.1, Table 1).

Dynamics (body frame, diagonal inertias)::

    I W'      = -W x (I W + I_RW W_RW) - D W + tau_RW
    I_RW W_RW' = -tau_RW
    Q'         = 1/2 Xi(Q) W            (Q = [Q1 Q2 Q3 Q4], scalar last)

``tau_RW`` [N m] is the torque the wheels exert on the body (the physical command). The
total angular momentum ``I W + I_RW W_RW`` is conserved in the inertial frame when D = 0.
J is the squared vector part of the error quaternion ``Qe = M(Qd) Q`` (paper's matrix).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from escvs_ros.schemas.params import ParamSpec, Schema
from plant_sims import kernels
from plant_sims.base import COMMON_SPECS, Plant, finite, nonneg, positive, vec


def _unit_quat(v: list[float]) -> str | None:
    n = math.sqrt(sum(x * x for x in v))
    if not all(math.isfinite(x) for x in v) or n == 0.0:
        return "must be a finite nonzero quaternion"
    if abs(n - 1.0) > 1e-2:
        return f"norm {n:.4f} is not 1 within 1e-2 (it is normalised, but this looks like a typo)"
    return None


SCHEMA = Schema(
    node="satellite_sim",
    specs=(
        ParamSpec("inertia", "double_array", None, "body inertia diag [Ixx, Iyy, Izz] [kg m^2]",
                  length=3, check=positive),
        ParamSpec("wheel_inertia", "double_array", None, "reaction wheel inertias [kg m^2]",
                  length=3, check=positive),
        ParamSpec("damping", "double_array", None, "damping D = diag(d1, d2, d3) [N m s/rad]",
                  length=3, check=nonneg),
        ParamSpec("q0", "double_array", None, "initial attitude quaternion [Q1 Q2 Q3 Q4] (scalar last); "
                  "normalised", length=4, check=_unit_quat),
        ParamSpec("q_desired", "double_array", [0.0, 0.0, 0.0, 1.0], "desired quaternion Qd (scalar last)",
                  length=4, check=_unit_quat),
        ParamSpec("omega0", "double_array", None, "initial body rates [rad/s]", length=3, check=finite),
        ParamSpec("wheel_speed0", "double_array", [0.0, 0.0, 0.0], "initial wheel speeds [rad/s]",
                  length=3, check=finite),
        *COMMON_SPECS,
    ),
)


class Satellite(Plant):
    """Satellite with three reaction wheels."""

    NAME = "satellite"
    NODE_NAME = "satellite_sim"
    PLANT_ID = kernels.SATELLITE
    STATE_NAMES = ("Q1", "Q2", "Q3", "Q4", "Wx", "Wy", "Wz", "Wrw_x", "Wrw_y", "Wrw_z")
    STATE_UNITS = ("", "", "", "", "rad/s", "rad/s", "rad/s", "rad/s", "rad/s", "rad/s")
    INPUT_AXES = ("torque.x", "torque.y", "torque.z")
    SCHEMA = SCHEMA

    def _build(self, v: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray]:
        qd = vec(v, "q_desired")
        qd = qd / np.linalg.norm(qd)
        p = np.concatenate([vec(v, "inertia"), vec(v, "wheel_inertia"), vec(v, "damping"), qd])
        q0 = vec(v, "q0")
        q0 = q0 / np.linalg.norm(q0)
        x0 = np.concatenate([q0, vec(v, "omega0"), vec(v, "wheel_speed0")])
        return p, x0

    @property
    def inertia(self) -> np.ndarray:
        """Body inertia diagonal [kg m^2]."""
        return self.p[0:3].copy()

    @property
    def wheel_inertia(self) -> np.ndarray:
        """Wheel inertias [kg m^2]."""
        return self.p[3:6].copy()

    def angular_momentum_inertial(self, x: np.ndarray | None = None) -> np.ndarray:
        """Total angular momentum (body + wheels) expressed in the inertial frame [N m s]."""
        xx = self.x if x is None else x
        q = xx[0:4]
        h_body = self.p[0:3] * xx[4:7] + self.p[3:6] * xx[7:10]
        return quat_to_matrix(q) @ h_body

    def kinetic_energy(self, x: np.ndarray | None = None) -> float:
        """Kinetic energy of body and wheels [J] (wheel speeds relative to the body frame model)."""
        xx = self.x if x is None else x
        w = xx[4:7]
        wr = xx[7:10]
        return float(0.5 * w @ (self.p[0:3] * w) + 0.5 * wr @ (self.p[3:6] * wr))

    def error_quaternion(self, x: np.ndarray | None = None) -> np.ndarray:
        """Qe = M(Qd) Q (paper's definition, scalar last)."""
        xx = self.x if x is None else x
        d1, d2, d3, d4 = self.p[9:13]
        M = np.array([[d4, d3, -d2, -d1], [-d3, d4, d1, -d2], [d2, -d1, d4, -d3], [d1, d2, d3, d4]])
        return M @ xx[0:4]

    # chart: vector part of Q (Q4 > 0 hemisphere)
    def to_chart(self, g: np.ndarray) -> np.ndarray:
        g = np.asarray(g, dtype=np.float64)
        return (g[0:3] * np.sign(g[3] if g[3] != 0 else 1.0)).copy()

    def from_chart(self, z: np.ndarray) -> np.ndarray:
        z = np.asarray(z, dtype=np.float64)
        return np.concatenate([z, [math.sqrt(max(0.0, 1.0 - float(z @ z)))]])

    def optimum_config(self) -> np.ndarray:
        return self.p[9:13].copy()


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrix body -> inertial of a scalar-last unit quaternion consistent with Q' = 1/2 Xi(Q) W."""
    x, y, z, w = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])
