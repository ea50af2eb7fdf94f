# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The Optuna study of ``escvs-tune``: problem, objective, storage, worker processes.

The study lives in Optuna storage (a SQLite file by default, any SQLAlchemy RDB URL with
``--storage``: :mod:`escvs_ros.tuning.storage`). Running the same command again continues the
study; several processes (or machines, with one RDB URL) work on one study at the same time. A
study records what it optimises (config, space, scenarios, objective) in its user attributes; a
later run with different settings is refused instead of mixing incompatible trials.

A worker runs either a number of new trials (``--trials``) or until the study holds a number
of COMPLETE trials, counted over every worker on the study (``--until-complete``: see
:func:`worker`). Each trial records the worker that ran it (``worker``: host:pid).
"""

from __future__ import annotations

import json
import math
import multiprocessing as mp
import os
import socket
import sys
import time
import zlib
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
from escvs_ros.tuning.storage import (
    GRACE_S,
    HEARTBEAT_S,
    PATIENCE_S,
    StorageGuard,
    fail_stale,
    quiet_storage_errors,
    storage_for,
)

ATTR = "escvs_tune"
SAMPLERS = ("tpe", "random", "nsga2")
#: Worker processes other than the first wait at most this long for the study's enqueued
#: (WAITING) trials to be taken before they start their own trials [s].
WAITING_TRIALS_WAIT_S = 600.0
#: A worker that finds a study just created by another waits at most this long for its settings [s].
CREATOR_WAIT_S = 30.0
#: How often a worker with nothing to start looks at the study again (``--until-complete``) [s].
POLL_S = 0.5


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
    heartbeat_s: int = HEARTBEAT_S          # the storage's heartbeat of running trials [s]
    grace_s: int = GRACE_S                  # a trial without heartbeat for this long is failed and retried
    storage_patience_s: float = PATIENCE_S  # how long a worker rides out a lost storage server [s]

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


def worker_name() -> str:
    """``host:pid`` of this process (recorded in each trial's ``worker`` attribute)."""
    return f"{socket.gethostname()}:{os.getpid()}"


def holders_before(trials: Sequence, number: int) -> int:
    """How many trials numbered below ``number`` hold a place among the study's complete trials
    (COMPLETE, RUNNING or WAITING: not failed, not pruned)."""
    import optuna

    S = optuna.trial.TrialState
    return sum(1 for t in trials if t.number < number and t.state in (S.COMPLETE, S.RUNNING, S.WAITING))


def n_complete(trials: Sequence) -> int:
    """The COMPLETE trials among ``trials``."""
    import optuna

    return sum(1 for t in trials if t.state == optuna.trial.TrialState.COMPLETE)


def admit(study, number: int, until_complete: int, poll_s: float = POLL_S) -> bool:
    """Whether trial ``number`` may run in a study that stops at ``until_complete`` COMPLETE trials.

    It runs once fewer than ``until_complete`` lower-numbered trials hold a place (see
    :func:`holders_before`); it is surplus (False) once the study has ``until_complete`` complete
    ones; in between it waits (failing stale trials meanwhile). Trial numbers grow with creation,
    and a trial that gave its place up (failed, pruned) never takes it back, so the study ends
    with at most ``until_complete`` COMPLETE trials however many workers race for the last ones."""
    while True:
        trials = study.get_trials(deepcopy=False)
        if holders_before(trials, number) < until_complete:
            return True
        if n_complete(trials) >= until_complete:
            return False
        fail_stale(study)
        time.sleep(poll_s)


class TrialWatch:
    """The trial this worker is running, so that one cut short by a storage outage is failed and
    re-run (:data:`~escvs_ros.tuning.storage.MAX_RETRY` times, as a stale one) as soon as the
    storage is back: its heartbeat may never have been written, and Optuna never finds a
    running trial without one stale."""

    def __init__(self) -> None:
        self.trial_id: int | None = None

    def recover(self, study) -> None:
        """Fail and re-enqueue the watched trial if the outage left it RUNNING (or FAIL)."""
        import copy

        import optuna

        if self.trial_id is None:
            return
        storage, tid = study._storage, self.trial_id
        S = optuna.trial.TrialState
        if storage.get_trial(tid).state == S.RUNNING:
            try:
                storage.set_trial_state_values(tid, state=S.FAIL)
            except optuna.exceptions.UpdateFinishedTrialError:
                pass
        t = storage.get_trial(tid)
        retry = storage.get_heartbeat_stale_trial_callback() if hasattr(storage, "get_heartbeat_stale_trial_callback") \
            else None
        retried = any(t.number in o.system_attrs.get("retry_history", ()) for o in study.get_trials(deepcopy=False))
        if t.state == S.FAIL and retry is not None and not retried:     # (not retried by a stale sweep already)
            retry(study, copy.deepcopy(t))
        self.trial_id = None



def make_objective(problem: Problem, until_complete: int | None = None,
                   watch: TrialWatch | None = None) -> Callable[[Any], Any]:
    """The Optuna objective of ``problem``; with ``until_complete`` each trial first waits for
    its place (:func:`admit`) and a surplus one is pruned without running; ``watch`` learns
    which trial runs."""
    import optuna

    s = problem.settings.objective
    dur = problem.settings.duration_s
    big = 1e12
    me = worker_name()

    def objective(trial: optuna.Trial):
        if watch is not None:
            watch.trial_id = trial._trial_id
        trial.set_user_attr("worker", me)
        if until_complete is not None and not admit(trial.study, trial.number, until_complete):
            reason = f"surplus: the study already holds {until_complete} complete trials"
            trial.set_user_attr("pruned_reason", reason)
            raise optuna.TrialPruned(reason)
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


def open_study(settings: TuneSettings, *, seed_offset: int = 0, create: bool = False):
    """Create or load the study; refuse one created with other settings."""
    import optuna

    storage = storage_for(settings.storage, heartbeat_s=settings.heartbeat_s, grace_s=settings.grace_s)
    n_existing = 0
    try:
        summaries = {s.study_name: s for s in optuna.get_all_study_summaries(storage)}
        if settings.study_name in summaries:
            n_existing = summaries[settings.study_name].n_trials
    except Exception:  # noqa: BLE001
        pass
    kw = dict(study_name=settings.study_name, storage=storage, directions=settings.objective.directions,
              sampler=make_sampler(settings, (settings.seed + n_existing + seed_offset) % 2**32),
              pruner=make_pruner(settings))
    try:
        study, created = optuna.create_study(load_if_exists=False, **kw), True
    except optuna.exceptions.DuplicatedStudyError:
        study, created = optuna.create_study(load_if_exists=True, **kw), False
    sig = json.loads(json.dumps(settings.signature()))
    have = study.user_attrs.get(ATTR)
    if have is None and create and not created:
        # another worker (machine) created the study a moment ago: it records the settings and
        # enqueues the first trial; wait for them rather than enqueue that trial twice
        deadline = time.monotonic() + CREATOR_WAIT_S
        while have is None and time.monotonic() < deadline:
            time.sleep(0.1)
            have = optuna.load_study(study_name=settings.study_name, storage=storage).user_attrs.get(ATTR)
    if have is None:
        if create:
            # the first trial is the config's own values (the reference every result is compared with);
            # enqueued before the settings are recorded: a worker that sees them sees it too
            base = Experiment.from_files(list(settings.configs)).controller_values
            first = space_from_description(settings.space).config_params(base)
            if first is not None and not study.trials:
                study.enqueue_trial(first, user_attrs={"enqueued": "config values"})
            study.set_user_attr(ATTR, sig)
    elif have != sig:
        diff = sorted(k for k in set(sig) | set(have) if sig.get(k) != have.get(k))
        raise ConfigError(f"study '{settings.study_name}' in {settings.storage} was created with different "
                          f"{', '.join(diff)}; use another --study name or --out directory", parameter=diff[0])
    return study


def _quiet_optuna() -> None:
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)


