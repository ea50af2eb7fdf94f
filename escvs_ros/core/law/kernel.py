# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The paper's law integrated exactly over one step (the closed forms of the discretisation
described in :mod:`escvs_ros.core.law`)."""

from __future__ import annotations

import math

from numba import njit


@njit(cache=True, nogil=True)
def dither_integrals(phi0: float, omega: float, e: float, dt: float) -> tuple[float, float]:
    """Closed-form integrals of the dither over one step.

    Returns ``(I_e, I_r)`` with, for tau in [0, dt]::

        I_e = int exp(-e tau) cos(phi0 + omega tau) dtau
        I_r = int r(tau) cos(phi0 + omega tau) dtau,  r(tau) = (1 - exp(-e tau)) / e  (= tau for e = 0)
    """
    phi1 = phi0 + omega * dt
    s0 = math.sin(phi0)
    s1 = math.sin(phi1)
    ic = (s1 - s0) / omega
    if e == 0.0:
        i_tau = dt * s1 / omega + (math.cos(phi1) - math.cos(phi0)) / (omega * omega)
        return ic, i_tau
    # Re[ exp(i phi0) (exp((-e + i omega) dt) - 1) / (-e + i omega) ]
    decay = math.exp(-e * dt)
    num_re = decay * math.cos(phi1) - math.cos(phi0)
    num_im = decay * math.sin(phi1) - math.sin(phi0)
    den = e * e + omega * omega
    # (num_re + i num_im) / (-e + i omega) = (num_re + i num_im)(-e - i omega) / den
    ie = (-e * num_re + omega * num_im) / den
    return ie, (ic - ie) / e


@njit(cache=True, nogil=True)
def advance_law(uhat: float, h: float, j0: float, j1: float, t0_rel: float, dt: float,
                k: float, omega: float, e: float) -> tuple[float, float]:
    """Integrate (uhat, h) exactly over one step of length ``dt`` for J linear from j0 to j1.

    With J(tau) = j0 + s tau, the filter output g = J - e h obeys g' = s - e g, so
    ``g(tau) = (j0 - e h0) exp(-e tau) + s r(tau)`` and
    ``uhat1 = uhat0 + k omega [ (j0 - e h0) I_e + s I_r ]``.

    Args:
        uhat, h: state at the start of the step.
        j0, j1: J samples at the start and the end of the step.
        t0_rel: time of the start of the step since the law's start [s].
        dt: step length [s], > 0.
        k, omega, e: learning gain, dither frequency [rad/s], filter gain [1/s] (0: no filter).
    """
    s = (j1 - j0) / dt
    ie, ir = dither_integrals(omega * t0_rel, omega, e, dt)
    uhat1 = uhat + k * omega * ((j0 - e * h) * ie + s * ir)
    if e == 0.0:
        return uhat1, h
    em = -math.expm1(-e * dt)          # 1 - exp(-e dt)
    h1 = h * (1.0 - em) + j0 * em / e + s * (dt - em / e) / e
    return uhat1, h1

