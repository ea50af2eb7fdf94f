# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""escvs-verify: Monte-Carlo verification of a config over a region of initial states,
plant perturbations, delay and noise (offline, the simulator of escvs-sim).

    escvs-verify CONFIG.yaml [CONFIG2.yaml ...] --region FILE --out DIR [--count N]
                 [--jobs J | --scheduler ADDRESS] [--seed S] [--duration S] [--ros] [--no-plots] [--no-progress]

With ``--ros`` each scenario is a real-time run over DDS instead (:mod:`escvs_ros.cli.verify_ros`:
escvs-run's nodes, one run at a time), so offline and real-time pass rates can be compared on
the same scenarios (same --seed and --count; another --out directory). With ``--scheduler
ADDRESS`` (e.g. ``tcp://10.0.0.5:8786``) the runs go to the workers of that dask.distributed
scheduler (docs/distributed.md) instead of local processes: the same results, bit for bit; a
scenario whose worker dies is re-run on another one and counted once.

The region file is a scenario file (:mod:`escvs_ros.tuning.scenarios`, with ``region``) plus
pass criteria and a target pass rate (:mod:`escvs_ros.verify.region`); shipped ones are in
``config/regions/``. Each run is ``escvs-sim CONFIG scenario.yaml`` of its scenario
(:mod:`escvs_ros.verify.runs`). Outputs in DIR: ``results.jsonl`` (one line per run, appended
as runs finish: an interrupted verification continues when the same command is run again;
other arguments are refused), ``results.json``, ``report.md``, ``worst/sNNNN.yaml`` (rerun
with ``escvs-sim CONFIG DIR/worst/sNNNN.yaml``), ``basin.png`` and ``worst_J.png``.

Exit codes: 0 every run done and the pass rate >= the region's target_pass_rate, 1 done but
the target is not met, 2 configuration or usage error (one line on stderr), 3 a run or a
worker process failed unexpectedly, 130 interrupted (finished runs are kept).
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from escvs_ros.cli.args import parse_or_exit_code

if TYPE_CHECKING:
    from escvs_ros.verify.runs import Plan

PROG = "escvs-verify"
EXIT_OK, EXIT_TARGET_MISSED, EXIT_CONFIG, EXIT_RUN, EXIT_INTERRUPTED = 0, 1, 2, 3, 130


def build_parser() -> argparse.ArgumentParser:
    """The command-line parser of escvs-verify."""
    p = argparse.ArgumentParser(prog=PROG, description="Monte-Carlo verification of an ESC-VS config over a "
                                "region of initial states, plant perturbations, delay and noise.")
    p.add_argument("configs", nargs="+", metavar="CONFIG.yaml", help="params file(s) or config names; later win")
    p.add_argument("--region", required=True, metavar="FILE",
                   help="region file (e.g. config/regions/quad.yaml, or regions/quad)")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory (resumable)")
    p.add_argument("--count", type=int, metavar="N", help="runs (default: the region file's count)")
    p.add_argument("--jobs", type=int, default=1, metavar="J", help="worker processes (default 1)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="run the scenarios on the workers of this dask.distributed scheduler "
                   "(e.g. tcp://10.0.0.5:8786) instead of local processes")
    p.add_argument("--seed", type=int, metavar="S", help="sampling seed (default: the region file's seed)")
    p.add_argument("--duration", type=float, metavar="S",
                   help="run length [s] (default: the region file's duration_s, else the config's)")
    p.add_argument("--ros", action="store_true",
                   help="run each scenario in real time over DDS (escvs-run's nodes; one at a time; slower: "
                   "use a smaller --count)")
    p.add_argument("--no-plots", action="store_true", help="do not write the figures")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    return p


def _plan(args: argparse.Namespace) -> Plan:
    from escvs_ros.errors import ConfigError
    from escvs_ros.schemas.files import find_config
    from escvs_ros.verify.region import load_region
    from escvs_ros.verify.runs import Plan

    if args.jobs < 1:
        raise ConfigError(f"--jobs = {args.jobs}: must be >= 1", parameter="jobs")
    if args.scheduler is not None and args.jobs != 1:
        raise ConfigError(f"--jobs = {args.jobs} with --scheduler: the scheduler's workers run the scenarios",
                          parameter="jobs")
    if args.scheduler is not None and args.ros:
        raise ConfigError("--scheduler with --ros: real-time runs go one at a time on this machine",
                          parameter="scheduler")
    if args.ros and args.jobs != 1:
        raise ConfigError(f"--jobs = {args.jobs} with --ros: real-time runs go one at a time (they must not "
                          "compete for the cores)", parameter="jobs")
    configs = [str(find_config(c)) for c in args.configs]
    region = load_region(find_config(args.region)).with_overrides(count=args.count, seed=args.seed,
                                                                  duration_s=args.duration)
    return Plan.build(configs, region, mode="ros" if args.ros else "offline")


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``escvs-verify``; returns the exit code."""
    args = parse_or_exit_code(build_parser(), argv, usage_code=EXIT_CONFIG)
    if isinstance(args, int):
        return args

    from escvs_ros.errors import ConfigError, EscVsError
    from escvs_ros.verify.report import headline, write_outputs
    from escvs_ros.verify.runs import Store, run_all

    out = Path(args.out)
    try:
        plan = _plan(args)
        store = Store(out, plan.signature())
        done = store.open()
    except ConfigError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return EXIT_CONFIG
    todo = [sc.index for sc in plan.scenarios if sc.index not in done]
    n = len(plan.scenarios)
    print(f"{PROG}: {plan.base.system}, {n} {'real-time runs over DDS' if args.ros else 'runs'} of "
          f"{plan.duration_s:g} s over {args.region} "
          f"({len(done)} done before, {len(todo)} to run, "
          + (f"on the dask scheduler {args.scheduler})" if args.scheduler else f"{args.jobs} job(s))"), flush=True)

    from tqdm import tqdm

    bar = tqdm(total=n, initial=len(done), desc=PROG, unit="run", disable=args.no_progress, dynamic_ncols=True,
               file=sys.stderr)
    passed = [sum(1 for r in done.values() if r["passed"])]

    def on_result(rec: dict) -> None:
        store.append(rec)
        done[int(rec["index"])] = rec
        passed[0] += bool(rec["passed"])
        bar.update(1)
        bar.set_postfix_str(f"pass {passed[0]}/{len(done)}")

    runner = None
    if args.ros:
        from escvs_ros.cli.verify_ros import ros_runner

        runner = ros_runner(out)
    t0 = time.perf_counter()
    try:
        run_all(plan, todo, args.jobs, on_result, runner=runner, scheduler=args.scheduler)
    except KeyboardInterrupt:
        bar.close()
        print(f"{PROG}: interrupted: {len(done)} of {n} runs kept in {store.path}; run the same command to "
              "continue", file=sys.stderr)
        return EXIT_INTERRUPTED
    except ConfigError as exc:
        bar.close()
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return EXIT_CONFIG
    except (EscVsError, OSError, RuntimeError) as exc:   # incl. a broken worker pool
        bar.close()
        print(f"{PROG}: error: a run failed: {type(exc).__name__}: {exc}", file=sys.stderr)
        return EXIT_RUN
    bar.close()
    wall = time.perf_counter() - t0
    command = " ".join([PROG, *map(shlex.quote, sys.argv[1:] if argv is None else argv)])
    summary, files = write_outputs(plan, done, out, command, plots=not args.no_plots)
    print(f"{PROG}: {headline(summary)}")
    kinds = ", ".join(f"{k} {v}" for k, v in summary["kinds"].items() if v)
    print(f"  verdicts: {kinds}; {len(todo)} runs in {wall:.1f} s wall")
    print(f"  wrote: {', '.join(str(f) for f in files)}")
    return EXIT_OK if summary["target_met"] else EXIT_TARGET_MISSED


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
