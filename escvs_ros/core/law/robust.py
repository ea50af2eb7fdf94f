# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Exact one-step integrators of the robust options (:class:`escvs_ros.core.law.EscVsParams`):
leak and demodulation phase, the proportional path's low-pass chain, the gain schedule, the
bounded update, and their combination :func:`_advance_estimates` that the step calls."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from escvs_ros.core.law.kernel import advance_law
from escvs_ros.core.law.layout import (
    O_BRATE,
    O_BREF,
    O_DCOMP,
    O_DHESS,
    O_GPOW,
    O_GREF,
    O_GTAU,
    O_KP,
    O_LEAK,
    O_NSTAGES,
    O_PHASE,
    O_WL,
    S_JBAR,
    S_PSI,
    S_W,
)


@njit(cache=True, nogil=True)
def exp_cos_integrals(a: float, phi0: float, omega: float, dt: float) -> tuple[float, float]:
    """Closed-form ``(I0, I1)`` with, for tau in [0, dt]::

        I0 = int exp(-a tau) cos(phi0 + omega tau) dtau
        I1 = int tau exp(-a tau) cos(phi0 + omega tau) dtau

    ``a`` may have either sign (a = -leak gives the growing weight of a leaky integrator);
    ``omega > 0`` keeps ``b = -a + i omega`` away from zero, so no case split is needed.
    """
    b = complex(-a, omega)
    rot = complex(math.cos(phi0), math.sin(phi0))
    ebt = complex(math.exp(-a * dt) * math.cos(omega * dt), math.exp(-a * dt) * math.sin(omega * dt))
    em1 = ebt - 1.0
    i0 = rot * em1 / b
    i1 = rot * (dt * ebt / b - em1 / (b * b))
    return i0.real, i1.real


@njit(cache=True, nogil=True)
def advance_leaky(x: float, h: float, j0: float, j1: float, t0_rel: float, dt: float,
                  gain: float, omega: float, e: float, phase: float, leak: float) -> float:
    """Exact step of ``x' = gain (J - e h) omega cos(omega t + phase) - leak x`` for J linear.

    The same integrand as :func:`advance_law` (J linear from j0 to j1 over the step, the
    high-pass filter integrated exactly), with a demodulation phase and an exponential
    forgetting ``leak`` >= 0 [1/s]::

        x1 = exp(-leak dt) [ x0 + gain omega int exp(leak tau) G(tau) cos(phi0 + omega tau) dtau ]
        G(tau) = (j0 - e h0) exp(-e tau) + s r(tau)      (= j0 + s tau for e = 0)

    Used for uhat with a leak or a phase (``gain = k``) and for the first low-pass stage of
    the proportional path (``gain = k wl``, ``leak = wl``).
    """
    s = (j1 - j0) / dt
    phi0 = omega * t0_rel + phase
    if e == 0.0:
        i0, i1 = exp_cos_integrals(-leak, phi0, omega, dt)
        acc = j0 * i0 + s * i1
    else:
        ia, _ = exp_cos_integrals(e - leak, phi0, omega, dt)
        ib, _ = exp_cos_integrals(-leak, phi0, omega, dt)
        # exp(leak tau) G = (j0 - e h0) exp(-(e - leak) tau) + s (exp(leak tau) - exp(-(e - leak) tau)) / e
        acc = (j0 - e * h) * ia + s * (ib - ia) / e
    return math.exp(-leak * dt) * (x + gain * omega * acc)


@njit(cache=True, nogil=True)
def _foh_weight(x: float) -> float:
    """``1 - (1 - exp(-x)) / x`` without cancellation (x >= 0)."""
    if x < 1e-2:
        return x * (0.5 - x * (1.0 / 6.0 - x * (1.0 / 24.0 - x / 120.0)))
    return 1.0 - (-math.expm1(-x)) / x


