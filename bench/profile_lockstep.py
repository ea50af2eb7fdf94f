#!/usr/bin/env python3
# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Per-step cost breakdown of the lockstep loop, sampled with py-spy.

    python bench/profile_lockstep.py [--config config/quad.yaml] [--mode single|multi]
                                     [--duration 20] [--rate 400] [--domain-id 89]

Starts ``escvs-run CONFIG --duration D`` (``--single-process`` for ``single``); from the plant's
``lockstep: started`` log line to its ``lockstep: done`` line it samples the process(es) doing
the work (single: escvs-run itself; multi: the plant and the controller processes) with
``py-spy record --pid`` and sorts every sample into a cost category by the innermost frame it
recognises. Printed per process: the CPU time per step over that window (/proc, all threads)
and each category's share of the samples, with that share of the CPU time per step (an
approximation: the CPU of Fast DDS's own threads is spread over the categories, and on a
loaded machine a runnable-but-waiting thread also counts as busy for py-spy).

py-spy (requirements-dev.txt) keeps only samples in which a Python thread is running (not
idle in the executor's wait). Sampling slows the process down a little.
"""

from __future__ import annotations

import argparse
import collections
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / "bench"))

from bench_lockstep import _env  # noqa: E402

CLK_TCK = os.sysconf("SC_CLK_TCK")

#: Samples with this frame anywhere in the stack: rclpy's own /clock subscription (sim time).
OUTER_NAME, OUTER = "rclpy /clock callback (TimeSource)", re.compile(r"^TimeSource\.")
#: (category, frame pattern), innermost match wins; checked from the leaf frame outwards.
CATEGORIES = (
    ("rclpy publish (serialize + DDS write)", re.compile(r"^Publisher\.publish ")),
    ("rclpy clock read (Clock.now)", re.compile(r"^(Clock\.now|ROSClock|Time\.)")),
    ("message objects (rosidl Python)",
     re.compile(r"\((sensor_msgs|geometry_msgs|std_msgs|rosgraph_msgs|builtin_interfaces)/msg/")),
    ("controller: law kernel", re.compile(r"^(EscVsLaw\.step|law_step)")),
    ("controller: guard + health bookkeeping",
     re.compile(r"^(GuardedLaw|InputGuard|HealthMonitor|ControllerNode\._log_events)")),
    ("controller: ~/state values + batch", re.compile(r"^ControllerNode\.(_state_values|_flush_batch)")),
    ("controller: callback + command encode",
     re.compile(r"^(ControllerNode\.|StampedCommandCdr|read_float64|JointStateCdr)")),
    ("plant: RK4 step", re.compile(r"^Plant\.step")),
    ("plant: objective + encode + publish logic",
     re.compile(r"^(PlantNode\._publish|TelemetryMixin\.|LockstepMixin\._publish|JointStateCdr)")),
    ("plant: command callback + handshake",
     re.compile(r"^(PlantNode\.|LockstepMixin\.|RealtimeMixin\.|CommandCdr)")),
    ("escvs-run probe", re.compile(r"^Probe\.")),
    ("executor loop (C++: wait, take, dispatch)",
     re.compile(r"^(_spin|run_nodes|spin_until_future_complete|spin_once) ")),
)


def cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / CLK_TCK


def children(pid: int) -> list[int]:
    out = []
    for task in Path(f"/proc/{pid}/task").iterdir():
        try:
            out += [int(x) for x in (task / "children").read_text().split()]
        except OSError:
            pass
    return out


def cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
    except OSError:
        return ""


def categorize(raw_file: Path) -> tuple[collections.Counter, int]:
    cats: collections.Counter = collections.Counter()
    total = 0
    for line in raw_file.read_text().splitlines():
        stack, n = line.rsplit(" ", 1)
        n = int(n)
        total += n
        frames = stack.split(";")
        if any(OUTER.search(fr) for fr in frames):      # rclpy's /clock reader, whatever it calls
            cats[OUTER_NAME] += n
            continue
        for fr in reversed(frames):
            hit = next((name for name, pat in CATEGORIES if pat.search(fr)), None)
            if hit:
                cats[hit] += n
                break
        else:
            cats["other"] += n
    return cats, total


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=str(REPO / "config" / "quad.yaml"))
    ap.add_argument("--mode", choices=["single", "multi"], default="single")
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--rate", type=int, default=400)
    ap.add_argument("--domain-id", type=int, default=89)
    ap.add_argument("--keep", metavar="DIR", help="keep the py-spy raw stacks (collapsed format) in DIR")
    a = ap.parse_args(argv)
    pyspy = shutil.which("py-spy", path=str(Path(sys.executable).parent)) or shutil.which("py-spy")
    if not pyspy:
        print("error: py-spy not found (pip install -r requirements-dev.txt)", file=sys.stderr)
        return 2
    tmp = Path(tempfile.mkdtemp(prefix="escvs_prof_"))
    err = open(tmp / "run.stderr", "w")
    cmd = [sys.executable, "-m", "escvs_ros.cli.run", a.config, "--duration", str(a.duration),
           "--domain-id", str(a.domain_id), "--out", str(tmp / "out")]
    if a.mode == "single":
        cmd.append("--single-process")
    run = subprocess.Popen(cmd, env=_env(a.domain_id), stdout=subprocess.DEVNULL, stderr=err)
    procs = []
    log = None
    try:
        end = time.monotonic() + 120
        targets: dict[str, int] = {}
        # attach when the plant logs "lockstep: started", stop sampling at "lockstep: done"
        while time.monotonic() < end and run.poll() is None:
            if a.mode == "multi":
                for c in children(run.pid):
                    cl = cmdline(c)
                    if "plant_sims.nodes" in cl:
                        targets["plant"] = c
                    elif "escvs_ros.nodes.controller" in cl:
                        targets["controller"] = c
                logs = tmp / "out" / "logs"
                found = sorted(logs.glob("*_sim.stderr")) if logs.exists() else []
                log = found[0] if found else None
            else:
                targets = {"escvs-run (all nodes)": run.pid}
                log = tmp / "run.stderr"
            text = log.read_text() if log is not None and log.exists() else ""
            if not procs and "lockstep: started" in text:
                for name, pid in targets.items():
                    out = tmp / f"{name.split()[0]}.raw"
                    procs.append((name, pid, out, cpu_seconds(pid),
                                  subprocess.Popen([pyspy, "record", "-r", str(a.rate), "-f", "raw", "-d", "600",
                                                    "-o", str(out), "--pid", str(pid)],
                                                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)))
            if procs and "lockstep: done" in text:
                break
            time.sleep(0.02)
        cpu = {name: cpu_seconds(pid) - c0 for name, pid, _, c0, _ in procs}
        for p in procs:
            p[4].send_signal(signal.SIGINT)
        for p in procs:
            p[4].wait(timeout=30)
        run.wait(timeout=600)
    finally:
        if run.poll() is None:
            run.terminate()
            run.wait()
        err.close()
    text = log.read_text() if log is not None and log.exists() else ""
    m = re.search(r"lockstep: done, (\d+) steps = \S+ s of simulated time in ([\d.]+) s wall", text)
    if not m or not procs:
        print(f"error: no 'lockstep: started/done' lines in {log}", file=sys.stderr)
        return 1
    steps, wall = int(m.group(1)), float(m.group(2))
    print(f"profile: {Path(a.config).name}, {a.mode} process, py-spy at {a.rate} Hz over the whole run "
          f"({steps} steps in {wall:.2f} s = {steps / 1000 / wall:.2f}x real time while sampled); "
          f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    for name, _pid, out, _, _ in procs:
        cats, total = categorize(out)
        us = cpu[name] / steps * 1e6
        print(f"\n{name}: CPU {cpu[name]:.2f} s = {us:.0f} us per step (all threads); {total} samples")
        for cat, n in cats.most_common():
            print(f"  {100 * n / total:5.1f} %  {us * n / total:6.1f} us  {cat}")
    if a.keep:
        Path(a.keep).mkdir(parents=True, exist_ok=True)
        for _, _, out, _, _ in procs:
            shutil.copy(out, Path(a.keep) / out.name)
    shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
