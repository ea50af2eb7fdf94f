#!/usr/bin/env python3
# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
r"""Faults in the real-time loop over DDS: stalls and J dropouts, recorded and analysed (issue 23).

For each config and case, ``runs`` real-time runs of ``escvs-run --realtime --record`` (own
domain, loopback only), each analysed with escvs-analyze's episodes
(:func:`escvs_ros.analysis.bag_metrics.analyze_bag`). A case is ``KIND@T+D``:

* ``controller@T+D`` / ``plant@T+D``: SIGSTOP of that process at T s after the first sample,
  SIGCONT D s later (``escvs-run --stall``); the fault is the command gap (controller) or the J
  gap (plant) that holds the stall, the restart after SIGCONT included;
* ``dropout@T+D``: a J dropout of the fault injector (nothing published for D s); its window is
  the schedule's (the injector keeps it on its own clock; a starved recorder distorts the gap it
  sees), the longest J dropout found near it is only reported (``found`` in ``--json``);
* ``none@T+0``: no fault (the baseline under the same load; "recovered": J below 1 % of J0
  over the last 2 s, the time column is t_1pct).

The run lasts T + D + ``--after`` seconds (default 10, the issue's recovery window). Columns:
the fault as found in the bag (start, length), ``recovered`` (J below 1 % of J0 within the
window after the fault's end), the time to get there, the peak of J/J0 from the fault's start
to then, ``diverged`` (escvs-run's metric: the plant stopped, e.g. at the Euler singularity, or
J ran away), and
``ctrl start``: when the controller's first nonzero command came (a late start moves a fault
meant "after convergence" into the transient). ``--busy`` starts one busy-loop process (stopped
by its PID at the end); the load average is printed before and after.

Usage::

    python bench/fault_matrix.py --busy --runs 2 \\
        --configs docs/tuning/quad_channels_paper/best.yaml config/quad_robust.yaml

``--sched-priority N`` runs every node on ``SCHED_FIFO`` at N (``escvs-run --sched-priority``;
the busy loop stays on the default policy). Each row also counts the late commands outside the
fault (``late_cmd``: episodes of plant ticks whose newest command was older than 5, 10, 20 ms,
``bench/loop_timing.py``).

``--start FILE`` lays a params file over every config, e.g. another initial state of its region
(``bench/quad_start_far.yaml``: J0 = 2, where 1 % of J0 is well above the dither's ripple floor
of J; from the paper's start, J0 = 0.14, it is not).

Prints a markdown table, one summary line per config and case (runs recovered, the slowest
recovery, the largest peak, diverged runs, the largest command), and ``--json FILE`` writes the rows. The caller sets
ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST; ``--domain-id`` (default: the environment's) isolates it.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import yaml

#: The reduced matrix of issue 23: after convergence (T = 6 s) and during the transient (T = 1 s).
DEFAULT_CASES = ("none@6+0", "controller@6+0.5", "controller@6+1", "controller@6+2",
                 "plant@6+0.5", "plant@6+1", "plant@6+2",
                 "dropout@6+0.5", "dropout@6+1", "dropout@6+2",
                 "controller@1+1", "plant@1+1", "dropout@1+1")
DEFAULT_CONFIGS = ("docs/tuning/quad_channels_paper/best.yaml", "config/quad_robust.yaml")


def parse_case(text: str) -> tuple[str, float, float]:
    """``KIND@T+D`` -> (kind, T, D); kind in controller, plant, dropout."""
    kind, rest = text.split("@", 1)
    at, dur = rest.split("+", 1)
    if kind not in ("controller", "plant", "dropout", "none"):
        raise SystemExit(f"case {text!r}: kind must be controller, plant, dropout or none")
    return kind, float(at), float(dur)


def run_case(config: Path, case: str, after_s: float, work: Path, domain: str | None,
             start: Path | None = None, sched_priority: int = 0) -> dict[str, Any]:
    """One recorded real-time run of ``case`` (``start``: a params file laid over the config,
    e.g. another initial state; ``sched_priority``: escvs-run's); its row (see the module docstring)."""
    from loop_timing import loop_timing

    from escvs_ros.analysis.bag_metrics import analyze_bag
    from escvs_ros.analysis.fault_episodes import COMMAND_GAP, J_DROPOUT, J_GAP
    from escvs_ros.cli.analyze import expand_bags
    from escvs_ros.tuning.report import best_params_doc

    kind, at, dur = parse_case(case)
    work.mkdir(parents=True, exist_ok=True)
    cfg = config
    args: list[str] = []
    if start is not None or kind == "dropout":
        # the config with ``start`` laid over it by the package's own params-file rules (later
        # wins), and the dropout's schedule for the fault injector
        faults = {"fault_injector": {"episodes": [f"dropout@{at:g}+{dur:g}"]}} if kind == "dropout" else None
        doc = best_params_doc([str(config)] if start is None else [str(config), str(start)], {}, faults)
        cfg = work / "config.yaml"
        cfg.write_text(yaml.safe_dump(doc, sort_keys=False))
    if kind not in ("dropout", "none"):
        args = ["--stall", f"{kind}@{at:g}+{dur:g}"]
    cmd = [sys.executable, "-m", "escvs_ros.cli.run", str(cfg), "--realtime", "--duration", f"{at + dur + after_s:g}",
           "--record", str(work / "rec"), "--out", str(work / "out"), "--quiet", *args]
    if domain:
        cmd += ["--domain-id", domain]
    if sched_priority:
        cmd += ["--sched-priority", str(sched_priority)]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=120 + 3 * (at + dur + after_s), check=False)
    name = config.name if config.parent.name != "quad_channels_paper" else "quad_channels_paper/best.yaml"
    row: dict[str, Any] = {"config": name if start is None else f"{name} + {start.name}", "case": case}
    try:
        m = json.loads(p.stdout)
    except ValueError:
        row.update(error=f"escvs-run exit {p.returncode}: {p.stderr.strip().splitlines()[-1:]}")
        return row
    row["diverged"] = bool(m.get("diverged"))
    row["command_peak"] = max((m.get("command_peak") or {}).values(), default=None)
    (bag,) = expand_bags([str(work / "rec")])
    run = analyze_bag(bag, averaged=False)
    # late commands outside the fault (bench/loop_timing.py): what a short command_timeout_s zeroes;
    # the topics analyze_bag read are not read again
    late = loop_timing(bag, skip=None if kind == "none" else (at - 0.5, at + dur + 1.0), topics=run.topics)
    row["late_cmd"] = late["late_cmd_episodes"]
    cols = run.columns()
    t, J = cols["t"], cols["J"]
    j0 = float(J[0])
    cmd_cols = [v for k, v in cols.items() if k.startswith("cmd.")]
    moving = np.flatnonzero(np.any([np.abs(c) > 0 for c in cmd_cols], axis=0)) if cmd_cols else np.zeros(0, int)
    row["ctrl_start_s"] = float(t[moving[0]]) if moving.size else None
    if kind == "none":
        # no fault: "recovered" = J below 1 % of J0 over the last 2 s; the time is t_1pct
        tail = t >= t[-1] - 2.0
        row.update(fault_start_s=None, fault_length_s=None, recover_s=m.get("t_1pct_s"),
                   **{"peak_J/J0": float(np.nanmax(J[tail]) / j0)})
        row["recovered"] = bool(np.nanmax(J[tail]) < 0.01 * j0) and not row["diverged"]
        return row
    want = {"controller": COMMAND_GAP, "plant": J_GAP, "dropout": J_DROPOUT}[kind]
    # the injected episode: the longest of its kind that overlaps [at - 1, at + dur + 1.5]
    eps = [e for e in run.metrics["fault_episodes"] if e["kind"] == want
           and e["start_s"] < at + dur + 1.5 and e["start_s"] + e["length_s"] > at - 1.0]
    if kind == "dropout":
        # the injector runs the schedule on its clock from its first J (measured on time, +-0.01 s,
        # from its log); the bag sees J_faulty at the recorder's reception times, which a starved
        # recorder stretches or shortens: the window is the schedule's, the episode only reported
        e = {"start_s": at, "length_s": dur}
        found = max(eps, key=lambda x: x["length_s"]) if eps else None
        row["found"] = None if found is None else [found["start_s"], found["length_s"]]
    elif not eps:
        row.update(error="fault not found in the bag")
        return row
    else:
        e = max(eps, key=lambda x: x["length_s"])
    end = e["start_s"] + e["length_s"]
    row.update(fault_start_s=e["start_s"], fault_length_s=e["length_s"])
    ok = np.flatnonzero((t >= end) & (t <= end + after_s) & (J < 0.01 * j0))
    row["recover_s"] = float(t[ok[0]] - end) if ok.size else None
    stop = t[ok[0]] if ok.size else end + after_s
    win = (t >= e["start_s"]) & (t <= stop)
    row["peak_J/J0"] = float(np.nanmax(J[win]) / j0) if win.any() else None
    row["recovered"] = row["recover_s"] is not None and not row["diverged"]
    return row