@njit(cache=True, nogil=True)
def advance_lpf_chain(z: np.ndarray, base: int, n: int, z1_new: float, wl: float, dt: float) -> None:
    """Advance stages 2..n of the low-pass chain ``z_i' = wl (z_{i-1} - z_i)`` in place.

    Stage 1 (``z1_new``, computed exactly by :func:`advance_leaky`) carries the dither ripple;
    the later stages see a smooth input and are integrated exactly for that input linear over
    the step (first-order hold, as J itself)::

        z_i1 = E z_i0 + (1 - E) z_{i-1,0} + (z_{i-1,1} - z_{i-1,0}) w(wl dt),  E = exp(-wl dt)

    with ``w(x) = 1 - (1 - exp(-x)) / x``.
    """
    x = wl * dt
    decay = math.exp(-x)
    w = _foh_weight(x)
    prev_old = z[base]
    z[base] = z1_new
    for i in range(1, n):
        old = z[base + i]
        z[base + i] = decay * old + (1.0 - decay) * prev_old + (z[base + i - 1] - prev_old) * w
        prev_old = old


@njit(cache=True, nogil=True)
def gain_factor(x: float, j_ref: float, power: float) -> float:
    """The gain schedule's factor ``(1 + |x| / j_ref)^-power`` (1 at x = 0, ~ (j_ref/|x|)^power far away)."""
    y = 1.0 + abs(x) / j_ref
    if power == 1.0:
        return 1.0 / y
    return y ** (-power)


@njit(cache=True, nogil=True)
def advance_mean(jbar: float, j0: float, j1: float, tau: float, dt: float) -> float:
    """Exact step of the slow mean ``Jbar' = (J - Jbar) / tau`` for J linear from j0 to j1
    (the first-order hold of :func:`advance_lpf_chain`)."""
    x = dt / tau
    decay = math.exp(-x)
    return decay * jbar + (1.0 - decay) * j0 + (j1 - j0) * _foh_weight(x)


@njit(cache=True, nogil=True)
def advance_bounded(x: float, g0: float, g1: float, t0_rel: float, dt: float, gain: float, omega: float,
                    phase: float, leak: float, js: float) -> float:
    """Exact step of the bounded (Scheinker-type) update for a filtered J linear over the step::

        x' = -gain js omega sin(omega t + phase - g / js) - leak x,   g = J - e h from g0 to g1

    ``|x' + leak x| <= gain js omega`` whatever J is. The phase is linear in tau with rate
    ``omega - (g1 - g0) / (js dt)``; the integral of ``exp(leak tau) sin(...)`` is taken in closed
    form (a sinc for leak = 0, which stays exact when that rate crosses zero).
    """
    phi0 = omega * t0_rel + phase - g0 / js
    w = omega - (g1 - g0) / (js * dt)
    if leak == 0.0:
        y = 0.5 * w * dt
        sinc = 1.0 - y * y / 6.0 if abs(y) < 1e-4 else math.sin(y) / y
        integral = dt * math.sin(phi0 + y) * sinc
        return x - gain * js * omega * integral
    i0, _ = exp_cos_integrals(-leak, phi0 - 0.5 * math.pi, w, dt)
    return math.exp(-leak * dt) * (x - gain * js * omega * i0)


@njit(cache=True, nogil=True)
def bounded_phase(psi0: float, g1: float, js: float, rho: float, omega: float, dt: float) -> float:
    """The bounded update's phase at the end of a step: ``g1 / js``, or with a rate limit
    (``rho > 0``) the phase ``psi0`` moved towards it by at most ``rho omega dt`` [rad].

    Without the limit the dither's phase ``omega t - psi`` slows, stops or runs backwards wherever
    ``|d(J - e h)/dt| / js`` reaches ``omega`` (a fast far-field transient, or J stepping after a
    gap): the dither's acceleration ``A omega cos(.)`` then acts as a push of up to ``A omega``
    held for as long as the phase stands still. With the limit the phase always advances at
    ``(1 - rho) omega`` to ``(1 + rho) omega``: the dither stays a dither (its velocity amplitude at
    most ``A / (1 - rho)``); where the limit acts, psi lags J and the phase modulation carries no
    gradient until J slows down. Where it does not act the law is the bounded update exactly.
    """
    target = g1 / js
    if rho <= 0.0:
        return target
    step = rho * omega * dt
    d = target - psi0
    if d > step:
        return psi0 + step
    if d < -step:
        return psi0 - step
    return target


