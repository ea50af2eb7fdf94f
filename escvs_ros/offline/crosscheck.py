# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Open-loop cross-check of the MuJoCo models against the plant_sims models (ROS-free).

Both plants get the same torque sequence, held over each interval of ``dt`` (the torque the
closed loop of ``escvs-sim`` commanded on the config, dither included), and are integrated with
their own RK4 at ``dt``, ``dt/2`` and ``dt/4`` (substeps inside each held interval, so every run
integrates the same piecewise-constant ODE). The MuJoCo state is mapped to the plant_sims
layout (:func:`to_plant_sims`).

Tolerance from the integrators: for each plant the global error of the ``dt`` run is
estimated by step halving (Richardson), ``err(dt) ~= |x(dt) - x(dt/2)| * 2^p / (2^p - 1)``,
with the order ``p`` observed from the three runs (``|x(dt) - x(dt/2)| / |x(dt/2) - x(dt/4)|
= 2^p``). Two correct models of the same ODE differ at ``dt`` by at most the sum of their
errors; the test allows twice that, plus a rounding floor.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from escvs_ros.offline.sim import Experiment, simulate
from plant_sims.base import Plant
from plant_sims.mujoco_objectives import euler321, euler321_to_quat_wxyz
from plant_sims.mujoco_plant import MujocoPlant
from plant_sims.quadcopter import Quadcopter
from plant_sims.satellite import Satellite

#: Rounding floor of the comparison (float64 state, 10^4 steps).
ROUND_FLOOR = 1e-11


def to_plant_sims(system: str, xm: np.ndarray) -> np.ndarray:
    """The plant_sims state of a MuJoCo state of the shipped model of ``system``."""
    if system == "satellite":
        qw, qx, qy, qz = xm[3:7]
        w = xm[13:16]
        return np.concatenate([[qx, qy, qz, qw], w, w + xm[16:19]])
    if system == "quadcopter":
        psi, theta, phi = euler321(xm[3:7])
        return np.concatenate([[psi, theta, phi], xm[10:13]])
    raise ValueError(f"no state map for {system!r}")


def mujoco_initial(system: str, x0: np.ndarray) -> tuple[list[float], list[float]]:
    """(qpos0, qvel0) of the shipped MuJoCo model for a plant_sims initial state."""
    if system == "satellite":
        q = x0[0:4] / np.linalg.norm(x0[0:4])
        w, wrw = x0[4:7], x0[7:10]
        return [0.0, 0.0, 0.0, q[3], q[0], q[1], q[2], 0.0, 0.0, 0.0], \
               [0.0, 0.0, 0.0, *w.tolist(), *(wrw - w).tolist()]
    if system == "quadcopter":
        return [0.0, 0.0, 0.0, *euler321_to_quat_wxyz(*x0[0:3]).tolist()], \
               [0.0, 0.0, 0.0, *x0[3:6].tolist()]
    raise ValueError(f"no state map for {system!r}")


def torque_sequence(config: str, duration_s: float, plant: Mapping[str, Any] | None = None) -> tuple[np.ndarray, float]:
    """(tau[k, input], dt) commanded by the escvs-sim closed loop of ``config`` (dither included)."""
    exp = Experiment.from_files(config, duration_s=duration_s, plant=plant)
    res = simulate(exp)
    imap = exp.input_map
    tau = np.zeros((len(res.t), len(imap)))
    for j, i in enumerate(imap):
        if i >= 0:
            tau[:, j] = res.command[:, i]
    return tau, exp.dt_s


def run_open_loop(plant: Plant, tau: np.ndarray, dt_s: float, sub: int,
                  to_ps: Callable[[np.ndarray], np.ndarray] | None = None) -> np.ndarray:
    """States at the start of every held interval and at the end ([n+1, nx], plant_sims layout)."""
    h = dt_s / sub
    out = []
    conv = (lambda x: x.copy()) if to_ps is None else to_ps
    out.append(conv(plant.x))
    for row in tau:
        for _ in range(sub):
            plant.step(row, h)
        out.append(conv(plant.x))
    return np.array(out)


@dataclass
class Comparison:
    """Result of :func:`compare` (max-norm over the run and the state)."""

    system: str
    dt_s: float
    t: np.ndarray
    x_ps: np.ndarray
    x_mj: np.ndarray
    diff: float                       # |x_mj(dt) - x_ps(dt)|
    diff_fine: float                  # |x_mj(dt/4) - x_ps(dt/4)|
    err_ps: float                     # Richardson estimate of plant_sims' error at dt
    err_mj: float                     # same for MuJoCo
    order_ps: float
    order_mj: float
    j_ps: np.ndarray = field(default_factory=lambda: np.zeros(0))
    j_mj: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @property
    def tolerance(self) -> float:
        """2 * (err_ps + err_mj) + rounding floor."""
        return 2.0 * (self.err_ps + self.err_mj) + ROUND_FLOOR


