# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Lockstep speed over DDS as a multiple of real time, per plant, at the config's dt (1 ms),
beside a bare loop of the same shape measured in the same run.

    python bench/bench_lockstep.py [--duration 5] [--repeat 3] [--domain-id 89]
                                   [--systems quad satellite unicycle] [--full-chain] [--json FILE]

Runs ``escvs-run CONFIG --duration D`` (plant and controller as separate processes) and
``escvs-run CONFIG --duration D --single-process`` (every node in one process, one
EventsExecutor) and prints ``run.realtime_factor`` of each: simulated time per wall time while
the plant is stepping (measured by escvs-run's probe from the first step after t = 0 to the
last sample; process start-up and the start gate at t = 0 are excluded), the median of
``--repeat`` runs, and the run's total wall time including start-up.

Beside each, the bare loop (``bench/bare_lockstep.py``: same processes, same message types,
QoS and executor loop, no physics, no law, no bookkeeping), run alternately with ours so both
see the same machine load; ``bare/ours`` is the ratio of the medians (goal <= 1.5). Last
column: CPU time per step of the plant's process (single: the whole process) from the plant's
summary line, ours and (bare) -- less sensitive to the machine's load than the wall figures.

Targets: 4x across processes, 8x in one process, or within 1.5x of the bare loop. The machine's
load average is printed: on a 2-core machine every other busy process slows the loop down (it
is latency bound: one DDS round trip per step).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
CONFIGS = {"quad": "quad.yaml", "satellite": "satellite.yaml", "unicycle": "unicycle.yaml"}
TARGETS = {"multi": 4.0, "single": 8.0}
#: Goal for the ratio bare loop / ours (same shape, same run).
BARE_RATIO_GOAL = 1.5


def _env(domain_id: int) -> dict[str, str]:
    env = dict(os.environ)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env.setdefault("ROS_LOG_DIR", str(Path(os.environ.get("TMPDIR", "/tmp")) / "escvs_bench_roslog"))
    env["AMENT_PREFIX_PATH"] = os.pathsep.join(
        [sys.prefix] + [p for p in env.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p and p != sys.prefix])
    env["PYTHONPATH"] = os.pathsep.join([str(REPO), *[p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p]])
    env.setdefault("FASTRTPS_DEFAULT_PROFILES_FILE", str(REPO / "config" / "fastdds_profile.xml"))
    return env


def run_once(system: str, mode: str, duration: float, domain_id: int, extra: list[str]) -> dict:
    with tempfile.TemporaryDirectory(prefix="escvs_bench_") as out:
        cmd = [sys.executable, "-m", "escvs_ros.cli.run", str(REPO / "config" / CONFIGS[system]),
               "--duration", str(duration), "--domain-id", str(domain_id), "--quiet", "--out", out, *extra]
        if mode == "single":
            cmd.append("--single-process")
        t0 = time.monotonic()
        p = subprocess.run(cmd, env=_env(domain_id), capture_output=True, text=True, timeout=600)
        total = time.monotonic() - t0
        if p.returncode != 0:
            raise RuntimeError(f"{' '.join(cmd)} failed ({p.returncode}):\n{p.stderr}")
        # the plant's summary line: process CPU per step (single: the whole process)
        logs = p.stderr + "".join(f.read_text() for f in Path(out, "logs").glob("*_sim.stderr"))
    m = json.loads(p.stdout)
    run = m["run"]
    cpu = re.search(r"process CPU (\d+) us per step", logs)
    return {"factor": run["realtime_factor"], "total_s": total, "samples": m["samples"],
            "resends": run["duplicate_samples"]["plant"], "missing": run["missing_samples"],
            "cpu_us_per_step": float(cpu.group(1)) if cpu else None}


