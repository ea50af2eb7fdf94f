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

The terms are compiled (numba): :func:`objective_value` is the one implementation of J, called
by :class:`Objective` (the ``mujoco_sim`` node) and inlined in the offline closed loop
(:mod:`escvs_ros.offline.mujoco_loop`), so both give the same J bit for bit.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numba import njit

#: Objective terms and what they need.
TERMS = ("orientation", "euler", "site_distance")
#: Term codes of the compiled objective (index in :data:`TERMS`).
ORIENTATION, EULER, SITE_DISTANCE = 0, 1, 2


@njit(cache=True, nogil=True)
def _quat_error_vec_sq(q_wxyz: np.ndarray, qd_xyzw: np.ndarray) -> float:
    w, x, y, z = q_wxyz[0], q_wxyz[1], q_wxyz[2], q_wxyz[3]
    d1, d2, d3, d4 = qd_xyzw[0], qd_xyzw[1], qd_xyzw[2], qd_xyzw[3]
    e1 = d4 * x + d3 * y - d2 * z - d1 * w
    e2 = -d3 * x + d4 * y + d1 * z - d2 * w
    e3 = d2 * x - d1 * y + d4 * z - d3 * w
    return e1 * e1 + e2 * e2 + e3 * e3


def quat_error_vec_sq(q_wxyz: Sequence[float], qd_xyzw: Sequence[float]) -> float:
    """``|vec(conj(Qd) (x) Q)|^2`` for ``Q`` scalar first (MuJoCo) and ``Qd`` scalar last (ROS)."""
    return float(_quat_error_vec_sq(np.asarray(q_wxyz, dtype=np.float64), np.asarray(qd_xyzw, dtype=np.float64)))


def euler321(q_wxyz: Sequence[float] | np.ndarray) -> tuple[float, float, float]:
    """3-2-1 Euler angles ``(psi, theta, phi)`` [rad] of a unit quaternion (scalar first) with
    ``q = q_z(psi) q_y(theta) q_x(phi)`` (body -> world)."""
    psi, theta, phi = _euler321(np.asarray(q_wxyz, dtype=np.float64))
    return float(psi), float(theta), float(phi)


@njit(cache=True, nogil=True)
def _euler321(q_wxyz: np.ndarray) -> tuple[float, float, float]:
    w, x, y, z = q_wxyz[0], q_wxyz[1], q_wxyz[2], q_wxyz[3]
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


@njit(cache=True, nogil=True)
def term_value(kind: int, index: int, target: np.ndarray, xquat: np.ndarray, site_xpos: np.ndarray) -> float:
    """One term (code ``kind``) on body / site ``index`` against ``target`` (see :class:`Term`)."""
    if kind == ORIENTATION:
        return _quat_error_vec_sq(xquat[index], target)
    if kind == EULER:
        psi, theta, phi = _euler321(xquat[index])
        a, b, c = psi - target[0], theta - target[1], phi - target[2]
        return a * a + b * b + c * c
    p = site_xpos[index]
    dx, dy, dz = p[0] - target[0], p[1] - target[1], p[2] - target[2]
    return dx * dx + dy * dy + dz * dz


@njit(cache=True, nogil=True)
def objective_value(kinds: np.ndarray, weights: np.ndarray, index: np.ndarray, targets: np.ndarray,
                    single: bool, xquat: np.ndarray, site_xpos: np.ndarray) -> float:
    """J from the forward kinematics ``xquat`` / ``site_xpos`` (``mj_kinematics`` done): the sum
    of ``weights[i] * term i`` from 0 in term order, or, with ``single`` (one term of weight 1,
    the paper's cases), the term itself (no multiplication)."""
    if single:
        return term_value(kinds[0], index[0], targets[0], xquat, site_xpos)
    s = 0.0
    for i in range(kinds.shape[0]):
        s += weights[i] * term_value(kinds[i], index[i], targets[i], xquat, site_xpos)
    return s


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
        target = np.zeros(4)
        target[:len(self.target)] = self.target
        return float(term_value(TERMS.index(self.kind), self.index, target, data.xquat, data.site_xpos))


class Objective:
    """J = sum of weighted :class:`Term` values (:func:`objective_value`).

    ``kinds``, ``weights``, ``index``, ``targets`` (one row of 4 per term, zero-padded) and
    ``single`` are the arguments of :func:`objective_value`.
    """

    def __init__(self, terms: Sequence[Term]) -> None:
        self.terms = tuple(terms)
        n = len(self.terms)
        self.kinds = np.array([TERMS.index(t.kind) for t in self.terms], dtype=np.int64)
        self.weights = np.array([t.weight for t in self.terms], dtype=np.float64)
        self.index = np.array([t.index for t in self.terms], dtype=np.int64)
        self.targets = np.zeros((n, 4))
        for i, t in enumerate(self.terms):
            self.targets[i, :len(t.target)] = t.target
        # one term of weight 1 (the paper's cases): no multiplication, same rounding as the kernels
        self.single = n == 1 and self.terms[0].weight == 1.0

    def __call__(self, data: Any) -> float:
        return float(objective_value(self.kinds, self.weights, self.index, self.targets, self.single,
                                     data.xquat, data.site_xpos))