def _richardson(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> tuple[float, float]:
    d1 = float(np.max(np.abs(a - b)))
    d2 = float(np.max(np.abs(b - c)))
    p = math.log2(d1 / d2) if d1 > 0 and d2 > 0 else 4.0
    pe = min(max(p, 1.0), 6.0)
    return d1 * 2 ** pe / (2 ** pe - 1), p


def compare(system: str, ps_config: str, mj_config: str, duration_s: float = 10.0,
            ps_overrides: Mapping[str, Any] | None = None) -> Comparison:
    """Drive both models with the closed-loop torque sequence of ``ps_config`` (see the module doc)."""
    from escvs_ros.schemas.files import load_params_files, node_params

    tau, dt = torque_sequence(ps_config, duration_s, ps_overrides)
    pcls = {"satellite": Satellite, "quadcopter": Quadcopter}[system]
    pvals = dict(node_params(load_params_files([ps_config]), pcls.NODE_NAME))
    pvals.update(ps_overrides or {})
    mvals = dict(node_params(load_params_files([mj_config]), MujocoPlant.NODE_NAME))
    x0 = pcls(pvals).x0
    mvals["qpos0"], mvals["qvel0"] = mujoco_initial(system, x0)
    conv = lambda x: to_plant_sims(system, x)  # noqa: E731
    ps = [run_open_loop(pcls(pvals), tau, dt, s) for s in (1, 2, 4)]
    mj = [run_open_loop(MujocoPlant(mvals), tau, dt, s, conv) for s in (1, 2, 4)]
    err_ps, p_ps = _richardson(*ps)
    err_mj, p_mj = _richardson(*mj)
    t = np.arange(len(tau) + 1) * dt
    pj = pcls(pvals)
    mp = MujocoPlant(mvals)
    j_ps = np.array([pj.objective(np.ascontiguousarray(x)) for x in ps[0]])
    j_mj = np.array([_j_from_ps(mp, system, x) for x in mj[0]])
    return Comparison(system=system, dt_s=dt, t=t, x_ps=ps[0], x_mj=mj[0],
                      diff=float(np.max(np.abs(mj[0] - ps[0]))),
                      diff_fine=float(np.max(np.abs(mj[2] - ps[2]))),
                      err_ps=err_ps, err_mj=err_mj, order_ps=p_ps, order_mj=p_mj, j_ps=j_ps, j_mj=j_mj)


def _j_from_ps(mp: MujocoPlant, system: str, x_ps: np.ndarray) -> float:
    q, v = mujoco_initial(system, x_ps)
    return mp.objective(np.array(q + v))


def summary(c: Comparison) -> dict[str, Any]:
    """Table row of a comparison."""
    return {"system": c.system, "dt_s": c.dt_s, "max_abs_diff": c.diff, "max_abs_diff_dt4": c.diff_fine,
            "err_plant_sims": c.err_ps, "order_plant_sims": c.order_ps, "err_mujoco": c.err_mj,
            "order_mujoco": c.order_mj, "tolerance": c.tolerance,
            "max_J_diff": float(np.max(np.abs(c.j_mj - c.j_ps)))}


class RotorQuadReference:
    """An independent model of ``plant_sims/models/quadcopter_rotors.xml``: its rigid-body ODE
    written out and integrated by RK4 in numpy (state in the MuJoCo layout ``[p, q (w, x, y, z),
    v (world), W (body), f (the four thrusts)]``)::

        p' = v,   q' = q (x) (0, W) / 2,   m v' = R(q) (0, 0, sum f) + m g,
        I W' = tau(f) - W x I W - k_r W,   f' = (clip(ctrl, 0, f_max) - f) / tau_m,
        tau(f) = sum_j r_j x (0, 0, f_j) + (0, 0, s_j k_m f_j),   ctrl = mixer_offset + mixer tau_cmd

    The physical values (mass, inertia, rotor positions and gears, lag, thrust range, drag) are
    read from the compiled ``MjModel`` of the plant, so the check is on the dynamics, not on a
    transcription of the numbers.
    """

    def __init__(self, plant: MujocoPlant) -> None:
        m = plant.model
        mj = plant._mj
        b = mj.mj_name2id(m, mj.mjtObj.mjOBJ_BODY, plant.values["objective_body"])
        self.mass = float(m.body_mass[b])
        self.inertia = np.array(m.body_inertia[b])
        self.gravity = np.array(m.opt.gravity)
        ids = plant._act_ids
        self.r = np.array([m.site_pos[m.actuator_trnid[a, 0]] for a in ids])
        self.km = np.array([m.actuator_gear[a, 5] for a in ids])
        self.tau_m = np.array([m.actuator_dynprm[a, 0] for a in ids])
        self.fmax = np.array([m.actuator_ctrlrange[a, 1] for a in ids])
        self.fmin = np.array([m.actuator_ctrlrange[a, 0] for a in ids])
        drag = [a for a in range(m.nu) if a not in set(ids.tolist())]
        self.kr = np.zeros(3)
        for a in drag:                                   # -k_r W about the axis of the gear
            self.kr += -m.actuator_biasprm[a, 2] * np.abs(m.actuator_gear[a, 3:6])
        if plant._mixer is None:
            raise ValueError("RotorQuadReference needs a plant with a mixer (docs/tuning/mujoco_quad_rotors.yaml)")
        self.mixer: np.ndarray = plant._mixer
        self.offset: np.ndarray = plant._mix_off
        self.x = plant.x0.copy()

    def deriv(self, x: np.ndarray, ctrl: np.ndarray) -> np.ndarray:
        """dx/dt at ``x`` with the rotor commands ``ctrl`` (already clipped)."""
        q, v, w, f = x[3:7], x[7:10], x[10:13], x[13:17]
        qw, qx, qy, qz = q
        wx, wy, wz = w
        dq = 0.5 * np.array([-qx * wx - qy * wy - qz * wz, qw * wx + qy * wz - qz * wy,
                             qw * wy - qx * wz + qz * wx, qw * wz + qx * wy - qy * wx])
        R = np.array([[1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qw * qz), 2 * (qx * qz + qw * qy)],
                      [2 * (qx * qy + qw * qz), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qw * qx)],
                      [2 * (qx * qz - qw * qy), 2 * (qy * qz + qw * qx), 1 - 2 * (qx * qx + qy * qy)]])
        nq = float(q @ q)
        dv = R @ np.array([0.0, 0.0, f.sum()]) / (self.mass * nq) + self.gravity
        tau = np.zeros(3)
        for j in range(4):
            tau += np.cross(self.r[j], [0.0, 0.0, f[j]]) + np.array([0.0, 0.0, self.km[j] * f[j]])
        Iw = self.inertia * w
        dw = (tau - np.cross(w, Iw) - self.kr * w) / self.inertia
        df = (ctrl - f) / self.tau_m
        return np.concatenate([v, dq, dv, dw, df])

    def step(self, tau: np.ndarray, h: float) -> None:
        """One RK4 step of ``h`` with the torque command ``tau`` held."""
        ctrl = np.clip(self.offset + self.mixer @ np.asarray(tau, dtype=np.float64), self.fmin, self.fmax)
        x = self.x
        k1 = self.deriv(x, ctrl)
        k2 = self.deriv(x + 0.5 * h * k1, ctrl)
        k3 = self.deriv(x + 0.5 * h * k2, ctrl)
        k4 = self.deriv(x + h * k3, ctrl)
        self.x = x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)


