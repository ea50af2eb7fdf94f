# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""escvs-sweep: a grid of recorded lockstep runs (delay x noise x seed), compared from the bags.

    escvs-sweep CONFIG --delay 0,0.01,0.02,0.05 [--noise-std 0,1e-4] [--seeds N] [--duration S]
                [--jobs N] [--domain-base N] [--namespace NS] [--set NODE.PARAM=VALUE ...]
                [--timeout S] [--no-case-plots] --out DIR

Each case is one ``escvs-run CONFIG --record ...`` subprocess (lockstep, deterministic), with its
own ``ROS_DOMAIN_ID`` (``--domain-base`` + worker slot; at most ``--jobs`` cases run at the same
time), then its bag is analysed with :func:`escvs_ros.analysis.bag_metrics.analyze_bag`. Layout::

    DIR/cases/<case>/bags/<bag>/        the recorded bag (MCAP)
    DIR/cases/<case>/run/               escvs-run's metrics.json, params.yaml, logs/
    DIR/cases/<case>/analysis/          metrics.json from the bag (+ the run's plots)
    DIR/cases/<case>/done.json          written last: the case is complete
    DIR/J_comparison.png                J(t) of every case (log axis), legend: what differs
    DIR/summary.md, DIR/summary.json    one row per case (J metrics, measured delay/noise, rate)

Resumable: a case with ``done.json``, a readable bag and its analysis is skipped; an incomplete
case directory is removed and run again. Seeds: ``--seeds N`` runs seeds 0..N-1 of every noisy
case (a noise-free case runs once: the seed does not matter without noise).

A case whose run the plant stopped (escvs-run exit 3: non-finite state, singularity) or whose J
diverged is a finished case (its bag is analysed) reported as diverged: ``DIVERGED`` on the
console, ``diverged: yes``, ``failed_at_s`` and the span its metrics cover in summary.md
(``0-0.52 s (failed at 0.52 s)``: the metrics of the part before the failure).

Progress on stderr (a bar on a terminal, one line per finished case otherwise). Exit codes
(also in ``--help``; the first that applies): 2 usage error; 1 some case failed to run (no bag:
see summary.md / the case's escvs-run.stderr); 3 every case ran, but some run diverged or was
stopped by its plant; 4 every case ran, but a requested per-case output (plots, averaged
overlay) was not produced (the cause on stderr and in the case's metrics.json
``output_errors``); 0 every case ran to its end without diverging, every output written.
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import queue
import shutil
import subprocess
import sys
import threading
import time
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from escvs_ros.cli.args import parse_or_exit_code

PROG = "escvs-sweep"
EXIT_OK = 0
EXIT_FAILED = 1
EXIT_USAGE = 2
EXIT_DIVERGED = 3
EXIT_OUTPUT = 4

EPILOG = """exit status: 0 every case ran to its end without diverging, 1 some case failed to run,
2 usage error, 3 some run diverged or was stopped by its plant, 4 a per-case output (plots,
averaged overlay) was not produced."""

DEFAULT_DOMAIN_BASE = 70

_PLOT_LOCK = threading.Lock()


def _floats(text: str) -> list[float]:
    try:
        vals = [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected comma-separated numbers") from None
    if not vals:
        raise argparse.ArgumentTypeError(f"{text!r}: no values")
    return vals


def build_parser() -> argparse.ArgumentParser:
    """The command-line parser of escvs-sweep."""
    p = argparse.ArgumentParser(prog=PROG, description="Sweep delay / noise / seed over recorded lockstep "
                                "runs (escvs-run --record) and compare them from the bags.",
                                epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("config", metavar="CONFIG", help="params file (e.g. config/quad.yaml, or a name: quad)")
    p.add_argument("--delay", type=_floats, default=[0.0], metavar="D1,D2,...", help="measurement delays [s]")
    p.add_argument("--noise-std", type=_floats, default=[0.0], metavar="X1,X2,...",
                   help="measurement noise std values (unit of J)")
    p.add_argument("--noise-dist", choices=("uniform", "gaussian"), help="noise distribution")
    p.add_argument("--seeds", type=int, default=1, metavar="N", help="noise seeds 0..N-1 per noisy case")
    p.add_argument("--duration", type=float, metavar="S", help="run length [s] (default: config)")
    p.add_argument("--jobs", type=int, default=1, metavar="N", help="cases run in parallel")
    p.add_argument("--domain-base", type=int, metavar="N",
                   help=f"ROS_DOMAIN_ID of worker 0 (worker i: N + i; default {DEFAULT_DOMAIN_BASE})")
    p.add_argument("--set", action="append", default=[], metavar="NODE.PARAM=VALUE",
                   help="passed to escvs-run --set (every case)")
    p.add_argument("--namespace", default="", metavar="NS", help="passed to escvs-run --namespace (every case)")
    p.add_argument("--timeout", type=float, metavar="S", help="escvs-run --timeout of each case")
    p.add_argument("--no-case-plots", action="store_true", help="no per-case plots (only the comparison)")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    return p


@dataclass(frozen=True)
class Case:
    delay_s: float
    noise_std: float
    seed: int

    @property
    def name(self) -> str:
        return f"delay{self.delay_s:g}_noise{self.noise_std:g}_seed{self.seed}".replace("+", "")

    def describe(self) -> dict[str, Any]:
        return {"delay_s": self.delay_s, "noise_std": self.noise_std, "seed": self.seed}


def make_cases(delays: Sequence[float], noises: Sequence[float], seeds: int) -> list[Case]:
    """The cases of the sweep: every (delay, noise) pair, with seeds 0..seeds-1 when noisy, no duplicates."""
    cases = []
    for d, n in itertools.product(delays, noises):
        for s in (range(seeds) if n > 0 else [0]):
            c = Case(float(d), float(n), int(s))
            if c not in cases:
                cases.append(c)
    return cases


def case_bag(case_dir: Path) -> Path | None:
    """The latest bag recorded in ``case_dir/bags``, or None if there is none."""
    bags = sorted(p.parent for p in (case_dir / "bags").glob("*/metadata.yaml"))
    return bags[-1] if bags else None


def case_complete(case_dir: Path) -> bool:
    """done.json, a readable bag and its analysis."""
    done = case_dir / "done.json"
    if not done.exists() or not (case_dir / "analysis" / "metrics.json").exists():
        return False
    bag = case_bag(case_dir)
    if bag is None:
        return False
    try:
        from escvs_ros.analysis.bags import BagReader

        BagReader(bag)
        json.loads(done.read_text())
    except Exception:  # noqa: BLE001
        return False
    return True


class Progress:
    """Progress bar (TTY) or one line per event on stderr."""

    def __init__(self, total: int, skipped: int) -> None:
        self.total = total
        self.done = skipped
        self.failed = 0
        self.running = 0
        self.t0 = time.monotonic()
        self.tty = sys.stderr.isatty()
        self.lock = threading.Lock()
        self._durations: list[float] = []

    def _line(self) -> str:
        width = 30
        frac = self.done / self.total if self.total else 1.0
        bar = "#" * int(round(width * frac)) + "." * (width - int(round(width * frac)))
        el = time.monotonic() - self.t0
        eta = ""
        if self._durations and self.done < self.total:
            per = sum(self._durations) / len(self._durations)
            jobs = max(1, self.running)
            eta = f", ETA {per * (self.total - self.done) / jobs:.0f} s"
        return (f"{PROG}: [{bar}] {self.done}/{self.total} cases ({self.running} running, "
                f"{self.failed} failed), {el:.0f} s{eta}")

    def event(self, msg: str | None = None, *, started: bool = False, finished: float | None = None,
              failed: bool = False) -> None:
        with self.lock:
            if started:
                self.running += 1
            if finished is not None:
                self.running -= 1
                self.done += 1
                self._durations.append(finished)
                if failed:
                    self.failed += 1
            if self.tty:
                if msg:
                    sys.stderr.write("\r\033[K" + f"{PROG}: {msg}\n")
                sys.stderr.write("\r\033[K" + self._line())
            elif msg:
                sys.stderr.write(f"{PROG}: {msg} -- {self._line()[len(PROG) + 2:]}\n")
            sys.stderr.flush()

    def close(self) -> None:
        if self.tty:
            sys.stderr.write("\n")
            sys.stderr.flush()


def run_case(case: Case, case_dir: Path, args, config: Path, domain: int) -> dict[str, Any]:
    """One recorded escvs-run subprocess + the analysis of its bag; returns the case record."""
    from escvs_ros.analysis.bag_metrics import analyze_bag
    from escvs_ros.analysis.results import write_metrics_json
    from escvs_ros.cli.analyze import case_plots

    if case_dir.exists():
        shutil.rmtree(case_dir)                   # incomplete leftovers of an earlier sweep
    (case_dir / "bags").mkdir(parents=True)
    cmd = [sys.executable, "-m", "escvs_ros.cli.run", str(config), "--delay", repr(case.delay_s),
           "--noise-std", repr(case.noise_std), "--seed", str(case.seed), "--record", str(case_dir / "bags"),
           "--out", str(case_dir / "run"), "--domain-id", str(domain), "--quiet"]
    if args.duration is not None:
        cmd += ["--duration", repr(args.duration)]
    if args.noise_dist:
        cmd += ["--noise-dist", args.noise_dist]
    if args.timeout:
        cmd += ["--timeout", repr(args.timeout)]
    for s in args.set:
        cmd += ["--set", s]
    if args.namespace:
        cmd += ["--namespace", args.namespace]
    env = dict(os.environ)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["ROS_DOMAIN_ID"] = str(domain)
    env.setdefault("ROS_LOG_DIR", str(case_dir / "roslog"))
    t0 = time.monotonic()
    started = time.time()
    with open(case_dir / "escvs-run.stdout", "wb") as fo, open(case_dir / "escvs-run.stderr", "wb") as fe:
        rc = subprocess.call(cmd, env=env, stdout=fo, stderr=fe, stdin=subprocess.DEVNULL)
    wall = time.monotonic() - t0
    rec: dict[str, Any] = {"case": case.name, **case.describe(), "domain_id": domain, "exit_code": rc,
                           "started_unix_s": started, "wall_s": wall}
    bag = case_bag(case_dir)
    if rc not in (0, 3) or bag is None:
        err = (case_dir / "escvs-run.stderr").read_text(errors="replace").strip().splitlines()
        rec["status"] = "failed"
        rec["error"] = (f"escvs-run exit code {rc}" + ("" if bag else ", no bag") + ": "
                        + (err[-1] if err else "no output"))
        return rec
    run = analyze_bag(bag)
    out = case_dir / "analysis"
    out.mkdir(parents=True, exist_ok=True)
    m = run.metrics
    m["case"] = case.describe()
    errors: list[str] = []
    if not args.no_case_plots:
        with _PLOT_LOCK:                          # matplotlib is not thread-safe
            errors = case_plots(run, out, averaged=True, title_extra=case.name)[1]
    write_metrics_json(out / "metrics.json", m)
    import numpy as np

    np.savez(out / "J.npz", t=run.t, J=run.cols["J"])
    rec.update(status="done", bag=str(bag), metrics=str(out / "metrics.json"), diverged=bool(m.get("diverged")),
               failed_at_s=m.get("failed_at_s"), output_errors=errors)
    (case_dir / "done.json").write_text(json.dumps(rec, indent=2, sort_keys=True) + "\n")
    return rec


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of escvs-sweep; returns the exit code (see the module docstring)."""
    args = parse_or_exit_code(build_parser(), argv, usage_code=EXIT_USAGE)
    if isinstance(args, int):
        return args
    from escvs_ros.errors import ConfigError
    from escvs_ros.schemas.files import find_config

    try:
        config = Path(find_config(args.config)).resolve()
        if args.jobs < 1:
            raise ConfigError(f"--jobs {args.jobs}: must be >= 1")
        if args.seeds < 1:
            raise ConfigError(f"--seeds {args.seeds}: must be >= 1")
        if any(d < 0 for d in args.delay) or any(n < 0 for n in args.noise_std):
            raise ConfigError("--delay and --noise-std values must be >= 0")
        base = args.domain_base if args.domain_base is not None else DEFAULT_DOMAIN_BASE
        if not (0 <= base and base + args.jobs - 1 <= 232):
            raise ConfigError(f"--domain-base {base} with --jobs {args.jobs}: domain ids must be in [0, 232]")
        # validate the config and every case's overrides before starting anything
        from escvs_ros.offline.sim import Experiment

        for d, n in itertools.product(args.delay, args.noise_std):
            Experiment.from_files([config], duration_s=args.duration, delay_s=d, noise_std=n,
                                  noise_distribution=args.noise_dist)
    except ConfigError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE

    out = Path(args.out)
    (out / "cases").mkdir(parents=True, exist_ok=True)
    cases = make_cases(args.delay, args.noise_std, args.seeds)
    todo = [c for c in cases if not case_complete(out / "cases" / c.name)]
    records: dict[str, dict[str, Any]] = {}
    for c in cases:
        if c not in todo:
            records[c.name] = json.loads((out / "cases" / c.name / "done.json").read_text())
            records[c.name]["skipped"] = True
    prog = Progress(len(cases), len(cases) - len(todo))
    if len(cases) - len(todo):
        prog.event(f"{len(cases) - len(todo)} of {len(cases)} cases already done (skipped)")
    slots: queue.Queue[int] = queue.Queue()
    for i in range(args.jobs):
        slots.put(base + i)

    def work(c: Case) -> dict[str, Any]:
        dom = slots.get()
        prog.event(f"start {c.name} (ROS_DOMAIN_ID={dom})", started=True)
        t0 = time.monotonic()
        try:
            rec = run_case(c, out / "cases" / c.name, args, config, dom)
        except Exception as exc:  # noqa: BLE001 - one failed case must not stop the sweep
            rec = {"case": c.name, **c.describe(), "status": "failed", "error": f"{type(exc).__name__}: {exc}"}
        finally:
            slots.put(dom)
        prog.event(f"{_case_word(rec)} {c.name} in {time.monotonic() - t0:.1f} s"
                   + (f": {rec.get('error')}" if rec["status"] != "done" else "")
                   + "".join(f"; error: {e}" for e in rec.get("output_errors") or []),
                   finished=time.monotonic() - t0, failed=rec["status"] != "done")
        return rec

    try:
        with ThreadPoolExecutor(max_workers=args.jobs) as pool:
            futs = {pool.submit(work, c): c for c in todo}
            for f in as_completed(futs):
                r = f.result()
                records[r["case"]] = r
    except KeyboardInterrupt:
        prog.close()
        print(f"{PROG}: interrupted; finished cases are kept (run again to resume)", file=sys.stderr)
        return EXIT_FAILED
    prog.close()
    return _compare(out, cases, records)


def _case_word(rec: dict[str, Any]) -> str:
    """FAILED (did not run), DIVERGED (ran; diverged or stopped by its plant) or done."""
    if rec.get("status") != "done":
        return "FAILED"
    if rec.get("diverged"):
        return "DIVERGED" + (f" (plant stopped the run at {rec['failed_at_s']:.4g} s)"
                             if rec.get("failed_at_s") is not None else "")
    return "done"


def case_J(case_dir: Path, bag: Path):
    """(t, J) of a case: analysis/J.npz, else read from the bag."""
    import numpy as np

    from escvs_ros.analysis.runs import clean_j

    f = case_dir / "analysis" / "J.npz"
    if f.exists():
        with np.load(f) as z:
            return z["t"], z["J"]
    return clean_j(bag)


def _compare(out: Path, cases: Sequence[Case], records: dict[str, dict[str, Any]]) -> int:
    """Comparison figure and table of every finished case."""
    from escvs_ros.analysis.results import to_jsonable
    from escvs_ros.cli.analyze import SUMMARY_COLUMNS, legend_labels, markdown_table, summary_row

    rows, runs, descs, failed, diverged, out_errors = [], [], [], [], [], []
    for c in cases:
        rec = records.get(c.name, {})
        if rec.get("status") != "done":
            failed.append(rec or {"case": c.name, "error": "not run"})
            rows.append({"bag": c.name, **c.describe(), "completed": False, "status": "failed",
                         "error": rec.get("error")})
            continue
        m = json.loads(Path(rec["metrics"]).read_text())
        row = summary_row(c.name, m)
        row.update(status="done", wall_s=rec.get("wall_s"))
        rows.append(row)
        if row.get("diverged"):
            diverged.append(row)
        out_errors += [f"{c.name}: {e}" for e in m.get("output_errors") or []]
        descs.append({**(m.get("experiment") or {}), **c.describe()})
        runs.append((c, Path(rec["bag"])))
    overlay = []
    if runs:
        for c, bag in runs:
            overlay.append(case_J(out / "cases" / c.name, bag))
        labels = legend_labels(descs, [c.name for c, _ in runs])
        from escvs_ros.analysis.plotting import plot_overlay

        plot_overlay([(lb, t, J) for lb, (t, J) in zip(labels, overlay)], out / "J_comparison.png",
                     title=f"J of {len(runs)} recorded runs (delay / noise / seed sweep)")
    cols = (*SUMMARY_COLUMNS, "status", "wall_s")
    notes = ([f"- FAILED {f.get('case')}: {f.get('error')}" for f in failed]
             + [f"- DIVERGED {r['bag']}: metrics over {r['metrics_span']}" for r in diverged]
             + [f"- OUTPUT NOT PRODUCED {e}" for e in out_errors])
    (out / "summary.md").write_text("# escvs-sweep summary\n\n" + markdown_table(rows, cols)
                                    + "".join(f"\n{n}" for n in notes) + ("\n" if notes else ""))
    (out / "summary.json").write_text(json.dumps(to_jsonable({"cases": rows, "failed": failed,
                                                              "diverged": [r["bag"] for r in diverged],
                                                              "output_errors": out_errors}), indent=2,
                                                 sort_keys=True, allow_nan=False) + "\n")
    for e in out_errors:
        print(f"{PROG}: error: {e}", file=sys.stderr)
    print(f"{PROG}: {len(runs)} of {len(cases)} cases done"
          + (f", {len(failed)} failed" if failed else "")
          + (f", {len(diverged)} diverged ({', '.join(r['bag'] for r in diverged)})" if diverged else "")
          + f"; {out / 'summary.md'}" + (f", {out / 'J_comparison.png'}" if runs else ""), file=sys.stderr)
    if failed:
        return EXIT_FAILED
    if diverged:
        return EXIT_DIVERGED
    return EXIT_OUTPUT if out_errors else EXIT_OK


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
