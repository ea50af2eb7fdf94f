# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The runs of a verification: one scenario through the offline simulator, its verdict, and
the resumable store of the results.

Every run is :func:`escvs_ros.offline.sim.simulate` of
:func:`escvs_ros.tuning.objective.experiment_for` (the experiment ``escvs-sim CONFIG
scenario.yaml`` builds from the scenario's params file), so a run's metrics are those
``escvs-sim`` reports for the same files. Verdicts (``kind``), the first that applies:

* ``run_error`` (``--ros`` only): a node failed or the run timed out (``error`` says which);
* ``plant_error``: the plant stopped (e.g. the quadcopter's Euler singularity);
* ``nonfinite``: J, the state, uhat or the command went NaN or infinite;
* ``diverged``: J_final > 10 J0 (:func:`escvs_ros.analysis.results.flag_divergence`);
* ``wheel_limit`` / ``command_limit``: a peak above the criteria's limit;
* ``not_settled`` (stay_to_end) / ``not_reached``: J not below the level in time;
* ``pass``.

The runs go one at a time in this process, over ``jobs`` local worker processes, or onto the
workers of a ``dask.distributed`` scheduler (:func:`run_on_scheduler`: the same records, bit
for bit; a scenario whose worker died is re-run on another, and each index is reported once).

The store: ``DIR/verify.json`` (what the runs are: configs, region, duration; a later run with
other settings is refused) and ``DIR/results.jsonl``, one JSON line per finished run, appended
as runs finish (in any order); a rerun skips the indices it holds.
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from escvs_ros.analysis.results import flag_divergence, to_jsonable
from escvs_ros.errors import ConfigError, EscVsError
from escvs_ros.offline.sim import Experiment, SimResult, simulate
from escvs_ros.tuning.objective import experiment_for, settle_time
from escvs_ros.tuning.scenarios import Scenario, build_scenarios
from escvs_ros.verify.region import Criteria, Region

#: Points of the J/J0 envelope kept per run (for the worst-runs figure).
ENVELOPE_POINTS = 400
KINDS = ("pass", "not_reached", "not_settled", "wheel_limit", "command_limit", "diverged", "nonfinite",
         "plant_error", "run_error")
#: How long a client waits to connect to a dask scheduler [s].
SCHEDULER_CONNECT_S = 30.0
#: How the runs are made: offline (escvs-sim's simulator) or ros (real time over DDS, escvs-run's nodes).
MODES = ("offline", "ros")
STORE_VERSION = 1


@dataclass
class Plan:
    """The experiment, its scenarios and the verdict rules of one verification."""

    configs: tuple[str, ...]
    region: Region
    base: Experiment
    scenarios: list[Scenario]
    duration_s: float
    mode: str = "offline"

    @classmethod
    def build(cls, configs: Sequence[str], region: Region, mode: str = "offline") -> Plan:
        """Read the configs and draw the scenarios."""
        base = Experiment.from_files(list(configs))
        duration = region.duration_s if region.duration_s is not None else base.duration_s
        w = region.criteria.within_s
        if w is not None and w > duration:
            raise ConfigError(f"criteria 'within_s' = {w:g} s is longer than the runs ({duration:g} s)",
                              parameter="within_s")
        J0 = float(base.plant().objective())
        scs = build_scenarios(region.spec, base.plant_cls, base.plant_values, J0)
        return cls(tuple(str(c) for c in configs), region, base, scs, float(duration), mode)

    @property
    def noise_distribution(self) -> str:
        return self.region.spec.noise_distribution

    def experiment(self, sc: Scenario) -> Experiment:
        """The experiment of one scenario (as ``escvs-sim CONFIG scenario.yaml``)."""
        return experiment_for(self.base, {}, sc, self.duration_s, self.noise_distribution)

    def signature(self) -> dict[str, Any]:
        """What must match for a store to be continued."""
        from escvs_ros.tuning.study import config_digest

        return json.loads(json.dumps(to_jsonable({
            "version": STORE_VERSION, "configs": [Path(c).name for c in self.configs],
            "config_sha256": config_digest(self.configs), "region": self.region.describe(),
            "duration_s": self.duration_s, "mode": self.mode})))


# ----------------------------------------------------------------------------- coordinates
def coordinates(system: str, plant: Mapping[str, Any]) -> dict[str, float]:
    """Initial-state coordinates of a run for the basin map.

    Satellite: the rotation from q_desired to q0 (angle [deg] in [0, 180], axis azimuth and
    elevation [deg]), |omega0|; quadcopter: yaw, pitch, roll [deg] (euler0 = [psi, theta, phi])
    and |omega0|; unicycle: position relative to the target, distance, heading [deg], v0.
    """
    if system == "satellite":
        q = np.asarray(plant["q0"], dtype=float)
        q = q / np.linalg.norm(q)
        d = np.asarray(plant.get("q_desired", [0.0, 0.0, 0.0, 1.0]), dtype=float)
        d = d / np.linalg.norm(d)
        # error quaternion qe = conj(d) * q (scalar last), the vector part as in the plant's J
        e = np.array([d[3] * q[0] + d[2] * q[1] - d[1] * q[2] - d[0] * q[3],
                      -d[2] * q[0] + d[3] * q[1] + d[0] * q[2] - d[1] * q[3],
                      d[1] * q[0] - d[0] * q[1] + d[3] * q[2] - d[2] * q[3]])
        w = float(np.dot(d, q))
        if w < 0.0:
            e, w = -e, -w
        n = float(np.linalg.norm(e))
        axis = e / n if n > 0 else np.array([0.0, 0.0, 1.0])
        return {"angle_deg": math.degrees(2.0 * math.atan2(n, w)),
                "axis_azimuth_deg": math.degrees(math.atan2(axis[1], axis[0])),
                "axis_elevation_deg": math.degrees(math.asin(max(-1.0, min(1.0, axis[2])))),
                "rate": float(np.linalg.norm(plant.get("omega0", [0.0, 0.0, 0.0])))}
    if system == "quadcopter":
        psi, theta, phi = (float(v) for v in plant["euler0"])
        return {"yaw_deg": math.degrees(psi), "pitch_deg": math.degrees(theta), "roll_deg": math.degrees(phi),
                "rate": float(np.linalg.norm(plant.get("omega0", [0.0, 0.0, 0.0])))}
    if system == "unicycle":
        x, y = (float(v) for v in plant["position0"])
        tx, ty = (float(v) for v in plant["target"])
        return {"dx": x - tx, "dy": y - ty, "distance": math.hypot(x - tx, y - ty),
                "heading_deg": math.degrees(float(plant.get("heading0", 0.0))), "v0": float(plant.get("v0", 0.0))}
    return {}


# ----------------------------------------------------------------------------- one run
def envelope(t: np.ndarray, y: np.ndarray, n: int = ENVELOPE_POINTS) -> tuple[list[float], list[float]]:
    """Maximum of ``y`` over ``n`` equal pieces of the record (the J envelope, ripple included)."""
    if y.size == 0:
        return [], []
    edges = np.linspace(0, y.size, min(n, y.size) + 1).astype(int)
    tt = [float(t[a]) for a, b in zip(edges[:-1], edges[1:]) if b > a]
    yy = [float(np.max(y[a:b])) for a, b in zip(edges[:-1], edges[1:]) if b > a]
    return tt, yy


def verdict(m: Mapping[str, Any], c: Criteria, duration_s: float) -> str:
    """The kind of a run from its metrics (see the module docstring)."""
    if m.get("run_error"):
        return "run_error"
    if m["error"]:
        return "plant_error"
    if not m["finite"]:
        return "nonfinite"
    if m["diverged"]:
        return "diverged"
    if c.max_wheel_speed is not None and (m.get("wheel_speed_peak") or 0.0) > c.max_wheel_speed:
        return "wheel_limit"
    if c.max_command is not None and m["command_peak_max"] > c.max_command:
        return "command_limit"
    within = c.within_s if c.within_s is not None else duration_s
    if c.stay_to_end:
        ts = m["t_settle_s"]
        return "pass" if ts is not None and ts <= within + 1e-9 else "not_settled"
    tb = m["t_below_s"]
    return "pass" if tb is not None and tb <= within + 1e-9 else "not_reached"


def run_one(plan: Plan, sc: Scenario) -> dict[str, Any]:
    """Simulate one scenario; its metrics, verdict and basin-map coordinates."""
    exp = plan.experiment(sc)
    t0 = time.perf_counter()
    r = simulate(exp)
    return record(plan, sc, exp, r, time.perf_counter() - t0)


def record(plan: Plan, sc: Scenario, exp: Experiment, r: SimResult, wall: float,
           run_error: str | None = None) -> dict[str, Any]:
    """The stored record of one run of ``sc`` (``r``: its result, offline or over DDS;
    ``run_error``: why the run itself failed, e.g. a node that died)."""
    m = r.metrics()
    J = r.J
    finite = bool(J.size and np.all(np.isfinite(J)) and np.all(np.isfinite(r.x)) and np.all(np.isfinite(r.uhat))
                  and np.all(np.isfinite(r.command)))
    j0 = float(m["J0"]) if m["J0"] is not None else math.nan
    level = plan.region.criteria.level(j0)
    below = np.flatnonzero(J < level) if finite else np.zeros(0, dtype=int)
    out: dict[str, Any] = {
        "index": sc.index, "seed": sc.seed, "delay_s": sc.delay_s, "noise_std": sc.noise_std,
        "noise_std_rel": sc.noise_std_rel, "label": sc.label(), "plant": dict(sc.plant),
        "J0": j0, "level": level, "t_below_s": float(r.t[below[0]]) if below.size else None,
        "t_settle_s": settle_time(r.t, J, level) if finite else None,
        "t_1pct_s": m["t_1pct_s"], "J_tail_mean": m["J_tail_mean"], "J_tail_max": m["J_tail_max"],
        "J_final": m["J_final"], "uhat_peak": m["uhat_peak"],
        "command_peak_max": max(m["command_peak"].values()) if m["command_peak"] else 0.0,
        "error": r.error or run_error, "run_error": run_error, "finite": finite,
        "diverged": flag_divergence(dict(m), J=J),
        "samples": int(r.t.size), "wall_s": wall,
    }
    # a stopped run has no tail (its record ends early): None, counted as never in the quantiles
    ok = finite and not r.error and j0 and out["J_tail_mean"] is not None
    out["tail_over_J0"] = (out["J_tail_mean"] / j0) if ok else None
    out["J_peak_over_J0"] = float(np.max(J) / j0) if finite and j0 else None
    if exp.system == "satellite" and len(r.x):
        idx = [r.state_names.index(n) for n in ("Wrw_x", "Wrw_y", "Wrw_z")]
        out["wheel_speed_peak"] = float(np.max(np.abs(r.x[:, idx]))) if finite else None
    out["kind"] = verdict(out, plan.region.criteria, plan.duration_s)
    out["passed"] = out["kind"] == "pass"
    out["coords"] = coordinates(exp.system, exp.plant_cls.SCHEMA.resolve(exp.plant_values))
    te, ye = envelope(r.t, J / j0 if j0 else J)
    out["envelope"] = {"t": te, "J_over_J0": ye}
    return to_jsonable(out)


# ----------------------------------------------------------------------------- store
class Store:
    """``verify.json`` + ``results.jsonl`` in the output directory."""

    def __init__(self, out: Path, signature: Mapping[str, Any]) -> None:
        self.out = out
        self.signature = dict(signature)
        self.path = out / "results.jsonl"

    def open(self) -> dict[int, dict[str, Any]]:
        """Create or check the store; returns the finished runs by index.

        Raises:
            ConfigError: if DIR holds a verification with other settings.
        """
        try:
            self.out.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ConfigError(f"--out '{self.out}': cannot create: {exc.strerror}", parameter="out") from None
        head = self.out / "verify.json"
        if head.exists():
            try:
                have = json.loads(head.read_text())
            except (OSError, ValueError) as exc:
                raise ConfigError(f"{head}: unreadable ({exc}); use another --out directory", parameter="out") from None
            if have != self.signature:
                diff = sorted(k for k in set(have) | set(self.signature) if have.get(k) != self.signature.get(k))
                raise ConfigError(f"--out '{self.out}' holds a verification with other {', '.join(diff)}; "
                                  "rerun with the same arguments or use another --out directory", parameter=diff[0])
        else:
            head.write_text(json.dumps(self.signature, indent=2, sort_keys=True) + "\n")
        return self.load()

    def load(self) -> dict[int, dict[str, Any]]:
        """Finished runs; a torn last line (an interrupted write) is dropped from the file."""
        done: dict[int, dict[str, Any]] = {}
        if not self.path.exists():
            return done
        text = self.path.read_text()
        good = 0
        for line in text.splitlines(keepends=True):
            if not line.endswith("\n"):
                break
            try:
                rec = json.loads(line)
            except ValueError:
                break
            done[int(rec["index"])] = rec
            good += len(line)
        if good != len(text):
            with open(self.path, "r+") as f:
                f.truncate(good)
        return done

    def append(self, rec: Mapping[str, Any]) -> None:
        """Append one finished run (one line, flushed)."""
        with open(self.path, "a") as f:
            f.write(json.dumps(rec, sort_keys=True, allow_nan=False) + "\n")
            f.flush()
            os.fsync(f.fileno())


# ----------------------------------------------------------------------------- workers
_PLAN: Plan | None = None


def _init_worker(configs: Sequence[str], region: Region) -> None:
    global _PLAN
    _PLAN = Plan.build(configs, region)


def _work(index: int) -> dict[str, Any]:
    assert _PLAN is not None
    return run_one(_PLAN, _PLAN.scenarios[index])


def _plan_task(plan: Plan) -> Plan:
    return plan


def _scenario_task(plan: Plan, index: int) -> dict[str, Any]:
    return run_one(plan, plan.scenarios[index])


def run_on_scheduler(plan: Plan, todo: Sequence[int], address: str,
                     on_result: Callable[[dict[str, Any]], None]) -> None:
    """Run the scenarios ``todo`` on the workers of the dask scheduler at ``address``.

    The plan goes to the cluster once, as the result of a task of its own (if every worker
    holding it dies, the scheduler computes it again); each scenario is one task of it and its
    index. A task whose worker dies is rescheduled on another by the scheduler (up to dask's
    ``distributed.scheduler.allowed-failures``, default 3 deaths), so a run may execute twice,
    but its index is reported once (the first result): none lost, none counted twice. The
    workers need the same escvs_ros (and any file a config names, e.g. a MuJoCo model, at the
    same path); the results are those of :func:`run_one` here, bit for bit.

    Raises:
        ConfigError: the scheduler cannot be reached.
        EscVsError: a scenario failed on the cluster (e.g. its workers died too often).
    """
    import uuid

    from distributed import Client, as_completed

    try:
        client = Client(address, timeout=SCHEDULER_CONNECT_S, set_as_default=False)
    except (OSError, TimeoutError, ValueError, TypeError) as exc:
        raise ConfigError(f"--scheduler '{address}': cannot connect: {type(exc).__name__}: {exc}",
                          parameter="scheduler") from None
    tag = uuid.uuid4().hex[:12]
    with client:
        plan_f = client.submit(_plan_task, plan, key=f"escvs-verify-plan-{tag}", pure=False)
        futures = {client.submit(_scenario_task, plan_f, int(i), key=f"escvs-verify-{tag}-{int(i):06d}",
                                 pure=False): int(i) for i in todo}
        seen: set[int] = set()
        try:
            for f in as_completed(list(futures), loop=client.loop):
                i = futures[f]
                try:
                    rec = f.result()
                except EscVsError:
                    raise
                except Exception as exc:   # noqa: BLE001 - e.g. KilledWorker: one line
                    raise EscVsError(f"scenario {i} failed on the cluster: {type(exc).__name__}: {exc}") from None
                if i not in seen:
                    seen.add(i)
                    on_result(rec)
        except BaseException:
            client.cancel([*futures, plan_f])
            raise


def run_all(plan: Plan, todo: Sequence[int], jobs: int, on_result: Callable[[dict[str, Any]], None],
            runner: Callable[[Plan, Scenario], dict[str, Any]] | None = None, scheduler: str | None = None) -> None:
    """Run the scenarios ``todo`` (indices), ``jobs`` at a time (1: in this process; else spawned
    worker processes, each rebuilding the plan from the files), calling ``on_result`` as each
    finishes (in completion order). ``runner`` (in this process, one at a time) replaces
    :func:`run_one` (the ``--ros`` runs). ``scheduler``: the address of a dask scheduler whose
    workers run them instead (:func:`run_on_scheduler`; ``jobs`` is not used)."""
    if scheduler is not None:
        if runner is not None:
            raise ConfigError("--scheduler runs offline scenarios; not with --ros", parameter="scheduler")
        run_on_scheduler(plan, todo, scheduler, on_result)
        return
    if jobs <= 1 or runner is not None:
        for i in todo:
            on_result((runner or run_one)(plan, plan.scenarios[i]))
        return
    import multiprocessing as mp

    ctx = mp.get_context("spawn")
    with ProcessPoolExecutor(max_workers=jobs, mp_context=ctx, initializer=_init_worker,
                             initargs=(plan.configs, plan.region)) as pool:
        pending: set[Future] = set()
        it: Iterator[int] = iter(todo)
        try:
            for i in it:          # keep 2 * jobs queued, so that an interrupt loses little
                pending.add(pool.submit(_work, i))
                if len(pending) >= 2 * jobs:
                    break
            while pending:
                finished, pending = wait(pending, return_when=FIRST_COMPLETED)
                for f in finished:
                    on_result(f.result())
                    nxt = next(it, None)
                    if nxt is not None:
                        pending.add(pool.submit(_work, nxt))
        except BaseException:
            for f in pending:
                f.cancel()
            raise
