# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""escvs-analyze: metrics, plots and tables from rosbag2 bags of ESC-VS runs (no ROS needed).

    escvs-analyze BAG [BAG ...] --out DIR [--csv] [--repair] [--no-plots] [--no-averaged]
    escvs-analyze --repair BAG [BAG ...]

A BAG is a bag directory (metadata.yaml + .mcap/.db3), or a directory holding bag directories
(e.g. the ``--record DIR`` of escvs-run): every bag below it is analysed. Bags written by the
``recorder`` node and by ``ros2 bag record`` are both read (:mod:`escvs_ros.analysis.bags`).

Per bag, into ``DIR/<bag name>/``:

* ``metrics.json``: the same keys and definitions as ``escvs-sim``'s metrics.json (J from
  J_true, uhat from the controller state, command from the command topic, final_state from the
  plant state), plus ``controller`` (rate, period and jitter p50/p99 from the command stamps,
  flag counters), ``controller_rate_hz``, ``J_rate_hz``, ``measured_delay_s``,
  ``measured_noise_std``, ``missing_samples`` (per topic), ``recorder_lost`` and ``bag`` (files,
  topics, roles, run description) -- see :mod:`escvs_ros.analysis.bag_metrics`;
* ``<system>_panels.png`` and ``<system>_J.png`` (:func:`escvs_ros.analysis.plotting.plot_run`; J also on
  a log axis), with the averaged-system prediction overlaid when the run's config is known
  (``escvs_run.json`` in the bag, written by the recorder from escvs-run's description);
* with ``--csv``: ``csv/<topic>.csv``, every topic of the bag as a flat table (``t`` = bag time
  and ``stamp_t`` = header stamp, both in s from the first J_true sample, then every field).

Into ``DIR/``: ``summary.json`` and ``summary.md`` (one row per bag) and, with several bags,
``J_overlay.png``: J of every bag in one axes (log), the legend showing what differs between
them (delay, noise, gains, seed ...).

``--repair``: first make each bag readable after its recorder was killed (rebuilds the bag from
the flushed MCAP chunks / committed sqlite3 rows: :func:`escvs_ros.analysis.repair.repair_bag`);
without ``--out`` nothing else is done.

``summary.md`` shows each run's J figures absolute and relative to J0 (``J_tail_mean/J0``,
``J_final/J0``), the span they cover (``0-43.57 s (failed at 43.57 s)`` for a run the plant
stopped: its metrics are those of the part before the failure) and ``diverged``.

Exit codes (also in ``--help``): 0 done, every requested output written; 2 usage error or a bag
that cannot be read (one line on stderr per bag); 4 a requested output was not produced (the
averaged-system overlay or the plots failed: one ``escvs-analyze: error:`` line with the cause;
metrics.json and the summary are written); 1 unexpected error.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from escvs_ros.cli.args import parse_or_exit_code

PROG = "escvs-analyze"
EXIT_OK = 0
EXIT_FAILED = 1
EXIT_USAGE = 2
EXIT_OUTPUT = 4

EPILOG = """exit status: 0 done, 2 usage error or an unreadable bag, 4 a requested output (averaged
overlay, plots) was not produced (the cause on stderr), 1 unexpected error."""

#: Keys of an experiment description that may differ between runs (legend of the overlay).
DIFF_KEYS = ("system", "delay_s", "noise_std", "noise_distribution", "seed", "k", "omega", "e", "dt_s",
             "duration_s")


