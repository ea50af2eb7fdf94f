# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The ESC-VS law (one scalar estimate ``uhat``, one dither; optionally one per channel), ROS-free.

Continuous law (paper, eqs. control, law_hat, adaptive_control_estimate_hpf)::

    u(t)    = C * uhat(t) + A * omega * cos(omega * t)
    uhat'   = k * (J - e*h) * omega * cos(omega * t)
    h'      = -e*h + J                      (high-pass filter; e = 0 disables it: uhat' = k*J*omega*cos)

``t`` is the time since the law was started (first step or :meth:`EscVsLaw.reset`), so the
dither phase does not depend on the clock's epoch.

Discretisation
--------------
The law sees J only as samples J_k at the step times t_k. Between two steps it takes J
linearly interpolated between J_{k-1} and J_k (first-order hold) and integrates ``h`` and
``uhat`` over [t_{k-1}, t_k] *exactly* for that J, in closed form (see
:func:`advance_law`). Consequences:

* the dither phase is exact for any step length, so missed timer ticks or a jittery rate cost
  nothing but the interpolation of J;
* the only error against the continuous law driven by a continuous J(t) is the linear
  interpolation of J: local error O(dt^2 * max|J''|), i.e. O(dt^2) globally for smooth J
  (tested against a fine-step solution in ``test/test_law.py``);
* the integration uses the measured step ``t_k - t_{k-1}``, never a nominal period.

Output and the actuator's hold
------------------------------
The plant holds each command until the next one (zero-order hold), as a real actuator does.
A held point sample ``u(t_k)`` lags the continuous law by half a hold period; in ESC-VS that
lag is not harmless: the large uhat oscillation (amplitude ~ k J) fed through C comes back in
J with a phase error omega*T/2 and demodulates into a spurious drift of uhat of order
``k^2 J (grad J . C) T / 4``, independent of omega and at 1 kHz larger than the gradient term
itself for the paper's quadcopter. With ``hold_s = T > 0`` (default: one nominal period,
``hold_compensation`` parameter) the output is instead the continuous law's average over the
coming hold interval [t_k, t_k + T]: the dither term is averaged exactly,
``A (sin(omega (t+T)) - sin(omega t)) / T``, and uhat is taken at the interval midpoint
(integrated exactly with J held at J_k), so the held command matches the continuous law to
O(T^2). Only this prediction horizon uses the nominal period; the integration always uses
the measured step. ``hold_s = 0`` outputs the point value u(t_k).

All numeric kernels are numba-compiled functions that the offline simulator calls inside its
own compiled loop and that the ROS controller calls through :class:`EscVsLaw`: one
implementation, used offline and online.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numba import njit

from escvs_ros.errors import ConfigError

# Layout of the law's state vector (float64 array).
S_INIT = 0      # 1.0 once the first sample has been taken
S_T0 = 1        # start time of the law [s] (dither phase reference)
S_TPREV = 2     # time of the previous step [s]
S_JPREV = 3     # previous J sample used (finite)
S_UHAT = 4      # control estimate uhat
S_H = 5         # high-pass filter state h
S_N_NONFINITE = 6   # count of non-finite J samples rejected
S_N_CLAMP = 7       # count of steps with uhat clamped (anti-windup)
S_N_SAT = 8         # count of steps with a saturated command
S_N_BACKWARD = 9    # count of steps with time going backwards (ignored)
S_PHASE = 10        # dither phase of the last output [rad], wrapped to [0, 2 pi)
#: Maximum number of stages of the proportional path's low-pass filter.
MAX_LPF_STAGES = 4
S_Z = 11            # low-pass filter stages z_1..z_n of the proportional path (MAX_LPF_STAGES slots)
S_ZTMP = S_Z + MAX_LPF_STAGES   # scratch for the hold-compensated output (MAX_LPF_STAGES slots)
S_W = S_ZTMP + MAX_LPF_STAGES   # delay predictor: w ~ integral of (uhat + kp z_n) over the last delay_comp_s
S_JBAR = S_W + 1    # gain schedule: slow first-order mean of J (seeded with the first J sample)
STATE_SIZE = S_JBAR + 1

# Layout of the options vector (EscVsParams.options); all zero = the paper's law.
O_KP = 0            # proportional gain kp [s] (0: no proportional path)
O_NSTAGES = 1       # number of low-pass stages n (1..MAX_LPF_STAGES)
O_WL = 2            # low-pass cutoff wl [rad/s]
O_LEAK = 3          # leak (forgetting) of uhat [1/s]
O_PHASE = 4         # demodulation phase [rad]
O_ACTIVE = 5        # 1.0 if any option (incl. a nonzero bias) is on, else 0.0
O_DCOMP = 6         # delay compensation: estimate of the measurement delay D_hat [s] (0: off)
O_DHESS = 7         # delay compensation: Hessian estimate H_hat of the predictor [1/s^2]
O_GREF = 8          # gain schedule: reference J_ref [unit of J] (0: off); k_eff = k (1 + |X|/J_ref)^-p
O_GPOW = 9          # gain schedule: exponent p (> 0)
O_GTAU = 10         # gain schedule: time constant of the mean X = Jbar [s] (0: X = the J sample itself)
O_BREF = 11         # bounded (Scheinker-type) update: J_s [unit of J] (0: off)
N_OPTIONS = 12

#: Largest delay estimate of the delay predictor [s].
MAX_DELAY_COMP_S = 10.0

#: Largest exponent of the gain schedule (p = 1: normalised, p = 1/2: unit-gradient for a quadratic J).
MAX_GAIN_POWER = 2.0

#: Smallest nonzero high-pass filter gain [1/s] (time constant 1000 s).
E_MIN = 1e-3

