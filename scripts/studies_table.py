#!/usr/bin/env python3
# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Markdown tables of the delay / noise studies (escvs-sweep outputs under one directory).

Usage: python scripts/studies_table.py out/studies > table.md
"""

from __future__ import annotations

import json
import sys
from pathlib import Path


def fmt(v) -> str:
    if v is None:
        return "never"
    if isinstance(v, float):
        return f"{v:.3g}"
    return str(v)


def main() -> int:
    root = Path(sys.argv[1])
    print("| system | study | delay [s] | noise std | t_10pct [s] | t_1pct [s] | J_tail_mean / J0 | J_final / J0 "
          "| diverged | samples missing in the bag |")
    print("|---|---|---|---|---|---|---|---|---|---|")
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
                  f"{'yes' if r.get('diverged') else 'no'} | {fmt(r.get('missing'))} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
