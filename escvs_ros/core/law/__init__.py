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

Modules of the package (each public name is re-exported here: import it from
``escvs_ros.core.law``)::

    layout     the state and options vectors' layout (S_*, O_*), the flags, the bounds
    kernel     the paper's law over one step in closed form (dither_integrals, advance_law)
    robust     the robust options' exact steps (leak and phase, low-pass chain, gain schedule,
               bounded update) and their combination _advance_estimates
    predictor  the delay predictor's window integral (advance_predictor)
    step       one step (law_step_opts; law_step, the paper's law); law_resume, law_reset,
               law_rephase and law_decay across a J gap (the resume policies), wind_active
               (the wind-down of a J gap, resume_phase last_j)
    channels   law_step_channels (one estimate per channel), entry_estimates, hold_estimate_output
    params     EscVsParams: validation, the packed options, the channels' layout
    escvs_law  EscVsLaw (reset, resume, rephase, decay, step) and warm_up

Numba invalidates a kernel's cache entry when its own file changes, not when a callee's file or
the layout constants it compiled in change. So every kernel of the package, and every compiled
caller outside it (:mod:`escvs_ros.offline.loop_step`, :mod:`escvs_ros.offline.sim`,
:mod:`escvs_ros.offline.mujoco_loop`), keys its cache on the sources of all of
:data:`KERNEL_MODULES` (:func:`escvs_ros.util.jitcache.depend_on`).
"""

from __future__ import annotations

from types import ModuleType

from numba.core.dispatcher import Dispatcher

from escvs_ros.core.law import channels, kernel, layout, predictor, robust, step
from escvs_ros.core.law.channels import entry_estimates, hold_estimate_output, law_step_channels
from escvs_ros.core.law.escvs_law import EscVsLaw, warm_up
from escvs_ros.core.law.kernel import advance_law, dither_integrals
from escvs_ros.core.law.layout import (
    CHANNEL_RESONANCE_MARGIN,
    E_MIN,
    FLAG_NONFINITE_J,
    FLAG_NOT_STARTED,
    FLAG_SATURATED,
    FLAG_TIME_BACKWARDS,
    FLAG_UHAT_CLAMPED,
    MAX_BOUNDED_RATE,
    MAX_DELAY_COMP_S,
    MAX_GAIN_POWER,
    MAX_LPF_STAGES,
    N_OPTIONS,
    O_ACTIVE,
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
from escvs_ros.core.law.params import EscVsParams
from escvs_ros.core.law.predictor import advance_predictor
from escvs_ros.core.law.robust import (
    advance_bounded,
    advance_leaky,
    advance_lpf_chain,
    advance_mean,
    bounded_phase,
    exp_cos_integrals,
    gain_factor,
)
from escvs_ros.core.law.step import (
    law_decay,
    law_rephase,
    law_reset,
    law_resume,
    law_step,
    law_step_opts,
    wind_active,
)
from escvs_ros.util.jitcache import depend_on

#: The modules the law's compiled kernels are built from (the kernels and the layout constants
#: they compile in). Each kernel's cache key depends on all of their sources, and so must the key
#: of every compiled function outside the package that calls one.
KERNEL_MODULES: tuple[ModuleType, ...] = (layout, kernel, robust, predictor, step, channels)


def _key_kernels_on_sources() -> None:
    """Key the cache of each kernel defined in :data:`KERNEL_MODULES` on all of their sources."""
    for mod in KERNEL_MODULES:
        for obj in vars(mod).values():
            if isinstance(obj, Dispatcher) and obj.py_func.__module__ == mod.__name__:
                depend_on(obj, *KERNEL_MODULES)


_key_kernels_on_sources()

__all__ = [
    "CHANNEL_RESONANCE_MARGIN",
    "E_MIN",
    "EscVsLaw",
    "EscVsParams",
    "FLAG_NONFINITE_J",
    "FLAG_NOT_STARTED",
    "FLAG_SATURATED",
    "FLAG_TIME_BACKWARDS",
    "FLAG_UHAT_CLAMPED",
    "KERNEL_MODULES",
    "MAX_BOUNDED_RATE",
    "MAX_DELAY_COMP_S",
    "MAX_GAIN_POWER",
    "MAX_LPF_STAGES",
    "N_OPTIONS",
    "O_ACTIVE",
    "O_BRATE",
    "O_BREF",
    "O_DCOMP",
    "O_DHESS",
    "O_GPOW",
    "O_GREF",
    "O_GTAU",
    "O_KP",
    "O_LEAK",
    "O_NSTAGES",
    "O_PHASE",
    "O_WL",
    "STATE_SIZE",
    "S_H",
    "S_INIT",
    "S_JBAR",
    "S_JPREV",
    "S_N_BACKWARD",
    "S_N_CLAMP",
    "S_N_NONFINITE",
    "S_N_SAT",
    "S_PHASE",
    "S_PSI",
    "S_T0",
    "S_TPREV",
    "S_UHAT",
    "S_W",
    "S_Z",
    "S_ZTMP",
    "advance_bounded",
    "advance_law",
    "advance_leaky",
    "advance_lpf_chain",
    "advance_mean",
    "advance_predictor",
    "bounded_phase",
    "dither_integrals",
    "entry_estimates",
    "exp_cos_integrals",
    "gain_factor",
    "hold_estimate_output",
    "law_decay",
    "law_rephase",
    "law_reset",
    "law_resume",
    "law_step",
    "law_step_channels",
    "law_step_opts",
    "warm_up",
    "wind_active",
]