# Flags returned by a step.
FLAG_NONFINITE_J = 1
FLAG_UHAT_CLAMPED = 2
FLAG_SATURATED = 4
FLAG_TIME_BACKWARDS = 8
FLAG_NOT_STARTED = 16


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
def law_step(state: np.ndarray, t: float, j: float, k: float, omega: float, e: float,
             uhat_limit: float, c: np.ndarray, a: np.ndarray, scale: np.ndarray,
             cmd_limit: np.ndarray, hold: float, u_out: np.ndarray, cmd_out: np.ndarray) -> int:
    """The paper's law: :func:`law_step_opts` with every option off (same numerics)."""
    return law_step_opts(state, t, j, k, omega, e, uhat_limit, c, a, scale, cmd_limit, hold,
                         np.zeros(N_OPTIONS), np.zeros(c.shape[0]), u_out, cmd_out)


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
def _advance_estimates(state: np.ndarray, uh: float, h: float, j0: float, j1: float, t0_rel: float,
                       dt: float, k: float, omega: float, e: float, opts: np.ndarray,
                       zbase: int) -> tuple[float, float]:
    """Advance uhat, h and (kp > 0) the low-pass chain stored at ``state[zbase:]`` over one step.

    With the delay predictor on (``opts[O_DCOMP] > 0``) the carrier is delayed by D_hat
    (phase ``demod_phase - omega D_hat``) and the predictor's term ``p = H_hat w`` (w at the
    middle of the step, from w and its rate at the start) is added to the demodulated signal
    that drives uhat and z_1, integrated exactly for p constant over the step. The gain
    schedule (``opts[O_GREF] > 0``) scales k by :func:`gain_factor` of the mean ``state[S_JBAR]``
    or of J, both taken at the middle of the step and held over it; the bounded form (``opts[O_BREF] > 0``) replaces the
    demodulation by :func:`advance_bounded`.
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
    if bref > 0.0:
        _u, h1 = advance_law(uh, h, j0, j1, t0_rel, dt, k, omega, e)
        g0 = j0 - e * h
        g1 = j1 - e * h1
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
    return uh1, h1


@njit(cache=True, nogil=True)
def advance_predictor(w: float, ue0: float, ue1: float, d_hat: float, dt: float) -> float:
    """Exact step of the predictor's window integral ``w' = (2 / D_hat) (D_hat ue - w)``.

    ``w`` approximates ``int_{t - D_hat}^{t} ue(tau) dtau`` (ue = uhat + kp z_n, the estimate the
    law feeds through C) by the first-order Pade form ``D_hat / (1 + s D_hat / 2)`` of
    ``(1 - exp(-s D_hat)) / s``; ue is taken linear from ``ue0`` to ``ue1`` over the step (the
    same first-order hold as the low-pass chain, :func:`advance_lpf_chain`).
    """
    x = 2.0 * dt / d_hat
    decay = math.exp(-x)
    return decay * w + (1.0 - decay) * d_hat * ue0 + d_hat * (ue1 - ue0) * _foh_weight(x)


@njit(cache=True, nogil=True)
def law_step_opts(state: np.ndarray, t: float, j: float, k: float, omega: float, e: float,
                  uhat_limit: float, c: np.ndarray, a: np.ndarray, scale: np.ndarray,
                  cmd_limit: np.ndarray, hold: float, opts: np.ndarray, bias: np.ndarray,
                  u_out: np.ndarray, cmd_out: np.ndarray) -> int:
    """One controller step at time ``t`` [s] with the latest measurement ``j``.

    Updates ``state`` in place and writes the generalized input ``u`` into ``u_out`` and the
    physical command ``clip(scale * u, +-cmd_limit)`` into ``cmd_out``::

        u = C (uhat + kp z_n) + A omega cos(omega t) + bias

    averaged over the coming hold interval of ``hold`` seconds when ``hold > 0`` (uhat and
    z_n taken at the interval midpoint with J held, the dither averaged exactly). With the
    delay predictor on (``opts[O_DCOMP]`` = D_hat > 0) the demodulated signal G that drives
    uhat and z_1 is replaced by ``G_pred = G(carrier delayed by D_hat) + H_hat w``, w the
    window integral of ``uhat + kp z_n`` (:func:`advance_predictor`). ``opts``
    (layout ``O_*``, see :class:`EscVsParams`) holds the robust options; all zero and
    ``bias = 0`` is the paper's law and takes exactly the paper's code path.

    * A non-finite ``j`` is never used: the previous good sample is held (flag, counter).
      Before the first good sample the output is zero (FLAG_NOT_STARTED).
    * ``t`` equal to the previous step time: the sample replaces the previous one, no integration.
    * ``t`` before the previous step time: ignored (flag, counter); output at the previous time.
    * ``|uhat|`` is clamped to ``uhat_limit`` (integrator clamping anti-windup).

    Returns:
        Bit flags (FLAG_*).
    """
    flags = 0
    n = c.shape[0]
    active = opts[O_ACTIVE] != 0.0
    dt_pred = 0.0      # > 0: the delay predictor's window integral is advanced over this step
    ue0 = 0.0
    if not math.isfinite(j):
        flags |= FLAG_NONFINITE_J
        state[S_N_NONFINITE] += 1.0
        if state[S_INIT] == 0.0:
            for i in range(n):
                u_out[i] = 0.0
                cmd_out[i] = 0.0
            return flags | FLAG_NOT_STARTED
        j = state[S_JPREV]
    if state[S_INIT] == 0.0:
        state[S_INIT] = 1.0
        state[S_T0] = t
        state[S_TPREV] = t
        state[S_JPREV] = j
        state[S_JBAR] = j
    else:
        dt = t - state[S_TPREV]
        if dt > 0.0:
            if active and opts[O_DCOMP] > 0.0:
                ue0 = state[S_UHAT]
                if opts[O_KP] != 0.0:
                    ue0 += opts[O_KP] * state[S_Z + int(opts[O_NSTAGES]) - 1]
                dt_pred = dt
            if active:
                uhat1, h1 = _advance_estimates(state, state[S_UHAT], state[S_H], state[S_JPREV], j,
                                               state[S_TPREV] - state[S_T0], dt, k, omega, e, opts, S_Z)
            else:
                uhat1, h1 = advance_law(state[S_UHAT], state[S_H], state[S_JPREV], j,
                                        state[S_TPREV] - state[S_T0], dt, k, omega, e)
            if active and opts[O_GTAU] > 0.0:
                state[S_JBAR] = advance_mean(state[S_JBAR], state[S_JPREV], j, opts[O_GTAU], dt)
            state[S_UHAT] = uhat1
            state[S_H] = h1
            state[S_TPREV] = t
            state[S_JPREV] = j
        elif dt == 0.0:
            state[S_JPREV] = j
        else:
            flags |= FLAG_TIME_BACKWARDS
            state[S_N_BACKWARD] += 1.0
            t = state[S_TPREV]
    uh = state[S_UHAT]
    if uh > uhat_limit:
        state[S_UHAT] = uhat_limit
        flags |= FLAG_UHAT_CLAMPED
    elif uh < -uhat_limit:
        state[S_UHAT] = -uhat_limit
        flags |= FLAG_UHAT_CLAMPED
    if flags & FLAG_UHAT_CLAMPED:
        state[S_N_CLAMP] += 1.0
    uh = state[S_UHAT]
    if dt_pred > 0.0:
        ue1 = uh + (opts[O_KP] * state[S_Z + int(opts[O_NSTAGES]) - 1] if opts[O_KP] != 0.0 else 0.0)
        state[S_W] = advance_predictor(state[S_W], ue0, ue1, opts[O_DCOMP], dt_pred)
    t_rel = t - state[S_T0]
    phase = omega * t_rel
    state[S_PHASE] = phase % (2.0 * math.pi)
    kp = opts[O_KP]
    nst = int(opts[O_NSTAGES])
    zn = state[S_Z + nst - 1] if kp != 0.0 else 0.0
    if hold > 0.0:
        # average of the continuous law over [t, t + hold] (J held at its latest sample)
        if active:
            if kp != 0.0:
                for i in range(nst):
                    state[S_ZTMP + i] = state[S_Z + i]
            uh, _h = _advance_estimates(state, uh, state[S_H], state[S_JPREV], state[S_JPREV], t_rel,
                                        0.5 * hold, k, omega, e, opts, S_ZTMP)
            if kp != 0.0:
                zn = state[S_ZTMP + nst - 1]
        else:
            uh, _h = advance_law(uh, state[S_H], state[S_JPREV], state[S_JPREV], t_rel, 0.5 * hold,
                                 k, omega, e)
        if uh > uhat_limit:
            uh = uhat_limit
        elif uh < -uhat_limit:
            uh = -uhat_limit
        dphase = phase
        if active and opts[O_BREF] > 0.0:
            dphase -= (state[S_JPREV] - e * state[S_H]) / opts[O_BREF]
        dither = (math.sin(dphase + omega * hold) - math.sin(dphase)) / hold
    else:
        dphase = phase
        if active and opts[O_BREF] > 0.0:
            dphase -= (state[S_JPREV] - e * state[S_H]) / opts[O_BREF]
        dither = omega * math.cos(dphase)
    sat = False
    for i in range(n):
        if active:
            ui = c[i] * (uh + kp * zn) + a[i] * dither + bias[i]
        else:
            ui = c[i] * uh + a[i] * dither
        u_out[i] = ui
        ci = scale[i] * ui
        lim = cmd_limit[i]
        if ci > lim:
            ci = lim
            sat = True
        elif ci < -lim:
            ci = -lim
            sat = True
        cmd_out[i] = ci
    if sat:
        flags |= FLAG_SATURATED
        state[S_N_SAT] += 1.0
    return flags


@njit(cache=True, nogil=True)
def law_resume(state: np.ndarray, t: float, j: float, e: float) -> None:
    """Restart the J hold at ``t`` [s] after an input gap (see :meth:`EscVsLaw.resume`), in
    every channel's block of ``state``."""
    if state[S_INIT] == 0.0:
        return
    for b in range(0, state.shape[0], STATE_SIZE):
        state[b + S_TPREV] = t
        if math.isfinite(j):
            state[b + S_JPREV] = j
            if e > 0.0:
                state[b + S_H] = j / e