def build_parser() -> argparse.ArgumentParser:
    """The command-line parser of escvs-analyze."""
    p = argparse.ArgumentParser(prog=PROG, description="Analyse rosbag2 bags of ESC-VS runs: metrics.json "
                                "(escvs-sim definitions), the paper's plots, comparison of several bags.",
                                epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("bags", nargs="+", metavar="BAG", help="bag directory, or a directory of bags")
    p.add_argument("--out", metavar="DIR", help="output directory (required unless only --repair)")
    p.add_argument("--csv", action="store_true", help="also write every topic as a flat CSV table")
    p.add_argument("--repair", action="store_true",
                   help="first repair bags whose recorder was killed (no metadata / MCAP summary)")
    p.add_argument("--no-plots", action="store_true", help="no PNG plots")
    p.add_argument("--no-averaged", action="store_true", help="do not compute the averaged-system prediction")
    p.add_argument("--quiet", action="store_true", help="no progress messages on stderr")
    return p


def is_bag_dir(p: Path) -> bool:
    """A bag directory: metadata.yaml or a storage file."""
    return p.is_dir() and ((p / "metadata.yaml").exists() or any(p.glob("*.mcap")) or any(p.glob("*.db3")))


def expand_bags(paths: Sequence[str]) -> list[Path]:
    """Bag directories named by the arguments (a directory of bags expands to its bags, sorted)."""
    out: list[Path] = []
    for a in paths:
        p = Path(a)
        if is_bag_dir(p):
            out.append(p)
        elif p.is_dir():
            found = sorted({m.parent for m in p.rglob("metadata.yaml")} |
                           {m.parent for m in p.rglob("*.mcap")} | {m.parent for m in p.rglob("*.db3")})
            found = [f for f in found if not f.name.endswith(".repair-tmp")]
            if not found:
                raise FileNotFoundError(f"{p}: no bag in this directory")
            out.extend(found)
        else:
            raise FileNotFoundError(f"{p}: no such bag directory")
    seen, uniq = set(), []
    for p in out:
        r = p.resolve()
        if r not in seen:
            seen.add(r)
            uniq.append(p)
    return uniq


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name.strip("/")) or "root"


def _bag_labels(bags: Sequence[Path]) -> list[str]:
    """Unique output names for the bags (the bag directory name, with its parent if needed)."""
    names = [b.name for b in bags]
    if len(set(names)) == len(names):
        return [_safe(n) for n in names]
    return [_safe(f"{b.parent.name}_{b.name}") if names.count(b.name) > 1 else _safe(b.name) for b in bags]


def describe(m: dict[str, Any]) -> dict[str, Any]:
    """What describes a run for the comparison: the experiment, else the measured figures."""
    d = dict(m.get("experiment") or {})
    if "delay_s" not in d and m.get("measured_delay_s") is not None:
        d["delay_s"] = round(float(m["measured_delay_s"]), 6)
    if "noise_std" not in d and m.get("measured_noise_std") is not None:
        d["noise_std"] = float(f"{m['measured_noise_std']:.3g}")
    return d


def differing_keys(descs: Sequence[dict[str, Any]]) -> list[str]:
    """The run-description keys (of DIFF_KEYS) whose values differ between ``descs``."""
    keys = []
    for k in DIFF_KEYS:
        vals = {json.dumps(d.get(k), sort_keys=True) for d in descs}
        if len(vals) > 1:
            keys.append(k)
    return keys


def _fmt_val(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:g}"
    return str(v)


def legend_labels(descs: Sequence[dict[str, Any]], fallback: Sequence[str]) -> list[str]:
    """Legend labels showing what differs between the runs; ``fallback`` (bag names) if nothing does."""
    keys = differing_keys(descs)
    if not keys:
        return list(fallback)
    labels = [", ".join(f"{k}={_fmt_val(d.get(k))}" for k in keys) for d in descs]
    if len(set(labels)) < len(labels):
        labels = [f"{lb} ({fb})" for lb, fb in zip(labels, fallback)]
    return labels


SUMMARY_COLUMNS = ("bag", "system", "delay_s", "noise_std", "seed", "J0", "t_10pct_s", "t_1pct_s",
                   "J_tail_mean", "J_tail_mean/J0", "J_final", "J_final/J0", "metrics_span", "uhat_peak",
                   "controller_rate_hz", "measured_delay_s", "measured_noise_std", "missing", "completed",
                   "failed_at_s", "diverged")