def markdown(rows: list[dict[str, Any]]) -> str:
    """The rows as a markdown table."""
    def f(v: Any, fmt: str = ".2f") -> str:
        return "-" if v is None else (format(v, fmt) if isinstance(v, float) else str(v))

    out = ["| config | case | fault found (start + length) [s] | recovered | to 1 % J0 after the end [s] | "
           "peak J/J0 | diverged | ctrl start [s] |", "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if "error" in r and "fault_start_s" not in r:
            out.append(f"| {r['config']} | {r['case']} | {r['error']} | no | - | - | {f(r.get('diverged'))} | "
                       f"{f(r.get('ctrl_start_s'))} |")
            continue
        found = "-" if r["fault_start_s"] is None else f"{f(r['fault_start_s'])} + {f(r['fault_length_s'])}"
        out.append(f"| {r['config']} | {r['case']} | {found} | "
                   f"{'yes' if r['recovered'] else '**no**'} | {f(r['recover_s'])} | {f(r['peak_J/J0'], '.3g')} | "
                   f"{'**yes**' if r['diverged'] else 'no'} | {f(r.get('ctrl_start_s'))} |")
    return "\n".join(out) + "\n"


def summary(rows: list[dict[str, Any]]) -> str:
    """One line per (config, case): runs recovered, the slowest recovery, the largest peak,
    diverged runs and the largest command [the command's unit]."""
    def worst(vals: list[Any]) -> str:
        vals = [v for v in vals if v is not None]
        return "-" if not vals else f"{max(vals):.3g}"

    def late(rs: list[dict[str, Any]], key: str) -> str:
        vals = [r["late_cmd"][key] for r in rs if r.get("late_cmd")]
        return "-" if not vals else str(max(vals))

    groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for r in rows:
        groups.setdefault((r["config"], r["case"]), []).append(r)
    out = ["| config | case | recovered | slowest recovery [s] | largest peak J/J0 | diverged | largest command | "
           "late commands > 5 / 10 ms per run (max) |", "|---|---|---|---|---|---|---|---|"]
    for (cfg, case), rs in groups.items():
        ok = sum(bool(r.get("recovered")) for r in rs)
        out.append(f"| {cfg} | {case} | {ok}/{len(rs)} | {worst([r.get('recover_s') for r in rs])} | "
                   f"{worst([r.get('peak_J/J0') for r in rs])} | {sum(bool(r.get('diverged')) for r in rs)} | "
                   f"{worst([r.get('command_peak') for r in rs])} | {late(rs, '>5ms')} / {late(rs, '>10ms')} |")
    return "\n".join(out) + "\n"


def main(argv: list[str] | None = None) -> int:
    """Entry point (see the module docstring)."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--configs", nargs="+", default=list(DEFAULT_CONFIGS))
    ap.add_argument("--cases", nargs="+", default=list(DEFAULT_CASES), help="KIND@T+D (default: the reduced matrix)")
    ap.add_argument("--runs", type=int, default=2)
    ap.add_argument("--after", type=float, default=10.0, help="recovery window after the fault's end [s]")
    ap.add_argument("--busy", action="store_true", help="one busy-loop process holding a core during the runs")
    ap.add_argument("--domain-id", default=None)
    ap.add_argument("--work", default=None, help="keep the bags here (default: a temporary directory)")
    ap.add_argument("--json", default=None, help="also write the rows to this file")
    ap.add_argument("--sched-priority", type=int, default=0,
                    help="escvs-run --sched-priority: every node on SCHED_FIFO at this priority (the busy "
                    "loop stays on the default policy)")
    ap.add_argument("--start", default=None,
                    help="params file laid over every config (e.g. another initial state of its region)")
    a = ap.parse_args(argv)
    busy = subprocess.Popen([sys.executable, "-c", "while True: pass"]) if a.busy else None
    rows: list[dict[str, Any]] = []
    load0 = os.getloadavg()
    t_start = time.monotonic()
    try:
        with tempfile.TemporaryDirectory(prefix="fault_matrix_") as tmp:
            root = Path(a.work) if a.work else Path(tmp)
            for ci, config in enumerate(a.configs):
                for case in a.cases:
                    for r in range(a.runs):
                        row = run_case(Path(config), case, a.after, root / f"c{ci}_{case.replace('@', '_')}_{r}",
                                       a.domain_id, Path(a.start) if a.start else None, a.sched_priority)
                        row["run"] = r
                        rows.append(row)
                        print(json.dumps(row), file=sys.stderr, flush=True)
    finally:
        if busy is not None:
            busy.kill()
            busy.wait()
    load1 = os.getloadavg()
    print(f"load average before {load0[0]:.2f} / after {load1[0]:.2f} (1 min), {os.cpu_count()} cores, "
          f"busy loop: {'yes' if a.busy else 'no'}, sched_priority {a.sched_priority}, "
          f"{time.monotonic() - t_start:.0f} s\n")
    print(markdown(rows))
    print(summary(rows))
    if a.json:
        Path(a.json).write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