@njit(cache=True, nogil=True)
def law_reset(state: np.ndarray, uhat0: float, h0: float) -> None:
    """The initial state in every channel's block: all zero, uhat = ``uhat0``, h = ``h0``
    (:meth:`EscVsLaw.reset`; the next step starts the law)."""
    state[:] = 0.0
    for b in range(0, state.shape[0], STATE_SIZE):
        state[b + S_UHAT] = uhat0
        state[b + S_H] = h0


@njit(cache=True, nogil=True)
def law_rephase(state: np.ndarray, gap_s: float) -> None:
    """Shift every channel's dither phase reference by ``gap_s`` [s] (:meth:`EscVsLaw.rephase`)."""
    if state[S_INIT] == 0.0 or not (math.isfinite(gap_s) and gap_s > 0.0):
        return
    for b in range(0, state.shape[0], STATE_SIZE):
        state[b + S_T0] += gap_s


@njit(cache=True, nogil=True)
def law_decay(state: np.ndarray, factor: float) -> None:
    """Multiply uhat, the low-pass states and the predictor's window of every channel by
    ``factor`` clipped to [0, 1] (:meth:`EscVsLaw.decay`)."""
    f = min(max(factor, 0.0), 1.0)
    for b in range(0, state.shape[0], STATE_SIZE):
        state[b + S_UHAT] *= f
        for i in range(MAX_LPF_STAGES):
            state[b + S_Z + i] *= f
        state[b + S_W] *= f


@njit(cache=True, nogil=True)
def law_step_channels(state: np.ndarray, t: float, j: float, k: float, omegas: np.ndarray, e: float,
                      uhat_limit: float, cs: np.ndarray, as_: np.ndarray, scale: np.ndarray,
                      cmd_limit: np.ndarray, hold: float, opts: np.ndarray, biases: np.ndarray,
                      chan: np.ndarray, u_out: np.ndarray, cmd_out: np.ndarray, u_tmp: np.ndarray,
                      cmd_tmp: np.ndarray) -> int:
    """One step of the law with one estimate and one dither frequency per channel.

    Channel g owns the entries i with ``chan[i] == g``; its row of ``cs`` / ``as_`` /
    ``biases`` holds C, A and bias on those entries and 0 elsewhere, and its state is the block
    ``state[g * STATE_SIZE:(g + 1) * STATE_SIZE]``. Each channel is the law of
    :func:`law_step_opts` with its own dither frequency ``omegas[g]`` and estimate, driven by
    the same J::

        u_i     = C_i (uhat_g + kp z_g) + A_i omega_g cos(omega_g t) + bias_i,   g = chan[i]
        uhat_g' = k (J - e h) omega_g cos(omega_g t + demod_phase) - leak uhat_g

    With one channel this is :func:`law_step_opts` itself (the same call, bit for bit). With
    several, the flags are OR-ed over the channels and block 0's counters count steps (a step
    with two channels saturated counts once); ``u_tmp`` / ``cmd_tmp`` are scratch (length n).
    """
    m = omegas.shape[0]
    if m == 1:
        return law_step_opts(state, t, j, k, omegas[0], e, uhat_limit, cs[0], as_[0], scale, cmd_limit, hold,
                             opts, biases[0], u_out, cmd_out)
    flags = 0
    f0 = 0
    n = u_out.shape[0]
    for g in range(m):
        f = law_step_opts(state[g * STATE_SIZE:(g + 1) * STATE_SIZE], t, j, k, omegas[g], e, uhat_limit, cs[g],
                          as_[g], scale, cmd_limit, hold, opts, biases[g], u_tmp, cmd_tmp)
        if g == 0:
            f0 = f
        flags |= f
        for i in range(n):
            if chan[i] == g:
                u_out[i] = u_tmp[i]
                cmd_out[i] = cmd_tmp[i]
    if (flags & FLAG_UHAT_CLAMPED) and not (f0 & FLAG_UHAT_CLAMPED):
        state[S_N_CLAMP] += 1.0
    if (flags & FLAG_SATURATED) and not (f0 & FLAG_SATURATED):
        state[S_N_SAT] += 1.0
    return flags


