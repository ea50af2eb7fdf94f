# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Objectives J of a MuJoCo model (ROS-free), for :class:`plant_sims.mujoco_plant.MujocoPlant`.

Each term reads the forward kinematics of an ``mujoco.MjData`` (``xquat``, ``site_xpos``; the
caller runs ``mj_kinematics`` first) and returns a scalar >= 0; J is the weighted sum of the
configured terms. The terms reproduce the objectives of the paper's three plants:

``orientation`` (the satellite's J)
    ``|vec(Qe)|^2`` with ``Qe = conj(Qd) (x) Q`` (Hamilton product), ``Q`` the body's
    orientation (body -> world, MuJoCo ``xquat``) and ``Qd`` the target. This is the paper's
    ``Qe = M(Qd) Q`` (``plant_sims.kernels.objective``, satellite) written as a product.
``euler`` (the quadcopter's J)
    ``(psi - psi_d)^2 + (theta - theta_d)^2 + (phi - phi_d)^2`` with the 3-2-1 (yaw-pitch-roll)
    Euler angles of the body's orientation, ``q = q_z(psi) q_y(theta) q_x(phi)``; psi and phi in
    (-pi, pi], theta in [-pi/2, pi/2] (no unwrapping: ``quadcopter_sim`` integrates the angles
    and can leave that range, so the two differ once psi or phi passes +-pi).
``site_distance`` (the unicycle's J)
    ``|p_site - p_target|^2`` [m^2], the squared distance of a site to a target point (world).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

#: Objective terms and what they need.
TERMS = ("orientation", "euler", "site_distance")


def quat_error_vec_sq(q_wxyz: Sequence[float], qd_xyzw: Sequence[float]) -> float:
    """``|vec(conj(Qd) (x) Q)|^2`` for ``Q`` scalar first (MuJoCo) and ``Qd`` scalar last (ROS)."""
    w, x, y, z = q_wxyz
    d1, d2, d3, d4 = qd_xyzw
    e1 = d4 * x + d3 * y - d2 * z - d1 * w
    e2 = -d3 * x + d4 * y + d1 * z - d2 * w
    e3 = d2 * x - d1 * y + d4 * z - d3 * w
    return e1 * e1 + e2 * e2 + e3 * e3


def euler321(q_wxyz: Sequence[float] | np.ndarray) -> tuple[float, float, float]:
    """3-2-1 Euler angles ``(psi, theta, phi)`` [rad] of a unit quaternion (scalar first) with
    ``q = q_z(psi) q_y(theta) q_x(phi)`` (body -> world)."""
    w, x, y, z = q_wxyz
    psi = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    s = 2.0 * (w * y - z * x)
    theta = math.asin(1.0 if s > 1.0 else -1.0 if s < -1.0 else s)
    phi = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    return psi, theta, phi


def euler321_to_quat_wxyz(psi: float, theta: float, phi: float) -> np.ndarray:
    """Unit quaternion (scalar first) of 3-2-1 Euler angles (inverse of :func:`euler321`)."""
    cy, sy = math.cos(0.5 * psi), math.sin(0.5 * psi)
    cp, sp = math.cos(0.5 * theta), math.sin(0.5 * theta)
    cr, sr = math.cos(0.5 * phi), math.sin(0.5 * phi)
    return np.array([cr * cp * cy + sr * sp * sy,
                     sr * cp * cy - cr * sp * sy,
                     cr * sp * cy + sr * cp * sy,
                     cr * cp * sy - sr * sp * cy])


@dataclass(frozen=True)
class Term:
    """One weighted objective term.

    Attributes:
        kind: one of :data:`TERMS`.
        weight: weight in the sum [-].
        index: body id (orientation, euler) or site id (site_distance) in the model.
        target: Qd (x, y, z, w), (psi_d, theta_d, phi_d) [rad] or the target point [m].
    """

    kind: str
    weight: float
    index: int
    target: tuple[float, ...]

    def value(self, data: Any) -> float:
        """The term's value on ``data`` (forward kinematics up to date)."""
        if self.kind == "orientation":
            return quat_error_vec_sq(data.xquat[self.index], self.target)
        if self.kind == "euler":
            psi, theta, phi = euler321(data.xquat[self.index])
            a, b, c = psi - self.target[0], theta - self.target[1], phi - self.target[2]
            return a * a + b * b + c * c
        p = data.site_xpos[self.index]
        dx, dy, dz = p[0] - self.target[0], p[1] - self.target[1], p[2] - self.target[2]
        return dx * dx + dy * dy + dz * dz


class Objective:
    """J = sum of weighted :class:`Term` values."""

    def __init__(self, terms: Sequence[Term]) -> None:
        self.terms = tuple(terms)
        # one term of weight 1 (the paper's cases): no multiplication, same rounding as the kernels
        self._single = self.terms[0] if len(self.terms) == 1 and self.terms[0].weight == 1.0 else None

    def __call__(self, data: Any) -> float:
        if self._single is not None:
            return self._single.value(data)
        return float(sum(t.weight * t.value(data) for t in self.terms))
