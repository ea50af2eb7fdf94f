# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Compiled dynamics of the three plants (numba), shared by the offline simulator and the nodes.

Every plant is written as ``x = [g, qd]``: configuration ``g`` (attitude or pose) and
generalized velocities ``qd``, with

    g'  = kinematics(g, qd)
    qd' = drift(g, qd) + G tau          (tau: physical input, G: constant input matrix)

which is the paper's ``qdd = f(q, qd) + u`` with ``u = G tau``. The functions dispatch on an
integer plant id so that one compiled simulator loop serves every plant.

State layouts (see the plant classes for names and units):

* satellite (id 0): ``[Q1 Q2 Q3 Q4 | Wx Wy Wz | Wrw_x Wrw_y Wrw_z]`` quaternion scalar last;
  params ``[Ixx Iyy Izz | Irw_x Irw_y Irw_z | d1 d2 d3 | Q1d Q2d Q3d Q4d]``; input wheel
  torques on the body ``tau_RW`` (3).
* quadcopter (id 1): ``[psi theta phi | p q r]`` (3-2-1 Euler angles, body rates); params
  ``[Ixx Iyy Izz | kr1 kr2 kr3 | psi_d theta_d phi_d]``; input body torque (3).
* unicycle (id 2): ``[x y heading | W v]``; params ``[d_W d_v x_d y_d]``; input ``[tau F]``
  (angular and linear acceleration commands: unit inertia and mass).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

SATELLITE = 0
QUADCOPTER = 1
UNICYCLE = 2

#: (state size, configuration size, input size) per plant id.
DIMS = {SATELLITE: (10, 4, 3), QUADCOPTER: (6, 3, 3), UNICYCLE: (5, 3, 2)}

#: Status codes of a step.
OK = 0
SINGULAR = 1
NONFINITE = 2

#: cos(theta) below this stops the quadcopter: the 3-2-1 kinematics are singular at +-90 deg.
#: theta is in (-90, 90) deg, so cos(theta) > 0; testing cos rather than |cos| also catches an
#: RK4 stage that jumps across +-90 deg between two evaluations.
COS_THETA_MIN = 1e-3


@njit(cache=True, nogil=True)
def kinematics(pid: int, x: np.ndarray, p: np.ndarray, out: np.ndarray) -> None:
    """Write g' (configuration rate) for state x into out[:ng]."""
    if pid == SATELLITE:
        q1 = x[0]
        q2 = x[1]
        q3 = x[2]
        q4 = x[3]
        wx = x[4]
        wy = x[5]
        wz = x[6]
        out[0] = 0.5 * (q4 * wx - q3 * wy + q2 * wz)
        out[1] = 0.5 * (q3 * wx + q4 * wy - q1 * wz)
        out[2] = 0.5 * (-q2 * wx + q1 * wy + q4 * wz)
        out[3] = 0.5 * (-q1 * wx - q2 * wy - q3 * wz)
    elif pid == QUADCOPTER:
        th = x[1]
        ph = x[2]
        pr = x[3]
        qr = x[4]
        rr = x[5]
        cth = math.cos(th)
        sth = math.sin(th)
        cph = math.cos(ph)
        sph = math.sin(ph)
        out[0] = (sph * qr + cph * rr) / cth
        out[1] = cph * qr - sph * rr
        out[2] = pr + (sph * sth * qr + cph * sth * rr) / cth
    else:
        hd = x[2]
        v = x[4]
        out[0] = v * math.cos(hd)
        out[1] = v * math.sin(hd)
        out[2] = x[3]


@njit(cache=True, nogil=True)
def drift(pid: int, x: np.ndarray, p: np.ndarray, out: np.ndarray, off: int = 0) -> None:
    """Write the drift f(g, qd) (generalized acceleration without input) into out[off:off+nqd]."""
    if pid == SATELLITE:
        wx = x[4]
        wy = x[5]
        wz = x[6]
        hx = p[0] * wx + p[3] * x[7]
        hy = p[1] * wy + p[4] * x[8]
        hz = p[2] * wz + p[5] * x[9]
        # I W' = -(W x (I W + I_RW W_RW)) - D W
        out[off + 0] = (-(wy * hz - wz * hy) - p[6] * wx) / p[0]
        out[off + 1] = (-(wz * hx - wx * hz) - p[7] * wy) / p[1]
        out[off + 2] = (-(wx * hy - wy * hx) - p[8] * wz) / p[2]
        out[off + 3] = 0.0
        out[off + 4] = 0.0
        out[off + 5] = 0.0
    elif pid == QUADCOPTER:
        wx = x[3]
        wy = x[4]
        wz = x[5]
        hx = p[0] * wx
        hy = p[1] * wy
        hz = p[2] * wz
        # I W' = -(W x I W) - k_r W
        out[off + 0] = (-(wy * hz - wz * hy) - p[3] * wx) / p[0]
        out[off + 1] = (-(wz * hx - wx * hz) - p[4] * wy) / p[1]
        out[off + 2] = (-(wx * hy - wy * hx) - p[5] * wz) / p[2]
    else:
        out[off + 0] = -p[0] * x[3]
        out[off + 1] = -p[1] * x[4]