@njit(cache=True, nogil=True)
def entry_estimates(state: np.ndarray, chan: np.ndarray, out: np.ndarray) -> None:
    """Write into ``out[i]`` the estimate that drives entry i: uhat of channel ``chan[i]``."""
    for i in range(chan.shape[0]):
        out[i] = state[chan[i] * STATE_SIZE + S_UHAT]


@njit(cache=True, nogil=True)
def hold_estimate_output(uhat_axis: np.ndarray, C: np.ndarray, scale: np.ndarray, command_limit: np.ndarray,
                         u_out: np.ndarray, cmd_out: np.ndarray) -> bool:
    """The ``hold_estimate`` safe output: ``u_i = C_i * uhat_axis_i`` (no dither; ``uhat_axis_i``
    the estimate that drives entry i, see :attr:`EscVsLaw.uhat_axis`), ``cmd = clip(scale * u,
    +-command_limit)``, 0 on an axis where either is non-finite; True if a command saturated."""
    sat = False
    for i in range(C.shape[0]):
        u = C[i] * uhat_axis[i]
        c = scale[i] * u
        if not (math.isfinite(u) and math.isfinite(c)):
            u = 0.0
            c = 0.0
        lim = command_limit[i]
        if abs(c) > lim:
            sat = True
        u_out[i] = u
        cmd_out[i] = min(max(c, -lim), lim)
    return sat


def _vector(name: str, value: Any, n: int | None = None) -> np.ndarray:
    arr = np.asarray(value, dtype=np.float64).reshape(-1)
    if arr.size == 0:
        raise ConfigError(f"{name} must not be empty", parameter=name)
    if n is not None and arr.size != n:
        raise ConfigError(f"{name} has length {arr.size}, expected {n} (one entry per axis)",
                          parameter=name)
    if not np.all(np.isfinite(arr)):
        raise ConfigError(f"{name} = {arr.tolist()} contains NaN or inf", parameter=name)
    return arr


#: Relative margin of the channel frequencies' resonance checks (:func:`_channels`). It catches
#: (near-)exact resonances only: a near-resonance leaves a beat at the frequency difference, which
#: averages out only if it is well above the loop's bandwidth (a property of the plant, not
#: checked here).
CHANNEL_RESONANCE_MARGIN = 0.01