def summary_row(label: str, m: dict[str, Any]) -> dict[str, Any]:
    """One row of the summary table (SUMMARY_COLUMNS) for the bag ``label`` with metrics ``m``."""
    from escvs_ros.core.metrics import ratio, span_text

    d = describe(m)
    lost = m.get("missing_samples") or {}
    j0 = m.get("J0")
    return {"bag": label, "system": m.get("system"), "delay_s": d.get("delay_s"), "noise_std": d.get("noise_std"),
            "seed": d.get("seed"), "J0": j0, "t_10pct_s": m.get("t_10pct_s"), "t_1pct_s": m.get("t_1pct_s"),
            "J_tail_mean": m.get("J_tail_mean"), "J_tail_mean/J0": ratio(m.get("J_tail_mean"), j0),
            "J_final": m.get("J_final"), "J_final/J0": ratio(m.get("J_final"), j0),
            "metrics_span": span_text(m).removeprefix("over "), "uhat_peak": m.get("uhat_peak"),
            "controller_rate_hz": m.get("controller_rate_hz"), "measured_delay_s": m.get("measured_delay_s"),
            "measured_noise_std": m.get("measured_noise_std"),
            "missing": _missing_total(lost), "completed": m.get("completed"),
            "failed_at_s": m.get("failed_at_s"), "diverged": m.get("diverged")}


def _missing_total(lost: dict[str, Any]) -> int | str:
    """Sum of the missing samples per topic; "unknown (>= n)" when a topic's count is unknown
    (a span the bag lacks of unknown length): never 0 for a bag that lacks part of the run."""
    total = sum(v for v in lost.values() if v)
    if any(v is None for v in lost.values()):
        return f"unknown (>= {total})"
    return total


def coverage_text(m: dict[str, Any]) -> str:
    """One line on the recording's coverage of the run: start/end, the spans each topic lacks,
    and the metrics computed over the recorded span only (escvs_ros.analysis.runs)."""
    cov = m.get("recording_coverage") or {}
    parts = [f"start {cov.get('start', 'unknown')}, end {cov.get('end', 'unknown')}"]
    spans = []
    for name, rec in sorted((cov.get("topics") or {}).items()):
        a, b = rec.get("start_missing_s"), rec.get("end_missing_s")
        if rec.get("start_missed") and a is None:
            spans.append(f"{name} lacks its start (span unknown)")
        elif a:
            spans.append(f"{name} lacks the first {a:.3f} s ({rec.get('start_missing_samples')} samples)")
        if b:
            spans.append(f"{name} lacks the last {b:.3f} s ({rec.get('end_missing_samples')} samples)")
    if spans:
        parts.append("; ".join(spans))
    labels = m.get("metric_labels") or {}
    if labels:
        parts.append("recorded span only / unknown coverage: " + ", ".join(sorted(labels)))
    if cov.get("why_unknown"):
        parts.append(str(cov["why_unknown"]))
    return "; ".join(parts)


def _cell(v: Any) -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        if not math.isfinite(v):
            return str(v)
        return f"{v:.4g}"
    return str(v)


def markdown_table(rows: Sequence[dict[str, Any]], columns: Sequence[str] = SUMMARY_COLUMNS) -> str:
    """``rows`` as a Markdown table of ``columns`` (missing values shown as '-')."""
    lines = ["| " + " | ".join(columns) + " |", "|" + "|".join("---" for _ in columns) + "|"]
    for r in rows:
        lines.append("| " + " | ".join(_cell(r.get(c)) for c in columns) + " |")
    return "\n".join(lines) + "\n"


