# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The controller half of one offline closed-loop step, shared by every compiled loop (ROS-free).

Between the plant's clean objective ``J_k`` and the plant step (command held over the step),
the offline loops do the same thing whatever the plant: :func:`controller_step`::

    Jd_k   = delay line (push, then query)   escvs_ros.core.measurement
    Jm_k   = Jd_k + noise(t_k)
    guard, law_step_channels / safe output  escvs_ros.core.law (the controller's input guard)
    tau_k  = command entries by axis         (-1: 0)
    record (every record_every steps)

Its callers differ only in the J line and the plant-step line:
:func:`escvs_ros.offline.sim._closed_loop` (the ODE plants' RK4, also inside the parallel
:func:`~escvs_ros.offline.sim._closed_loop_batch`) and
:func:`escvs_ros.offline.mujoco_loop._mujoco_closed_loop` (MuJoCo, also in its thread batch).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from escvs_ros.core import faults as faultmod
from escvs_ros.core import law as lawmod
from escvs_ros.core import measurement as measmod
from escvs_ros.core.faults import fault_apply
from escvs_ros.core.measurement import TIME_TOL_S, delay_push, delay_query, noise_index
from escvs_ros.util.jitcache import depend_on

#: Entries of the guard state (an int64 array of :data:`GUARD_SIZE`): the time of the last
#: finite J [ns] (0 before the first), then flags: a finite J seen, stale, resume at the next step;
#: then the time of the law's last step [ns] (the length of a gap is measured from it); the time
#: of its last step with a new J and whether there was one; the first stale step of a wind-down
#: (``resume_phase`` last_j) and whether one is on.
G_REF_NS, G_HAD_GOOD, G_STALE, G_RESUME, G_LAST_NS, G_LASTJ_NS, G_HAS_LASTJ, G_WIND_NS, G_WINDING = range(9)
GUARD_SIZE = 9
#: Entries of the resume policy array (float64, :data:`GAP_SIZE`; :func:`gap_args`): the policy
#: code (:data:`GAP_KEEP`, :data:`GAP_DECAY`, :data:`GAP_RESEED`), resume_decay_s, resume_rephase
#: (0/1), uhat0, h0, resume_phase (0 last_step, 1 last_j), max_step_s in ns (the J gap of last_j).
P_POLICY, P_DECAY_S, P_REPHASE, P_UHAT0, P_H0, P_PHASE, P_MAX_STEP_NS = 0, 1, 2, 3, 4, 5, 6
GAP_SIZE = 7
GAP_KEEP, GAP_DECAY, GAP_RESEED = 0.0, 1.0, 2.0
_GAP_CODES = {"keep": GAP_KEEP, "decay": GAP_DECAY, "reseed": GAP_RESEED}


def gap_args(policy: str, decay_s: float, rephase: bool, uhat0: float, h0: float,
             phase: str, max_step_ns: int) -> np.ndarray:
    """The resume policy array of :func:`controller_step` (GapPolicy's fields and the law's initial
    state, :class:`escvs_ros.core.safety.GapPolicy`; ``max_step_ns``: its ``max_step_ns``)."""
    out = np.zeros(GAP_SIZE)
    out[P_PHASE] = 1.0 if phase == "last_j" else 0.0
    out[P_MAX_STEP_NS] = float(max_step_ns)
    out[P_POLICY] = _GAP_CODES[policy]
    out[P_DECAY_S] = float(decay_s)
    out[P_REPHASE] = 1.0 if rephase else 0.0
    out[P_UHAT0] = float(uhat0)
    out[P_H0] = float(h0)
    return out


@njit(cache=True, nogil=True)
def resume_law(lstate: np.ndarray, gap_pol: np.ndarray, t: float, jm: float, e: float, gap_ns: int) -> None:
    """The resume policy across a J gap of ``gap_ns`` (since the law's last step), then the law's
    J hold restarted at ``t``: what :meth:`escvs_ros.core.safety.GuardedLaw._resume` does, with the
    same kernels (``reseed``: the law restarts at the next step)."""
    gap_s = max(0, gap_ns) / 1e9
    code = gap_pol[P_POLICY]
    if code == GAP_RESEED:
        lawmod.law_reset(lstate, gap_pol[P_UHAT0], gap_pol[P_H0])
        return
    if code == GAP_DECAY:
        lawmod.law_decay(lstate, math.exp(-gap_s / gap_pol[P_DECAY_S]))
    if gap_pol[P_REPHASE] != 0.0:
        lawmod.law_rephase(lstate, gap_s)
    lawmod.law_resume(lstate, t, jm, e)
#: Rows of the controller's work array (float64, shape (:data:`WORK_ROWS`, entries)).
W_U, W_CMD, W_U_TMP, W_CMD_TMP, W_UHAT_AXIS, W_WIND = 0, 1, 2, 3, 4, 5
WORK_ROWS = 6


@njit(cache=True, nogil=True)
def controller_step(kk, dt_ns, jt, x, lstate, k, omegas, e, uhat_limit, cs, as_, scale, cmd_limit, hold, opts,
                    biases, chan, c, j_timeout_ns, safe_hold, gap_pol, in_index, delay_s, dbuf_t, dbuf_v, dmeta, noise,
                    noise_period, fcode, fval, fperiod, flate, fst, fbt, fbv, fbm, guard, work, tau, record_every,
                    r, rec_t, rec_j, rec_jm, rec_uhat, rec_h, rec_x, rec_cmd):
    """Step ``kk`` of the controller side, given the plant's clean objective ``jt`` at ``x``;
    fills ``tau`` (the plant inputs, held over the plant step) and returns the records written.

    The law arguments (``k`` .. ``gap_pol``) are :func:`escvs_ros.offline.sim._law_args`, in
    order; ``fcode`` .. ``fbm`` the J fault schedule and its state
    (:func:`escvs_ros.core.faults.fault_apply`; an empty schedule passes J through).
    ``guard`` (int64, :data:`GUARD_SIZE`, zeros at the start) and ``work`` (float64,
    (:data:`WORK_ROWS`, entries)) carry the state between steps. Records every
    ``record_every`` steps at index ``r``.

    The controller's input guard as the node applies it in lockstep (one J per step, the clock
    only going forward; :class:`escvs_ros.core.safety.GuardedLaw`): the J age is the time since
    the last finite J (since 0 before one); above ``j_timeout_ns`` the controller is stale and
    the law is not stepped, the output is the safe output (zero, or with ``safe_hold`` the held
    estimate); the next finite J resumes the law with the resume policy ``gap_pol``
    (:func:`gap_args`, :func:`resume_law`).
    The law is :func:`escvs_ros.core.law.law_step_channels` (one channel: the paper's layout)."""
    u = work[W_U]
    cmd = work[W_CMD]
    t_ns = kk * dt_ns
    t = t_ns / 1e9
    delay_push(dbuf_t, dbuf_v, dmeta, t, jt)
    jm = delay_query(dbuf_t, dbuf_v, dmeta, t, delay_s, TIME_TOL_S)
    if noise.shape[0] > 0:
        ni = noise_index(t, noise_period, TIME_TOL_S)
        if ni >= noise.shape[0]:
            ni = noise.shape[0] - 1
        jm = jm + noise[ni]
    jm = fault_apply(fcode, fval, fperiod, flate, fst, fbt, fbv, fbm, t, jm)
    if guard[G_STALE] == 0 and t_ns - guard[G_REF_NS] > j_timeout_ns:
        guard[G_STALE] = 1
    if math.isfinite(jm):
        # resume after a stale episode, or after a wound-down J gap (resume_phase last_j)
        guard[G_RESUME] = 1 if ((guard[G_STALE] != 0 and guard[G_HAD_GOOD] != 0) or guard[G_WINDING] != 0) else 0
        guard[G_STALE] = 0
        guard[G_HAD_GOOD] = 1
        guard[G_REF_NS] = t_ns
    # resume_phase last_j with timeout_action zero, once the law stepped with a new J: a J gap or
    # a stale J winds the dither down (GuardedLaw._winds)
    winds = (gap_pol[P_PHASE] != 0.0 and not safe_hold and guard[G_HAS_LASTJ] != 0
             and lstate[lawmod.S_INIT] != 0.0)
    # J usable but no new J for more than max_step_s: a J gap
    j_gap = (winds and guard[G_STALE] == 0 and not math.isfinite(jm)
             and t_ns - guard[G_LASTJ_NS] > gap_pol[P_MAX_STEP_NS])
    if guard[G_HAD_GOOD] != 0 and guard[G_STALE] == 0 and not j_gap:
        if guard[G_RESUME] != 0:
            started = lstate[lawmod.S_INIT] != 0.0
            ref = guard[G_LASTJ_NS] if (gap_pol[P_PHASE] != 0.0 and guard[G_HAS_LASTJ] != 0) else guard[G_LAST_NS]
            resume_law(lstate, gap_pol, t, jm, e, t_ns - ref if started else 0)
            guard[G_RESUME] = 0
        lawmod.law_step_channels(lstate, t, jm, k, omegas, e, uhat_limit, cs, as_, scale, cmd_limit, hold,
                                 opts, biases, chan, u, cmd, work[W_U_TMP], work[W_CMD_TMP])
        guard[G_LAST_NS] = t_ns
        if math.isfinite(jm):
            guard[G_LASTJ_NS] = t_ns
            guard[G_HAS_LASTJ] = 1
        guard[G_WINDING] = 0
    elif safe_hold and lstate[lawmod.S_INIT] != 0.0:
        uhat_axis = work[W_UHAT_AXIS]
        lawmod.entry_estimates(lstate, chan, uhat_axis)
        lawmod.hold_estimate_output(uhat_axis, c, scale, cmd_limit, u, cmd)
    else:
        u[:] = 0.0
        cmd[:] = 0.0
        if winds:
            # a J gap or stale: the dither winds down to whole periods since the last new J
            if guard[G_WINDING] == 0:
                guard[G_WINDING] = 1
                guard[G_WIND_NS] = t_ns
            on = work[W_WIND]
            if lawmod.wind_active(t, guard[G_LASTJ_NS] / 1e9, guard[G_WIND_NS] / 1e9, omegas, on):
                wu = work[W_U_TMP]
                lawmod.law_step_channels(lstate, t, jm, k, omegas, e, uhat_limit, cs, as_, scale, cmd_limit, hold,
                                         opts, biases, chan, u, cmd, wu, work[W_CMD_TMP])
                for a in range(u.shape[0]):
                    if on[chan[a]] == 0.0:
                        u[a] = 0.0
                        cmd[a] = 0.0
    for j in range(in_index.shape[0]):
        tau[j] = cmd[in_index[j]] if in_index[j] >= 0 else 0.0
    if kk % record_every == 0:
        rec_t[r] = t
        rec_j[r] = jt
        rec_jm[r] = jm
        rec_uhat[r] = lstate[lawmod.S_UHAT]
        rec_h[r] = lstate[lawmod.S_H]
        for i in range(x.shape[0]):
            rec_x[r, i] = x[i]
        for i in range(cmd.shape[0]):
            rec_cmd[r, i] = cmd[i]
        r += 1
    return r


# resume_law is compiled (and cached) on its own and linked into controller_step as it is: it
# needs its own key on the law's sources, or an edit of the layout (e.g. STATE_SIZE) leaves its
# stale machine code looping over the old block size (seen: out-of-bounds writes, a corrupted heap)
depend_on(resume_law, *lawmod.KERNEL_MODULES)
depend_on(controller_step, *lawmod.KERNEL_MODULES, measmod, faultmod)
