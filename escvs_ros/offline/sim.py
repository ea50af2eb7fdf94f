# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Offline closed-loop simulator: ESC-VS law + plant + measurement models, ROS-free.

One step k (t_k = k * dt, time counted in integer nanoseconds and converted with
:func:`escvs_ros.util.timeconv.ns_to_s`, exactly as the lockstep ROS loop does)::

    J_k      = J(x_k)                              plant objective (clean)
    Jd_k     = DelayLine(delay_s)(t_k, J_k)        measurement delay
    Jm_k     = Jd_k + noise(t_k)                   measurement noise
    Jm_k     = faults(t_k, Jm_k)                   J faults (escvs_ros.core.faults; dropout = NaN)
    u_k      = law.step(t_k, Jm_k)                 ESC-VS law (uhat, h integrated exactly, FOH of J)
    tau_k    = clip(B * u_k)                        physical command, mapped to the plant inputs
    x_{k+1}  = RK4(x_k, tau_k, dt)                  plant, command held over the step

This is the same sequence of operations, through the same compiled kernels, as the ROS
lockstep loop (plant node -> delay_injector -> noise_injector -> controller), so both give
the same J(t).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from numba import njit, prange

from escvs_ros.core import faults as faultmod
from escvs_ros.core import law as lawmod
from escvs_ros.core import measurement as measmod
from escvs_ros.core.faults import FaultModel
from escvs_ros.core.measurement import NoiseModel
from escvs_ros.core.safety import j_timeout_ns as guard_timeout_ns
from escvs_ros.errors import ConfigError
from escvs_ros.offline import loop_step as ls
from escvs_ros.schemas.controller import NODE_NAME as CONTROLLER_NODE
from escvs_ros.schemas.controller import ControllerConfig
from escvs_ros.schemas.files import load_params_files, node_params
from escvs_ros.schemas.injector import (
    DELAY_NODE,
    DELAY_SCHEMA,
    FAULT_NODE,
    FAULT_SCHEMA,
    NOISE_NODE,
    NOISE_SCHEMA,
    fault_model_from_values,
)
from escvs_ros.util.jitcache import depend_on
from escvs_ros.util.timeconv import s_to_ns
from plant_sims import PLANTS, MujocoPlant, Plant, plant_class_for_sections
from plant_sims import kernels as pk


