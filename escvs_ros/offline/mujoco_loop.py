# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The offline closed loop on a MuJoCo plant: the lockstep step sequence, compiled (ROS-free).

:func:`escvs_ros.offline.sim.simulate` and :func:`~escvs_ros.offline.sim.simulate_batch` run
this loop for a :class:`plant_sims.mujoco_plant.MujocoPlant`. One step k is the step of the
``mujoco_sim`` node in lockstep with the controller and the injectors, and of the offline loop
of the ODE plants (:func:`escvs_ros.offline.sim._closed_loop`)::

    J_k   = J(data)                       plant_sims.mujoco_objectives.objective_value (kinematics of x_k)
    Jd_k  = delay line (push, then query)  escvs_ros.core.measurement
    Jm_k  = Jd_k + noise(t_k)
    guard, law_step_channels / safe output escvs_ros.core.law (the controller's input guard)
    tau   = command entries by axis        (-1: 0)
    x_k+1 = mj_step with tau held; mj_kinematics   plant_sims.mujoco_kernels.plant_step

The law, the delay line, the noise index, the objective and the plant step are the compiled
functions the nodes call, inlined here; MuJoCo runs through its C entry points on the plant's
own ``mjData``. So a lockstep run over DDS and this loop agree bit for bit.

Batches run one loop per thread (the loop holds no GIL; MuJoCo runs in C).
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numpy as np
from numba import njit

from escvs_ros.core import law as lawmod
from escvs_ros.core import measurement as measmod
from escvs_ros.core.measurement import TIME_TOL_S, delay_push, delay_query, noise_index
from escvs_ros.util.jitcache import depend_on
from plant_sims import mujoco_kernels as mk
from plant_sims import mujoco_objectives as mo


@njit(cache=True, nogil=True)
def _mujoco_closed_loop(ints, ids, ctrl, xfrc, xmat, f6, mixer, mix_off, qpos, qvel, act, warn, warn_idx,
                        warn_counts,
                        ok, ow, oi, ot, osingle, xquat, site_xpos, x, bad,
                        dt_ns, n_steps, lstate, k, omegas, e, uhat_limit, cs, as_, scale, cmd_limit,
                        hold, opts, biases, chan, c, j_timeout_ns, safe_hold, in_index, delay_s, dbuf_t, dbuf_v,
                        dmeta, noise, noise_period, record_every, rec_t, rec_j, rec_jm, rec_uhat, rec_h, rec_x,
                        rec_cmd):
    """Compiled closed loop on a MuJoCo plant; returns (status, failing step, records).

    The arguments from ``dt_ns`` on are those of :func:`escvs_ros.offline.sim._closed_loop` (the
    law's come from :func:`escvs_ros.offline.sim._law_args` in the same order): a law argument
    added there is added here too, and passed on to ``law_step_channels`` the same way.

    ``x`` is the plant state ``[qpos, qvel, act]`` (kept in step with the data), ``bad``
    receives the state of a failed step. The controller side (delay, noise, input guard, law,
    command by axis) is the sequence of :func:`escvs_ros.offline.sim._closed_loop`."""
    nx = x.shape[0]
    n = c.shape[0]
    nu = in_index.shape[0]
    u = np.zeros(n)
    cmd = np.zeros(n)
    u_tmp = np.zeros(n)
    cmd_tmp = np.zeros(n)
    uhat_axis = np.zeros(n)
    tau = np.zeros(nu)
    has_noise = noise.shape[0] > 0
    r = 0
    ref_ns = 0                  # time of the last finite J (0 before the first)
    had_good = False
    stale = False
    resume = False
    for kk in range(n_steps):
        t_ns = kk * dt_ns
        t = t_ns / 1e9
        jt = mo.objective_value(ok, ow, oi, ot, osingle, xquat, site_xpos)
        delay_push(dbuf_t, dbuf_v, dmeta, t, jt)
        jm = delay_query(dbuf_t, dbuf_v, dmeta, t, delay_s, TIME_TOL_S)
        if has_noise:
            ni = noise_index(t, noise_period, TIME_TOL_S)
            if ni >= noise.shape[0]:
                ni = noise.shape[0] - 1
            jm = jm + noise[ni]
        if not stale and t_ns - ref_ns > j_timeout_ns:
            stale = True
        if math.isfinite(jm):
            resume = stale and had_good
            stale = False
            had_good = True
            ref_ns = t_ns
        if had_good and not stale:
            if resume:
                lawmod.law_resume(lstate, t, jm, e)
                resume = False
            lawmod.law_step_channels(lstate, t, jm, k, omegas, e, uhat_limit, cs, as_, scale, cmd_limit, hold,
                                     opts, biases, chan, u, cmd, u_tmp, cmd_tmp)
        elif safe_hold and lstate[lawmod.S_INIT] != 0.0:
            lawmod.entry_estimates(lstate, chan, uhat_axis)
            lawmod.hold_estimate_output(uhat_axis, c, scale, cmd_limit, u, cmd)
        else:
            u[:] = 0.0
            cmd[:] = 0.0
        for j in range(nu):
            tau[j] = cmd[in_index[j]] if in_index[j] >= 0 else 0.0
        if kk % record_every == 0:
            rec_t[r] = t
            rec_j[r] = jt
            rec_jm[r] = jm
            rec_uhat[r] = lstate[lawmod.S_UHAT]
            rec_h[r] = lstate[lawmod.S_H]
            for i in range(nx):
                rec_x[r, i] = x[i]
            for i in range(n):
                rec_cmd[r, i] = cmd[i]
            r += 1
        status = mk.plant_step(ints, ids, tau, ctrl, xfrc, xmat, f6, mixer, mix_off, qpos, qvel, act, warn,
                               warn_idx, warn_counts, x, bad)
        if status != mk.OK:
            return status, kk, r
    return 0, n_steps, r


depend_on(_mujoco_closed_loop, lawmod, measmod, mk, mo)


def run(plant: Any, n_steps: int, dt_ns: int, lstate: np.ndarray, law_args: Sequence[Any], in_index: np.ndarray,
        delay_s: float, noise: np.ndarray, noise_period: float, record_every: int,
        rec: dict[str, np.ndarray]) -> tuple[int, int, str | None]:
    """Run the closed loop on ``plant`` (a fresh :class:`~plant_sims.mujoco_plant.MujocoPlant` at its
    initial state) into the record arrays ``rec`` (keys t, j, jm, uhat, h, x, cmd).

    ``law_args`` is :func:`escvs_ros.offline.sim._law_args`. Returns (records written, steps
    done, error text or None); a bad step ends the run with the plant node's error text.
    """
    plant.model.opt.timestep = dt_ns / 1e9           # the node's step: ns_to_s(dt_ns)
    pack = mk.step_pack(plant)
    x = np.ascontiguousarray(plant.x, dtype=np.float64).copy()
    bad = np.zeros_like(x)
    dcap = int(math.ceil(delay_s / (dt_ns / 1e9))) + 4
    status, kdone, nr = _mujoco_closed_loop(
        *pack.step_args(), *pack.objective_args(), x, bad, dt_ns, n_steps, lstate, *law_args, in_index,
        delay_s, np.zeros(dcap), np.zeros(dcap), np.zeros(2), noise, noise_period, record_every,
        rec["t"], rec["j"], rec["jm"], rec["uhat"], rec["h"], rec["x"], rec["cmd"])
    plant.x = x.copy()
    plant.t_s = (kdone * dt_ns) / 1e9
    plant._warn_counts = [int(v) for v in pack.warn_counts]
    error = None
    if status != mk.OK:
        error = str(plant.nonfinite_error((kdone * dt_ns) / 1e9, bad))
    return int(nr), int(kdone), error


def workers(runs: int) -> int:
    """Threads for a batch of ``runs`` loops: one per available core, at most ``runs``."""
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:                      # pragma: no cover - not Linux
        cores = os.cpu_count() or 1
    return max(1, min(runs, cores))


def run_batch(plants: Sequence[Any], n_entries: int, n_steps: int, dt_ns: int, lstate0: np.ndarray,
              law_args: Sequence[Any], in_index: np.ndarray, delay_s: float, noise: np.ndarray, noise_period: float,
              record_every: int, threads: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """One loop per plant (row ``i`` of ``noise`` for plant ``i``; ``n_entries`` controller
    entries), in parallel threads (``threads``: default one per core).

    Returns (J records of shape (runs, samples), NaN past a failure; status per run, 0 = completed).
    """
    runs = len(plants)
    nrec = (n_steps + record_every - 1) // record_every
    rec_j = np.full((runs, nrec), np.nan)
    status = np.zeros(runs, dtype=np.int64)

    def one(i: int) -> None:
        p = plants[i]
        rec = dict(t=np.zeros(nrec), j=np.zeros(nrec), jm=np.zeros(nrec), uhat=np.zeros(nrec),
                   h=np.zeros(nrec), x=np.zeros((nrec, p.x.size)), cmd=np.zeros((nrec, n_entries)))
        nr, _, err = run(p, n_steps, dt_ns, lstate0.copy(), law_args, in_index, delay_s, noise[i],
                         noise_period, record_every, rec)
        rec_j[i, :nr] = rec["j"][:nr]
        status[i] = 0 if err is None else mk.NONFINITE

    n_threads = workers(runs) if threads is None else max(1, int(threads))
    if n_threads == 1:
        for i in range(runs):
            one(i)
    else:
        with ThreadPoolExecutor(max_workers=n_threads) as pool:
            list(pool.map(one, range(runs)))
    return rec_j, status