def write_csv_tables(run, out: Path) -> list[Path]:
    """Every topic of the bag as a flat CSV (decodes the topics not read for the metrics)."""
    from escvs_ros.analysis.bags import is_state_batch, read_state_batches, read_topics, topic_table
    from escvs_ros.analysis.results import write_timeseries_csv

    out.mkdir(parents=True, exist_ok=True)
    info = run.metrics["bag"]["topics"]
    missing = [t for t in info if t not in run.topics]
    batches = [t for t in missing if is_state_batch(t, info[t]["type"])]
    topics = dict(run.topics)
    if batches:
        topics.update(read_state_batches(run.path, batches))      # one row per step
    if set(missing) - set(batches):
        topics.update(read_topics(run.path, [t for t in missing if t not in batches]))
    jt = topics.get(run.clean_topic) if run.clean_topic else None
    t0 = int(jt.log_ns[0]) if jt is not None and jt.n else min(
        (int(td.log_ns[0]) for td in topics.values() if td.n), default=0)
    written = []
    for name, td in sorted(topics.items()):
        if td.n == 0:
            continue
        written.append(write_timeseries_csv(out / f"{_safe(name)}.csv", topic_table(td, t0)))
    return written


def case_plots(run, out: Path, *, averaged: bool, title_extra: str) -> tuple[list[Path], list[str]]:
    """The run's plots (with the averaged overlay when ``averaged``) into ``out``.

    Returns (written files, errors): an overlay or plot that fails is an error with its cause
    (the caller reports it and exits with its "output not produced" status), never a silent skip;
    an overlay that does not apply (config of the run unknown) is a note in ``bag.notes``."""
    from escvs_ros.analysis.bag_metrics import AveragedPredictionError, averaged_prediction

    errors: list[str] = []
    avg = None
    if averaged:
        try:
            avg, note = averaged_prediction(run)
            run.metrics["bag"]["notes"].append(note)
        except AveragedPredictionError as exc:
            errors.append(str(exc))
    try:
        from escvs_ros.analysis.plotting import plot_run

        written = plot_run(run, run.system or "unknown", out, averaged=avg, title_extra=title_extra,
                           episodes=run.metrics.get("fault_episodes") or ())
    except Exception as exc:  # noqa: BLE001 - reported as an error with its cause
        errors.append(f"plots not written: {type(exc).__name__}: {exc}")
        written = []
    if errors:
        run.metrics["output_errors"] = list(errors)
    return written, errors