@dataclass(frozen=True)
class Experiment:
    """A closed-loop experiment: plant, controller and measurement chain.

    Build it with :meth:`from_files`; derive variants with :meth:`with_overrides`.
    """

    system: str
    plant_cls: type[Plant]
    plant_values: Mapping[str, Any]
    controller_values: Mapping[str, Any]
    delay_values: Mapping[str, Any] = field(default_factory=dict)
    noise_values: Mapping[str, Any] = field(default_factory=dict)
    duration_s: float = 200.0
    source: tuple[str, ...] = ()
    fault_values: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        # validate everything up front: a wrong parameter fails here, with its name
        _ = self.controller  # the property validates the controller parameters
        self.plant()
        DELAY_SCHEMA.resolve(self.delay_values)
        NOISE_SCHEMA.resolve(self.noise_values)
        self.faults()
        if not (math.isfinite(self.duration_s) and self.duration_s > 0):
            raise ConfigError(f"duration_s = {self.duration_s!r}: must be finite and > 0", parameter="duration_s")
        _ = self.input_map  # checks the axis mapping

    @classmethod
    def from_files(cls, paths: str | Path | Sequence[str | Path], **overrides: Any) -> Experiment:
        """Read a config (params file(s)) and apply :meth:`with_overrides` keywords."""
        if isinstance(paths, (str, Path)):
            paths = [paths]
        sections = load_params_files(paths)
        pcls = plant_class_for_sections(sections)
        plant_values = node_params(sections, pcls.NODE_NAME)
        exp = cls(system=pcls.NAME, plant_cls=pcls, plant_values=plant_values,
                  controller_values=node_params(sections, CONTROLLER_NODE),
                  delay_values=node_params(sections, DELAY_NODE) if DELAY_NODE in sections else {},
                  noise_values=node_params(sections, NOISE_NODE) if NOISE_NODE in sections else {},
                  fault_values=node_params(sections, FAULT_NODE) if FAULT_NODE in sections else {},
                  duration_s=float(plant_values.get("duration_s") or 200.0),
                  source=tuple(str(p) for p in paths))
        return exp.with_overrides(**overrides) if overrides else exp

    def with_overrides(self, *, duration_s: float | None = None, dt_s: float | None = None,
                       delay_s: float | None = None, noise_std: float | None = None,
                       noise_distribution: str | None = None, seed: int | None = None,
                       controller: Mapping[str, Any] | None = None,
                       plant: Mapping[str, Any] | None = None) -> Experiment:
        """A copy with some values replaced (``None`` keeps the current value)."""
        pv = dict(self.plant_values)
        cv = dict(self.controller_values)
        dv = dict(self.delay_values)
        nv = dict(self.noise_values)
        if dt_s is not None:
            pv["dt"] = float(dt_s)
        if plant:
            pv.update(plant)
        if controller:
            cv.update(controller)
        if delay_s is not None:
            dv["delay_s"] = float(delay_s)
        if noise_std is not None:
            nv["std"] = float(noise_std)
        if noise_distribution is not None:
            nv["distribution"] = noise_distribution
        if seed is not None:
            nv["seed"] = int(seed)
        return replace(self, plant_values=pv, controller_values=cv, delay_values=dv, noise_values=nv,
                       duration_s=float(duration_s) if duration_s is not None else self.duration_s)

    # -------------------------------------------------------------- derived views
    @property
    def controller(self) -> ControllerConfig:
        """Validated controller configuration."""
        return ControllerConfig.from_values(self.controller_values)

    def plant(self) -> Plant:
        """A fresh plant at its initial state."""
        return self.plant_cls(self.plant_values)

    @property
    def dt_s(self) -> float:
        """Plant step [s]."""
        return float(self.plant().dt_s)

    @property
    def dt_ns(self) -> int:
        """Plant step [ns] (must be a whole number of nanoseconds)."""
        dt = self.dt_s
        ns = s_to_ns(dt)
        if abs(ns / 1e9 - dt) > 1e-15 * max(1.0, dt) and abs(ns - dt * 1e9) > 1e-3:
            raise ConfigError(f"dt = {dt!r} s is not a whole number of nanoseconds", parameter="dt")
        return ns

    @property
    def delay_s(self) -> float:
        """Measurement delay [s]."""
        return float(DELAY_SCHEMA.resolve(self.delay_values)["delay_s"])

    def faults(self) -> FaultModel:
        """A fresh J fault schedule (section ``fault_injector``; inactive without one)."""
        return fault_model_from_values(FAULT_SCHEMA.resolve(self.fault_values))

    @property
    def noise(self) -> Mapping[str, Any]:
        """Resolved noise parameters (std, distribution, seed, sample_period_s)."""
        return NOISE_SCHEMA.resolve(self.noise_values)

    @property
    def input_map(self) -> np.ndarray:
        """For each plant input, the controller entry that drives it (-1: none)."""
        cfg = self.controller
        if cfg.command_type == "float64_multi_array" and not self.plant_values.get("actuator_array_topic"):
            raise ConfigError(f"parameter '{CONTROLLER_NODE}.command_type' = 'float64_multi_array': the "
                              "plant simulators take a stamped WrenchStamped/Vector3Stamped (lockstep "
                              "matches commands by stamp); float64_multi_array is for ros2_control robots "
                              "(or a realtime mujoco_sim with actuator_array_topic)",
                              parameter="command_type")
        plant_axes = self.plant().INPUT_AXES
        if cfg.command_type == "float64_multi_array" and [a for _, a in cfg.published_axes] != list(plant_axes):
            raise ConfigError(f"parameter '{CONTROLLER_NODE}.axes': a float64_multi_array command is read "
                              f"by position: the published axes must be the plant's inputs in order "
                              f"({', '.join(plant_axes)})", parameter="axes")
        idx = np.full(len(plant_axes), -1, dtype=np.int64)
        for i, axis in cfg.published_axes:
            if axis not in plant_axes:
                raise ConfigError(
                    f"parameter '{CONTROLLER_NODE}.axes': '{axis}' is not an input of the "
                    f"{self.system} (inputs: {', '.join(plant_axes)})", parameter="axes")
            idx[plant_axes.index(axis)] = i
        return idx

    @property
    def n_steps(self) -> int:
        """Number of plant steps in the run."""
        return int(round(self.duration_s / self.dt_s))

    def describe(self) -> dict[str, Any]:
        """Short description (what differs between runs) for legends and metrics."""
        cfg = self.controller
        nz = self.noise
        return {"system": self.system, "k": cfg.law.k, "omega": cfg.law.omega, "e": cfg.law.e,
                "delay_s": self.delay_s, "noise_std": nz["std"], "noise_distribution": nz["distribution"],
                "seed": nz["seed"], "dt_s": self.dt_s, "duration_s": self.duration_s}


