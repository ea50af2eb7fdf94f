# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""One step of the law (:func:`law_step_opts`; :func:`law_step`, the paper's law) and the restart
of its J hold after an input gap (:func:`law_resume`)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from escvs_ros.core.law.kernel import advance_law
from escvs_ros.core.law.layout import (
    FLAG_NONFINITE_J,
    FLAG_NOT_STARTED,
    FLAG_SATURATED,
    FLAG_TIME_BACKWARDS,
    FLAG_UHAT_CLAMPED,
    MAX_LPF_STAGES,
    N_OPTIONS,
    O_ACTIVE,
    O_BRATE,
    O_BREF,
    O_DCOMP,
    O_GTAU,
    O_KP,
    O_NSTAGES,
    S_H,
    S_INIT,
    S_JBAR,
    S_JPREV,
    S_N_BACKWARD,
    S_N_CLAMP,
    S_N_NONFINITE,
    S_N_SAT,
    S_PHASE,
    S_PSI,
    S_T0,
    S_TPREV,
    S_UHAT,
    S_W,
    S_Z,
    S_ZTMP,
    STATE_SIZE,
)
from escvs_ros.core.law.predictor import advance_predictor
from escvs_ros.core.law.robust import _advance_estimates, advance_mean


@njit(cache=True, nogil=True)
def _bounded_psi(state: np.ndarray, e: float, opts: np.ndarray) -> float:
    """The bounded update's phase psi of the output: ``(J - e h) / J_s`` of the latest sample, or
    the rate-limited phase ``state[S_PSI]`` with ``opts[O_BRATE] > 0``."""
    if opts[O_BRATE] > 0.0:
        return state[S_PSI]
    return (state[S_JPREV] - e * state[S_H]) / opts[O_BREF]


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
        if active and opts[O_BREF] > 0.0:
            state[S_PSI] = (j - e * state[S_H]) / opts[O_BREF]
    else:
        dt = t - state[S_TPREV]
        if dt > 0.0:
            if active and opts[O_DCOMP] > 0.0:
                ue0 = state[S_UHAT]
                if opts[O_KP] != 0.0:
                    ue0 += opts[O_KP] * state[S_Z + int(opts[O_NSTAGES]) - 1]
                dt_pred = dt
            if active:
                uhat1, h1, psi1 = _advance_estimates(state, state[S_UHAT], state[S_H], state[S_JPREV], j,
                                                     state[S_TPREV] - state[S_T0], dt, k, omega, e, opts, S_Z)
                state[S_PSI] = psi1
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
            uh, _h, _psi = _advance_estimates(state, uh, state[S_H], state[S_JPREV], state[S_JPREV], t_rel,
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
            dphase -= _bounded_psi(state, e, opts)
        dither = (math.sin(dphase + omega * hold) - math.sin(dphase)) / hold
    else:
        dphase = phase
        if active and opts[O_BREF] > 0.0:
            dphase -= _bounded_psi(state, e, opts)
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
def law_step(state: np.ndarray, t: float, j: float, k: float, omega: float, e: float,
             uhat_limit: float, c: np.ndarray, a: np.ndarray, scale: np.ndarray,
             cmd_limit: np.ndarray, hold: float, u_out: np.ndarray, cmd_out: np.ndarray) -> int:
    """The paper's law: :func:`law_step_opts` with every option off (same numerics)."""
    return law_step_opts(state, t, j, k, omega, e, uhat_limit, c, a, scale, cmd_limit, hold,
                         np.zeros(N_OPTIONS), np.zeros(c.shape[0]), u_out, cmd_out)


@njit(cache=True, nogil=True)
def law_resume(state: np.ndarray, t: float, j: float, e: float) -> None:
    """Restart the J hold at ``t`` [s] after an input gap (see :meth:`EscVsLaw.resume`), in
    every channel's block of ``state``. The bounded update's rate-limited phase (``bounded_rate``)
    is kept: it moves from where it was towards the new J at its limited rate, so the dither's
    phase does not jump with J across the gap (without the limit it jumps by the step of J / J_s)."""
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
def wind_active(t: float, t_j: float, t_stale: float, omegas: np.ndarray, out: np.ndarray) -> bool:
    """The wind-down of ``resume_phase`` = ``last_j`` (GuardedLaw and the offline loop): for
    each channel c, ``out[c]`` = 1.0 while its dither still runs at time ``t`` [s], i.e. up to the
    first whole number of its periods ``2 pi / omegas[c]`` since ``t_j`` (the law's last step with
    a new J) that is not before ``t_stale`` (the first step of the J gap), else 0.0; True if any runs.
    The dither then stops at the phase of the last J, the one it resumes from."""
    any_on = False
    for c in range(omegas.shape[0]):
        period = 2.0 * math.pi / omegas[c]
        end = t_j + math.ceil((t_stale - t_j) / period) * period
        on = t <= end
        out[c] = 1.0 if on else 0.0
        any_on = any_on or on
    return any_on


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