def _channels(channels: Any, ratios: Any, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Validated ``(channel of each entry (int64), dither ratio of each channel)``."""
    raw = [] if channels is None else list(np.asarray(channels).reshape(-1).tolist())
    if not raw:
        chan = np.zeros(n, dtype=np.int64)
    else:
        if len(raw) != n:
            raise ConfigError(f"channels has length {len(raw)}, expected {n} (one channel per axis of C/A) "
                              "or empty", parameter="channels")
        if any(isinstance(g, bool) or not float(g).is_integer() or g < 0 for g in raw):
            raise ConfigError(f"channels = {raw}: entries must be integers >= 0", parameter="channels")
        chan = np.asarray([int(g) for g in raw], dtype=np.int64)
        used = set(chan.tolist())
        if used != set(range(len(used))):
            raise ConfigError(f"channels = {raw}: the channels must be numbered 0..m-1 with each used "
                              f"(missing: {sorted(set(range(max(used) + 1)) - used)})", parameter="channels")
    m = int(chan.max()) + 1
    rr = [] if ratios is None else list(np.asarray(ratios, dtype=np.float64).reshape(-1).tolist())
    if not rr:
        if m > 1:
            raise ConfigError(f"channel_ratios is empty but channels = {chan.tolist()} has {m} channels: "
                              f"give one dither ratio per channel (omega_g = omega * ratio_g)",
                              parameter="channel_ratios")
        rr = [1.0]
    if len(rr) != m:
        raise ConfigError(f"channel_ratios has length {len(rr)}, expected {m} (one per channel of "
                          f"channels = {chan.tolist()})", parameter="channel_ratios")
    r = np.asarray(rr, dtype=np.float64)
    if not np.all(np.isfinite(r)) or np.any(r <= 0.0):
        raise ConfigError(f"channel_ratios = {rr}: entries must be finite and > 0", parameter="channel_ratios")
    tol = CHANNEL_RESONANCE_MARGIN
    for a in range(m):
        for b in range(m):
            if a == b:
                continue
            if abs(r[a] - r[b]) <= tol * max(r[a], r[b]):
                raise ConfigError(f"channel_ratios = {rr}: channels {b} and {a} share a dither frequency "
                                  f"(ratios within {tol:.0%}); each channel needs its own",
                                  parameter="channel_ratios")
            if abs(r[a] - 2.0 * r[b]) <= tol * r[a]:
                raise ConfigError(f"channel_ratios = {rr}: ratio {r[a]:g} (channel {a}) is twice ratio "
                                  f"{r[b]:g} (channel {b}) within {tol:.0%}: J's second harmonic of channel "
                                  f"{b} would demodulate into channel {a}", parameter="channel_ratios")
            for c in range(b + 1, m):
                if c == a:
                    continue
                if abs(r[a] - r[b] - r[c]) <= tol * r[a]:
                    raise ConfigError(f"channel_ratios = {rr}: ratio {r[a]:g} (channel {a}) is the sum of "
                                      f"channels {b} and {c} within {tol:.0%}: their product in J would "
                                      f"demodulate into channel {a}", parameter="channel_ratios")
                if abs(2.0 * r[a] - r[b] - r[c]) <= tol * 2.0 * r[a]:
                    raise ConfigError(f"channel_ratios = {rr}: twice ratio {r[a]:g} (channel {a}) is the sum "
                                      f"of channels {b} and {c} within {tol:.0%}: a third-order product in J "
                                      f"would demodulate into channel {a}", parameter="channel_ratios")
    return chan, r


@dataclass(frozen=True)
class EscVsParams:
    """Parameters of the ESC-VS law.

    Attributes:
        C: Gain of uhat per axis (generalized acceleration per unit uhat), length n.
        A: Dither amplitude per axis; the dither acceleration is ``A * omega * cos(omega t)``.
        k: Learning gain (> 0).
        omega: Dither frequency [rad/s] (> 0).
        e: High-pass filter gain [1/s] (>= 0; 0 disables the filter, as in the paper's
            unfiltered law ``uhat' = k J omega cos``).
        h0: Initial filter state.
        uhat0: Initial control estimate.
        scale: Per-axis input scale B (physical command = B * u), default ones.
        uhat_limit: Bound on |uhat| (anti-windup), default inf.
        command_limit: Per-axis bound on |B * u|, default inf.
        hold_s: Hold compensation horizon [s]: the output is the law averaged over the coming
            hold interval of this length (normally one nominal period); 0 outputs u(t_k).

    Robust options (all off by default; off, the law is the paper's, bit for bit)::

        u      = C (uhat + kp z_n) + A omega cos(omega t) + bias
        uhat'  = k (J - e h) omega cos(omega t + demod_phase) - leak uhat
        z_1'   = wl (k (J - e h) omega cos(omega t + demod_phase) - z_1),   z_i' = wl (z_{i-1} - z_i)

    ``z_n`` is an n-stage low-pass of the demodulated signal, i.e. of uhat's rate: the
    proportional path adds ``kp * uhat'`` (kp in seconds), the ``s`` term the paper's
    averaged loop lacks (see :mod:`escvs_ros.offline.averaging`).

    Delay predictor (Oliveira-Krstic-type, for a known measurement delay D; docs/concepts/options.md "Delay
    predictor")::

        G      = k (J - e h) omega cos(omega (t - D_hat) + demod_phase)     (carrier delayed by D_hat)
        G_pred = G + H_hat w,    w ~ int_{t - D_hat}^{t} (uhat + kp z_n) dtau
        uhat'  = G_pred - leak uhat,   z_1' = wl (G_pred - z_1)

    In a damped plant the configuration moves at a rate proportional to ``uhat + kp z_n``
    (quasi-static), so ``H_hat w`` predicts how much the gradient estimate changes over the
    delay; ``H_hat`` (< 0 for a minimum) is ``-(k/2) A' hess(J) (-df/dqd)^-1 C``
    (:func:`escvs_ros.offline.averaging.predictor_hessian`).

    Attributes:
        kp: Proportional gain [s] (>= 0; 0 disables the path).
        lpf_stages: Stages n of the proportional path's low-pass (1..MAX_LPF_STAGES).
        lpf_cutoff: Cutoff wl of each stage [rad/s] (> 0).
        leak: Forgetting rate of uhat [1/s] (>= 0).
        demod_phase: Phase of the demodulation carrier relative to the dither [rad], in [-pi, pi].
        bias: Constant generalized input per axis (added to u), length n; default zeros.
        delay_comp_s: Delay predictor: estimate D_hat of the measurement delay [s]
            (0 <= D_hat <= MAX_DELAY_COMP_S; 0 disables the predictor).
        delay_comp_hessian: Delay predictor: Hessian estimate H_hat [1/s^2] (finite; used
            when delay_comp_s > 0; 0 leaves only the delayed carrier).
        options: The options packed for the kernel (layout ``O_*``), read-only.

    Gain schedule and normalised update (issue 17; off: ``gain_ref = 0``)::

        uhat'  = k g(X) (J - e h) omega cos(omega t + demod_phase) - leak uhat    (z_1 alike)
        g(X)   = (1 + |X| / gain_ref)^-gain_power
        X      = Jbar,  Jbar' = (J - Jbar) / gain_tau_s      (gain_tau_s > 0: normalised update)
        X      = J                                            (gain_tau_s = 0: schedule on J itself)

    With p = 1 and the mean this is the normalised update ``k' (J - e h) / (Jbar + eps)`` with
    ``k' = k gain_ref``, ``eps = gain_ref``, written so that k keeps its meaning near the optimum
    (g = 1 for J << gain_ref) and only the far field is scaled. g is held over each step at its
    value at the step's middle (Jbar or J, J linear over the step), so the step stays the exact
    closed form with a gain k g and the error stays O(dt^2); Jbar is integrated exactly for J
    linear over the step. Averaged, the gradient term
    is ``-(k/2) g(X) grad J . A`` (with X = J and e = 0: ``-(k/2) (g + J g') grad J . A``,
    :mod:`escvs_ros.offline.averaging`).

    Bounded update (Scheinker's bounded ES carried to the vibrational law; off:
    ``bounded_ref = 0``), with ``psi = (J - e h) / bounded_ref``::

        u      = C (uhat + kp z_n) + A omega cos(omega t - psi) + bias
        uhat'  = -k J_s omega sin(omega t + demod_phase - psi) - leak uhat,     J_s = bounded_ref

    The dither and the demodulation are both modulated by J in phase, the dither keeps its
    amplitude, and ``|uhat' + leak uhat| <= k J_s omega`` whatever J is. Averaged (second-order
    vibrational averaging, two quadrature inputs cos and sin with coefficient fields
    ``(A cos psi, k J_s sin psi)`` and ``(A sin psi, -k J_s cos psi)``), the brackets add up to
    ``k (cos^2 + sin^2) grad J . A``: at second order the averaged system is the paper's,
    ``uhat' = -(k/2) grad J . A``, at every J. For J << J_s the update is the paper's
    ``k J omega cos(omega t)`` plus a pure oscillation ``-k J_s omega sin(omega t)`` (a ripple of
    uhat of amplitude k J_s instead of the paper's k J). That ripple is in phase with the dither
    (the paper's is in quadrature), so at the next order it acts as an extra dither
    ``k J_s C / omega``: averaged, ``uhat' = -(k/2) grad J . (cos(phi) A + k J_s C / omega)``
    with phi the demodulation phase (:func:`escvs_ros.offline.averaging.averaged_gains`); J_s
    must keep ``k J_s |C| << omega |A|`` unless the loop is damped for the larger gain (kp,
    leak), and with phi = pi the extra term opposes the descent.

    Attributes:
        gain_ref: Gain schedule's reference J_ref [unit of J] (>= 0; 0 disables the schedule).
        gain_power: Exponent p of the schedule (0 < p <= MAX_GAIN_POWER).
        gain_tau_s: Time constant of the mean Jbar [s] (>= 0; 0 schedules on the J sample).
        bounded_ref: J_s of the bounded update [unit of J] (>= 0; 0 disables it).

    Channels (one estimate and one dither frequency per group of entries,
    :func:`law_step_channels`)::

        u_i     = C_i (uhat_g + kp z_g) + A_i omega_g cos(omega_g t) + bias_i,   g = channels[i]
        uhat_g' = k (J - e h) omega_g cos(omega_g t + demod_phase) - leak uhat_g,   omega_g = omega r_g

    Every option applies to each channel. Averaged, channel g follows the gradient along its own
    entries, ``uhat_g' = -(k/2) grad J . A_g``, so the equilibria are the isolated stationary
    points of J instead of the (n_free - 1)-dimensional set ``grad J . A = 0`` of the single
    estimate. The averaging needs the frequencies free of the low-order resonances of J
    (Ariyur and Krstic's conditions for multi-parameter extremum seeking): ``r_a != r_b``,
    ``r_a != 2 r_b``, ``r_a != r_b + r_c`` and ``2 r_a != r_b + r_c``, each checked with a
    1 % margin (:data:`CHANNEL_RESONANCE_MARGIN`).

    Attributes:
        channels: Channel of each entry, length n, integers 0..m-1 each used; None or empty:
            all 0, the paper's single estimate.
        channel_ratios: Dither frequency of each channel as a multiple of ``omega``, length m
            (> 0); None or empty: [1.0] (one channel only).
        n_channels: Number of channels m.
        omegas: Dither frequency of each channel, ``omega * channel_ratios`` [rad/s].
        channel_C, channel_A, channel_bias: (m, n) arrays, row g = C, A, bias on the entries
            of channel g and 0 elsewhere (the kernel's layout).
        channel_index: ``channels`` as an int64 array.
    """

    C: np.ndarray
    A: np.ndarray
    k: float
    omega: float
    e: float = 0.0
    h0: float = 0.0
    uhat0: float = 0.0
    scale: np.ndarray | None = None
    uhat_limit: float = math.inf
    command_limit: np.ndarray | None = None
    hold_s: float = 0.0
    kp: float = 0.0
    lpf_stages: int = 1
    lpf_cutoff: float = 1.0
    leak: float = 0.0
    demod_phase: float = 0.0
    bias: np.ndarray | None = None
    delay_comp_s: float = 0.0
    delay_comp_hessian: float = 0.0
    channels: Any = None
    channel_ratios: Any = None
    gain_ref: float = 0.0
    gain_power: float = 1.0
    gain_tau_s: float = 0.0
    bounded_ref: float = 0.0
    n: int = field(init=False)
    options: np.ndarray = field(init=False, repr=False)
    n_channels: int = field(init=False)
    omegas: np.ndarray = field(init=False, repr=False)
    channel_C: np.ndarray = field(init=False, repr=False)
    channel_A: np.ndarray = field(init=False, repr=False)
    channel_bias: np.ndarray = field(init=False, repr=False)
    channel_index: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        c = _vector("C", self.C)
        n = c.size
        a = _vector("A", self.A, n)
        scale = np.ones(n) if self.scale is None else _vector("input_scale", self.scale, n)
        if self.command_limit is None:
            lim = np.full(n, math.inf)
        else:
            lim = np.asarray(self.command_limit, dtype=np.float64).reshape(-1)
            if lim.size != n or np.any(np.isnan(lim)) or np.any(lim <= 0):
                raise ConfigError(f"command_limit = {lim.tolist()}: need {n} values > 0 (inf allowed)",
                                  parameter="command_limit")
        for name in ("k", "omega"):
            v = float(getattr(self, name))
            if not (math.isfinite(v) and v > 0):
                raise ConfigError(f"{name} = {v!r}: must be finite and > 0", parameter=name)
        e = float(self.e)
        if not (math.isfinite(e) and (e == 0.0 or e >= E_MIN)):
            raise ConfigError(f"e = {e!r}: must be 0 (no filter) or finite and >= {E_MIN} 1/s "
                              "(a slower filter is no filter, and the closed form loses precision)",
                              parameter="e")
        for name in ("h0", "uhat0"):
            v = float(getattr(self, name))
            if not math.isfinite(v):
                raise ConfigError(f"{name} = {v!r}: must be finite", parameter=name)
        ul = float(self.uhat_limit)
        if not (ul > 0) or math.isnan(ul):
            raise ConfigError(f"uhat_limit = {ul!r}: must be > 0 (inf for no limit)", parameter="uhat_limit")
        hs = float(self.hold_s)
        if not (math.isfinite(hs) and hs >= 0.0):
            raise ConfigError(f"hold_s = {hs!r}: must be finite and >= 0", parameter="hold_s")
        object.__setattr__(self, "hold_s", hs)
        if abs(float(self.uhat0)) > ul:
            raise ConfigError(f"uhat0 = {self.uhat0!r} exceeds uhat_limit = {ul!r}", parameter="uhat0")
        for name, arr in (("C", c), ("A", a), ("scale", scale), ("command_limit", lim)):
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        object.__setattr__(self, "k", float(self.k))
        object.__setattr__(self, "omega", float(self.omega))
        object.__setattr__(self, "e", e)
        object.__setattr__(self, "h0", float(self.h0))
        object.__setattr__(self, "uhat0", float(self.uhat0))
        object.__setattr__(self, "uhat_limit", ul)
        object.__setattr__(self, "n", n)
        kp = float(self.kp)
        if not (math.isfinite(kp) and kp >= 0.0):
            raise ConfigError(f"kp = {kp!r}: must be finite and >= 0 (0: no proportional path)", parameter="kp")
        ns = self.lpf_stages
        if isinstance(ns, bool) or int(ns) != ns or not (1 <= int(ns) <= MAX_LPF_STAGES):
            raise ConfigError(f"lpf_stages = {ns!r}: must be an integer in [1, {MAX_LPF_STAGES}]",
                              parameter="lpf_stages")
        wl = float(self.lpf_cutoff)
        if not (math.isfinite(wl) and wl > 0.0):
            raise ConfigError(f"lpf_cutoff = {wl!r}: must be finite and > 0 rad/s", parameter="lpf_cutoff")
        leak = float(self.leak)
        if not (math.isfinite(leak) and leak >= 0.0):
            raise ConfigError(f"leak = {leak!r}: must be finite and >= 0 1/s", parameter="leak")
        ph = float(self.demod_phase)
        if not (math.isfinite(ph) and abs(ph) <= math.pi):
            raise ConfigError(f"demod_phase = {ph!r}: must be in [-pi, pi] rad", parameter="demod_phase")
        bias = np.zeros(n) if self.bias is None or np.asarray(self.bias).size == 0 else _vector("bias", self.bias, n)
        bias.setflags(write=False)
        dc = float(self.delay_comp_s)
        if not (math.isfinite(dc) and 0.0 <= dc <= MAX_DELAY_COMP_S):
            raise ConfigError(f"delay_comp_s = {dc!r}: must be in [0, {MAX_DELAY_COMP_S:g}] s (0: no predictor)",
                              parameter="delay_comp_s")
        dh = float(self.delay_comp_hessian)
        if not math.isfinite(dh):
            raise ConfigError(f"delay_comp_hessian = {dh!r}: must be finite (1/s^2)",
                              parameter="delay_comp_hessian")
        gref = float(self.gain_ref)
        if not (math.isfinite(gref) and gref >= 0.0):
            raise ConfigError(f"gain_ref = {gref!r}: must be finite and >= 0 (unit of J; 0: no gain schedule)",
                              parameter="gain_ref")
        gpow = float(self.gain_power)
        if not (math.isfinite(gpow) and 0.0 < gpow <= MAX_GAIN_POWER):
            raise ConfigError(f"gain_power = {gpow!r}: must be in (0, {MAX_GAIN_POWER:g}]", parameter="gain_power")
        gtau = float(self.gain_tau_s)
        if not (math.isfinite(gtau) and gtau >= 0.0):
            raise ConfigError(f"gain_tau_s = {gtau!r}: must be finite and >= 0 s (0: schedule on the J sample)",
                              parameter="gain_tau_s")
        bref = float(self.bounded_ref)
        if not (math.isfinite(bref) and bref >= 0.0):
            raise ConfigError(f"bounded_ref = {bref!r}: must be finite and >= 0 (unit of J; 0: the paper's "
                              "unbounded update)", parameter="bounded_ref")
        active = (kp != 0.0 or leak != 0.0 or ph != 0.0 or bool(np.any(bias != 0.0)) or dc > 0.0
                  or gref > 0.0 or bref > 0.0)
        opts = np.zeros(N_OPTIONS)
        if active:
            opts[O_KP] = kp
            opts[O_NSTAGES] = float(int(ns))
            opts[O_WL] = wl
            opts[O_LEAK] = leak
            opts[O_PHASE] = ph
            opts[O_ACTIVE] = 1.0
            if dc > 0.0:
                opts[O_DCOMP] = dc
                opts[O_DHESS] = dh
            if gref > 0.0:
                opts[O_GREF] = gref
                opts[O_GPOW] = gpow
                opts[O_GTAU] = gtau
            opts[O_BREF] = bref
        opts.setflags(write=False)
        for name, val in (("kp", kp), ("lpf_stages", int(ns)), ("lpf_cutoff", wl), ("leak", leak),
                          ("demod_phase", ph), ("bias", bias), ("delay_comp_s", dc),
                          ("delay_comp_hessian", dh), ("gain_ref", gref), ("gain_power", gpow),
                          ("gain_tau_s", gtau), ("bounded_ref", bref), ("options", opts)):
            object.__setattr__(self, name, val)
        chan, ratios = _channels(self.channels, self.channel_ratios, n)
        m = ratios.size
        omegas = float(self.omega) * ratios
        cc = np.zeros((m, n))
        ca = np.zeros((m, n))
        cb = np.zeros((m, n))
        for i in range(n):
            cc[chan[i], i] = c[i]
            ca[chan[i], i] = a[i]
            cb[chan[i], i] = bias[i]
        for arr in (omegas, cc, ca, cb, chan):
            arr.setflags(write=False)
        object.__setattr__(self, "channels", tuple(int(g) for g in chan))
        object.__setattr__(self, "channel_ratios", tuple(float(r) for r in ratios))
        for name, val in (("n_channels", m), ("omegas", omegas), ("channel_C", cc), ("channel_A", ca),
                          ("channel_bias", cb), ("channel_index", chan)):
            object.__setattr__(self, name, val)

    @property
    def omega_max(self) -> float:
        """Highest dither frequency over the channels [rad/s]."""
        return float(np.max(self.omegas))

    @property
    def robust(self) -> bool:
        """True if any robust option is on (else the law is the paper's)."""
        return bool(self.options[O_ACTIVE])

    @property
    def dither_period_s(self) -> float:
        """Dither period 2 pi / omega [s]."""
        return 2.0 * math.pi / self.omega


class EscVsLaw:
    """Stateful ESC-VS law; the caller owns the loop and the clock.

    Example::

        law = EscVsLaw(EscVsParams(C=[20.5, 31.6, 14.2], A=[6.7e-4, 1e-3, 6.5e-4], k=3.95, omega=25.0, e=4.0))
        u = law.step(t_s, J)          # generalized input, one entry per axis
        tau = law.command             # B * u, saturated
    """

    def __init__(self, params: EscVsParams) -> None:
        self._params = params
        self._state = np.zeros(STATE_SIZE * params.n_channels)
        self._u = np.zeros(params.n)
        self._cmd = np.zeros(params.n)
        self._u_tmp = np.zeros(params.n)
        self._cmd_tmp = np.zeros(params.n)
        self.last_flags = 0
        self.reset()

    @property
    def params(self) -> EscVsParams:
        """Current parameters."""
        return self._params

    def set_params(self, params: EscVsParams) -> None:
        """Swap parameters between steps (same number of axes); the state is kept."""
        if params.n != self._params.n:
            raise ConfigError(f"cannot change the number of axes at run time ({self._params.n} -> {params.n})",
                              parameter="C")
        if params.channels != self._params.channels or params.channel_ratios != self._params.channel_ratios:
            raise ConfigError(f"cannot change the channels at run time ({list(self._params.channels)} ratios "
                              f"{list(self._params.channel_ratios)} -> {list(params.channels)} ratios "
                              f"{list(params.channel_ratios)})", parameter="channels")
        old = self._params
        self._params = params
        lim = params.uhat_limit
        for b in range(0, self._state.size, STATE_SIZE):
            st = self._state[b:b + STATE_SIZE]
            st[S_UHAT] = min(max(st[S_UHAT], -lim), lim)
            if params.kp == 0.0 or old.kp == 0.0 or params.lpf_stages != old.lpf_stages:
                # the low-pass chain only runs while kp > 0: restart it from zero when the path is
                # switched on (no stale filter state from an earlier episode) or re-shaped
                st[S_Z:S_Z + MAX_LPF_STAGES] = 0.0
            if params.delay_comp_s != old.delay_comp_s:
                # the predictor's window integral: seeded at its steady state D_hat * (uhat + kp z_n)
                # when switched on (no stale window), rescaled to the new window when D_hat changes
                if old.delay_comp_s == 0.0:
                    ue = st[S_UHAT]
                    if params.kp != 0.0:
                        ue += params.kp * st[S_Z + params.lpf_stages - 1]
                    st[S_W] = params.delay_comp_s * ue
                else:
                    st[S_W] *= params.delay_comp_s / old.delay_comp_s
            if params.gain_ref > 0.0 and params.gain_tau_s > 0.0 and not (old.gain_ref > 0.0 and old.gain_tau_s > 0.0):
                # the slow mean only runs while it is used: seeded with the latest J when switched on
                st[S_JBAR] = st[S_JPREV]

    def reset(self) -> None:
        """Return uhat, h and the dither phase to their initial values (next step restarts time)."""
        law_reset(self._state, float(self._params.uhat0), float(self._params.h0))
        self._u[:] = 0.0
        self._cmd[:] = 0.0
        self.last_flags = 0

    def resume(self, t_s: float, J: float) -> None:
        """Restart the J hold at ``t_s`` after an input gap, without integrating over the gap.

        Called by the controller when J comes back after a timeout (or when it is re-enabled):
        the next :meth:`step` integrates from ``t_s`` on, not from the last step before the
        gap with J interpolated linearly across it (that would feed seconds of invented J
        into uhat). Kept: ``uhat`` (the learned estimate), the dither phase reference
        (``omega * (t - t0)`` stays a function of the clock) and the counters. With the
        high-pass filter on (``e > 0``), ``h`` is re-seeded to ``J / e``, its steady state for
        a constant J, so the jump of J across the gap does not enter the filtered J
        (``J - e h = 0`` at ``t_s``) and does not kick uhat. ``t_s`` may be before the last
        step (a stale episode after the clock went back). A non-finite ``J`` keeps the
        previous sample; before the first step there is nothing to restart (the next step
        starts the law).

        The kernel is :func:`law_resume` (also called by the offline simulator's loop).
        """
        law_resume(self._state, float(t_s), float(J), float(self._params.e))

    def rephase(self, gap_s: float) -> None:
        """Shift the dither's phase reference by ``gap_s`` [s] (every channel): after a gap the
        dither continues from the phase it had at the last step before the gap instead of
        jumping by ``omega * gap_s``, so the oscillating part of uhat (``k J sin(omega t)``
        for e = 0) stays in phase with the dither. Call before :meth:`resume`."""
        law_rephase(self._state, float(gap_s))

    def decay(self, factor: float) -> None:
        """Multiply uhat, the proportional path's low-pass states and the predictor's window by
        ``factor`` in [0, 1] (every channel): a partial forgetting of what was learned before a gap."""
        law_decay(self._state, float(factor))

    def step(self, t_s: float, J: float) -> np.ndarray:
        """Advance to time ``t_s`` [s] with the latest measurement ``J``; return u (a copy)."""
        p = self._params
        self.last_flags = int(law_step_channels(self._state, float(t_s), float(J), p.k, p.omegas, p.e,
                                                p.uhat_limit, p.channel_C, p.channel_A, p.scale,
                                                p.command_limit, p.hold_s, p.options, p.channel_bias,
                                                p.channel_index, self._u, self._cmd, self._u_tmp,
                                                self._cmd_tmp))
        return self._u.copy()

    @property
    def u(self) -> np.ndarray:
        """Generalized input of the last step."""
        return self._u.copy()

    @property
    def command(self) -> np.ndarray:
        """Physical command of the last step: clip(B * u, +-command_limit)."""
        return self._cmd.copy()

    @property
    def uhat(self) -> float:
        """Control estimate (channel 0's with several channels)."""
        return float(self._state[S_UHAT])

    @property
    def uhat_channels(self) -> np.ndarray:
        """Control estimate of each channel (length n_channels)."""
        return self._state[S_UHAT::STATE_SIZE].copy()

    @property
    def uhat_axis(self) -> np.ndarray:
        """For each entry, the estimate of its channel (what multiplies C_i; :func:`entry_estimates`)."""
        out = np.empty(self._params.n)
        entry_estimates(self._state, self._params.channel_index, out)
        return out

    @property
    def z(self) -> float:
        """Output z_n of the proportional path's low-pass chain (0 while kp = 0; channel 0's)."""
        p = self._params
        return float(self._state[S_Z + p.lpf_stages - 1]) if p.kp != 0.0 else 0.0

    @property
    def h(self) -> float:
        """High-pass filter state."""
        return float(self._state[S_H])

    @property
    def j_used(self) -> float:
        """The J sample used in the last step (after NaN hold)."""
        return float(self._state[S_JPREV])

    @property
    def j_filtered(self) -> float:
        """J after the high-pass filter, ``J - e h`` (equals J when the filter is off)."""
        return float(self._state[S_JPREV] - self._params.e * self._state[S_H])

    @property
    def phase_rad(self) -> float:
        """Dither phase of the last output, wrapped to [0, 2 pi) (channel 0's)."""
        return float(self._state[S_PHASE])

    @property
    def started(self) -> bool:
        """True once a finite J sample has been taken."""
        return bool(self._state[S_INIT])

    @property
    def t_prev_s(self) -> float:
        """Time of the last step that was integrated [s] (0 before the first step)."""
        return float(self._state[S_TPREV])

    @property
    def counters(self) -> dict[str, int]:
        """Event counters since the last reset (steps, over all channels)."""
        s = self._state
        return {"nonfinite_j": int(s[S_N_NONFINITE]), "uhat_clamped": int(s[S_N_CLAMP]),
                "saturated": int(s[S_N_SAT]), "time_backwards": int(s[S_N_BACKWARD])}

    @property
    def raw_state(self) -> np.ndarray:
        """The kernel state vector (read-only view), for the offline simulator and tests."""
        v = self._state.view()
        v.setflags(write=False)
        return v


def warm_up(params: EscVsParams) -> None:
    """Step a throw-away law twice, so that numba loads the law's compiled kernels from its
    cache (or compiles them) now.

    The controller node calls it at start, so that the load does not come at its first J, where
    the delay would look like a J gap to the input guard; ``escvs_ros.cli.precompile`` calls it
    at set-up to fill the cache.
    """
    law = EscVsLaw(params)
    law.step(0.0, 1.0)
    law.step(1e-3, 1.0)