@njit(cache=True, nogil=True)
def _closed_loop(pid, x, p, dt_ns, n_steps, lstate, k, omegas, e, uhat_limit, cs, as_, scale, cmd_limit,
                 hold, opts, biases, chan, c, j_timeout_ns, safe_hold, gap_pol, in_index, delay_s, dbuf_t, dbuf_v,
                 dmeta, noise, noise_period, record_every, rec_t, rec_j, rec_jm, rec_uhat, rec_h, rec_x, rec_cmd,
                 fcode, fval, fperiod, flate, fst, fbt, fbv, fbm):
    """Compiled closed loop; returns (status, failing step, records). Records every ``record_every``
    steps. ``fcode`` .. ``fbm``: the J fault schedule and its state (:mod:`escvs_ros.core.faults`;
    an empty schedule passes J through).

    One step: the plant's objective, the controller side
    (:func:`escvs_ros.offline.loop_step.controller_step`: delay, noise, J faults, input guard,
    law, command by axis, record), then RK4 with the command held over the step."""
    work = np.zeros((5, x.shape[0]))
    ctl = np.zeros((ls.WORK_ROWS, c.shape[0]))
    guard = np.zeros(ls.GUARD_SIZE, dtype=np.int64)
    tau = np.zeros(in_index.shape[0])
    dt = dt_ns / 1e9
    r = 0
    for kk in range(n_steps):
        jt = pk.objective(pid, x, p)
        r = ls.controller_step(kk, dt_ns, jt, x, lstate, k, omegas, e, uhat_limit, cs, as_, scale, cmd_limit, hold,
                               opts, biases, chan, c, j_timeout_ns, safe_hold, gap_pol, in_index, delay_s, dbuf_t,
                               dbuf_v, dmeta, noise, noise_period, fcode, fval, fperiod, flate, fst, fbt, fbv, fbm,
                               guard, ctl, tau, record_every, r, rec_t, rec_j, rec_jm, rec_uhat, rec_h, rec_x, rec_cmd)
        status = pk.rk4_step(pid, x, tau, p, dt, work)
        if status != pk.OK:
            return status, kk, r
    return 0, n_steps, r


@njit(cache=True, nogil=True, parallel=True)
def _closed_loop_batch(pid, x0, p, dt_ns, n_steps, lstate0, k, omegas, e, uhat_limit, cs, as_, scale,
                       cmd_limit, hold, opts, biases, chan, c, j_timeout_ns, safe_hold, gap_pol, in_index, delay_s,
                       dcap, noise, noise_period, record_every, rec_j, status_out):
    """Batch of independent runs (one per noise row), parallel over runs; records J only."""
    runs = noise.shape[0]
    nrec = rec_j.shape[1]
    for rr in prange(runs):
        x = x0.copy()
        ls = lstate0.copy()
        dbt = np.zeros(dcap)
        dbv = np.zeros(dcap)
        dm = np.zeros(2)
        rt = np.zeros(nrec)
        rjm = np.zeros(nrec)
        ru = np.zeros(nrec)
        rh = np.zeros(nrec)
        rx = np.zeros((nrec, x0.shape[0]))
        rc = np.zeros((nrec, c.shape[0]))
        rj = np.zeros(nrec)
        fz = np.zeros(0)
        st, kf, nr = _closed_loop(pid, x, p, dt_ns, n_steps, ls, k, omegas, e, uhat_limit, cs, as_, scale,
                                  cmd_limit, hold, opts, biases, chan, c, j_timeout_ns, safe_hold, gap_pol, in_index,
                                  delay_s, dbt, dbv, dm, noise[rr], noise_period, record_every, rt, rj, rjm, ru, rh, rx,
                                  rc, np.zeros(0, dtype=np.int8), fz, 1.0, 0.0, np.zeros(2), fz, fz, np.zeros(2))
        for i in range(nrec):
            rec_j[rr, i] = rj[i] if i < nr else np.nan
        status_out[rr] = st


