#!/usr/bin/env python3
# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Offline simulator speed: closed-loop steps per second, single run and a 100-seed batch.

Goal (issue 2): a 200 s run at dt = 1 ms in under 4 s (50k steps/s); the 100-seed batch at
2M run-steps/s or better. Usage: python bench/bench_sim.py [--duration 200] [--seeds 100]
"""

from __future__ import annotations

import argparse
import time

from escvs_ros.offline.sim import Experiment, simulate, simulate_batch

CONFIGS = {"satellite": "config/satellite.yaml", "quadcopter": "config/quad.yaml", "unicycle": "config/unicycle.yaml"}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--duration", type=float, default=200.0)
    ap.add_argument("--seeds", type=int, default=100)
    a = ap.parse_args()
    print(f"{'plant':<11} {'single run':>22} {f'batch of {a.seeds} seeds':>30}")
    for name, path in CONFIGS.items():
        exp = Experiment.from_files(path, duration_s=a.duration, noise_std=0.01)
        simulate(exp.with_overrides(duration_s=0.01))                  # compile/load cache
        simulate_batch(exp.with_overrides(duration_s=0.01), [0, 1])
        t0 = time.perf_counter()
        simulate(exp)
        t1 = time.perf_counter()
        simulate_batch(exp, range(a.seeds), record_every=10)
        t2 = time.perf_counter()
        n = exp.n_steps
        print(f"{name:<11} {n / (t1 - t0) / 1e6:6.2f} M steps/s ({t1 - t0:5.2f} s)   "
              f"{a.seeds * n / (t2 - t1) / 1e6:6.2f} M run-steps/s ({t2 - t1:5.2f} s)")


if __name__ == "__main__":
    main()