def worker(settings: TuneSettings, n_trials: int | None, worker_id: int, timeout_s: float | None,
           callbacks: Sequence[Callable] = (), until_complete: int | None = None) -> int:
    """Run trials of the study in this process; returns the number run (finished, any state).

    ``n_trials``: that many new trials. ``until_complete``: until the study holds that many
    COMPLETE trials, counted over every worker on it (on any machine); while the study's
    complete and running trials already make that many, the worker starts nothing and watches
    (a running trial of a dead worker goes stale, is failed and retried, and this worker may
    take it); a trial that wins no place is pruned as surplus (:func:`admit`). Either way no new
    trial is started after ``timeout_s``. A lost storage server is ridden out for
    ``settings.storage_patience_s`` (:class:`~escvs_ros.tuning.storage.StorageGuard`)."""
    import optuna

    _quiet_optuna()
    quiet_storage_errors()
    # workers started at once on one study would draw the same samples from one seed: a shared
    # study's sampling depends on the workers' timing anyway, so each mixes in its host and PID
    own = zlib.crc32(worker_name().encode()) if until_complete is not None else 0
    study = open_study(settings, seed_offset=7919 * worker_id + own)
    problem = Problem.build(settings)
    guard = StorageGuard(settings.storage, settings.storage_patience_s)
    if worker_id > 0:
        guard.call(lambda: wait_for_waiting_trials(study, WAITING_TRIALS_WAIT_S))
    watch = TrialWatch()
    objective = make_objective(problem, until_complete, watch)
    done = [0]

    def count(study, trial) -> None:
        done[0] += 1

    def one_trial() -> None:
        watch.recover(study)               # a trial an outage cut short: failed and re-enqueued
        try:
            study.optimize(objective, n_trials=1, catch=(EscVsError,), callbacks=[count, *callbacks],
                           gc_after_trial=False)
        except optuna.exceptions.UpdateFinishedTrialError as exc:
            # another worker failed this trial as stale while it ran (and enqueued its retry)
            print(f"escvs-tune: trial {watch.trial_id} was failed as stale by another worker "
                  f"({exc}); its retry runs instead", file=sys.stderr, flush=True)
        watch.trial_id = None

    S = optuna.trial.TrialState
    t0 = time.monotonic()
    while (n_trials is None or done[0] < n_trials) and (timeout_s is None or time.monotonic() - t0 < timeout_s):
        if until_complete is not None:
            trials = guard.call(lambda: study.get_trials(deepcopy=False, states=(S.COMPLETE, S.RUNNING)))
            complete = n_complete(trials)
            if complete >= until_complete:
                break
            if len(trials) >= until_complete:        # every place taken: watch for a stale trial
                # (this worker's own trial cut short by an outage first: it may have no heartbeat)
                guard.call(lambda: (watch.recover(study), fail_stale(study)))
                time.sleep(POLL_S)
                continue
        guard.call(lambda: one_trial())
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


