# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""escvs-sim: offline (ROS-free) closed-loop simulation of one experiment.

    escvs-sim CONFIG.yaml [CONFIG2.yaml ...] [--duration S] [--dt S] [--delay S]
              [--noise-std X] [--noise-dist uniform|gaussian] [--seed N] [--record-every N]
              [--no-plots] [--averaged] --out DIR

Reads the same ROS 2 params file(s) as the nodes (later files win), applies the command-line
overrides, runs :func:`escvs_ros.offline.sim.simulate` and writes into DIR:

* ``metrics.json``: :meth:`SimResult.metrics` (with ``diverged``:
  :func:`escvs_ros.core.metrics.flag_divergence`) + ``config_files``, ``record_every``, ``samples``;
* ``timeseries.csv``: :meth:`SimResult.columns` (one row per recorded step);
* ``<system>_panels.png``, ``<system>_J.png``: the paper's panels (unless ``--no-plots``);
* ``averaged.csv`` with ``--averaged``: :func:`escvs_ros.offline.averaging.simulate_averaged`,
  overlaid on the plots; if it fails, that is an error (exit 4), not a silent skip.

Exit codes (also in ``--help``):

* 0: the run completed and every requested output was written (also when J diverged: see
  ``diverged`` in metrics.json and the summary);
* 2: configuration/usage error (one line on stderr), nothing run;
* 3: the plant simulation stopped (non-finite state, Euler-angle singularity): ``completed:
  false``, ``error``, ``failed_at_s`` and ``diverged: true`` in metrics.json, the metrics
  being those of the part before the failure (``metrics_span_s``);
* 4: the run completed but a requested output was not produced (``--averaged`` or the plots
  failed): one ``escvs-sim: error:`` line with the cause on stderr per missing output; the
  metrics and time series are written.