@njit(cache=True, nogil=True)
def add_input(pid: int, tau: np.ndarray, p: np.ndarray, out: np.ndarray, off: int = 0) -> None:
    """Add G tau to the generalized acceleration in out[off:off+nqd]."""
    if pid == SATELLITE:
        for i in range(3):
            out[off + i] += tau[i] / p[i]
            out[off + 3 + i] -= tau[i] / p[3 + i]       # tau_RW = -I_RW W_RW'
    elif pid == QUADCOPTER:
        for i in range(3):
            out[off + i] += tau[i] / p[i]
    else:
        out[off + 0] += tau[0]
        out[off + 1] += tau[1]


@njit(cache=True, nogil=True)
def config_size(pid: int) -> int:
    """Size of the configuration part g of the state."""
    if pid == SATELLITE:
        return 4
    return 3


@njit(cache=True, nogil=True)
def deriv(pid: int, x: np.ndarray, tau: np.ndarray, p: np.ndarray, out: np.ndarray) -> None:
    """Full state derivative x' = [kinematics; drift + G tau] into out."""
    ng = config_size(pid)
    kinematics(pid, x, p, out)
    drift(pid, x, p, out, ng)
    add_input(pid, tau, p, out, ng)


@njit(cache=True, nogil=True)
def objective(pid: int, x: np.ndarray, p: np.ndarray) -> float:
    """The measured objective J(x) of the plant."""
    if pid == SATELLITE:
        q1 = x[0]
        q2 = x[1]
        q3 = x[2]
        q4 = x[3]
        d1 = p[9]
        d2 = p[10]
        d3 = p[11]
        d4 = p[12]
        e1 = d4 * q1 + d3 * q2 - d2 * q3 - d1 * q4
        e2 = -d3 * q1 + d4 * q2 + d1 * q3 - d2 * q4
        e3 = d2 * q1 - d1 * q2 + d4 * q3 - d3 * q4
        return e1 * e1 + e2 * e2 + e3 * e3
    elif pid == QUADCOPTER:
        a = x[0] - p[6]
        b = x[1] - p[7]
        c = x[2] - p[8]
        return a * a + b * b + c * c
    else:
        dx = x[0] - p[2]
        dy = x[1] - p[3]
        return dx * dx + dy * dy


@njit(cache=True, nogil=True)
def check_state(pid: int, x: np.ndarray) -> int:
    """Status of a state: OK, SINGULAR (quadcopter at theta = +-90 deg) or NONFINITE."""
    for i in range(x.shape[0]):
        if not math.isfinite(x[i]):
            return NONFINITE
    if pid == QUADCOPTER and math.cos(x[1]) < COS_THETA_MIN:
        return SINGULAR
    return OK


@njit(cache=True, nogil=True)
def rk4_step(pid: int, x: np.ndarray, tau: np.ndarray, p: np.ndarray, dt: float,
             work: np.ndarray) -> int:
    """Advance x in place by one classic RK4 step of length dt with tau held constant.

    ``work`` is a (5, nx) scratch array (no allocation per step). The satellite's quaternion is
    renormalised after the step (projection onto the unit sphere); a quaternion that cannot be
    (norm zero, or overflowing to inf) is NONFINITE. Returns a status code; on a status other
    than OK the state is left at the failing value for the error report.
    """
    n = x.shape[0]
    k1 = work[0, :]
    k2 = work[1, :]
    k3 = work[2, :]
    k4 = work[3, :]
    xs = work[4, :]
    deriv(pid, x, tau, p, k1)
    for i in range(n):
        xs[i] = x[i] + 0.5 * dt * k1[i]
    if pid == QUADCOPTER and math.cos(xs[1]) < COS_THETA_MIN:
        return SINGULAR
    deriv(pid, xs, tau, p, k2)
    for i in range(n):
        xs[i] = x[i] + 0.5 * dt * k2[i]
    if pid == QUADCOPTER and math.cos(xs[1]) < COS_THETA_MIN:
        return SINGULAR
    deriv(pid, xs, tau, p, k3)
    for i in range(n):
        xs[i] = x[i] + dt * k3[i]
    if pid == QUADCOPTER and math.cos(xs[1]) < COS_THETA_MIN:
        return SINGULAR
    deriv(pid, xs, tau, p, k4)
    for i in range(n):
        x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    if pid == SATELLITE:
        nrm = math.sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2] + x[3] * x[3])
        if not (nrm > 0.0 and math.isfinite(nrm)):
            # no attitude left to normalise: a zero quaternion (or one whose norm overflows,
            # which x / inf would turn into zero) has J = 0 and would read as converged
            return NONFINITE
        for i in range(4):
            x[i] /= nrm
    return check_state(pid, x)
