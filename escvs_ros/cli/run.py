# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""escvs-run: the closed loop over DDS -- plant, injectors and controller as ROS 2 nodes.

    escvs-run CONFIG [--duration S] [--delay S] [--noise-std X] [--noise-dist uniform|gaussian]
              [--seed N] [--realtime] [--record DIR] [--single-process] [--domain-id N]
              [--namespace NS] [--set NODE.PARAM=VALUE ...] [--full-chain] [--timeout S] [--out DIR]
              [--stall NODE@T+D ...]

Reads the same params file as ``escvs-sim`` (validated the same way, with the same overrides),
writes one merged params file and starts the nodes:

* ``<system>_sim`` (``python -m plant_sims.nodes <system>``), ``delay_injector``,
  ``noise_injector`` and ``controller`` as separate processes (``--single-process``: all of them
  in this process, one EventsExecutor, :func:`escvs_ros.ros.spin.run_nodes`);
* the measurement chain ``plant J_true -> delay_injector -> J_delayed -> noise_injector -> J ->
  controller``; an injector that would be the identity (delay 0, noise std 0) is not started
  and the topics around it are remapped instead (:func:`chain_remaps`; ``--full-chain`` starts
  both anyway). Offline the identity injectors are exact no-ops, so either way the run equals
  ``escvs-sim``.

Lockstep (default): the plant is the clock (``mode: lockstep``, ``duration_s``), every other
node runs on ``use_sim_time: true`` and the controller with ``trigger: measurement``; the run
ends when the plant has simulated the duration and exits. J(t) is then identical to
``escvs-sim``'s (same kernels, same step sequence; see :mod:`plant_sims.nodes`). ``--realtime``:
the plant integrates wall-clock time (``mode: realtime``), the controller keeps its config's
trigger (timer at ``rate_hz``), and the run lasts ``--duration`` seconds of wall time.

Start gate: the plant holds step 0 until /clock has one matched subscription per sim-time node
plus one for this tool's probe, which subscribes /clock only once its own subscriptions
(plant and controller ``~/state``) are matched -- so no sample is missed by the metrics.

Stalls (``--stall NODE@T+D``, repeatable): the node's process is stopped (SIGSTOP) T seconds
of wall time after the first plant sample and continued (SIGCONT) D seconds later
(:mod:`escvs_ros.core.faults`); what was done is in ``run.stalls`` of the metrics.

Output: the metrics of the run as JSON on stdout (same keys as ``escvs-sim``'s metrics.json,
plus ``run``: mode, wall time, speed, counts of duplicate / missing samples, nodes);
``--out DIR`` also writes DIR/metrics.json, DIR/timeseries.csv, DIR/params.yaml and the node
logs DIR/logs/<node>.{stdout,stderr} (without --out the logs go to a temporary directory that
is removed unless the run failed).

Recording (``--record DIR``): if :mod:`escvs_ros.nodes.recorder` is importable, it is started
first (``python -m escvs_ros.nodes.recorder``, params section ``recorder``: ``output_dir`` = DIR,
``use_sim_time`` = true in lockstep), counted as one /clock subscription in the start gate, and
stopped last (SIGINT). Otherwise: ``error: recording not available``.

