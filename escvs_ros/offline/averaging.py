# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The VOC-averaged system of the paper and its linearisation at the optimum (ROS-free).

For ``qdd = f(q, qd) + u`` with ``u = C uhat + A omega cos(omega t)`` the averaged system is::

    g'    = kinematics(g, qd)
    qd'   = f(g, qd) + C uhat + M22 A / 4,       (M22 A)_i = sum_jk d2 f_i / (dqd_k dqd_j) a_j a_k
    uhat' = -(k/2) grad_q J . A

Here ``C`` and ``A`` are the *effective* generalized gains seen by the plant,
``G (B * C)`` and ``G (B * A)`` restricted to the published axes (G: the plant's input
matrix), so a satellite driven by three wheel torques gets the six-entry C and A that the
physics implies. ``M22 A`` is the second directional derivative of f along A (central
differences: exact for f quadratic in qd, assumption A2). ``grad_q J . A`` is the rate of J
when the velocities equal A: ``dJ/ds`` along ``g' = kinematics(g, A)``. The high-pass filter
does not change the first-order average (its state is slow), so it is not part of it.

The averaged system has no measurement delay: with the delay predictor on it averages the law as
it is (carrier delayed by D_hat against an undelayed J, plus the predictor's term ``H_hat w``).

Robust options (:class:`escvs_ros.core.law.EscVsParams`) in the averaged system, at first order::

    qd'   += C kp z_n + bias
    uhat' = cos(phi) G - leak uhat,           G = -(k/2) grad_q J . A
    z_1'  = wl (cos(phi) G - z_1),   z_i' = wl (z_{i-1} - z_i)

Gain schedule (``gain_ref > 0``): the gradient term G is multiplied by
:func:`schedule_factor` of the slow mean Jbar (an extra state, ``Jbar' = (J - Jbar) / gain_tau_s``)
or of J itself. At the optimum with J* = 0 the factor is 1: the linearisation is the law's
without the schedule, and only the far field changes. The bounded update (``bounded_ref``)
averages, at second order, to the paper's law at every J; at the next order its own ripple
adds the effective dither ``k J_s C / omega`` (:func:`averaged_gains`). Its phase-rate limit
(``bounded_rate``) is not in the averaged system: it acts only where ``|d(J - e h)/dt| / J_s``
exceeds ``rho omega``, i.e. where the averaging's time-scale separation is already lost.

(phi: demodulation phase; the quadrature part of the demodulated J is taken to average to zero
at this order, an assumption the simulations check only at phi = 0 and pi). For one
configuration direction with curvature, linearised ``x'' = -d x' + c u`` and ``G = -g x / c``
(g = k a c times the curvature of J, phi = 0), uhat = G / (s + leak) and z_n = G / (1 + s/wl)^n
give the characteristic polynomial of the loop::

    s (s + d) (s + leak) (1 + s/wl)^n + g [ (1 + s/wl)^n + kp (s + leak) ] = 0

Without the filter (wl -> inf): ``s^3 + (d + leak) s^2 + (d leak + g kp) s + g (1 + kp leak)``,
Hurwitz iff ``(d + leak)(d leak + g kp) > g (1 + kp leak)`` (Routh); with leak = 0 that is
``d kp > 1``. The paper's law (kp = leak = 0) has no s term and is never asymptotically
stable; kp or the leak each supply one. The filter's lag bounds kp from above; :func:`linearise_at_optimum`
computes the eigenvalues of the full linearisation, filter stages included.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numba import njit

from escvs_ros.offline.sim import Experiment
from escvs_ros.util.jitcache import depend_on
from plant_sims import kernels as pk

_FD_H = 1e-3


@njit(cache=True, nogil=True)
def averaged_rhs(pid: int, z: np.ndarray, p: np.ndarray, ceff: np.ndarray, aeff: np.ndarray, k: float,
                 out: np.ndarray, tmp: np.ndarray) -> None:
    """Averaged vector field at z = [g, qd, uhat] (x = z[:-1] has the plant's state layout)."""
    nx = z.shape[0] - 1
    ng = pk.config_size(pid)
    nq = nx - ng
    x = z[:nx]
    pk.kinematics(pid, x, p, out)
    acc = out[ng:nx]
    pk.drift(pid, x, p, acc)
    uhat = z[nx]
    # second directional derivative of the drift along A: (f(qd + hA) - 2 f(qd) + f(qd - hA)) / h^2
    xs = tmp[0]
    fp = tmp[1]
    fm = tmp[2]
    for i in range(nx):
        xs[i] = x[i]
    for i in range(nq):
        xs[ng + i] = x[ng + i] + _FD_H * aeff[i]
    pk.drift(pid, xs, p, fp)
    for i in range(nq):
        xs[ng + i] = x[ng + i] - _FD_H * aeff[i]
    pk.drift(pid, xs, p, fm)
    for i in range(nq):
        m22a = (fp[i] - 2.0 * acc[i] + fm[i]) / (_FD_H * _FD_H)
        acc[i] = acc[i] + ceff[i] * uhat + 0.25 * m22a
    # grad J . A: derivative of J along g' = kinematics(g, qd = A)
    for i in range(nx):
        xs[i] = x[i]
    for i in range(nq):
        xs[ng + i] = aeff[i]
    vel = tmp[3]
    pk.kinematics(pid, xs, p, vel)
    for i in range(ng):
        xs[i] = x[i] + _FD_H * vel[i]
    jp = pk.objective(pid, xs, p)
    for i in range(ng):
        xs[i] = x[i] - _FD_H * vel[i]
    jm = pk.objective(pid, xs, p)
    out[nx] = -0.5 * k * (jp - jm) / (2.0 * _FD_H)


#: Rows of the scratch array :func:`averaged_rhs_opts` takes (4 for :func:`averaged_rhs`, 2 its own).
RHS_SCRATCH_ROWS = 6


@njit(cache=True, nogil=True)
def schedule_factor(x: float, j_ref: float, power: float, product: bool) -> float:
    """Averaged factor of the gradient under the gain schedule ``g = (1 + |x|/j_ref)^-power``.

    ``product`` (the schedule on J itself with no high-pass filter): the demodulated signal is
    ``g(J) J``, whose average gradient is ``d(J g)/dJ grad J``, i.e.
    ``(1 + (1 - p) J/j_ref) / (1 + J/j_ref)^(p + 1)`` (J >= 0); else (on the slow mean, or with
    the filter removing J's mean) the factor is g itself.
    """
    y = abs(x) / j_ref
    g = (1.0 + y) ** (-power)
    if product:
        return g * (1.0 + (1.0 - power) * y) / (1.0 + y)
    return g


@njit(cache=True, nogil=True)
def averaged_rhs_opts(pid: int, z: np.ndarray, p: np.ndarray, ceffs: np.ndarray, aeffs: np.ndarray, k: float,
                      opt: np.ndarray, beff: np.ndarray, nst: int, out: np.ndarray, tmp: np.ndarray,
                      base: np.ndarray) -> None:
    """Averaged field with the robust options and m channels at
    z = [g, qd, uhat_0..uhat_{m-1}, z chain of channel 0 (nst), ..., (w_0..w_{m-1})].

    ``ceffs`` / ``aeffs`` (m, nq): each channel's effective gains (:func:`channel_effective_gains`);
    ``opt`` = (kp, wl, leak, cos(demod_phase - omega D_hat), D_hat, H_hat, gain_ref, gain_power,
    gain_tau_s, 1 if e = 0 else 0) (:func:`_option_vector`); ``beff`` the
    effective bias; ``tmp`` scratch of at least :data:`RHS_SCRATCH_ROWS` rows of len(z), ``base``
    of len(x) + 1; ``nst`` the number of filter stages carried per channel (0 when kp = 0); the
    delay predictor's window integrals w_g follow when D_hat > 0, and the gain schedule's mean
    Jbar comes last when gain_ref > 0 and gain_tau_s > 0. Channels at distinct,
    non-resonant frequencies average separately: each adds ``C_g (uhat_g + kp z_g) + M22_g A_g / 4``
    to qd' (cross-channel products average out) and follows its own gradient
    ``-(k/2) grad_q J . A_g``. With one channel and every option off this is :func:`averaged_rhs`.
    """
    m = ceffs.shape[0]
    dcomp = opt[4]
    nw = 1 if dcomp > 0.0 else 0
    nj = 1 if opt[6] > 0.0 and opt[8] > 0.0 else 0
    nx = z.shape[0] - m * (1 + nst + nw) - nj
    ng = pk.config_size(pid)
    kp = opt[0]
    wl = opt[1]
    leak = opt[2]
    cphi = opt[3]
    if opt[6] > 0.0:
        # gain schedule: on the slow mean (its own state, last), or on J itself
        jx = pk.objective(pid, z[:nx], p)
        if nj:
            cphi *= schedule_factor(z[z.shape[0] - 1], opt[6], opt[7], False)
            out[z.shape[0] - 1] = (jx - z[z.shape[0] - 1]) / opt[8]
        else:
            cphi *= schedule_factor(jx, opt[6], opt[7], opt[9] != 0.0)
    zz = tmp[4, :nx + 1]        # [x, uhat_g] for averaged_rhs (which uses rows 0-3)
    for i in range(nx):
        zz[i] = z[i]
    fx = tmp[5, :nx]            # the drift alone (m > 1)
    if m > 1:
        pk.drift(pid, z[:nx], p, fx)
    for g in range(m):
        zz[nx] = z[nx + g]
        averaged_rhs(pid, zz, p, ceffs[g], aeffs[g], k, base, tmp)
        if g == 0:
            for i in range(nx):
                out[i] = base[i]
        else:
            for i in range(ng, nx):
                out[i] += base[i] - fx[i - ng]
        zb = nx + m + g * nst
        zn = z[zb + nst - 1] if nst > 0 else 0.0
        for i in range(nx - ng):
            out[ng + i] += ceffs[g, i] * kp * zn + (beff[i] if g == 0 else 0.0)
        grad = cphi * base[nx]
        if nw:
            wi = nx + m + m * nst + g
            grad += opt[5] * z[wi]
            out[wi] = 2.0 * ((z[nx + g] + kp * zn) - z[wi] / dcomp)
        out[nx + g] = grad - leak * z[nx + g]
        prev = grad
        for i in range(nst):
            out[zb + i] = wl * (prev - z[zb + i])
            prev = z[zb + i]


@njit(cache=True, nogil=True)
def _integrate(pid, z, p, ceff, aeff, k, opt, beff, nst, dt, n_steps, record_every, rec):
    nz = z.shape[0]
    nx = nz - ceff.shape[0] * (1 + nst + (1 if opt[4] > 0.0 else 0)) - (1 if opt[6] > 0.0 and opt[8] > 0.0 else 0)
    k1 = np.zeros(nz)
    k2 = np.zeros(nz)
    k3 = np.zeros(nz)
    k4 = np.zeros(nz)
    zs = np.zeros(nz)
    tmp = np.zeros((RHS_SCRATCH_ROWS, nz))
    base = np.zeros(nx + 1)
    r = 0
    for kk in range(n_steps + 1):
        if kk % record_every == 0 and r < rec.shape[0]:
            for i in range(nz):
                rec[r, i] = z[i]
            r += 1
        if kk == n_steps:
            break
        averaged_rhs_opts(pid, z, p, ceff, aeff, k, opt, beff, nst, k1, tmp, base)
        for i in range(nz):
            zs[i] = z[i] + 0.5 * dt * k1[i]
        averaged_rhs_opts(pid, zs, p, ceff, aeff, k, opt, beff, nst, k2, tmp, base)
        for i in range(nz):
            zs[i] = z[i] + 0.5 * dt * k2[i]
        averaged_rhs_opts(pid, zs, p, ceff, aeff, k, opt, beff, nst, k3, tmp, base)
        for i in range(nz):
            zs[i] = z[i] + dt * k3[i]
        averaged_rhs_opts(pid, zs, p, ceff, aeff, k, opt, beff, nst, k4, tmp, base)
        for i in range(nz):
            z[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
        if pid == pk.SATELLITE:
            nrm = math.sqrt(z[0] ** 2 + z[1] ** 2 + z[2] ** 2 + z[3] ** 2)
            for i in range(4):
                z[i] /= nrm
        ok = True
        for i in range(nz):
            if not math.isfinite(z[i]):
                ok = False
        if not ok or pk.check_state(pid, z[:nx]) != pk.OK:
            return r
    return r


depend_on(averaged_rhs, pk)
depend_on(averaged_rhs_opts, pk)
depend_on(_integrate, pk)


def effective_gains(exp: Experiment) -> tuple[np.ndarray, np.ndarray]:
    """(C_eff, A_eff): generalized gains G (B * C) and G (B * A) the plant actually receives."""
    ceffs, aeffs = channel_effective_gains(exp)
    return ceffs.sum(axis=0), aeffs.sum(axis=0)


def channel_effective_gains(exp: Experiment) -> tuple[np.ndarray, np.ndarray]:
    """(m, nq) arrays: row g = G (B * C) and G (B * A) over the entries of channel g only."""
    plant = exp.plant()
    lp = exp.controller.law
    G = plant.input_matrix()
    idx = exp.input_map
    m = lp.n_channels
    sc = np.zeros((m, len(idx)))
    sa = np.zeros((m, len(idx)))
    for j, i in enumerate(idx):
        if i >= 0:
            g = int(lp.channel_index[i])
            sc[g, j] = np.asarray(lp.scale)[i] * lp.C[i]
            sa[g, j] = np.asarray(lp.scale)[i] * lp.A[i]
    return sc @ G.T, sa @ G.T


def averaged_gains(exp: Experiment) -> tuple[np.ndarray, np.ndarray]:
    """(m, nq) gains of the averaged system: :func:`channel_effective_gains`, with the bounded
    update's effective dither ``A_g + (k J_s / omega_g) C_g`` per channel.

    In the bounded update the ripple of uhat, ``k J_s cos(omega t - psi)``, is in phase with the
    dither ``A omega cos(omega t - psi)`` (the paper's ripple ``k J sin(omega t)`` is in
    quadrature with its carrier and averages out): fed through C it displaces the body like a
    dither of amplitude ``k J_s C / omega`` more, so the averaged gradient is taken along
    ``A + k J_s C / omega`` (and the dither's second-order term M22 too). The ripple follows the
    demodulation phase phi while the gradient term is scaled by cos(phi), so the term is
    ``A + cos(phi) k J_s C / omega`` (exact for phi = 0 or pi): with phi = pi (the unicycle's
    spin mode) the extra term opposes the descent. Harmless when ``k J_s |C| << omega |A|``;
    otherwise the extra term is the paper's averaged loop (no s term) with a larger gain.
    """
    ceffs, aeffs = channel_effective_gains(exp)
    lp = exp.controller.law
    if lp.bounded_ref > 0.0:
        # the ripple follows the carrier's phase phi, the gradient term is scaled by cos(phi):
        # A + cos(phi) (k J_s / omega) C gives both (exact for cos(phi) = +-1)
        cphi = math.cos(lp.demod_phase - lp.omega * lp.delay_comp_s)
        aeffs = aeffs + (cphi * lp.k * lp.bounded_ref / np.asarray(lp.omegas))[:, None] * ceffs
    return ceffs, aeffs


def _effective_bias(exp: Experiment) -> np.ndarray:
    """G (B * bias): the generalized bias input the plant receives (zeros when off)."""
    plant = exp.plant()
    cfg = exp.controller
    G = plant.input_matrix()
    sb = np.zeros(len(exp.input_map))
    for j, i in enumerate(exp.input_map):
        if i >= 0:
            sb[j] = np.asarray(cfg.law.scale)[i] * np.asarray(cfg.law.bias)[i]
    return G @ sb


def _option_vector(lp: Any) -> np.ndarray:
    """(kp, wl, leak, cos(demod_phase - omega D_hat), D_hat, H_hat, gain_ref, gain_power, gain_tau_s,
    1 if e = 0 else 0) for :func:`averaged_rhs_opts`. The bounded update (``bounded_ref``) is not
    in it: it enters through the effective dither (:func:`averaged_gains`)."""
    return np.array([lp.kp, lp.lpf_cutoff, lp.leak, math.cos(lp.demod_phase - lp.omega * lp.delay_comp_s),
                     lp.delay_comp_s, lp.delay_comp_hessian if lp.delay_comp_s > 0 else 0.0,
                     lp.gain_ref, lp.gain_power, lp.gain_tau_s, 1.0 if lp.e == 0.0 else 0.0])


def _has_mean(lp: Any) -> bool:
    """True if the averaged state carries the gain schedule's mean Jbar."""
    return lp.gain_ref > 0.0 and lp.gain_tau_s > 0.0


def initial_averaged_state(exp: Experiment) -> np.ndarray:
    """z(0) = [x(0), uhat_g(0) for each channel] (same initial condition as the full system)."""
    plant = exp.plant()
    lp = exp.controller.law
    return np.concatenate([plant.x0, np.full(lp.n_channels, lp.uhat0)])


def simulate_averaged(exp: Experiment, t_eval: np.ndarray | None = None, *, dt_s: float = 1e-3,
                      duration_s: float | None = None) -> dict[str, np.ndarray]:
    """Integrate the averaged system (RK4, step dt_s) and return columns.

    Columns: ``t``, the plant's state names, ``uhat`` and ``J``. With ``t_eval`` the result is
    interpolated at those times.
    """
    plant = exp.plant()
    ceff, aeff = averaged_gains(exp)
    dur = exp.duration_s if duration_s is None else float(duration_s)
    if t_eval is not None and len(t_eval):
        dur = max(dur, float(np.max(t_eval)))
    n_steps = int(math.ceil(dur / dt_s - 1e-9))
    lp = exp.controller.law
    nst = lp.lpf_stages if lp.kp != 0.0 else 0
    opt = _option_vector(lp)
    m = lp.n_channels
    z = np.concatenate([initial_averaged_state(exp), np.zeros(m * nst), np.zeros(m) if lp.delay_comp_s > 0 else [],
                        [plant.objective(plant.x0)] if _has_mean(lp) else []])
    rec = np.full((n_steps + 1, z.size), np.nan)
    nr = _integrate(plant.PLANT_ID, z, plant.p, ceff, aeff, lp.k, opt, _effective_bias(exp), nst, dt_s,
                    n_steps, 1, rec)
    t = np.arange(n_steps + 1) * dt_s
    rec = rec[:nr]
    t = t[:nr]
    nx = plant.x0.size
    J = np.array([plant.objective(np.ascontiguousarray(row[:nx])) for row in rec]) if nr else np.zeros(0)
    cols: dict[str, np.ndarray] = {"t": t}
    for i, name in enumerate(plant.STATE_NAMES):
        cols[name] = rec[:, i]
    cols["uhat"] = rec[:, nx]
    for g in range(1, m):
        cols[f"uhat.{g}"] = rec[:, nx + g]
    cols["J"] = J
    if t_eval is not None:
        te = np.asarray(t_eval, dtype=np.float64)
        cols = {name: (te if name == "t" else np.interp(te, t, v, right=np.nan)) for name, v in cols.items()}
    return cols


@dataclass
class Linearisation:
    """Linearisation of the averaged system at the optimum of J."""

    system: str
    coordinates: list[str]
    jacobian: np.ndarray
    eigenvalues: np.ndarray
    residual: float          # |averaged vector field| at the linearisation point
    n_zero: int              # eigenvalues with |Re| < tol
    n_unstable: int          # eigenvalues with Re > tol
    tol: float

    def summary(self) -> dict[str, Any]:
        """JSON-friendly summary."""
        ev = sorted(self.eigenvalues, key=lambda c: (c.real, c.imag))
        return {"system": self.system, "coordinates": self.coordinates,
                "eigenvalues": [[float(c.real), float(c.imag)] for c in ev],
                "n_zero": self.n_zero, "n_unstable": self.n_unstable,
                "residual_at_optimum": self.residual, "tol": self.tol,
                "asymptotically_stable": self.n_zero == 0 and self.n_unstable == 0}


def linearise_at_optimum(exp: Experiment, *, eps: float = 1e-6, tol: float = 1e-7,
                         qd0: np.ndarray | None = None) -> Linearisation:
    """Jacobian of the averaged system at (g*, qd = qd0, uhat = 0) in the plant's chart coordinates.

    ``qd0`` (default zeros) are the generalized velocities of the operating point, e.g. the
    satellite's stored wheel speeds ``[0, 0, 0, W_RW]`` (body at rest): every wheel speed is an
    equilibrium, and the wheels' momentum couples the body axes gyroscopically, so the
    stability of the loop depends on it. The residual reports whether ``qd0`` is an equilibrium.
    Zero eigenvalues mean neutral directions: the optimum is then at best stable, not
    asymptotically stable, and J need not converge to its minimum.
    """
    plant = exp.plant()
    ceffs, aeffs = averaged_gains(exp)
    lp = exp.controller.law
    beff = _effective_bias(exp)
    m = lp.n_channels
    nz = lp.lpf_stages if lp.kp != 0.0 else 0
    opt = _option_vector(lp)
    nw = 1 if lp.delay_comp_s > 0 else 0
    pid = plant.PLANT_ID
    ng = plant.n_config
    nx = plant.x0.size
    gstar = plant.optimum_config()
    zc0 = plant.to_chart(gstar)
    nc = zc0.size
    nq = nx - ng
    nj = 1 if _has_mean(lp) else 0
    nlaw = m * (1 + nz + nw) + nj

    def field(w: np.ndarray) -> np.ndarray:
        g = plant.from_chart(w[:nc])
        z = np.concatenate([g, w[nc:]])
        out = np.zeros(z.size)
        tmp = np.zeros((RHS_SCRATCH_ROWS, z.size))
        averaged_rhs_opts(pid, z, plant.p, ceffs, aeffs, lp.k, opt, beff, nz, out, tmp, np.zeros(nx + 1))
        gdot = out[:ng]
        h = 1e-7
        cdot = (plant.to_chart(g + h * gdot) - plant.to_chart(g - h * gdot)) / (2 * h)
        return np.concatenate([cdot, out[ng:]])

    v0 = np.zeros(nq) if qd0 is None else np.asarray(qd0, dtype=np.float64)
    if v0.shape != (nq,):
        raise ValueError(f"qd0 has shape {v0.shape}: the {plant.NAME} has {nq} generalized velocities")
    w0 = np.concatenate([zc0, v0, np.zeros(nlaw)])
    if nj:      # the mean at its equilibrium J*
        xs = np.concatenate([gstar, v0])
        w0[-1] = plant.objective(np.ascontiguousarray(xs))
    f0 = field(w0)
    n = w0.size
    Jm = np.zeros((n, n))
    for j in range(n):
        d = np.zeros(n)
        d[j] = eps
        Jm[:, j] = (field(w0 + d) - field(w0 - d)) / (2 * eps)
    ev = np.linalg.eigvals(Jm)
    names = [f"chart{i}" for i in range(nc)] if nc != ng else list(plant.STATE_NAMES[:ng])
    if plant.NAME == "satellite":
        names = ["Q1", "Q2", "Q3"]
    sfx = [""] if m == 1 else [f".{g}" for g in range(m)]
    coords = (names + list(plant.STATE_NAMES[ng:]) + [f"uhat{x}" for x in sfx]
              + [f"z{i + 1}{x}" for x in sfx for i in range(nz)] + [f"w{x}" for x in sfx] * nw + ["Jbar"] * nj)
    scale = max(1.0, float(np.max(np.abs(ev))))
    return Linearisation(system=plant.NAME, coordinates=coords, jacobian=Jm, eigenvalues=ev,
                         residual=float(np.linalg.norm(f0)),
                         n_zero=int(np.sum(np.abs(ev.real) < tol * scale)),
                         n_unstable=int(np.sum(ev.real > tol * scale)), tol=tol * scale)


def predictor_hessian(exp: Experiment) -> float:
    """The delay predictor's Hessian estimate ``H_hat`` [1/s^2] from the averaged linearisation.

    At the optimum, with the paper's averaged law ``uhat' = G = -(k/2) grad_q J . A``, the
    gradient estimate changes at ``G' = a_g . g'`` (a_g = dG/dchart) and, quasi-statically
    (the velocities settled, ``qd' = 0``), the configuration moves at
    ``g' = K qd = K (-F)^-1 C ue`` for the estimate ``ue = uhat + kp z`` the law feeds through
    C (F = dqd'/dqd, K = dchart'/dqd). So ``G(t) - G(t - D) = H_hat int_{t-D}^{t} ue`` with::

        H_hat = a_g K (-F)^-1 C_eff

    the value ``delay_comp_hessian`` should take (a model-based number; the law itself uses
    only the number). Needs an invertible F (a damped plant).

    Raises:
        ValueError: F is singular (no quasi-static velocity: an undamped plant).
    """
    if exp.controller.law.n_channels > 1:
        raise ValueError("predictor_hessian is defined for the single estimate (one channel); "
                         f"this config has {exp.controller.law.n_channels} channels")
    lin = linearise_at_optimum(exp.with_overrides(controller={"kp": 0.0, "leak": 0.0, "demod_phase": 0.0,
                                                              "delay_comp_s": 0.0}))
    plant = exp.plant()
    nc = plant.to_chart(plant.optimum_config()).size
    nq = plant.x0.size - plant.n_config
    jm = lin.jacobian
    a_g = jm[nc + nq, :nc]
    kq = jm[:nc, nc:nc + nq]
    f = jm[nc:nc + nq, nc:nc + nq]
    c = jm[nc:nc + nq, nc + nq]
    if np.linalg.cond(f) > 1e12:
        raise ValueError(f"{plant.NAME}: dqd'/dqd is singular at the optimum (no damping): "
                         "no quasi-static rate, the predictor's H_hat is undefined")
    return float(a_g @ kq @ np.linalg.solve(-f, c))
