# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The stateful law the controller node steps (:class:`EscVsLaw`) and :func:`warm_up`."""

from __future__ import annotations

import numpy as np

from escvs_ros.core.law.channels import entry_estimates, law_step_channels
from escvs_ros.core.law.layout import (
    MAX_LPF_STAGES,
    S_H,
    S_INIT,
    S_JBAR,
    S_JPREV,
    S_N_BACKWARD,
    S_N_CLAMP,
    S_N_NONFINITE,
    S_N_SAT,
    S_PHASE,
    S_TPREV,
    S_UHAT,
    S_W,
    S_Z,
    STATE_SIZE,
)
from escvs_ros.core.law.params import EscVsParams
from escvs_ros.core.law.step import law_decay, law_rephase, law_reset, law_resume
from escvs_ros.errors import ConfigError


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
    """Step a throw-away law twice and take it through a gap (decay, re-phase, resume, reset),
    so that numba loads the law's compiled kernels from its cache (or compiles them) now, not
    at the first gap of a real-time run.

    The controller node calls it at start, so that the load does not come at its first J, where
    the delay would look like a J gap to the input guard; ``escvs_ros.cli.precompile`` calls it
    at set-up to fill the cache.
    """
    law = EscVsLaw(params)
    law.step(0.0, 1.0)
    law.step(1e-3, 1.0)
    law.decay(1.0)
    law.rephase(1e-3)
    law.resume(2e-3, 1.0)
    law.reset()