def run_bare(mode: str, duration: float, domain_id: int) -> dict:
    """One bare loop (bench/bare_lockstep.py) of ``duration`` simulated seconds."""
    script = str(REPO / "bench" / "bare_lockstep.py")
    steps = int(round(duration / 1e-3))
    env = _env(domain_id)
    ctrl = None
    try:
        if mode == "multi":
            ctrl = subprocess.Popen([sys.executable, script, "controller"], env=env,
                                    stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        p = subprocess.run([sys.executable, script, "plant" if mode == "multi" else "single",
                            "--steps", str(steps)], env=env, capture_output=True, text=True, timeout=300)
    finally:
        if ctrl is not None:
            ctrl.send_signal(signal.SIGINT)
            try:
                ctrl.wait(timeout=10)
            except subprocess.TimeoutExpired:
                ctrl.kill()
                ctrl.wait()
    if p.returncode != 0:
        raise RuntimeError(f"bare loop ({mode}) failed ({p.returncode}):\n{p.stderr}")
    return json.loads(p.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=5.0, help="simulated seconds per run (default 5)")
    ap.add_argument("--repeat", type=int, default=3, help="runs per case (median reported; default 3)")
    ap.add_argument("--domain-id", type=int, default=89)
    ap.add_argument("--systems", nargs="+", default=list(CONFIGS), choices=list(CONFIGS))
    ap.add_argument("--modes", nargs="+", default=["multi", "single"], choices=["multi", "single"])
    ap.add_argument("--full-chain", action="store_true", help="also start identity delay/noise injectors")
    ap.add_argument("--no-bare", action="store_true", help="skip the bare reference loops")
    ap.add_argument("--json", metavar="FILE", help="write the figures as JSON")
    args = ap.parse_args(argv)
    extra = ["--full-chain"] if args.full_chain else []
    print(f"lockstep bench: dt = 1 ms, {args.duration:g} s simulated per run, median of {args.repeat}; "
          f"{os.cpu_count()} CPUs, load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}"
          + (", full chain (identity delay and noise injectors)" if args.full_chain else ""))
    print(f"{'system':<10} {'mode':<7} {'x real time':>12} {'runs':>22} {'bare loop':>10} {'bare/ours':>10} "
          f"{'target':>7} {'total s':>8} {'plant CPU us/step (bare)':>25}")
    rows = []
    for system in args.systems:
        for mode in args.modes:
            runs, bare = [], []
            for _ in range(args.repeat):        # alternate: both see the same load
                if not args.no_bare:
                    bare.append(run_bare(mode, args.duration, args.domain_id))
                runs.append(run_once(system, mode, args.duration, args.domain_id, extra))
            f = [r["factor"] for r in runs]
            med = statistics.median(f)
            bmed = statistics.median(b["factor"] for b in bare) if bare else None
            ratio = bmed / med if bmed else None
            tgt = TARGETS[mode]
            ok = med >= tgt or (ratio is not None and ratio <= BARE_RATIO_GOAL)
            cpu = [r["cpu_us_per_step"] for r in runs if r["cpu_us_per_step"] is not None]
            bcpu = [b["cpu_us_per_step"] for b in bare]
            cpu_s = (f"{statistics.median(cpu):.0f}" if cpu else "-") + \
                (f" ({statistics.median(bcpu):.0f})" if bcpu else "")
            print(f"{system:<10} {mode:<7} {med:>11.2f}x {' '.join(f'{x:.2f}' for x in f):>22} "
                  f"{(f'{bmed:.2f}x' if bmed else '-'):>10} {(f'{ratio:.2f}' if ratio else '-'):>10} "
                  f"{'ok' if ok else 'below':>7} {statistics.median(r['total_s'] for r in runs):>8.1f} "
                  f"{cpu_s:>25}", flush=True)
            rows.append({"system": system, "mode": mode, "median_factor": med, "factors": f,
                         "target": tgt, "runs": runs, "bare_median_factor": bmed,
                         "bare_factors": [b["factor"] for b in bare], "bare_over_ours": ratio})
    print(f"load average at the end {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    if args.json:
        Path(args.json).write_text(json.dumps({"duration_s": args.duration, "rows": rows,
                                               "loadavg_end": os.getloadavg()}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