Environment of every node: ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``, ``ROS_DOMAIN_ID`` from
``--domain-id`` or the environment, ``ROS_LOG_DIR`` (kept if set, else the logs dir),
``AMENT_PREFIX_PATH`` (the interpreter's prefix is added), ``FASTRTPS_DEFAULT_PROFILES_FILE``
(config/fastdds_profile.xml), ``PYTHONPATH`` starting with this package's parent directory.

Exit codes: 0 run completed; 1 a node failed (non-zero exit, crash, or exit before the end --
the message names it) or the run timed out; 2 configuration/usage error (one line on stderr);
3 the plant simulation stopped (PlantError, e.g. Euler-angle singularity).

Code: this module is the command line (:func:`build_parser`, :func:`main`); the run plan
(nodes, merged params, remaps, namespace) is :mod:`escvs_ros.cli.run_plan`, the probe
:mod:`escvs_ros.cli.run_probe`, process start/stop, signals and the single-process executor
:mod:`escvs_ros.cli.run_supervise`, the result, outcome and run end record
:mod:`escvs_ros.cli.run_report`. Their names are re-exported here.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

# Re-exported: ``escvs_ros.cli.run`` keeps every name it had before the split (tests, launch checks).
from escvs_ros.cli.args import parse_or_exit_code
from escvs_ros.cli.run_plan import (  # noqa: F401
    ACK_TELEMETRY_MAX_EVERY,
    CONTROLLER,
    DELAY,
    EXECUTABLES,
    EXIT_CONFIG,
    EXIT_FAILED,
    EXIT_OK,
    EXIT_PLANT,
    MODULES,
    NOISE,
    PLANT_ERROR_CODE,
    PLANT_MODULE,
    PLANT_STATE_BATCH,
    PROG,
    RECORD_ACK_TOPIC,
    RECORD_WINDOW,
    RECORDER,
    RECORDER_MODULE,
    NodeSpec,
    RunPlan,
    _parse_sets,
    _run_info,
    chain_remaps,
    make_plan,
    recorded_step_topics,
)
from escvs_ros.cli.run_probe import PROBE_DEPTH, Probe, _ns_topic  # noqa: F401
from escvs_ros.cli.run_report import (  # noqa: F401
    RunOutcome,
    _build_outcome,
    _plant_summary_line,
    _record_run_end,
    _result_from_probe,
    _rows,
    _tail,
    write_run_end,
)
from escvs_ros.cli.run_supervise import (  # noqa: F401
    DRAIN_S,
    STOP_GRACE_S,
    _Child,
    _describe_exit,
    _fastdds_profile,
    _no_signals,
    _package_root,
    _plant_error_line,
    _stop_children,
    ros_environment,
    run_multiprocess,
    run_single_process,
)


# -------------------------------------------------------------------------------------- CLI
def build_parser() -> argparse.ArgumentParser:
    """The argument parser of escvs-run."""
    p = argparse.ArgumentParser(
        prog=PROG, description="Run the ESC-VS closed loop over ROS 2 (plant, injectors and controller "
        "nodes); deterministic lockstep by default. Prints the run's metrics as JSON.")
    p.add_argument("config", metavar="CONFIG", help="params file (e.g. config/quad.yaml, or a name: quad)")
    p.add_argument("--duration", type=float, metavar="S", help="run length [s] (default: plant duration_s)")
    p.add_argument("--delay", type=float, metavar="S", help="measurement delay on J [s]")
    p.add_argument("--noise-std", type=float, metavar="X", help="additive measurement noise std (unit of J)")
    p.add_argument("--noise-dist", choices=("uniform", "gaussian"), help="noise distribution")
    p.add_argument("--seed", type=int, metavar="N", help="noise seed")
    p.add_argument("--realtime", action="store_true", help="plant on wall-clock time instead of lockstep")
    p.add_argument("--record", metavar="DIR", help="also start the recorder node writing into DIR")
    p.add_argument("--single-process", action="store_true", help="all nodes in this process (one executor)")
    p.add_argument("--domain-id", type=int, metavar="N", help="ROS_DOMAIN_ID (default: environment)")
    p.add_argument("--namespace", default="", metavar="NS",
                   help="ROS namespace of every node (and of /clock)")
    p.add_argument("--set", action="append", default=[], metavar="NODE.PARAM=VALUE",
                   help="extra parameter on one node's command line (not validated here; e.g. "
                   "quadcopter_sim.telemetry_every=10); may be repeated")
    p.add_argument("--sched-priority", type=int, default=0, metavar="N",
                   help="every node's sched_priority: SCHED_FIFO at priority N (1-99) for each node's "
                   "process, so a loaded machine does not make ticks and commands late (needs "
                   "CAP_SYS_NICE or ulimit -r >= N; refused: a warning per node); a node's own value "
                   "in the config wins; default 0 (the default policy)")
    p.add_argument("--full-chain", action="store_true",
                   help="start the delay and noise injectors even when they are the identity")
    p.add_argument("--timeout", type=float, metavar="S",
                   help="wall-time limit of a lockstep run [s] (default: 60 + 20 * duration)")
    p.add_argument("--out", metavar="DIR",
                   help="write metrics.json, timeseries.csv, params.yaml and logs/ here")
    p.add_argument("--stall", action="append", default=[], metavar="NODE@T+D",
                   help="stop the process of NODE (a node name or a role: plant, controller, delay, "
                   "noise) with SIGSTOP T seconds after the first sample and continue it (SIGCONT) D "
                   "seconds later; may be repeated (not with --single-process)")
    p.add_argument("--quiet", action="store_true", help="no progress messages on stderr")
    return p


def _load(args):
    from escvs_ros.errors import ConfigError
    from escvs_ros.offline.sim import Experiment
    from escvs_ros.schemas.files import find_config

    path = find_config(args.config)
    exp = Experiment.from_files([path], duration_s=args.duration, delay_s=args.delay,
                                noise_std=args.noise_std, noise_distribution=args.noise_dist, seed=args.seed)
    exp.dt_ns  # noqa: B018 - validates dt
    if exp.n_steps < 1:
        raise ConfigError(f"duration_s = {exp.duration_s:g} s is shorter than one step dt = {exp.dt_s:g} s",
                          parameter="duration_s")
    from escvs_ros.schemas.process import SCHED_PRIORITY

    SCHED_PRIORITY.coerce(args.sched_priority, node="--sched-priority")   # the nodes' own range check
    if args.domain_id is not None and not (0 <= args.domain_id <= 232):
        raise ConfigError(f"--domain-id {args.domain_id}: must be in [0, 232]")
    return exp, path


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``escvs-run``; returns the exit code."""
    args = parse_or_exit_code(build_parser(), argv, usage_code=EXIT_CONFIG)
    if isinstance(args, int):
        return args

    from escvs_ros.analysis.results import flag_divergence, write_metrics_json, write_timeseries_csv
    from escvs_ros.errors import ConfigError

    def progress(msg: str) -> None:
        if not args.quiet:
            print(f"{PROG}: {msg}", file=sys.stderr, flush=True)

    try:
        exp, path = _load(args)
        from escvs_ros.core.faults import check_stalls, parse_stall

        stalls = [parse_stall(t) for t in args.stall]
        check_stalls(stalls)
        if stalls and args.single_process:
            raise ConfigError("--stall stops a node's process: not with --single-process")
        record_dir = None
        if args.record is not None:
            import importlib.util

            try:
                found = importlib.util.find_spec(RECORDER_MODULE) is not None
            except (ImportError, ValueError):
                found = False
            if not found:
                raise ConfigError(f"recording not available ({RECORDER_MODULE} is not installed)")
            record_dir = Path(args.record).resolve()
            record_dir.mkdir(parents=True, exist_ok=True)
        plan = make_plan(exp, lockstep=not args.realtime, record_dir=str(record_dir) if record_dir else None,
                         namespace=args.namespace, full_chain=args.full_chain, sets=args.set,
                         probe_state_topic=not args.single_process, sched_priority=args.sched_priority)
        out = Path(args.out) if args.out else None
        from escvs_ros.cli.run_supervise import stall_targets

        stall_targets(plan, stalls)
        if out is not None:
            out.mkdir(parents=True, exist_ok=True)
            workdir = out
        else:
            workdir = Path(tempfile.mkdtemp(prefix="escvs_run_"))
        logs = workdir / "logs"
        logs.mkdir(parents=True, exist_ok=True)
    except ConfigError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return EXIT_CONFIG
    except OSError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return EXIT_CONFIG

    params_file = workdir / "params.yaml"
    params_file.write_text(plan.params_yaml)
    env = ros_environment(args.domain_id, logs)
    timeout_s = args.timeout if args.timeout else 60.0 + 20.0 * exp.duration_s
    progress(f"{exp.system}: {'lockstep' if plan.lockstep else 'realtime'}, {exp.duration_s:g} s, nodes "
             f"{' -> '.join(s.name for s in plan.nodes)}, ROS_DOMAIN_ID={env.get('ROS_DOMAIN_ID', '0')}")
    t0 = time.monotonic()
    try:
        if args.single_process:
            outcome = run_single_process(plan, params_file=params_file, env=env, timeout_s=timeout_s,
                                         progress=progress)
        else:
            outcome = run_multiprocess(plan, params_file=params_file, logs=logs, env=env,
                                       timeout_s=timeout_s, progress=progress, stalls=stalls)
    except ConfigError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return EXIT_CONFIG
    total_s = time.monotonic() - t0

    res = outcome.result
    metrics = res.metrics()
    flag_divergence(metrics, J=res.J)
    metrics["config_files"] = [str(path)]
    metrics["record_every"] = 1
    metrics["samples"] = int(res.t.size)
    run = dict(outcome.stats)
    run.update(mode="lockstep" if plan.lockstep else "realtime", total_time_s=total_s,
               domain_id=int(env.get("ROS_DOMAIN_ID", "0") or 0), namespace=plan.namespace,
               chain=[s.name for s in plan.nodes], record_dir=str(args.record) if args.record else None,
               failures=[{"node": n, "reason": r} for n, r in outcome.failures])
    metrics["run"] = run
    if outcome.failures:
        metrics["completed"] = False
        metrics["error"] = metrics.get("error") or "; ".join(f"{n}: {r}" for n, r in outcome.failures)
    from escvs_ros.analysis.results import to_jsonable

    if args.out:
        write_metrics_json(Path(args.out) / "metrics.json", metrics)
        if plan.lockstep and len(res.t):
            write_timeseries_csv(Path(args.out) / "timeseries.csv", res.columns())
    print(json.dumps(to_jsonable(metrics), indent=2, sort_keys=True))

    code = EXIT_OK
    for name, reason in outcome.failures:
        print(f"{PROG}: error: node {name} failed: {reason}", file=sys.stderr)
        node_info = run.get("nodes", {}).get(name)
        if node_info:
            tail = _tail(Path(node_info["stderr"]))
            if tail:
                print(f"{PROG}: last lines of {name}'s stderr ({node_info['stderr']}):\n{tail}",
                      file=sys.stderr)
        code = EXIT_FAILED
    if outcome.plant_error is not None:
        print(f"{PROG}: error: node {plan.plant.name} failed: plant error: {outcome.plant_error}",
              file=sys.stderr)
        code = code or EXIT_PLANT
    if record_dir is not None:
        _record_run_end(plan, outcome, run, record_dir, sets=args.set or [])
    missing = run.get("missing_samples") or {}
    if code == EXIT_OK and plan.lockstep and any(missing.values()):
        print(f"{PROG}: warning: samples missing from the probe: {missing}", file=sys.stderr)
    if code == EXIT_OK and args.out is None:
        shutil.rmtree(workdir, ignore_errors=True)
    elif code != EXIT_OK and args.out is None:
        print(f"{PROG}: logs kept in {logs}", file=sys.stderr)
    rf = run.get("realtime_factor")
    progress(f"done in {total_s:.2f} s" + (f", {rf:.2f}x real time" if rf else ""))
    return code


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
