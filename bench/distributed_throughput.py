#!/usr/bin/env python3
# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Throughput of the distributed paths against the local ones, in one run on this machine.

Tuning (trials/s): escvs-tune ``--jobs 1`` and ``--jobs 2`` on the default SQLite storage, then
1 and 2 independent escvs-tune workers (``--until-complete``) on a throwaway PostgreSQL server.
Verification (runs/s): escvs-verify ``--jobs 1`` and ``--jobs 2``, then ``--scheduler`` on a
throwaway dask scheduler with 1 and 2 worker processes. The servers are those of the tests
(``test/support/servers.py``), started and stopped here.

trials/s is counted over the optimisation (first trial start to last trial end, from the study),
runs/s over escvs-verify's own "runs in X s wall" (with --jobs 2 that includes starting the
worker pool, as every escvs-verify call does; the dask workers are warmed up first, as a
long-lived cluster is); the process wall (start-up, report) is shown too. Usage (from the
repository root, with the project's environment):
    python bench/distributed_throughput.py [--trials 8] [--duration 20] [--scenarios 4]
                                           [--runs 48] [--run-duration 30]
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "test"))

from support.servers import DaskCluster, PostgresServer, child_env, pg_bindir  # noqa: E402

STUDY = "bench"
#: A narrow box around the quadcopter config's gains: every trial runs its whole batch (none is
#: pruned or diverges), so every path does the same work per trial.
SPACE = """params:
  k: {low: 3.9, high: 4.0, log: true}
  omega: {low: 24.9, high: 25.1}
  e: {low: 3.98, high: 4.02}
"""
REGION = """count: {count}
method: random
seed: 4
include_nominal: false
region: {{q0: {{rotation: uniform}}, omega0: {{ball: 0.05}}}}
duration_s: {duration}
criteria: {{below: 0.3, stay_to_end: false}}
target_pass_rate: 0.5
"""


def _run(cmds: list[list[str]]) -> tuple[float, list[subprocess.CompletedProcess]]:
    """Start ``cmds`` at once; their process wall time and results."""
    t0 = time.perf_counter()
    procs = [subprocess.Popen(c, cwd=REPO, env=child_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for c in cmds]
    outs = [p.communicate() for p in procs]
    wall = time.perf_counter() - t0
    res = [subprocess.CompletedProcess(c, p.returncode, o, e) for c, p, (o, e) in zip(cmds, procs, outs)]
    for r in res:
        if r.returncode not in (0, 1, 4, 5):
            sys.exit(f"failed ({r.returncode}): {' '.join(r.args)}\n{r.stderr.strip()[-2000:]}")
    return wall, res


def _trial_rate(storage: str) -> tuple[int, float]:
    """COMPLETE trials of the study and their rate over first start .. last end [1/s]."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    done = [t for t in optuna.load_study(study_name=STUDY, storage=storage).trials
            if t.state == optuna.trial.TrialState.COMPLETE]
    span = (max(t.datetime_complete for t in done) - min(t.datetime_start for t in done)).total_seconds()
    return len(done), len(done) / span


def tuning(a: argparse.Namespace, tmp: Path) -> None:
    space = tmp / "space.yaml"
    space.write_text(SPACE)
    base = [sys.executable, "-m", "escvs_ros.cli.tune", a.config, "--study", STUDY, "--duration", str(a.duration),
            "--n-scenarios", str(a.scenarios), "--space", str(space), "--no-progress"]
    print(f"\ntuning: {a.config}, {a.trials} trials of {a.scenarios} runs of {a.duration:g} s")
    print(f"{'path':<34} {'complete':>8} {'trials/s':>9} {'process wall [s]':>17}")
    for jobs in (1, 2):
        out = tmp / f"tune_jobs{jobs}"
        wall, _ = _run([[*base, "--out", str(out), "--trials", str(a.trials), "--jobs", str(jobs)]])
        n, rate = _trial_rate(f"sqlite:///{out / 'study.db'}")
        print(f"{f'local --jobs {jobs} (SQLite)':<34} {n:>8} {rate:>9.2f} {wall:>17.1f}", flush=True)
    bindir = pg_bindir()
    if bindir is None:
        print("PostgreSQL not installed: the worker rows are skipped")
        return
    for n_workers in (1, 2):
        server = PostgresServer(bindir)
        try:
            url = server.start().url()
            wall, _ = _run([[*base, "--out", str(tmp / f"tune_w{n_workers}_{i}"), "--storage", url,
                             "--until-complete", str(a.trials)] for i in range(n_workers)])
            n, rate = _trial_rate(url)
        finally:
            server.close()
        print(f"{f'{n_workers} worker(s) (PostgreSQL)':<34} {n:>8} {rate:>9.2f} {wall:>17.1f}", flush=True)


def _runs_rate(res: subprocess.CompletedProcess) -> tuple[int, float]:
    m = re.search(r"(\d+) runs in ([0-9.]+) s wall", res.stdout)
    assert m, res.stdout
    return int(m.group(1)), int(m.group(1)) / float(m.group(2))


def verification(a: argparse.Namespace, tmp: Path) -> None:
    region = tmp / "region.yaml"
    region.write_text(REGION.format(count=a.runs, duration=a.run_duration))
    base = [sys.executable, "-m", "escvs_ros.cli.verify", "config/satellite.yaml", "--region", str(region),
            "--no-progress", "--no-plots"]
    print(f"\nverification: config/satellite.yaml, {a.runs} runs of {a.run_duration:g} s")
    print(f"{'path':<34} {'runs':>8} {'runs/s':>9} {'process wall [s]':>17}")
    for jobs in (1, 2):
        wall, (res,) = _run([[*base, "--out", str(tmp / f"verify_jobs{jobs}"), "--jobs", str(jobs)]])
        n, rate = _runs_rate(res)
        print(f"{f'local --jobs {jobs}':<34} {n:>8} {rate:>9.2f} {wall:>17.1f}", flush=True)
    warm = tmp / "warm.yaml"
    warm.write_text(REGION.format(count=2 * 2, duration=1.0))
    for n_workers in (1, 2):
        cluster = DaskCluster(n_workers)
        try:
            # a long-lived cluster is warm: its workers have imported escvs_ros and loaded the kernels
            _run([[*base[:5], str(warm), "--no-progress", "--no-plots", "--out", str(tmp / f"warm{n_workers}"),
                   "--scheduler", cluster.address]])
            wall, (res,) = _run([[*base, "--out", str(tmp / f"verify_dask{n_workers}"), "--scheduler",
                                  cluster.address]])
        finally:
            cluster.close()
        n, rate = _runs_rate(res)
        print(f"{f'dask, {n_workers} worker(s)':<34} {n:>8} {rate:>9.2f} {wall:>17.1f}", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default="config/quad.yaml")
    ap.add_argument("--trials", type=int, default=8)
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--scenarios", type=int, default=4)
    ap.add_argument("--runs", type=int, default=48)
    ap.add_argument("--run-duration", type=float, default=30.0)
    a = ap.parse_args()
    with open("/proc/loadavg") as f:
        print(f"load average at start: {' '.join(f.read().split()[:3])}")
    with tempfile.TemporaryDirectory(prefix="escvs_bench_dist_") as tmp:
        tuning(a, Path(tmp))
        verification(a, Path(tmp))


if __name__ == "__main__":
    main()
