# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Speed of the offline closed loop on MuJoCo plants (prints figures, asserts nothing).

For the MuJoCo quadcopter and satellite (RK4 at the config's dt), in the same run:

* ``mj_step`` alone in a C loop (``mujoco.rollout``, no control), and in a Python loop;
* the closed loop of :mod:`escvs_ros.offline.mujoco_loop` (law, guard, delay, noise, J,
  ``mj_step`` + ``mj_kinematics``), loop time only and the whole ``simulate()`` call;
* the numba plant of the same body (``config/quad.yaml`` / ``config/satellite.yaml``,
  :func:`escvs_ros.offline.sim.simulate`);

then ratios (closed loop / rollout, closed loop / numba plant), and a batch of runs in 1 and 2
threads and in 2 processes.

    python bench/bench_mujoco_offline.py [--duration S] [--repeat N] [--batch N]

Each figure is the best of ``--repeat`` interleaved measurements (on a shared machine the load
only ever slows a measurement down).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from escvs_ros.offline import mujoco_loop  # noqa: E402
from escvs_ros.offline.sim import Experiment, simulate, simulate_batch  # noqa: E402

CASES = (("quadcopter", "mujoco_quad.yaml", "quad.yaml"), ("satellite", "mujoco_satellite.yaml", "satellite.yaml"))


def rollout_rate(plant, n: int) -> float:
    """Steps/s of mj_step in MuJoCo's C rollout loop (no control)."""
    import mujoco
    from mujoco import rollout

    m, d = plant.model, plant.data
    state = np.zeros((1, mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_FULLPHYSICS)))
    mujoco.mj_getState(m, d, state[0], mujoco.mjtState.mjSTATE_FULLPHYSICS)
    rollout.rollout(m, d, state, nstep=100)
    t0 = time.perf_counter()
    rollout.rollout(m, d, state, nstep=n)
    return n / (time.perf_counter() - t0)


def python_rate(plant, n: int) -> float:
    """Steps/s of a Python loop calling only mj_step."""
    import mujoco

    m, d = plant.model, plant.data
    t0 = time.perf_counter()
    for _ in range(n):
        mujoco.mj_step(m, d)
    return n / (time.perf_counter() - t0)


def loop_rate(exp: Experiment) -> tuple[float, float]:
    """(steps/s of the compiled loop alone, steps/s of the whole simulate() call)."""
    simulate(exp.with_overrides(duration_s=0.01))              # compile / load the cache
    orig = mujoco_loop._mujoco_closed_loop
    spent = [0.0]

    def timed(*a):
        t = time.perf_counter()
        out = orig(*a)
        spent[0] += time.perf_counter() - t
        return out

    mujoco_loop._mujoco_closed_loop = timed
    try:
        t0 = time.perf_counter()
        r = simulate(exp)
        total = time.perf_counter() - t0
    finally:
        mujoco_loop._mujoco_closed_loop = orig
    assert r.completed, r.error
    return exp.n_steps / spent[0], exp.n_steps / total


def _one(args: tuple[str, float, int]) -> int:
    cfg, dur, seed = args
    exp = Experiment.from_files([cfg], duration_s=dur, delay_s=0.002, noise_std=1e-4)
    return int(simulate_batch(exp, [seed], record_every=10).status[0])


def batch_rates(cfg: Path, dur: float, runs: int) -> dict[str, float]:
    """Steps/s over a batch of ``runs`` runs: threads 1 and 2, processes 2."""
    exp = Experiment.from_files([cfg], duration_s=dur, delay_s=0.002, noise_std=1e-4)
    seeds = list(range(runs))
    out = {}
    orig = mujoco_loop.workers
    for n in (1, 2):
        mujoco_loop.workers = lambda r, n=n: n     # noqa: E731
        try:
            t0, c0 = time.perf_counter(), time.process_time()
            b = simulate_batch(exp, seeds, record_every=10)
            wall = time.perf_counter() - t0
            out[f"threads {n}"] = runs * exp.n_steps / wall
            out[f"threads {n} CPU/wall"] = (time.process_time() - c0) / wall
        finally:
            mujoco_loop.workers = orig
        assert not b.status.any()
    with ProcessPoolExecutor(max_workers=2) as pool:
        list(pool.map(_one, [(str(cfg), 0.01, 0)] * 2))      # start and warm the workers
        t0 = time.perf_counter()
        list(pool.map(_one, [(str(cfg), dur, s) for s in seeds]))
        out["processes 2"] = runs * exp.n_steps / (time.perf_counter() - t0)
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--duration", type=float, default=10.0, help="run length [s] (default 10)")
    ap.add_argument("--repeat", type=int, default=3, help="measurements per figure, best kept (default 3)")
    ap.add_argument("--batch", type=int, default=16, help="runs in the batch measurement (default 16; 0: skip)")
    ap.add_argument("--batch-duration", type=float, default=5.0, help="run length in the batch [s]")
    a = ap.parse_args()
    print(f"load average {os.getloadavg()[0]:.1f}, {os.cpu_count()} cores; {a.duration:g} s runs, best of {a.repeat}")
    for name, mcfg, pcfg in CASES:
        mexp = Experiment.from_files([ROOT / "config" / mcfg], duration_s=a.duration, delay_s=0.002, noise_std=1e-4)
        pexp = Experiment.from_files([ROOT / "config" / pcfg], duration_s=a.duration, delay_s=0.002, noise_std=1e-4)
        n = mexp.n_steps
        simulate(pexp.with_overrides(duration_s=0.01))
        best = {"roll": 0.0, "py": 0.0, "loop": 0.0, "whole": 0.0, "numba": 0.0}
        for _ in range(a.repeat):       # interleaved, best of N: a busy machine only slows a measurement
            best["roll"] = max(best["roll"], rollout_rate(mexp.plant(), n))
            best["py"] = max(best["py"], python_rate(mexp.plant(), n))
            lr, wr = loop_rate(mexp)
            best["loop"], best["whole"] = max(best["loop"], lr), max(best["whole"], wr)
            t0 = time.perf_counter()
            simulate(pexp)
            best["numba"] = max(best["numba"], n / (time.perf_counter() - t0))
        roll, py, loop, whole, numba_plant = (best[k] for k in ("roll", "py", "loop", "whole", "numba"))
        print(f"{name}: steps/s  mj_step C rollout {roll:,.0f} | mj_step Python loop {py:,.0f} | "
              f"closed loop (loop) {loop:,.0f} | simulate() {whole:,.0f} | numba plant simulate() {numba_plant:,.0f}")
        print(f"{name}: rollout / closed loop = {roll / loop:.2f}x; numba plant / MuJoCo closed loop = "
              f"{numba_plant / whole:.1f}x (simulate() to simulate())")
        if a.batch:
            rates = batch_rates(ROOT / "config" / mcfg, a.batch_duration, a.batch)
            print(f"{name}: batch of {a.batch} x {a.batch_duration:g} s, steps/s: "
                  + ", ".join(f"{k} {v:,.2f}" if "CPU" in k else f"{k} {v:,.0f}" for k, v in rates.items()))


if __name__ == "__main__":
    main()