depend_on(_closed_loop, ls, *lawmod.KERNEL_MODULES, measmod, pk, faultmod)
depend_on(_closed_loop_batch, ls, *lawmod.KERNEL_MODULES, measmod, pk, faultmod)


@dataclass
class SimResult:
    """Time series of one run (every recorded step)."""

    experiment: Experiment
    t: np.ndarray
    J: np.ndarray
    J_measured: np.ndarray
    uhat: np.ndarray
    h: np.ndarray
    x: np.ndarray
    command: np.ndarray
    state_names: tuple[str, ...]
    axes: tuple[str, ...]
    error: str | None = None
    counters: dict[str, int] = field(default_factory=dict)
    #: time [s] of the step whose integration failed (None: completed, or not known)
    failed_at_s: float | None = None

    @property
    def completed(self) -> bool:
        """True if the run reached its duration."""
        return self.error is None

    def metrics(self) -> dict[str, Any]:
        """Metrics (see :mod:`escvs_ros.core.metrics`) + ``diverged``.

        A run the plant stopped (``error``) has its metrics over the part before the failure
        (``failed_at_s``: the failing step's time, else the last sample's) and is ``diverged``
        (:func:`escvs_ros.core.metrics.flag_divergence`)."""
        from escvs_ros.core.metrics import compute_metrics, flag_divergence

        fail = None
        if self.error is not None:
            fail = self.failed_at_s if self.failed_at_s is not None else (float(self.t[-1]) if len(self.t) else 0.0)
        m = compute_metrics(self.t, self.J, self.uhat, self.command, axes=self.axes,
                            duration_s=self.experiment.duration_s, failed_at_s=fail,
                            final_state=dict(zip(self.state_names, map(float, self.x[-1]))) if len(self.t) else {})
        m["system"] = self.experiment.system
        m["completed"] = self.completed
        m["error"] = self.error
        m["experiment"] = self.experiment.describe()
        m["counters"] = dict(self.counters)
        flag_divergence(m, J=self.J)
        return m

    def columns(self) -> dict[str, np.ndarray]:
        """Flat columns for CSV: t, J, J_measured, uhat, h, state..., cmd.<axis>..."""
        cols = {"t": self.t, "J": self.J, "J_measured": self.J_measured, "uhat": self.uhat, "h": self.h}
        for i, n in enumerate(self.state_names):
            cols[n] = self.x[:, i]
        for i, a in enumerate(self.axes):
            name = f"cmd.{a}" if a != "none" else f"cmd.none{i}"
            cols[name] = self.command[:, i]
        return cols


def _noise_array(exp: Experiment, n_steps: int, seed: int | None = None) -> tuple[np.ndarray, float]:
    nz = exp.noise
    if nz["std"] == 0.0:
        return np.zeros(0), 1.0
    model = NoiseModel(nz["std"], distribution=nz["distribution"],
                       seed=nz["seed"] if seed is None else int(seed), sample_period_s=nz["sample_period_s"])
    count = int(math.floor(n_steps * exp.dt_s / nz["sample_period_s"] + 1e-9)) + 2
    return model.values(count), float(nz["sample_period_s"])


def _law_args(cfg: ControllerConfig, dt_s: float) -> tuple:
    lp = cfg.law
    if lp.hold_s > 0.0 and abs(lp.hold_s - dt_s) > 1e-12 * max(1.0, dt_s):
        raise ConfigError(
            f"parameter '{CONTROLLER_NODE}.rate_hz' = {cfg.rate_hz!r}: offline and in lockstep the "
            f"controller steps once per plant step, so rate_hz must be 1/dt = {1.0 / dt_s!r}",
            parameter="rate_hz")
    return (lp.k, np.ascontiguousarray(lp.omegas), lp.e, lp.uhat_limit, np.ascontiguousarray(lp.channel_C),
            np.ascontiguousarray(lp.channel_A), np.ascontiguousarray(lp.scale),
            np.ascontiguousarray(lp.command_limit), lp.hold_s, np.ascontiguousarray(lp.options),
            np.ascontiguousarray(lp.channel_bias), np.ascontiguousarray(lp.channel_index),
            np.ascontiguousarray(lp.C),
            # the input guard: j_timeout_s on the same integer-ns grid as the node's InputGuard
            np.int64(guard_timeout_ns(cfg.j_timeout_s)), cfg.timeout_action == "hold_estimate",
            # across a J gap: the controller's resume policy (GuardedLaw._resume)
            ls.gap_args(cfg.gap.resume_policy, cfg.gap.resume_decay_s, cfg.gap.resume_rephase, lp.uhat0, lp.h0,
                        cfg.gap.resume_phase, cfg.gap.max_step_ns))


