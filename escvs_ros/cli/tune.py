# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""escvs-tune: robust tuning of the ESC-VS controller with Optuna, on the offline simulator.

    escvs-tune CONFIG.yaml [CONFIG2.yaml ...] --out DIR [--trials N | --until-complete N] [--jobs J]
               [--storage URL] [--heartbeat S] [--grace S] [--storage-patience S] [--study NAME]
               [--space FILE] [--scenarios FILE] [--objective tail|t1pct|settle|multi]
               [--quantile Q] [--max-wheel-speed RAD_S] [--max-command X] [--max-tail X]
               [--duration S] [--timeout S] [--seed N] [--sampler tpe|random|nsga2] [--no-plots]

Each trial runs the whole scenario batch (:mod:`escvs_ros.tuning.scenarios`) and is scored by
:mod:`escvs_ros.tuning.objective`. The study lives in ``sqlite:///DIR/study.db`` unless
``--storage`` names another SQLAlchemy URL (PostgreSQL, MySQL: Optuna's distributed mode);
the same command run again adds ``--trials`` more trials to it.

Several machines (docs/distributed.md): every machine runs the same command with the same
``--storage`` server URL and ``--study`` name (each with its own ``--jobs`` and ``--out``) and
``--until-complete N``: every worker stops once the study holds N COMPLETE trials, counted over
all of them. A trial whose worker dies (SIGKILL, a lost machine) stops sending its heartbeat
(every ``--heartbeat`` s); after ``--grace`` s another worker marks it FAIL and enqueues it again
(same parameters). A worker that loses the server retries with backoff for ``--storage-patience``
s, then stops with one line (exit 3). Outputs in DIR: ``best.yaml``,
``scenarios/sNN.yaml``, ``best_metrics.json``, ``trials.csv``, ``report.md`` and PNGs.

Exit codes (also in ``--help``; the outputs are written in cases 0, 4 and 5):

* 0: the best trial meets every constraint (with no ``--max-*`` constraint every completed
  trial is feasible) *and* converges in every scenario when rerun from best.yaml: each run
  completes, does not diverge and has ``J_tail_mean/J0 < 0.1``
  (:data:`escvs_ros.tuning.objective.CONVERGED_TAIL`);
* 4: no trial met the constraints (or none completed): ``closest_infeasible.yaml`` holds the
  least violating one, no best.yaml is written;
* 5: a feasible best trial was found (best.yaml written) but it does not converge in every
  scenario (see the report's outcome column);
* 2: configuration or usage error (one line on stderr); 3: a worker process failed;
  130: interrupted (the finished trials stay in the study).

The console counts the trials this run finished ("N run now"; a new study's first trial is the
config's own values, enqueued, and is one of the ``--trials``).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from escvs_ros.cli.args import parse_or_exit_code
from escvs_ros.tuning.storage import GRACE_S, HEARTBEAT_S, PATIENCE_S

PROG = "escvs-tune"
EXIT_OK, EXIT_CONFIG, EXIT_RUN, EXIT_INFEASIBLE, EXIT_NOT_CONVERGED, EXIT_INTERRUPTED = 0, 2, 3, 4, 5, 130

EPILOG = """exit status: 0 the best trial meets every constraint and converges in every scenario
(completed, not diverged, J_tail_mean/J0 < 0.1); 4 no trial met the constraints (none feasible);
5 feasible, but the best trial does not converge in every scenario; 2 configuration/usage error;
3 a worker process failed; 130 interrupted."""


def build_parser() -> argparse.ArgumentParser:
    """The command-line parser of escvs-tune."""
    p = argparse.ArgumentParser(prog=PROG,
                                description="Robust ESC-VS gain tuning with Optuna on the offline simulator.",
                                epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("configs", nargs="+", metavar="CONFIG.yaml",
                   help="params file(s) (e.g. config/quad.yaml); later win")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory (holds the SQLite study by default)")
    p.add_argument("--trials", type=int, metavar="N", help="new trials in this run (default 50)")
    p.add_argument("--until-complete", type=int, metavar="N",
                   help="instead of --trials: run trials until the study holds N COMPLETE trials, counted over "
                   "every worker on it (several machines on one --storage)")
    p.add_argument("--jobs", type=int, default=1, metavar="J", help="worker processes on the study (default 1)")
    p.add_argument("--storage", metavar="URL", help="Optuna storage URL (default sqlite:///DIR/study.db)")
    p.add_argument("--study", metavar="NAME", help="study name (default escvs-<config stem>-<objective>)")
    p.add_argument("--heartbeat", type=int, default=HEARTBEAT_S, metavar="S",
                   help=f"heartbeat of a running trial in the storage, every S s (default {HEARTBEAT_S})")
    p.add_argument("--grace", type=int, default=GRACE_S, metavar="S",
                   help=f"a running trial without heartbeat for S s (its worker died) is failed and re-run "
                   f"(default {GRACE_S})")
    p.add_argument("--storage-patience", type=float, default=PATIENCE_S, metavar="S",
                   help=f"a worker that loses the storage server retries for S s, then stops (default {PATIENCE_S:g})")
    p.add_argument("--space", metavar="FILE", help="search space YAML (default: derived from the controller schema)")
    p.add_argument("--paper-law", action="store_true",
                   help="default space without the law variants (kp, leak, demod_phase pinned off)")
    p.add_argument("--scenarios", metavar="FILE", help="scenario batch YAML (default: 8 runs, +-30 %% plant, "
                   "delay 0-20 ms, noise std 0-0.1 %% of J0, Latin hypercube)")
    p.add_argument("--n-scenarios", type=int, metavar="N", help="override the batch's count")
    p.add_argument("--objective", choices=("tail", "t1pct", "settle", "multi"), default="tail",
                   help="tail (default): J_tail_mean/J0 + time_weight*t_10pct/T; t1pct: t_1pct; "
                   "settle: time from which J stays below 1 %% of J0; "
                   "multi: (t_1pct, J_tail_mean/J0) Pareto")
    p.add_argument("--quantile", type=float, default=1.0, metavar="Q", help="quantile over the batch (1: worst case)")
    p.add_argument("--time-weight", type=float, default=0.02, metavar="W", help="weight of t_10pct/T in 'tail'")
    p.add_argument("--max-wheel-speed", type=float, metavar="RAD_S", help="constraint: peak wheel speed (satellite)")
    p.add_argument("--max-command", type=float, metavar="X", help="constraint: peak |command| on every axis")
    p.add_argument("--max-tail", type=float, metavar="X", help="constraint: quantile of J_tail_mean/J0")
    p.add_argument("--prune-factor", type=float, default=10.0, metavar="F",
                   help="a run whose J exceeds F*J0 makes the trial hopeless (pruned); default 10")
    p.add_argument("--duration", type=float, metavar="S", help="run length [s] (default: the config's duration_s)")
    p.add_argument("--timeout", type=float, metavar="S", help="stop starting trials after S seconds")
    p.add_argument("--seed", type=int, default=0, metavar="N", help="sampler seed (default 0)")
    p.add_argument("--sampler", choices=("tpe", "random", "nsga2"), default="tpe")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--no-plots", action="store_true",
                   help="do not write the figures (history, importances, Pareto front, best J); "
                        "report.md, trials.csv, best.yaml and best_metrics.json are written as always")
    p.add_argument("--report-only", action="store_true", help="run no trial; rewrite the outputs from the study")
    return p


def _settings(args: argparse.Namespace):
    from dataclasses import replace

    from escvs_ros.errors import ConfigError
    from escvs_ros.offline.sim import Experiment
    from escvs_ros.schemas.files import find_config
    from escvs_ros.tuning.objective import ObjectiveSettings
    from escvs_ros.tuning.scenarios import ScenarioSpec, load_spec
    from escvs_ros.tuning.space import default_space, load_space
    from escvs_ros.tuning.study import TuneSettings

    if args.trials is not None and args.until_complete is not None:
        raise ConfigError("--trials and --until-complete: give one of them", parameter="until_complete")
    if args.trials is not None and args.trials < 0:
        raise ConfigError(f"--trials = {args.trials}: must be >= 0", parameter="trials")
    if args.until_complete is not None and args.until_complete < 1:
        raise ConfigError(f"--until-complete = {args.until_complete}: must be >= 1", parameter="until_complete")
    for name in ("heartbeat", "grace", "storage_patience"):
        if not getattr(args, name) > 0:
            raise ConfigError(f"--{name.replace('_', '-')} = {getattr(args, name)}: must be > 0", parameter=name)
    if args.grace <= args.heartbeat:
        raise ConfigError(f"--grace = {args.grace}: must be longer than --heartbeat = {args.heartbeat}",
                          parameter="grace")
    if args.jobs < 1:
        raise ConfigError(f"--jobs = {args.jobs}: must be >= 1", parameter="jobs")
    if not 0.0 < args.quantile <= 1.0:
        raise ConfigError(f"--quantile = {args.quantile}: must be in (0, 1]", parameter="quantile")
    if args.prune_factor <= 1.0:
        raise ConfigError(f"--prune-factor = {args.prune_factor}: must be > 1", parameter="prune_factor")
    configs = tuple(str(find_config(c)) for c in args.configs)
    base = Experiment.from_files(list(configs))
    if args.max_wheel_speed is not None and base.system != "satellite":
        raise ConfigError(f"--max-wheel-speed: the {base.system} has no reaction wheels", parameter="max_wheel_speed")
    duration = float(args.duration) if args.duration is not None else base.duration_s
    if not duration > 0:
        raise ConfigError(f"--duration = {duration}: must be > 0", parameter="duration")
    space = load_space(args.space, base.controller_values) if args.space else default_space(base.controller_values,
                                                                                  paper_law=args.paper_law)
    if args.space and args.paper_law:
        raise ConfigError("--paper-law applies to the default space; leave it out with --space", parameter="paper_law")
    spec = load_spec(args.scenarios) if args.scenarios else ScenarioSpec()
    if args.n_scenarios is not None:
        if args.n_scenarios < 1:
            raise ConfigError(f"--n-scenarios = {args.n_scenarios}: must be >= 1", parameter="n_scenarios")
        spec = replace(spec, count=args.n_scenarios)
    obj = ObjectiveSettings(objective=args.objective, quantile=args.quantile, time_weight=args.time_weight,
                            max_wheel_speed=args.max_wheel_speed, max_command=args.max_command,
                            max_tail=args.max_tail, prune_factor=args.prune_factor)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    storage = args.storage or f"sqlite:///{(out / 'study.db').resolve()}"
    name = args.study or f"escvs-{Path(configs[0]).stem}-{args.objective}"
    return TuneSettings(configs=configs, space=space.describe(), scenarios=spec, objective=obj, duration_s=duration,
                        study_name=name, storage=storage, sampler=args.sampler, seed=args.seed,
                        heartbeat_s=args.heartbeat, grace_s=args.grace,
                        storage_patience_s=args.storage_patience), out


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``escvs-tune``; returns the exit code."""
    args = parse_or_exit_code(build_parser(), argv, usage_code=EXIT_CONFIG)
    if isinstance(args, int):
        return args
    from escvs_ros.errors import ConfigError, EscVsError
    from escvs_ros.tuning.report import write_outputs
    from escvs_ros.tuning.study import Problem, open_study, run

    command = [PROG, *(argv if argv is not None else sys.argv[1:])]
    try:
        settings, out = _settings(args)
        Problem.build(settings)      # scenario errors (e.g. an unknown plant parameter) fail here
        if args.report_only:
            study, wall, n_new = open_study(settings), 0.0, 0
        else:
            n_trials = None if args.until_complete is not None else (50 if args.trials is None else args.trials)
            res = run(settings, n_trials, args.jobs, args.timeout, progress=not args.no_progress,
                      until_complete=args.until_complete)
            study, wall, n_new = res["study"], res["wall_s"], res["n_new"]
        summary = write_outputs(out, study, settings, command=command, wall_s=wall, n_new=n_new,
                                plots=not args.no_plots)
    except ConfigError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return EXIT_CONFIG
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted; the finished trials are in the study, run the same command to "
              f"continue (or add --report-only --trials 0 to write the outputs)", file=sys.stderr)
        return EXIT_INTERRUPTED
    except EscVsError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return EXIT_RUN
    except OSError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return EXIT_CONFIG
    except Exception as exc:
        from escvs_ros.tuning.storage import describe, redact, storage_error

        err = storage_error(exc)
        if err is None:
            raise
        url = args.storage or f"sqlite:///{Path(args.out).resolve() / 'study.db'}"
        print(f"{PROG}: error: storage {redact(url)}: {describe(err)}", file=sys.stderr)
        return EXIT_RUN
    from escvs_ros.tuning.objective import CONVERGED_TAIL
    from escvs_ros.tuning.report import fmt_value

    print(f"{PROG}: study '{settings.study_name}': {summary['n_trials']} trials "
          f"({', '.join(f'{k.lower()} {v}' for k, v in summary['states'].items())}); {n_new} run now "
          + (f"by this worker (until {args.until_complete} complete)" if args.until_complete is not None else
             f"(of --trials {0 if args.report_only else (50 if args.trials is None else args.trials)})")
          + f" in {wall:.1f} s")
    if not summary["feasible"]:
        print(f"{PROG}: no trial met the constraints (exit {EXIT_INFEASIBLE}); see {out / 'report.md'}"
              + (f" (least violating: trial {summary['best_trial']}, {out / 'closest_infeasible.yaml'})"
                 if summary.get("best_trial") is not None else ""))
        return EXIT_INFEASIBLE
    cons = settings.objective.constraint_names()
    print(f"  best trial {summary['best_trial']}: {', '.join(f'{v:.4g}' for v in summary['values'])}; "
          f"constraints: {', '.join(cons) if cons else 'none (every completed trial is feasible)'}")
    for label, a in summary["per_set"].items():
        tail = (f"diverged ({a['n_diverged']} of the runs)" if a["n_diverged"] else f"{a['tail_worst']:.4g}")
        print(f"  {label}: worst J_tail_mean/J0 = {tail}, worst t_1pct = {fmt_value(a['t1pct_worst'])}"
              + (" s" if a["t1pct_worst"] is not None else "")
              + f", converged in {a['n_converged']} scenario(s)"
              + (f", worst wheel peak = {a['wheel_worst']:.4g} rad/s" if "wheel_worst" in a else ""))
    print(f"  wrote {out / 'best.yaml'}, {out / 'report.md'}, {out / 'trials.csv'}")
    if not summary["converged"]:
        print(f"{PROG}: the best trial does not converge in every scenario (completed, not diverged, "
              f"J_tail_mean/J0 < {CONVERGED_TAIL:g}): exit {EXIT_NOT_CONVERGED}; see {out / 'report.md'}")
        return EXIT_NOT_CONVERGED
    print(f"{PROG}: exit {EXIT_OK}: the best trial meets "
          + ("every constraint" if cons else "no constraint (none given)")
          + f" and converges in every scenario (J_tail_mean/J0 < {CONVERGED_TAIL:g})")
    return EXIT_OK


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
