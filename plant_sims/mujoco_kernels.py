# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Compiled MuJoCo plant step (numba), for loops that run without the Python interpreter (ROS-free).

:func:`plant_step` is the step of :meth:`plant_sims.mujoco_plant.MujocoPlant.step` (inputs
written, ``mj_step``, bad-state check, ``mj_kinematics``) as a numba function: it calls
libmujoco's ``mj_step(m, d)`` and ``mj_kinematics(m, d)`` through their C function pointers
(:func:`mj_functions`) on the raw ``mjModel*`` / ``mjData*`` of the Python bindings
(``MjModel._address``, ``MjData._address``), and reads and writes ``qpos``, ``qvel``, ``act``,
``ctrl``, ``xfrc_applied``, ``xmat`` as the bindings' numpy views of that ``mjData``. The
libmujoco that runs is the one the ``mujoco`` package loaded, so a compiled loop and the
``mujoco_sim`` node do the same floating-point operations on the same data.

The addresses are arguments, never compiled-in constants, so the functions stay in numba's
on-disk cache across processes. A function pointer is called by :func:`call_mj`, a numba
intrinsic (``inttoptr`` + ``call``), which holds no GIL: a loop of these steps runs in
parallel threads.

:class:`StepPack` bundles the arguments of :func:`plant_step` for one plant.
"""

from __future__ import annotations

import ctypes
import functools
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic

#: Status of :func:`plant_step`: OK, or MuJoCo flagged a bad qpos/qvel/qacc / the state is non-finite.
OK = 0
NONFINITE = 2

#: Slots of the integer header ``ints`` of :func:`plant_step`.
I_MODEL, I_DATA, I_STEP, I_KIN, I_MODE, I_BODY, I_WORLD = range(7)
#: ``ints[I_MODE]``: inputs into ``ctrl`` of actuators, into ``xfrc_applied`` of a body, or through a
#: mixer into ``ctrl`` of actuators.
MODE_ACTUATORS, MODE_BODY, MODE_MIXER = 0, 1, 2


@intrinsic
def call_mj(typingctx: Any, fn: Any, m: Any, d: Any) -> Any:
    """``((void (*)(const mjModel*, mjData*)) fn)(m, d)``: call a libmujoco function by address."""
    sig = types.void(types.intp, types.intp, types.intp)

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        i8p = ir.IntType(8).as_pointer()
        fnty = ir.FunctionType(ir.VoidType(), [i8p, i8p])
        f = builder.inttoptr(args[0], fnty.as_pointer())
        builder.call(f, [builder.inttoptr(args[1], i8p), builder.inttoptr(args[2], i8p)])
        return context.get_dummy_value()

    return sig, codegen


@functools.lru_cache(maxsize=1)
def mj_functions() -> tuple[int, int]:
    """Addresses of ``mj_step`` and ``mj_kinematics`` in the libmujoco of the ``mujoco`` package."""
    import mujoco

    libs = sorted(Path(mujoco.__file__).parent.glob("libmujoco.so*")) or \
        sorted(Path(mujoco.__file__).parent.glob("libmujoco*.dylib")) or \
        sorted(Path(mujoco.__file__).parent.glob("mujoco*.dll"))
    if not libs:
        raise RuntimeError(f"libmujoco not found beside {mujoco.__file__}")
    lib = ctypes.CDLL(str(libs[0]))           # already loaded by the bindings: the same handle
    return (int(ctypes.cast(lib.mj_step, ctypes.c_void_p).value or 0),
            int(ctypes.cast(lib.mj_kinematics, ctypes.c_void_p).value or 0))


@njit(cache=True, nogil=True)
def rotate_to_world(xmat9: np.ndarray, f6: np.ndarray) -> None:
    """``f6[0:3] = R f6[0:3]`` and ``f6[3:6] = R f6[3:6]`` with ``R = xmat9`` (row-major body -> world)."""
    for b in (0, 3):
        v0, v1, v2 = f6[b], f6[b + 1], f6[b + 2]
        f6[b] = xmat9[0] * v0 + xmat9[1] * v1 + xmat9[2] * v2
        f6[b + 1] = xmat9[3] * v0 + xmat9[4] * v1 + xmat9[5] * v2
        f6[b + 2] = xmat9[6] * v0 + xmat9[7] * v1 + xmat9[8] * v2


@njit(cache=True, nogil=True)
def read_state(qpos: np.ndarray, qvel: np.ndarray, act: np.ndarray, x: np.ndarray) -> None:
    """``x = [qpos, qvel, act]``."""
    nq, nv = qpos.shape[0], qvel.shape[0]
    for i in range(nq):
        x[i] = qpos[i]
    for i in range(nv):
        x[nq + i] = qvel[i]
    for i in range(act.shape[0]):
        x[nq + nv + i] = act[i]


@njit(cache=True, nogil=True)
def write_state(x: np.ndarray, qpos: np.ndarray, qvel: np.ndarray, act: np.ndarray) -> None:
    """``[qpos, qvel, act] = x``."""
    nq, nv = qpos.shape[0], qvel.shape[0]
    for i in range(nq):
        qpos[i] = x[i]
    for i in range(nv):
        qvel[i] = x[nq + i]
    for i in range(act.shape[0]):
        act[i] = x[nq + nv + i]


@njit(cache=True, nogil=True)
def apply_input(ints: np.ndarray, ids: np.ndarray, tau: np.ndarray, ctrl: np.ndarray, xfrc: np.ndarray,
                xmat: np.ndarray, f6: np.ndarray, mixer: np.ndarray, mix_off: np.ndarray) -> None:
    """Write the plant inputs ``tau``: ``ctrl[ids[j]] = tau[j]`` (actuators); ``ctrl[ids[j]] =
    mix_off[j] + sum_i mixer[j, i] tau[i]`` (mixer, summed in input order); or ``f6[ids[j]] =
    tau[j]`` (wrench components), rotated to the world frame with the body's ``xmat`` unless
    world-frame, into ``xfrc_applied[body]``."""
    mode = ints[I_MODE]
    if mode == MODE_ACTUATORS:
        for j in range(ids.shape[0]):
            ctrl[ids[j]] = tau[j]
        return
    if mode == MODE_MIXER:
        for j in range(ids.shape[0]):
            c = mix_off[j]
            for i in range(tau.shape[0]):
                c += mixer[j, i] * tau[i]
            ctrl[ids[j]] = c
        return
    b = ints[I_BODY]
    f6[:] = 0.0
    for j in range(ids.shape[0]):
        f6[ids[j]] = tau[j]
    if ints[I_WORLD] == 0:
        rotate_to_world(xmat[b], f6)
    for i in range(6):
        xfrc[b, i] = f6[i]


@njit(cache=True, nogil=True)
def plant_step(ints: np.ndarray, ids: np.ndarray, tau: np.ndarray, ctrl: np.ndarray, xfrc: np.ndarray,
               xmat: np.ndarray, f6: np.ndarray, mixer: np.ndarray, mix_off: np.ndarray, qpos: np.ndarray,
               qvel: np.ndarray, act: np.ndarray, warn: np.ndarray, warn_idx: np.ndarray, warn_counts: np.ndarray,
               x: np.ndarray, bad: np.ndarray) -> int:
    """One RK4 step of the plant with ``tau`` held (:meth:`MujocoPlant.step`).

    ``x`` holds the state before the step and receives the state after it. On a bad step
    (a count of ``warn[warn_idx]`` changed from ``warn_counts``, or a non-finite state) the
    counts are updated, the bad state goes to ``bad``, the data is put back to ``x`` with its
    kinematics, and NONFINITE is returned.
    """
    m, d = ints[I_MODEL], ints[I_DATA]
    apply_input(ints, ids, tau, ctrl, xfrc, xmat, f6, mixer, mix_off)
    call_mj(ints[I_STEP], m, d)
    changed = False
    for i in range(warn_idx.shape[0]):
        c = warn[warn_idx[i]]
        if c != warn_counts[i]:
            changed = True
            warn_counts[i] = c
    read_state(qpos, qvel, act, bad)
    finite = True
    for i in range(bad.shape[0]):
        if not np.isfinite(bad[i]):
            finite = False
    if changed or not finite:
        write_state(x, qpos, qvel, act)
        call_mj(ints[I_KIN], m, d)
        return NONFINITE
    call_mj(ints[I_KIN], m, d)
    for i in range(x.shape[0]):
        x[i] = bad[i]
    return OK


@dataclass
class StepPack:
    """The arguments of :func:`plant_step` (and of the compiled objective) for one plant.

    The arrays alias the plant's ``MjData``; keep the plant alive while they are used.
    """

    ints: np.ndarray
    ids: np.ndarray
    ctrl: np.ndarray
    xfrc: np.ndarray
    xmat: np.ndarray
    f6: np.ndarray
    mixer: np.ndarray
    mix_off: np.ndarray
    qpos: np.ndarray
    qvel: np.ndarray
    act: np.ndarray
    warn: np.ndarray
    warn_idx: np.ndarray
    warn_counts: np.ndarray
    xquat: np.ndarray
    site_xpos: np.ndarray
    obj_kinds: np.ndarray
    obj_weights: np.ndarray
    obj_index: np.ndarray
    obj_targets: np.ndarray
    obj_single: bool

    def step_args(self) -> tuple:
        """``(ints, ids)``, then (after ``tau``) the rest of :func:`plant_step`'s arguments but
        ``x`` and ``bad``."""
        return (self.ints, self.ids, self.ctrl, self.xfrc, self.xmat, self.f6, self.mixer, self.mix_off,
                self.qpos, self.qvel,
                self.act, self.warn, self.warn_idx, self.warn_counts)

    def objective_args(self) -> tuple:
        """The arguments of :func:`plant_sims.mujoco_objectives.objective_value`."""
        return (self.obj_kinds, self.obj_weights, self.obj_index, self.obj_targets, self.obj_single,
                self.xquat, self.site_xpos)


def step_pack(plant: Any) -> StepPack:
    """The :class:`StepPack` of a :class:`~plant_sims.mujoco_plant.MujocoPlant` (its model and data)."""
    m, d = plant.model, plant.data
    f_step, f_kin = mj_functions()
    body = int(getattr(plant, "_body", -1))
    mixer = getattr(plant, "_mixer", None)
    mode = (MODE_BODY if plant.input_mode != "actuators" else MODE_ACTUATORS if mixer is None else MODE_MIXER)
    world = 1 if getattr(plant, "_xfrc_world", False) else 0
    ints = np.array([m._address, d._address, f_step, f_kin, mode, body, world], dtype=np.int64)
    ids = plant._xfrc_cols if mode == MODE_BODY else plant._act_ids
    obj = plant.objective_fn
    return StepPack(ints=ints, ids=np.ascontiguousarray(ids, dtype=np.int64), ctrl=d.ctrl, xfrc=d.xfrc_applied,
                    xmat=d.xmat, f6=np.zeros(6),
                    mixer=np.zeros((0, 0)) if mixer is None else mixer,
                    mix_off=np.zeros(0) if mixer is None else plant._mix_off,
                    qpos=d.qpos, qvel=d.qvel, act=d.act, warn=d.warning.number,
                    warn_idx=np.array(plant._warn, dtype=np.int64),
                    warn_counts=np.array(plant._warn_counts, dtype=np.int32),
                    xquat=d.xquat, site_xpos=d.site_xpos, obj_kinds=obj.kinds, obj_weights=obj.weights,
                    obj_index=obj.index, obj_targets=obj.targets, obj_single=bool(obj.single))
