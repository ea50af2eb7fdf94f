# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The Optuna study of ``escvs-tune``: problem, objective, storage, worker processes.

The study lives in Optuna storage (a SQLite file by default, any SQLAlchemy RDB URL with
``--storage``). Running the same command again continues the study; several processes (or
machines, with one RDB URL) work on one study at the same time. A study records what it
optimises (config, space, scenarios, objective) in its user attributes; a later run with
different settings is refused instead of mixing incompatible trials.
"""

from __future__ import annotations

import json
import math
import multiprocessing as mp
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from escvs_ros.errors import ConfigError, EscVsError
from escvs_ros.offline.sim import Experiment
from escvs_ros.schemas.files import read_yaml
from escvs_ros.tuning.objective import (
    ObjectiveSettings,
    aggregate,
    experiment_for,
    is_hopeless,
    run_metrics,
    run_score,
)
from escvs_ros.tuning.scenarios import Scenario, ScenarioSpec, build_scenarios
from escvs_ros.tuning.space import SearchSpace, space_from_description

ATTR = "escvs_tune"
SAMPLERS = ("tpe", "random", "nsga2")
#: Worker processes other than the first wait at most this long for the study's enqueued
#: (WAITING) trials to be taken before they start their own trials [s].
WAITING_TRIALS_WAIT_S = 600.0


def config_digest(configs: Sequence[str]) -> str:
    """SHA-256 of the parsed YAML of ``configs`` in order (keys sorted): equal for files that
    differ only in comments or layout."""
    import hashlib

    doc = [read_yaml(c, "config") for c in configs]
    return hashlib.sha256(json.dumps(doc, sort_keys=True, default=repr).encode()).hexdigest()


@dataclass(frozen=True)
class TuneSettings:
    """Everything a worker needs to rebuild the problem (picklable)."""

    configs: tuple[str, ...]
    space: Mapping[str, Any]               # SearchSpace.describe()
    scenarios: ScenarioSpec
    objective: ObjectiveSettings
    duration_s: float
    study_name: str
    storage: str
    sampler: str = "tpe"
    seed: int = 0
    record_every: int = 1

    def signature(self) -> dict[str, Any]:
        """What must match for a study to be continued: the configs' names and contents (their
        parsed YAML: a comment may change, a value may not), space, batch, objective, length."""
        return {"configs": [Path(c).name for c in self.configs], "config_sha256": config_digest(self.configs),
                "space": dict(self.space),
                "scenarios": self.scenarios.describe(), "objective": self.objective.describe(),
                "duration_s": self.duration_s, "record_every": self.record_every}


@dataclass
class Problem:
    """The rebuilt problem: base experiment, space, scenario batch."""

    settings: TuneSettings
    base: Experiment
    space: SearchSpace
    scenarios: list[Scenario]
    J0: float
    noise_distribution: str
    controller_base: Mapping[str, Any] = field(default_factory=dict)

    @classmethod
    def build(cls, settings: TuneSettings) -> Problem:
        base = Experiment.from_files(list(settings.configs))
        J0 = float(base.plant().objective())
        scs = build_scenarios(settings.scenarios, base.plant_cls, base.plant_values, J0)
        return cls(settings, base, space_from_description(settings.space), scs, J0,
                   settings.scenarios.noise_distribution, dict(base.controller_values))

    def controller_for(self, params: Mapping[str, Any]) -> dict[str, Any]:
        """Controller overrides for Optuna params."""
        return self.space.controller_values(self.controller_base, params)

    def experiment(self, controller: Mapping[str, Any], sc: Scenario) -> Experiment:
        return experiment_for(self.base, controller, sc, self.settings.duration_s, self.noise_distribution)

    def evaluate(self, controller: Mapping[str, Any], *, on_run: Callable[[int, dict], bool] | None = None
                 ) -> tuple[list[dict[str, Any]], bool]:
        """Run the batch for controller overrides; ``on_run(i, metrics)`` returning True stops early.

        Returns (per-run metrics, stopped early).
        """
        out = []
        for sc in self.scenarios:
            m = run_metrics(self.experiment(controller, sc), self.settings.record_every)
            m["scenario"] = sc.index
            out.append(m)
            if on_run is not None and on_run(sc.index, m):
                return out, True
        return out, False


def _compact(m: Mapping[str, Any]) -> dict[str, Any]:
    keys = ("scenario", "J0", "t_10pct_s", "t_1pct_s", "J_tail_mean", "J_tail_max", "J_final", "uhat_peak",
            "tail_over_J0", "wheel_speed_peak", "command_peak_max", "completed", "diverged", "failed_at_s",
            "metrics_span_s", "error")
    return {k: (None if isinstance(m.get(k), float) and not math.isfinite(m[k]) else m.get(k)) for k in keys if k in m}


def make_objective(problem: Problem) -> Callable[[Any], Any]:
    """The Optuna objective of ``problem``."""
    import optuna

    s = problem.settings.objective
    dur = problem.settings.duration_s
    big = 1e12

    def objective(trial: optuna.Trial):
        params = problem.space.suggest(trial)
        controller = problem.controller_for(params)
        worst = [0.0]
        why: list[str] = []

        def on_run(i: int, m: dict) -> bool:
            if is_hopeless(m, s):
                why.append(f"scenario {i}: " + (m["error"] or ("J non-finite" if not m["finite"] else
                           f"J reached {m['J_peak_over_J0']:.3g} J0 > {s.prune_factor:g} J0")))
                return True
            if s.n_objectives == 1:
                worst[0] = max(worst[0], min(run_score(m, s, dur), big))
                trial.report(worst[0], step=i)
                if trial.should_prune():
                    why.append(f"pruned after scenario {i} (running worst {worst[0]:.4g})")
                    return True
            return False

        t0 = time.perf_counter()
        runs, stopped = problem.evaluate(controller, on_run=on_run)
        trial.set_user_attr("wall_s", time.perf_counter() - t0)
        trial.set_user_attr("runs", [_compact(m) for m in runs])
        trial.set_user_attr("controller", controller)
        if stopped:
            trial.set_user_attr("pruned_reason", why[0] if why else "stopped")
            trial.set_user_attr("constraints", [big] * len(s.constraint_names()))
            trial.set_user_attr("feasible", False)
            for name in s.constraint_names():
                trial.set_constraint(name, big)
            raise optuna.TrialPruned(why[0] if why else "")
        agg = aggregate(runs, s, dur)
        for k, v in agg.items():
            if k not in ("values",):
                trial.set_user_attr(k, v if not (isinstance(v, float) and not math.isfinite(v)) else big)
        for name, v in zip(s.constraint_names(), agg["constraints"]):
            trial.set_constraint(name, v)      # Optuna constraint: feasible when <= 0
        return agg["values"][0] if s.n_objectives == 1 else tuple(agg["values"])

    return objective


def make_sampler(settings: TuneSettings, seed: int):
    """Sampler (TPE by default); constraints reach it through ``trial.set_constraint``."""
    import optuna

    if settings.sampler == "random":
        return optuna.samplers.RandomSampler(seed=seed)
    if settings.sampler == "nsga2":
        return optuna.samplers.NSGAIISampler(seed=seed)
    return optuna.samplers.TPESampler(seed=seed, constant_liar=True, multivariate=True, n_startup_trials=10)


def make_pruner(settings: TuneSettings):
    """The Optuna pruner: none for a multi-objective study, else a 75th-percentile pruner."""
    import optuna

    if settings.objective.n_objectives > 1:
        return optuna.pruners.NopPruner()
    return optuna.pruners.PercentilePruner(75.0, n_startup_trials=8, n_warmup_steps=1)


def storage_for(url: str):
    """Optuna storage for ``url`` (SQLite: a generous lock timeout for parallel workers)."""
    import optuna

    kw = {"connect_args": {"timeout": 120}} if url.startswith("sqlite") else {}
    try:
        return optuna.storages.RDBStorage(url, engine_kwargs=kw)
    except Exception as exc:  # noqa: BLE001 - any SQLAlchemy/driver error becomes one line
        raise ConfigError(f"--storage '{url}': cannot open: {type(exc).__name__}: {exc}", parameter="storage") from None


def open_study(settings: TuneSettings, *, seed_offset: int = 0, create: bool = False):
    """Create or load the study; refuse one created with other settings."""
    import optuna

    storage = storage_for(settings.storage)
    n_existing = 0
    try:
        summaries = {s.study_name: s for s in optuna.get_all_study_summaries(storage)}
        if settings.study_name in summaries:
            n_existing = summaries[settings.study_name].n_trials
    except Exception:  # noqa: BLE001
        pass
    study = optuna.create_study(study_name=settings.study_name, storage=storage, load_if_exists=True,
                                directions=settings.objective.directions,
                                sampler=make_sampler(settings, settings.seed + n_existing + seed_offset),
                                pruner=make_pruner(settings))
    sig = json.loads(json.dumps(settings.signature()))
    have = study.user_attrs.get(ATTR)
    if have is None:
        if create:
            study.set_user_attr(ATTR, sig)
            # the first trial is the config's own values (the reference every result is compared with)
            base = Experiment.from_files(list(settings.configs)).controller_values
            first = space_from_description(settings.space).config_params(base)
            if first is not None and not study.trials:
                study.enqueue_trial(first, user_attrs={"enqueued": "config values"})
    elif have != sig:
        diff = sorted(k for k in set(sig) | set(have) if sig.get(k) != have.get(k))
        raise ConfigError(f"study '{settings.study_name}' in {settings.storage} was created with different "
                          f"{', '.join(diff)}; use another --study name or --out directory", parameter=diff[0])
    return study


def _quiet_optuna() -> None:
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)


def worker(settings: TuneSettings, n_trials: int, worker_id: int, timeout_s: float | None,
           callbacks: Sequence[Callable] = ()) -> int:
    """Run ``n_trials`` trials of the study in this process; returns the number run."""
    _quiet_optuna()
    study = open_study(settings, seed_offset=7919 * worker_id)
    problem = Problem.build(settings)
    if worker_id > 0:
        wait_for_waiting_trials(study, WAITING_TRIALS_WAIT_S)
    done = [0]

    def count(study, trial) -> None:
        done[0] += 1

    study.optimize(make_objective(problem), n_trials=n_trials, timeout=timeout_s,
                   catch=(EscVsError,), callbacks=[count, *callbacks], gc_after_trial=False)
    return done[0]


def wait_for_waiting_trials(study, timeout_s: float, poll_s: float = 0.1) -> bool:
    """Block until ``study`` holds no WAITING (enqueued) trial, at most ``timeout_s``.

    Optuna takes a WAITING trial by reading it and then setting it RUNNING. On SQLite (no row
    locks) two processes can both read it as WAITING and both run it; the second to finish then
    fails with "Cannot tell a COMPLETE trial" (optuna/optuna#4621). So only the first worker takes
    the enqueued trials (the config's own values); the others start once they are taken.
    Returns False on timeout (the caller goes on: a worker that died leaves its trial WAITING)."""
    import optuna

    deadline = time.monotonic() + timeout_s
    while study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.WAITING,)):
        if time.monotonic() >= deadline:
            return False
        time.sleep(poll_s)
    return True


def _worker_entry(settings: TuneSettings, n_trials: int, worker_id: int, timeout_s: float | None) -> None:
    worker(settings, n_trials, worker_id, timeout_s)


def split_trials(n: int, jobs: int) -> list[int]:
    """N trials over jobs workers, as even as possible (sums to n exactly)."""
    return [n // jobs + (1 if i < n % jobs else 0) for i in range(jobs)]


def finished_trials(study) -> list:
    """The trials of ``study`` that are complete, pruned or failed."""
    import optuna

    return study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,
                                                    optuna.trial.TrialState.PRUNED,
                                                    optuna.trial.TrialState.FAIL))


def best_value_text(study, settings: TuneSettings) -> str:
    """Best feasible value so far, for the progress bar."""
    b = pick_best(study, settings)
    if b is None:
        return "none feasible"
    return ", ".join(f"{v:.4g}" for v in b.values)


def run(settings: TuneSettings, n_trials: int, jobs: int, timeout_s: float | None,
        progress: bool = True) -> dict[str, Any]:
    """Run ``n_trials`` new trials with ``jobs`` worker processes (jobs = 1: in this process).

    Shows a progress bar (best feasible value, trial rate) on stderr.
    """
    from tqdm import tqdm

    _quiet_optuna()
    study = open_study(settings, create=True)
    # counted before: the finished trials (a new study already holds the enqueued, WAITING trial
    # of the config's own values, which this run then runs as one of its n_trials)
    n_before = len(finished_trials(study))
    Problem.build(settings)       # fail here, not in every worker
    bar = tqdm(total=n_trials, desc="escvs-tune", unit="trial", disable=not progress, dynamic_ncols=True)
    t0 = time.perf_counter()
    try:
        if jobs == 1:
            def cb(study, trial) -> None:
                bar.update(1)
                bar.set_postfix_str(f"best {best_value_text(study, settings)}")

            worker(settings, n_trials, 0, timeout_s, callbacks=[cb])
        else:
            ctx = mp.get_context("spawn")
            procs = [ctx.Process(target=_worker_entry, args=(settings, n, i, timeout_s), daemon=False)
                     for i, n in enumerate(split_trials(n_trials, jobs)) if n > 0]
            for p in procs:
                p.start()
            seen = 0
            try:
                while any(p.is_alive() for p in procs):
                    time.sleep(0.5)
                    n_now = len(finished_trials(study)) - n_before
                    if n_now > seen:
                        bar.update(n_now - seen)
                        seen = n_now
                        bar.set_postfix_str(f"best {best_value_text(study, settings)}")
            finally:
                for p in procs:
                    p.join()
            bad = [p.exitcode for p in procs if p.exitcode != 0]
            if bad:
                raise EscVsError(f"{len(bad)} worker process(es) failed (exit codes {bad})")
            n_now = len(finished_trials(study)) - n_before
            if n_now > seen:
                bar.update(n_now - seen)
    finally:
        bar.close()
    wall = time.perf_counter() - t0
    study = open_study(settings)
    return {"study": study, "wall_s": wall, "n_new": len(finished_trials(study)) - n_before,
            "n_total": len(study.trials)}


def dominates(a: Sequence[float], b: Sequence[float]) -> bool:
    """True if ``a`` Pareto-dominates ``b`` (minimisation: no worse everywhere, better somewhere)."""
    return all(x <= y for x, y in zip(a, b)) and any(x < y for x, y in zip(a, b))


def feasible_complete(study) -> list:
    """The complete trials of ``study`` marked feasible."""
    import optuna

    return [t for t in study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,))
            if t.user_attrs.get("feasible", False)]


def pareto_front(trials: Sequence) -> list:
    """Non-dominated trials (by values)."""
    return [t for t in trials if not any(dominates(o.values, t.values) for o in trials if o is not t)]


def pick_best(study, settings: TuneSettings):
    """The best feasible trial: lowest value; multi-objective: the Pareto trial with the lowest
    first objective (t_1pct). None if no completed trial is feasible."""
    fe = feasible_complete(study)
    if not fe:
        return None
    if settings.objective.n_objectives == 1:
        return min(fe, key=lambda t: (t.values[0], t.number))
    front = pareto_front(fe)
    return min(front, key=lambda t: (t.values[0], t.values[1], t.number))