def _initial_law_state(cfg: ControllerConfig) -> np.ndarray:
    law = lawmod.EscVsLaw(cfg.law)
    return np.array(law.raw_state)


def _is_mujoco(plant: Plant) -> bool:
    """True for a MuJoCo plant: its closed loop is :mod:`escvs_ros.offline.mujoco_loop`."""
    return isinstance(plant, MujocoPlant)


def _require_kernel_plant(plant: Plant) -> None:
    """ConfigError for a plant without a compiled kernel or loop (runs only as a node)."""
    if plant.PLANT_ID not in pk.DIMS and not _is_mujoco(plant):
        raise ConfigError(f"the {plant.NAME} plant ({plant.NODE_NAME}) has no compiled kernel and runs "
                          "only as a ROS node: use escvs-run (over DDS), not the offline simulator")


def simulate(exp: Experiment, *, record_every: int = 1) -> SimResult:
    """Run one closed loop; a plant failure (e.g. singularity) ends the run and sets ``error``."""
    if record_every < 1:
        raise ConfigError(f"record_every = {record_every!r}: must be >= 1")
    plant = exp.plant()
    _require_kernel_plant(plant)
    cfg = exp.controller
    n_steps = exp.n_steps
    nrec = (n_steps + record_every - 1) // record_every
    nx = plant.x.size
    n = cfg.n
    rec = dict(t=np.zeros(nrec), j=np.zeros(nrec), jm=np.zeros(nrec), uhat=np.zeros(nrec),
               h=np.zeros(nrec), x=np.zeros((nrec, nx)), cmd=np.zeros((nrec, n)))
    noise, period = _noise_array(exp, n_steps)
    dcap = int(math.ceil(exp.delay_s / exp.dt_s)) + 4
    lstate = _initial_law_state(cfg)
    t_fail = None
    fm = exp.faults()
    if fm.active and _is_mujoco(plant):
        raise ConfigError("J faults (fault_injector) are not replayed by the offline MuJoCo loop yet: "
                          "use an ODE plant, or escvs-run over DDS", parameter="fault_injector")
    fcode, fval = fm.schedule(int(math.floor(n_steps * exp.dt_s / fm.sample_period_s + 1e-9)) + 2)
    fcap = int(math.ceil(fm.late_s / exp.dt_s)) + 4 if fcode.size else 1
    if _is_mujoco(plant):
        from escvs_ros.offline import mujoco_loop

        nr, kdone, error = mujoco_loop.run(plant, n_steps, exp.dt_ns, lstate, _law_args(cfg, exp.dt_s),
                                           exp.input_map, exp.delay_s, noise, period, record_every, rec)
        status = pk.OK
        if error is not None:
            t_fail = (kdone * exp.dt_ns) / 1e9
    else:
        x = plant.x.copy()
        status, kfail, nr = _closed_loop(
            plant.PLANT_ID, x, plant.p, exp.dt_ns, n_steps, lstate, *_law_args(cfg, exp.dt_s), exp.input_map,
            exp.delay_s, np.zeros(dcap), np.zeros(dcap), np.zeros(2), noise, period, record_every,
            rec["t"], rec["j"], rec["jm"], rec["uhat"], rec["h"], rec["x"], rec["cmd"],
            fcode, fval, fm.sample_period_s, fm.late_s, np.zeros(2), np.zeros(fcap), np.zeros(fcap), np.zeros(2))
        error = None
    if status != pk.OK:
        t_fail = (kfail * exp.dt_ns) / 1e9
        try:
            plant.raise_status(int(status), t_fail, x)
        except Exception as exc:  # noqa: BLE001 - turned into the result's error text
            error = str(exc)
    counters = {"nonfinite_j": int(lstate[lawmod.S_N_NONFINITE]), "uhat_clamped": int(lstate[lawmod.S_N_CLAMP]),
                "saturated": int(lstate[lawmod.S_N_SAT])}
    sl = slice(0, nr)
    return SimResult(experiment=exp, t=rec["t"][sl], J=rec["j"][sl], J_measured=rec["jm"][sl],
                     uhat=rec["uhat"][sl], h=rec["h"][sl], x=rec["x"][sl], command=rec["cmd"][sl],
                     state_names=plant.STATE_NAMES, axes=cfg.axes, error=error, counters=counters,
                     failed_at_s=t_fail if error is not None else None)