def compare_rotor_quad(config: str, duration_s: float = 10.0) -> Comparison:
    """The MuJoCo rotor quadcopter against :class:`RotorQuadReference` under the closed-loop
    torque sequence of ``config`` (escvs-sim on the MuJoCo model itself), as :func:`compare`.
    The quaternion of the reference is normalised for the comparison (RK4 in R^4 drifts off
    the unit sphere at the order of its error)."""
    from escvs_ros.schemas.files import load_params_files, node_params

    tau, dt = torque_sequence(config, duration_s)
    mvals = dict(node_params(load_params_files([config]), MujocoPlant.NODE_NAME))

    def unit(x: np.ndarray) -> np.ndarray:
        y = x.copy()
        y[3:7] /= np.linalg.norm(y[3:7])
        return y

    ref = [run_open_loop(RotorQuadReference(MujocoPlant(mvals)), tau, dt, s, unit) for s in (1, 2, 4)]  # type: ignore[arg-type]
    mj = [run_open_loop(MujocoPlant(mvals), tau, dt, s) for s in (1, 2, 4)]
    err_ref, p_ref = _richardson(*ref)
    err_mj, p_mj = _richardson(*mj)
    mp = MujocoPlant(mvals)
    j_ref = np.array([mp.objective(np.ascontiguousarray(x)) for x in ref[0]])
    j_mj = np.array([mp.objective(np.ascontiguousarray(x)) for x in mj[0]])
    return Comparison(system="quadcopter_rotors", dt_s=dt, t=np.arange(len(tau) + 1) * dt, x_ps=ref[0], x_mj=mj[0],
                      diff=float(np.max(np.abs(mj[0] - ref[0]))), diff_fine=float(np.max(np.abs(mj[2] - ref[2]))),
                      err_ps=err_ref, err_mj=err_mj, order_ps=p_ref, order_mj=p_mj, j_ps=j_ref, j_mj=j_mj)


__all__ = ["Comparison", "RotorQuadReference", "compare", "compare_rotor_quad", "mujoco_initial", "run_open_loop",
           "summary", "to_plant_sims", "torque_sequence"]


def _main(argv: Sequence[str] | None = None) -> None:  # pragma: no cover - manual use
    import json

    print(json.dumps(summary(compare("quadcopter", "config/quad.yaml", "config/mujoco_quad.yaml")), indent=1))
