"""Lockstep speed over DDS as a multiple of real time, per plant, at the config's dt (1 ms).

    python bench/bench_lockstep.py [--duration 5] [--repeat 3] [--domain-id 89]
                                   [--systems quad satellite unicycle] [--full-chain] [--json FILE]

Runs ``escvs-run CONFIG --duration D`` (plant and controller as separate processes) and
``escvs-run CONFIG --duration D --single-process`` (every node in one process, one
EventsExecutor) and prints ``run.realtime_factor`` of each: simulated time per wall time while
the plant is stepping (measured by escvs-run's probe from the first step after t = 0 to the
last sample; process start-up and the start gate at t = 0 are excluded), the median of
``--repeat`` runs, and the run's total wall time including start-up.

Targets: 5x across processes, 10x in one process. The machine's load average is printed: on a
2-core machine every other busy process slows the loop down (it is latency bound: one DDS
round trip per step).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
CONFIGS = {"quad": "quad.yaml", "satellite": "satellite.yaml", "unicycle": "unicycle.yaml"}
TARGETS = {"multi": 5.0, "single": 10.0}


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
    cmd = [sys.executable, "-m", "escvs_ros.cli.run", str(REPO / "config" / CONFIGS[system]),
           "--duration", str(duration), "--domain-id", str(domain_id), "--quiet", *extra]
    if mode == "single":
        cmd.append("--single-process")
    t0 = time.monotonic()
    p = subprocess.run(cmd, env=_env(domain_id), capture_output=True, text=True, timeout=600)
    total = time.monotonic() - t0
    if p.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed ({p.returncode}):\n{p.stderr}")
    m = json.loads(p.stdout)
    run = m["run"]
    return {"factor": run["realtime_factor"], "total_s": total, "samples": m["samples"],
            "resends": run["duplicate_samples"]["plant"], "missing": run["missing_samples"]}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=5.0, help="simulated seconds per run (default 5)")
    ap.add_argument("--repeat", type=int, default=3, help="runs per case (median reported; default 3)")
    ap.add_argument("--domain-id", type=int, default=89)
    ap.add_argument("--systems", nargs="+", default=list(CONFIGS), choices=list(CONFIGS))
    ap.add_argument("--modes", nargs="+", default=["multi", "single"], choices=["multi", "single"])
    ap.add_argument("--full-chain", action="store_true", help="also start identity delay/noise injectors")
    ap.add_argument("--json", metavar="FILE", help="write the figures as JSON")
    args = ap.parse_args(argv)
    extra = ["--full-chain"] if args.full_chain else []
    print(f"lockstep bench: dt = 1 ms, {args.duration:g} s simulated per run, median of {args.repeat}; "
          f"{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f}"
          + (", full chain (identity delay and noise injectors)" if args.full_chain else ""))
    print(f"{'system':<10} {'mode':<7} {'x real time':>12} {'runs':>24} {'target':>7} {'total s':>8}")
    rows = []
    for system in args.systems:
        for mode in args.modes:
            runs = [run_once(system, mode, args.duration, args.domain_id, extra) for _ in range(args.repeat)]
            f = [r["factor"] for r in runs]
            med = statistics.median(f)
            tgt = TARGETS[mode]
            print(f"{system:<10} {mode:<7} {med:>11.2f}x {' '.join(f'{x:.2f}' for x in f):>24} "
                  f"{'ok' if med >= tgt else 'below':>7} {statistics.median(r['total_s'] for r in runs):>8.1f}",
                  flush=True)
            rows.append({"system": system, "mode": mode, "median_factor": med, "factors": f,
                         "target": tgt, "runs": runs})
    print(f"load average at the end {os.getloadavg()[0]:.2f}")
    if args.json:
        Path(args.json).write_text(json.dumps({"duration_s": args.duration, "rows": rows}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