def analyze_one(path: Path, out: Path, *, csv: bool, plots: bool, averaged: bool,
                progress) -> tuple[dict[str, Any], Any]:
    """Analyse one bag into ``out`` (metrics.json, plots, CSV); returns its metrics and the run.

    A requested output that could not be produced is listed in the metrics' ``output_errors``."""
    from escvs_ros.analysis.bag_metrics import analyze_bag
    from escvs_ros.analysis.results import write_metrics_json

    t0 = time.perf_counter()
    run = analyze_bag(path)
    out.mkdir(parents=True, exist_ok=True)
    m = run.metrics
    written: list[Path] = []
    if plots:
        written += case_plots(run, out, averaged=averaged, title_extra=f"bag {path.name}")[0]
    if csv:
        written += write_csv_tables(run, out / "csv")
    m["bag"]["analysis_total_s"] = time.perf_counter() - t0
    written.insert(0, write_metrics_json(out / "metrics.json", m))
    from escvs_ros.core.metrics import ratio, span_text

    progress(f"{path}: {m.get('system')}, {m['samples']} samples, J0 = {_cell(m.get('J0'))}, "
             f"J_tail_mean = {_cell(m.get('J_tail_mean'))} (J_tail_mean/J0 = "
             f"{_cell(ratio(m.get('J_tail_mean'), m.get('J0')))} {span_text(m)}), "
             f"measured delay = {_cell(m.get('measured_delay_s'))} s, "
             f"controller {_cell(m.get('controller_rate_hz'))} Hz, loop latency p50/p99 "
             f"{_cell(m.get('loop_latency_p50_s'))}/{_cell(m.get('loop_latency_p99_s'))} s; "
             f"{time.perf_counter() - t0:.2f} s -> {out}")
    lost = m.get("missing_samples") or {}
    progress(f"{path}: completed: {_cell(m.get('completed'))}"
             + (f" ({m['error']})" if m.get("error") else "")
             + f"; diverged: {_cell(m.get('diverged'))}"
             + "; missing samples per topic: "
             + (", ".join(f"{t} {_cell(v)}" for t, v in sorted(lost.items())) or "-")
             + (f"; recorder lost (sequence gaps): {m['recorder_lost']}" if m.get("recorder_lost") else ""))
    progress(f"{path}: recording coverage: {coverage_text(m)}")
    return m, run


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of escvs-analyze; returns the exit code (see the module docstring)."""
    args = parse_or_exit_code(build_parser(), argv, usage_code=EXIT_USAGE)
    if isinstance(args, int):
        return args

    from escvs_ros.analysis.bags import BagError
    from escvs_ros.analysis.repair import repair_bag

    def progress(msg: str) -> None:
        if not args.quiet:
            print(f"{PROG}: {msg}", file=sys.stderr, flush=True)

    if args.out is None and not args.repair:
        print(f"{PROG}: error: --out DIR is required (unless only repairing with --repair)", file=sys.stderr)
        return EXIT_USAGE
    try:
        bags = expand_bags(args.bags)
    except FileNotFoundError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE

    code = EXIT_OK
    if args.repair:
        for b in bags:
            try:
                rep = repair_bag(b)
            except BagError as exc:
                print(f"{PROG}: error: {exc}", file=sys.stderr)
                code = EXIT_USAGE
                continue
            span = ""
            if rep.start_ns is not None and rep.end_ns is not None:
                span = f", {(rep.end_ns - rep.start_ns) / 1e9:.3f} s of bag time"
            print(f"{PROG}: {b}: {rep.status}: {rep.messages} messages{span}"
                  + "".join(f"\n  {n}" for n in rep.notes), file=sys.stderr)
        if args.out is None:
            return code

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    labels = _bag_labels(bags)
    rows, overlay, metrics_all = [], [], {}
    descs = []
    for b, label in zip(bags, labels):
        try:
            m, run = analyze_one(b, out / label, csv=args.csv, plots=not args.no_plots,
                                 averaged=not args.no_averaged, progress=progress)
        except BagError as exc:
            print(f"{PROG}: error: {exc}", file=sys.stderr)
            code = EXIT_USAGE
            continue
        metrics_all[label] = m
        for e in m.get("output_errors") or []:
            print(f"{PROG}: error: {b}: {e}", file=sys.stderr)
            if code == EXIT_OK:
                code = EXIT_OUTPUT
        rows.append(summary_row(label, m))
        descs.append(describe(m))
        overlay.append((label, run.t, run.cols["J"]))
    if not rows:
        return code
    from escvs_ros.analysis.results import to_jsonable

    diff = differing_keys(descs)
    summary = {"bags": {lb: str(b) for b, lb in zip(bags, labels) if lb in metrics_all},
               "differing": diff, "rows": rows}
    (out / "summary.json").write_text(json.dumps(to_jsonable(summary), indent=2, sort_keys=True,
                                                 allow_nan=False) + "\n")
    from escvs_ros.analysis.fault_episodes import episodes_markdown

    episodes = episodes_markdown({lb: metrics_all[lb].get("fault_episodes") or [] for lb in metrics_all})
    (out / "summary.md").write_text("# escvs-analyze summary\n\n" + markdown_table(rows)
                                    + (f"\nDiffering: {', '.join(diff)}\n" if diff else "")
                                    + (f"\n{episodes}" if episodes else ""))
    if len(overlay) > 1 and not args.no_plots:
        from escvs_ros.analysis.plotting import plot_overlay

        legend = legend_labels(descs, [o[0] for o in overlay])
        systems = sorted({str(r["system"]) for r in rows})
        plot_overlay([(lb, t, J) for lb, (_, t, J) in zip(legend, overlay)], out / "J_overlay.png",
                     title=f"J of {len(overlay)} runs ({', '.join(systems)})"
                     + (f": {', '.join(diff)} differ" if diff else ""))
    progress(f"summary: {out / 'summary.md'}" + (f", {out / 'J_overlay.png'}" if len(overlay) > 1 else ""))
    return code


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