A plant stop with a missing output exits 3 (both are reported).
"""

from __future__ import annotations

import argparse
import importlib
import math
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from escvs_ros.cli.args import parse_or_exit_code

PROG = "escvs-sim"

EXIT_OK = 0
EXIT_CONFIG = 2
EXIT_PLANT = 3
EXIT_OUTPUT = 4

EPILOG = """exit status: 0 done (every requested output written; J may still have diverged: see the
summary), 2 configuration/usage error, 3 the plant stopped the run (metrics over the part
before the failure, diverged), 4 run done but a requested output (--averaged, plots) was not
produced (the cause on stderr)."""

#: Samples at which the averaged system is evaluated (it is smooth; no need for every step).
AVERAGED_SAMPLES = 4001


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of escvs-sim."""
    p = argparse.ArgumentParser(
        prog=PROG, description="Offline ESC-VS closed-loop simulation (no ROS): metrics.json, "
        "timeseries.csv and the paper's plots.", epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("configs", nargs="+", metavar="CONFIG.yaml",
                   help="ROS 2 params file(s) (e.g. config/quad.yaml, or a name: quad); later files win")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory (created)")
    p.add_argument("--duration", type=float, metavar="S", help="run length [s] (default: plant duration_s or 200)")
    p.add_argument("--dt", type=float, metavar="S",
                   help="plant step [s]; the controller's rate_hz is set to 1/dt (one step per plant step)")
    p.add_argument("--delay", type=float, metavar="S", help="measurement delay on J [s]")
    p.add_argument("--noise-std", type=float, metavar="X", help="additive measurement noise std (unit of J)")
    p.add_argument("--noise-dist", choices=("uniform", "gaussian"), help="noise distribution")
    p.add_argument("--seed", type=int, metavar="N", help="noise seed")
    p.add_argument("--record-every", type=int, default=1, metavar="N",
                   help="record every N-th step (default 1: every step)")
    p.add_argument("--no-plots", action="store_true", help="do not write PNG plots")
    p.add_argument("--averaged", action="store_true",
                   help="also compute the averaged (VOC) system and overlay it on the plots")
    return p


def _fmt(v: Any, unit: str = "", spec: str = ".6g") -> str:
    if v is None:
        return "never" if unit == " s" else "n/a"
    if isinstance(v, float) and not math.isfinite(v):
        return str(v)
    return f"{v:{spec}}{unit}"


def _load_experiment(args: argparse.Namespace):
    from escvs_ros.errors import ConfigError
    from escvs_ros.offline.sim import Experiment
    from escvs_ros.schemas.files import find_config

    if args.record_every < 1:
        raise ConfigError(f"--record-every = {args.record_every}: must be >= 1", parameter="record_every")
    paths = [find_config(c) for c in args.configs]
    exp = Experiment.from_files(paths)
    # offline the controller steps once per plant step, so --dt also sets its rate_hz = 1/dt
    ctrl = {"rate_hz": 1.0 / args.dt} if args.dt is not None and args.dt > 0 else None
    exp = exp.with_overrides(duration_s=args.duration, dt_s=args.dt, delay_s=args.delay,
                             noise_std=args.noise_std, noise_distribution=args.noise_dist, seed=args.seed,
                             controller=ctrl)
    exp.dt_ns  # noqa: B018 - validates that dt is a whole number of nanoseconds
    if exp.n_steps < 1:
        raise ConfigError(f"duration_s = {exp.duration_s:g} s is shorter than one step dt = {exp.dt_s:g} s",
                          parameter="duration_s")
    return exp, paths


def _averaged(exp, t: np.ndarray) -> tuple[dict[str, np.ndarray] | None, str]:
    """(averaged columns, note) or (None, the error: why it was not produced)."""
    try:
        mod = importlib.import_module("escvs_ros.offline.averaging")
    except ImportError as exc:
        return None, f"--averaged: escvs_ros.offline.averaging cannot be imported ({exc})"
    fn = getattr(mod, "simulate_averaged", None)
    if not callable(fn):
        return None, "--averaged: escvs_ros.offline.averaging has no simulate_averaged(experiment, t_eval)"
    if t.size == 0:
        return None, "--averaged: the run recorded no samples"
    t_eval = np.linspace(float(t[0]), float(t[-1]), min(t.size, AVERAGED_SAMPLES))
    try:
        cols = fn(exp, t_eval)
        cols = {str(k): np.asarray(v, dtype=np.float64) for k, v in dict(cols).items()}
    except Exception as exc:  # noqa: BLE001 - reported as an error with its cause (exit 4)
        return None, f"--averaged: simulate_averaged failed: {type(exc).__name__}: {exc}"
    cols.setdefault("t", t_eval)
    return cols, f"averaged (VOC) prediction: {len(cols) - 1} columns at {cols['t'].size} samples"


def _summary(m: dict[str, Any], exp, paths: Sequence[Path], sim_s: float, written: Sequence[Path]) -> str:
    from escvs_ros.core.metrics import ratio, span_text

    j0 = m.get("J0")
    failed = m.get("failed_at_s") is not None
    lines = [
        f"{PROG}: {m['system']} ({', '.join(str(p) for p in paths)}): {exp.duration_s:g} s at dt = "
        f"{exp.dt_s:g} s, {m.get('samples', 0)} samples, simulated in {sim_s:.2f} s",
        f"  J0 = {_fmt(j0)}   t_10pct = {_fmt(m.get('t_10pct_s'), ' s')}   t_1pct = {_fmt(m.get('t_1pct_s'), ' s')}",
        f"  J_tail_mean/J0 = {_fmt(ratio(m.get('J_tail_mean'), j0), '', '.3e')} {span_text(m)}"
        f"   J_final = {_fmt(m.get('J_final'), '', '.4e')} (J_final/J0 = {_fmt(ratio(m.get('J_final'), j0), '', '.3e')}"
        + (", last sample before the failure" if failed else "") + ")"
        f"   uhat_peak = {_fmt(m.get('uhat_peak'), '', '.4g')}",
        f"  completed: {'yes' if m['completed'] else 'NO'}"
        + (f" (FAILED at {m['failed_at_s']:.6g} s)" if failed else "")
        + (f"   error: {m['error']}" if m.get("error") else "")
        + f"   diverged: {'YES' if m.get('diverged') else 'no'}",
    ]
    c = m.get("counters") or {}
    if any(c.values()):
        lines.append("  counters: " + ", ".join(f"{k} = {v}" for k, v in c.items()))
    lines.append("  wrote: " + ", ".join(str(p) for p in written))
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``escvs-sim``; returns the exit code."""
    args = parse_or_exit_code(build_parser(), argv, usage_code=EXIT_CONFIG)
    if isinstance(args, int):
        return args

    from escvs_ros.analysis.results import write_metrics_json, write_timeseries_csv
    from escvs_ros.errors import ConfigError
    from escvs_ros.offline.sim import simulate

    try:
        exp, paths = _load_experiment(args)
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        t0 = time.perf_counter()
        result = simulate(exp, record_every=args.record_every)
        sim_s = time.perf_counter() - t0
    except ConfigError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return EXIT_CONFIG
    except OSError as exc:
        print(f"{PROG}: error: cannot create output directory '{args.out}': {exc.strerror}", file=sys.stderr)
        return EXIT_CONFIG

    metrics = result.metrics()          # diverged included (flag_divergence)
    metrics["config_files"] = [str(p) for p in paths]
    metrics["record_every"] = int(args.record_every)
    metrics["samples"] = int(result.t.size)
    written = [write_metrics_json(out / "metrics.json", metrics)]
    cols = result.columns()
    written.append(write_timeseries_csv(out / "timeseries.csv", cols))

    notes: list[str] = []
    errors: list[str] = []             # requested outputs not produced (exit 4)
    averaged = None
    if args.averaged:
        averaged, note = _averaged(exp, result.t)
        if averaged is None:
            errors.append(note)
        else:
            notes.append(note)
            written.append(write_timeseries_csv(out / "averaged.csv", averaged))
    if not args.no_plots:
        try:
            from escvs_ros.analysis.plotting import plot_run

            written.extend(plot_run(result, exp.system, out, averaged=averaged))
        except Exception as exc:  # noqa: BLE001 - reported as an error with its cause (exit 4)
            errors.append(f"plots not written: {type(exc).__name__}: {exc}")

    print(_summary(metrics, exp, paths, sim_s, written))
    for n in notes:
        print(f"  {n}")
    for e in errors:
        print(f"{PROG}: error: {e}", file=sys.stderr)
    if not result.completed:
        print(f"{PROG}: plant error: {result.error}", file=sys.stderr)
        return EXIT_PLANT
    return EXIT_OUTPUT if errors else EXIT_OK


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
