#!/usr/bin/env python3
# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Markdown tables of the delay / noise studies (escvs-sweep outputs under one directory).

Usage: python scripts/studies_table.py out/studies > table.md

The last column holds each recorded run against the offline simulator: the run is rebuilt from
the bag's own description (``escvs_run.json``: config files and overrides), simulated with
``escvs_ros.offline.sim.simulate``, and its metrics compared for equality (not a tolerance).
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path


def fmt(v) -> str:
    if v is None:
        return "never"
    if isinstance(v, float):
        return f"{v:.3g}"
    return str(v)


#: metrics a recorded lockstep run shares with escvs-sim, bit for bit
SAME_KEYS = ("J0", "t_10pct_s", "t_1pct_s", "J_tail_mean", "J_tail_max", "J_final", "uhat_peak")


def _nonfinite(v) -> bool:
    return v is None or (isinstance(v, float) and not math.isfinite(v))


def _same(a, b) -> bool:
    """Equal; a non-finite metric (inf/NaN, written to JSON as null) equals a non-finite one."""
    if _nonfinite(a) and _nonfinite(b):
        return True
    return a == b


def same_as_offline(case_dir: Path, r: dict) -> str:
    """``yes`` when the recorded run's metrics equal escvs-sim's for its own description."""
    from escvs_ros.offline.sim import Experiment, simulate

    info = sorted(case_dir.glob("bags/*/escvs_run.json"))
    rec_file = case_dir / "analysis" / "metrics.json"
    if not info or not rec_file.exists():
        return "-"
    desc = json.loads(info[0].read_text())
    rec = json.loads(rec_file.read_text())
    off = json.loads(json.dumps(simulate(Experiment.from_files(desc["config_files"], **desc["overrides"])).metrics()))
    keys = SAME_KEYS
    if rec.get("plant_error"):
        # the bag's tail is taken over the run up to the error, escvs-sim's over the nominal
        # duration: compare what both define the same way
        keys = tuple(k for k in SAME_KEYS if k not in ("J_tail_mean", "J_tail_max"))
    bad = [k for k in keys if not _same(off.get(k), rec.get(k))]
    return "yes" if not bad else "NO (" + ", ".join(bad) + ")"


def main() -> int:
    root = Path(sys.argv[1])
    print("| system | study | delay [s] | noise std | t_10pct [s] | t_1pct [s] | J_tail_mean / J0 | J_final / J0 "
          "| diverged | samples missing in the bag | = escvs-sim |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for d in sorted(root.glob("*/summary.json")):
        study = d.parent.name
        for r in json.loads(d.read_text())["cases"]:
            j0 = r.get("J0") or float("nan")
            tm = r["J_tail_mean"] / j0 if r.get("J_tail_mean") is not None else None
            jf = r["J_final"] / j0 if r.get("J_final") is not None else None
            print(f"| {r.get('system')} | {study.split('_')[-1]} | {fmt(r.get('delay_s'))} | "
                  f"{fmt(r.get('noise_std'))} | {fmt(r.get('t_10pct_s'))} | {fmt(r.get('t_1pct_s'))} | "
                  f"{fmt(tm) if tm is not None else 'non-finite'} | "
                  f"{fmt(jf) if jf is not None else 'non-finite'} | "
                  f"{'yes' if r.get('diverged') else 'no'} | {fmt(r.get('missing'))} | "
                  f"{same_as_offline(d.parent / 'cases' / r['bag'], r)} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