def _worker_entry(settings: TuneSettings, n_trials: int | None, worker_id: int, timeout_s: float | None,
                  until_complete: int | None = None) -> None:
    try:
        worker(settings, n_trials, worker_id, timeout_s, until_complete=until_complete)
    except (EscVsError, ConfigError) as exc:           # one line, no traceback
        print(f"escvs-tune: worker {worker_id}: error: {exc}", file=sys.stderr, flush=True)
        sys.exit(3)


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


def run(settings: TuneSettings, n_trials: int | None, jobs: int, timeout_s: float | None,
        progress: bool = True, until_complete: int | None = None) -> dict[str, Any]:
    """Run ``n_trials`` new trials, or trials until the study holds ``until_complete`` COMPLETE
    ones (see :func:`worker`), with ``jobs`` worker processes (jobs = 1: in this process).

    Shows a progress bar (best feasible value, trial rate) on stderr. ``n_new`` of the result
    counts the trials this run's own workers finished (other machines' trials are not in it).
    """
    from tqdm import tqdm

    from escvs_ros.tuning.storage import storage_error

    _quiet_optuna()
    study = open_study(settings, create=True)
    Problem.build(settings)       # fail here, not in every worker
    if until_complete is not None:
        bar = tqdm(total=until_complete, initial=min(n_complete(study.trials), until_complete), desc="escvs-tune",
                   unit="complete trial", disable=not progress, dynamic_ncols=True)
    else:
        bar = tqdm(total=n_trials, desc="escvs-tune", unit="trial", disable=not progress, dynamic_ncols=True)
    names = {worker_name()}
    # trials of earlier runs are not this run's, even from the same process (an in-process
    # caller running twice has one worker name); a waiting (enqueued) trial is still to be run
    import optuna

    before = {t.number for t in study.get_trials(deepcopy=False)
              if t.state != optuna.trial.TrialState.WAITING}

    def ours(t) -> bool:
        return t.number not in before and t.user_attrs.get("worker") in names

    def show() -> None:
        trials = study.get_trials(deepcopy=False)
        n = (n_complete(trials) if until_complete is not None
             else sum(1 for t in finished_trials(study) if ours(t)))
        if bar.total is not None:
            n = min(n, bar.total)
        if n != bar.n:
            bar.n = n
            bar.set_postfix_str(f"best {best_value_text(study, settings)}")
            bar.refresh()

    t0 = time.perf_counter()
    try:
        if jobs == 1:
            worker(settings, n_trials, 0, timeout_s, callbacks=[lambda study, trial: show()] if progress else [],
                   until_complete=until_complete)
        else:
            ctx = mp.get_context("spawn")
            shares = [None] * jobs if n_trials is None else split_trials(n_trials, jobs)
            procs = [ctx.Process(target=_worker_entry, args=(settings, n, i, timeout_s, until_complete), daemon=False)
                     for i, n in enumerate(shares) if n is None or n > 0]
            for p in procs:
                p.start()
            names = {f"{socket.gethostname()}:{p.pid}" for p in procs}
            try:
                while any(p.is_alive() for p in procs):
                    time.sleep(0.5)
                    try:
                        if progress:
                            show()
                    except Exception as exc:
                        if storage_error(exc) is None:
                            raise          # a lost server: the workers ride it out or stop
            finally:
                for p in procs:
                    p.join()
            bad = [p.exitcode for p in procs if p.exitcode != 0]
            if bad:
                raise EscVsError(f"{len(bad)} worker process(es) failed (exit codes {bad})")
            if progress:
                show()
    finally:
        bar.close()
    wall = time.perf_counter() - t0
    study = open_study(settings)
    mine = [t for t in finished_trials(study) if ours(t)]
    return {"study": study, "wall_s": wall, "n_new": len(mine), "n_total": len(study.trials)}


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