@njit(cache=True, nogil=True)
def _advance_estimates(state: np.ndarray, uh: float, h: float, j0: float, j1: float, t0_rel: float,
                       dt: float, k: float, omega: float, e: float, opts: np.ndarray,
                       zbase: int) -> tuple[float, float, float]:
    """Advance uhat, h and (kp > 0) the low-pass chain stored at ``state[zbase:]`` over one step;
    returns uhat, h and the bounded update's phase psi at the step's end (0 if that is off).

    With the delay predictor on (``opts[O_DCOMP] > 0``) the carrier is delayed by D_hat
    (phase ``demod_phase - omega D_hat``) and the predictor's term ``p = H_hat w`` (w at the
    middle of the step, from w and its rate at the start) is added to the demodulated signal
    that drives uhat and z_1, integrated exactly for p constant over the step. The gain
    schedule (``opts[O_GREF] > 0``) scales k by :func:`gain_factor` of the mean ``state[S_JBAR]``
    or of J, both taken at the middle of the step and held over it; the bounded form (``opts[O_BREF] > 0``) replaces the
    demodulation by :func:`advance_bounded`, its phase from ``state[S_PSI]`` to :func:`bounded_phase`
    (``g / J_s`` at both ends when the phase-rate limit ``opts[O_BRATE]`` is off: the same numbers as
    before the limit existed).
    """
    dcomp = opts[O_DCOMP]
    phase = opts[O_PHASE] - omega * dcomp
    leak = opts[O_LEAK]
    if opts[O_GREF] > 0.0:
        # gain schedule, held over the step at its midpoint value (second order in dt, as the
        # rest): on the slow mean (normalised update) or on J itself
        jm = 0.5 * (j0 + j1)
        if opts[O_GTAU] > 0.0:
            jm = advance_mean(state[S_JBAR], j0, jm, opts[O_GTAU], 0.5 * dt)
        k = k * gain_factor(jm, opts[O_GREF], opts[O_GPOW])
    bref = opts[O_BREF]
    g0 = 0.0
    g1 = 0.0
    psi1 = 0.0
    if bref > 0.0:
        _u, h1 = advance_law(uh, h, j0, j1, t0_rel, dt, k, omega, e)
        g0 = j0 - e * h
        g1 = j1 - e * h1
        rho = opts[O_BRATE]
        psi1 = bounded_phase(state[S_PSI], g1, bref, rho, omega, dt)
        if rho > 0.0:
            # the phase moves linearly from psi0 to psi1 over the step: advance_bounded's linear g
            g0 = state[S_PSI] * bref
            g1 = psi1 * bref
        uh1 = advance_bounded(uh, g0, g1, t0_rel, dt, k, omega, phase, leak, bref)
    elif leak == 0.0 and phase == 0.0:
        uh1, h1 = advance_law(uh, h, j0, j1, t0_rel, dt, k, omega, e)
    else:
        uh1 = advance_leaky(uh, h, j0, j1, t0_rel, dt, k, omega, e, phase, leak)
        _u, h1 = advance_law(uh, h, j0, j1, t0_rel, dt, k, omega, e)
    p = 0.0
    if dcomp > 0.0 and opts[O_DHESS] != 0.0:
        # H_hat w at the middle of the step (w advanced half a step at its rate at the start,
        # w' = 2 (ue - w / D_hat)): the held term is then second order in dt, as the rest
        ue0 = uh + (opts[O_KP] * state[zbase + int(opts[O_NSTAGES]) - 1] if opts[O_KP] != 0.0 else 0.0)
        w0 = state[S_W]
        p = opts[O_DHESS] * (w0 + dt * (ue0 - w0 / dcomp))
    if p != 0.0:
        uh1 += p * (dt if leak == 0.0 else -math.expm1(-leak * dt) / leak)
    if opts[O_KP] != 0.0:
        wl = opts[O_WL]
        if bref > 0.0:
            z1 = advance_bounded(state[zbase], g0, g1, t0_rel, dt, k * wl, omega, phase, wl, bref)
        else:
            z1 = advance_leaky(state[zbase], h, j0, j1, t0_rel, dt, k * wl, omega, e, phase, wl)
        if p != 0.0:
            z1 += p * -math.expm1(-wl * dt)
        advance_lpf_chain(state, zbase, int(opts[O_NSTAGES]), z1, wl, dt)
    return uh1, h1, psi1
