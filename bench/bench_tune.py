#!/usr/bin/env python3
# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""escvs-tune wall time: per trial and per study, with --jobs 1 and --jobs 2.

Runs the same fresh study (same seed, same batch) once per --jobs value in a temporary
directory and prints wall time per study, per trial, and the simulation time per trial
(the trials' own ``wall_s``, median). Usage:
    python bench/bench_tune.py [--config config/quad.yaml] [--trials 12] [--duration 30] [--jobs 1 2]
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--config", default="config/quad.yaml")
    ap.add_argument("--trials", type=int, default=12)
    ap.add_argument("--duration", type=float, default=30.0)
    ap.add_argument("--scenarios", type=int, default=8)
    ap.add_argument("--jobs", type=int, nargs="+", default=[1, 2])
    a = ap.parse_args()
    import optuna

    with open("/proc/loadavg") as f:
        load = f.read().split()[:3]
    print(f"escvs-tune {a.config}: {a.trials} trials, {a.scenarios} runs of {a.duration:g} s per trial "
          f"(load average at start {' '.join(load)})")
    print(f"{'jobs':>4} {'study wall [s]':>15} {'per trial [s]':>14} {'sim per trial, median [s]':>26} {'states':>24}")
    for jobs in a.jobs:
        with tempfile.TemporaryDirectory() as tmp:
            cmd = [sys.executable, "-m", "escvs_ros.cli.tune", a.config, "--out", tmp, "--trials", str(a.trials),
                   "--jobs", str(jobs), "--duration", str(a.duration), "--n-scenarios", str(a.scenarios),
                   "--no-progress"]
            t0 = time.perf_counter()
            r = subprocess.run(cmd, capture_output=True, text=True)
            wall = time.perf_counter() - t0
            if r.returncode not in (0, 1):
                sys.exit(f"escvs-tune failed ({r.returncode}): {r.stderr.strip()}")
            st = optuna.load_study(study_name=f"escvs-{Path(a.config).stem}-tail", storage=f"sqlite:///{tmp}/study.db")
            sims = [t.user_attrs["wall_s"] for t in st.trials if "wall_s" in t.user_attrs]
            states: dict[str, int] = {}
            for t in st.trials:
                states[t.state.name.lower()] = states.get(t.state.name.lower(), 0) + 1
            print(f"{jobs:>4} {wall:>15.1f} {wall / len(st.trials):>14.2f} {statistics.median(sims):>26.2f} "
                  f"{', '.join(f'{k} {v}' for k, v in states.items()):>24}")


if __name__ == "__main__":
    main()
