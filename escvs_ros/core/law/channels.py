# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The law with one estimate and one dither frequency per channel (:func:`law_step_channels`), the
estimate of each entry and the ``hold_estimate`` safe output built from it."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from escvs_ros.core.law.layout import FLAG_SATURATED, FLAG_UHAT_CLAMPED, S_N_CLAMP, S_N_SAT, S_UHAT, STATE_SIZE
from escvs_ros.core.law.step import law_step_opts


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