@dataclass
class BatchResult:
    """J(t) of a batch of runs that differ only in the noise seed."""

    experiment: Experiment
    seeds: tuple[int, ...]
    t: np.ndarray
    J: np.ndarray          # (runs, samples)
    status: np.ndarray     # per run, 0 = completed

    def metrics(self) -> list[dict[str, Any]]:
        """Per-run J metrics (same definitions as single runs; no command/uhat) + ``completed``,
        ``status`` and ``diverged``.

        A run that did not complete (``status`` != 0: the plant stopped it) is measured over
        the samples it recorded (up to its last finite one), ``failed_at_s`` being the time of
        the last recorded sample (the failing step's with ``record_every = 1``), and is
        ``diverged`` (:func:`escvs_ros.core.metrics.flag_divergence`)."""
        from escvs_ros.core.metrics import flag_divergence, j_metrics

        out = []
        for i in range(len(self.seeds)):
            J = self.J[i]
            status = int(self.status[i])
            fail = None
            n = J.size
            if status != 0:
                finite = np.flatnonzero(np.isfinite(J))
                n = int(finite[-1]) + 1 if finite.size else 0
                fail = float(self.t[n - 1]) if n else 0.0
            m = j_metrics(self.t[:n], J[:n], duration_s=self.experiment.duration_s, failed_at_s=fail)
            m.update(seed=self.seeds[i], status=status, completed=status == 0)
            flag_divergence(m, J=J[:n])
            out.append(m)
        return out


def simulate_batch(exp: Experiment, seeds: Iterable[int], *, record_every: int = 1) -> BatchResult:
    """Run the same experiment for several noise seeds, in parallel over runs (compiled)."""
    seeds = tuple(int(s) for s in seeds)
    if not seeds:
        raise ConfigError("simulate_batch needs at least one seed")
    plant = exp.plant()
    _require_kernel_plant(plant)
    if exp.faults().active:
        raise ConfigError("J faults (fault_injector) are replayed by simulate(), not by the batch runner",
                          parameter="fault_injector")
    cfg = exp.controller
    n_steps = exp.n_steps
    nrec = (n_steps + record_every - 1) // record_every
    rows = [_noise_array(exp, n_steps, seed=s) for s in seeds]
    period = rows[0][1]
    width = max(r[0].size for r in rows)
    noise = np.zeros((len(seeds), width))
    for i, (arr, _) in enumerate(rows):
        noise[i, :arr.size] = arr
    dcap = int(math.ceil(exp.delay_s / exp.dt_s)) + 4
    if _is_mujoco(plant):
        from escvs_ros.offline import mujoco_loop

        plants = [plant, *(exp.plant() for _ in seeds[1:])]       # one model and data per run
        rec_j, status = mujoco_loop.run_batch(plants, cfg.n, n_steps, exp.dt_ns, _initial_law_state(cfg),
                                              _law_args(cfg, exp.dt_s), exp.input_map, exp.delay_s, noise, period,
                                              record_every)
        t = (np.arange(nrec) * record_every * exp.dt_ns) / 1e9
        return BatchResult(experiment=exp, seeds=seeds, t=t, J=rec_j, status=status)
    rec_j = np.zeros((len(seeds), nrec))
    status = np.zeros(len(seeds), dtype=np.int64)
    _closed_loop_batch(plant.PLANT_ID, plant.x.copy(), plant.p, exp.dt_ns, n_steps, _initial_law_state(cfg),
                       *_law_args(cfg, exp.dt_s), exp.input_map, exp.delay_s, dcap, noise, period, record_every,
                       rec_j, status)
    t = (np.arange(nrec) * record_every * exp.dt_ns) / 1e9
    return BatchResult(experiment=exp, seeds=seeds, t=t, J=rec_j, status=status)


def available_systems() -> tuple[str, ...]:
    """Names of the plant simulators."""
    return tuple(c.NAME for c in PLANTS.values())
