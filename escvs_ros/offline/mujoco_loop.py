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

The controller side (delay to record) is :func:`escvs_ros.offline.loop_step.controller_step`,
the one of the ODE plants' loop too; the law, the delay line, the noise index, the objective
and the plant step are the compiled functions the nodes call; MuJoCo runs through its C entry
points on the plant's own ``mjData``. So a lockstep run over DDS and this loop agree bit for bit.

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

from escvs_ros.core import faults as faultmod
from escvs_ros.core import law as lawmod
from escvs_ros.core import measurement as measmod
from escvs_ros.offline import loop_step as ls
from escvs_ros.util.jitcache import depend_on
from plant_sims import mujoco_kernels as mk
from plant_sims import mujoco_objectives as mo


@njit(cache=True, nogil=True)
def _mujoco_closed_loop(ints, ids, ctrl, xfrc, xmat, f6, mixer, mix_off, qpos, qvel, act, warn, warn_idx,
                        warn_counts,
                        ok, ow, oi, ot, osingle, xquat, site_xpos, x, bad,
                        dt_ns, n_steps, lstate, k, omegas, e, uhat_limit, cs, as_, scale, cmd_limit,
                        hold, opts, biases, chan, c, j_timeout_ns, safe_hold, gap_pol, in_index, delay_s, dbuf_t,
                        dbuf_v, dmeta, noise, noise_period, record_every, rec_t, rec_j, rec_jm, rec_uhat, rec_h, rec_x,
                        rec_cmd):
    """Compiled closed loop on a MuJoCo plant; returns (status, failing step, records).

    The arguments from ``dt_ns`` on are those of :func:`escvs_ros.offline.sim._closed_loop` (the
    law's come from :func:`escvs_ros.offline.sim._law_args` in the same order), passed on to
    :func:`escvs_ros.offline.loop_step.controller_step`, the controller side of both loops
    (delay, noise, input guard, law, command by axis, record).

    ``x`` is the plant state ``[qpos, qvel, act]`` (kept in step with the data), ``bad``
    receives the state of a failed step."""
    ctl = np.zeros((ls.WORK_ROWS, c.shape[0]))
    guard = np.zeros(ls.GUARD_SIZE, dtype=np.int64)
    tau = np.zeros(in_index.shape[0])
    # no J fault schedule here (simulate() refuses one for a MuJoCo plant): an empty one passes J through
    fcode = np.zeros(0, dtype=np.int8)
    fz = np.zeros(0)
    fst = np.zeros(2)
    fbm = np.zeros(2)
    r = 0
    for kk in range(n_steps):
        jt = mo.objective_value(ok, ow, oi, ot, osingle, xquat, site_xpos)
        r = ls.controller_step(kk, dt_ns, jt, x, lstate, k, omegas, e, uhat_limit, cs, as_, scale, cmd_limit, hold,
                               opts, biases, chan, c, j_timeout_ns, safe_hold, gap_pol, in_index, delay_s, dbuf_t,
                               dbuf_v, dmeta, noise, noise_period, fcode, fz, 1.0, 0.0, fst, fz, fz, fbm, guard, ctl,
                               tau, record_every, r, rec_t, rec_j, rec_jm, rec_uhat, rec_h, rec_x, rec_cmd)
        status = mk.plant_step(ints, ids, tau, ctrl, xfrc, xmat, f6, mixer, mix_off, qpos, qvel, act, warn,
                               warn_idx, warn_counts, x, bad)
        if status != mk.OK:
            return status, kk, r
    return 0, n_steps, r


depend_on(_mujoco_closed_loop, ls, *lawmod.KERNEL_MODULES, measmod, mk, mo, faultmod)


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
