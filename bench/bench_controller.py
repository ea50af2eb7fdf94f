#!/usr/bin/env python3
# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Controller timing in real time, against a bare rclpy timer in the same run.

For each rate (1 kHz, 2 kHz) the controller (config/quad.yaml, trigger=timer), a bare timer
node (bench/bare_timer.py, same executor) and two bare timers that also receive J (the
controller's shape with no work: a raw J subscription whose executor callback stores the value,
and one taken at each tick from a subscription no executor spins) run as separate processes
while a probe in this process publishes J at 1 kHz and records the four command streams for
--window seconds. Printed: achieved rate, period p50/p99 and CPU of each, and the controller's
ratios to each (goal against the bare timer: rate >= 97 %, CPU <= 1.3x; the bare timers with J
separate the cost of receiving J at all from the controller's own work). Then the J -> command
latency between processes with trigger=measurement (probe publishes J, the controller answers
each one): p50/p99.

Usage: python bench/bench_controller.py [--window 8] [--domain-id 88] [--rates 1000,2000] [--refs bare,bare_j,bare_take]
DDS stays on loopback (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST is forced).
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parent.parent
CLK_TCK = os.sysconf("SC_CLK_TCK")
#: Reference nodes (bench/bare_timer.py arguments after RATE_HZ TOPIC): none receives J; J by an
#: executor callback; J taken at each tick.
REF_ARGS: dict[str, tuple[str, ...]] = {"bare": (), "bare_j": ("J",), "bare_take": ("J", "take")}
LABELS = {"ctrl": "controller", "bare": "bare timer", "bare_j": "bare+J cb", "bare_take": "bare+J take"}


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of a process [s]."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / CLK_TCK


def stats(stamps_ns: list[int], window_s: float) -> dict:
    import numpy as np

    st = np.array(sorted(stamps_ns), dtype=np.int64)
    per = np.diff(st) / 1e9
    return {"rate_hz": len(st) / window_s, "p50_ms": float(np.percentile(per, 50) * 1e3),
            "p99_ms": float(np.percentile(per, 99) * 1e3)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--window", type=float, default=8.0)
    ap.add_argument("--domain-id", type=int, default=88)
    ap.add_argument("--rates", default="1000,2000")
    ap.add_argument("--refs", default=",".join(REF_ARGS),
                    help=f"reference nodes run beside the controller, from {list(REF_ARGS)} (default: all; "
                         "'bare' alone is the issue's two-node set-up)")
    a = ap.parse_args()
    refs = [r for r in a.refs.split(",") if r]
    if not refs or any(r not in REF_ARGS for r in refs):
        ap.error(f"--refs {a.refs!r}: a comma list from {list(REF_ARGS)}")
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    os.environ["ROS_DOMAIN_ID"] = str(a.domain_id)
    os.environ.setdefault("ROS_LOG_DIR", tempfile.mkdtemp(prefix="escvs_bench_log"))
    os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)
    prof = REPO / "config" / "fastdds_profile.xml"
    if prof.exists():
        os.environ.setdefault("FASTRTPS_DEFAULT_PROFILES_FILE", str(prof))

    import numpy as np
    import rclpy
    from geometry_msgs.msg import WrenchStamped
    from rclpy.experimental import EventsExecutor
    from std_msgs.msg import Float64

    from escvs_ros.ros.qos import COMMAND_MONITOR_QOS, J_QOS

    rclpy.init()
    node = rclpy.create_node("bench_probe")
    ex = EventsExecutor()
    ex.add_node(node)
    jpub = node.create_publisher(Float64, "J", J_QOS)
    got: dict[str, list[int]] = {"ctrl": [], **{k: [] for k in REF_ARGS}}
    recv_wall: list[int] = []

    def stamp_into(key: str) -> Callable[[Any], None]:
        def on_command(m: Any) -> None:
            got[key].append(m.header.stamp.sec * 10**9 + m.header.stamp.nanosec)
            if key == "ctrl":
                recv_wall.append(time.monotonic_ns())
        return on_command

    node.create_subscription(WrenchStamped, "command", stamp_into("ctrl"), COMMAND_MONITOR_QOS)
    for key in REF_ARGS:
        node.create_subscription(WrenchStamped, f"{key}_command", stamp_into(key), COMMAND_MONITOR_QOS)
    py = sys.executable

    def spin_for(seconds: float, j_rate: float = 1000.0) -> None:
        end = time.monotonic() + seconds
        nxt = time.monotonic()
        msg = Float64()
        while time.monotonic() < end:
            now = time.monotonic()
            if now >= nxt:
                msg.data = 0.1
                jpub.publish(msg)
                nxt += 1.0 / j_rate
            ex.spin_once(timeout_sec=max(0.0, min(nxt - time.monotonic(), 0.001)))

    procs = []
    try:
        print(f"{'rate':>6} {'node':<11} {'achieved Hz':>11} {'period p50 ms':>13} {'p99 ms':>8} {'CPU %':>6}")
        for rate in [float(r) for r in a.rates.split(",")]:
            ctrl = subprocess.Popen([py, "-m", "escvs_ros.nodes.controller", "--ros-args", "--params-file",
                                     str(REPO / "config" / "quad.yaml"), "-p", f"rate_hz:={rate}"],
                                    stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            nodes = {"ctrl": ctrl}
            for key in refs:
                nodes[key] = subprocess.Popen([py, str(REPO / "bench" / "bare_timer.py"), str(rate),
                                               f"{key}_command", *REF_ARGS[key]],
                                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            procs = list(nodes.values())
            spin_for(4.0)                               # start-up, discovery, numba cache load
            for v in got.values():
                v.clear()
            c0 = {p.pid: cpu_seconds(p.pid) for p in procs}
            t0 = time.monotonic()
            spin_for(a.window)
            dt = time.monotonic() - t0
            c1 = {p.pid: cpu_seconds(p.pid) for p in procs}
            res = {}
            for key, p in nodes.items():
                s = stats(got[key], dt)
                s["cpu_pct"] = 100.0 * (c1[p.pid] - c0[p.pid]) / dt
                res[key] = s
                print(f"{rate:6.0f} {LABELS[key]:<11} {s['rate_hz']:11.1f} "
                      f"{s['p50_ms']:13.3f} {s['p99_ms']:8.3f} {s['cpu_pct']:6.1f}")
            for ref in refs:
                print(f"{rate:6.0f} ratio controller/{LABELS[ref]}: "
                      f"rate {res['ctrl']['rate_hz'] / res[ref]['rate_hz']:.3f}, "
                      f"p99 {res['ctrl']['p99_ms'] / res[ref]['p99_ms']:.2f}, "
                      f"CPU {res['ctrl']['cpu_pct'] / max(res[ref]['cpu_pct'], 1e-9):.2f}")
            for p in procs:
                p.send_signal(signal.SIGINT)
            for p in procs:
                p.wait(timeout=10)
            procs = []
        # latency: one command per J
        ctrl = subprocess.Popen([py, "-m", "escvs_ros.nodes.controller", "--ros-args", "--params-file",
                                 str(REPO / "config" / "quad.yaml"), "-p", "trigger:=measurement"],
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        procs = [ctrl]
        spin_for(4.0, 200.0)
        lat = []
        msg = Float64()
        for i in range(3000):
            n0 = len(recv_wall)
            t_send = time.monotonic_ns()
            msg.data = 0.1 + 1e-4 * i
            jpub.publish(msg)
            deadline = time.monotonic() + 0.2
            while len(recv_wall) == n0 and time.monotonic() < deadline:
                ex.spin_once(timeout_sec=0.001)
            if len(recv_wall) > n0:
                lat.append((recv_wall[-1] - t_send) / 1e3)
            time.sleep(0.0005)
        lat_a = np.array(lat)
        print(f"J -> command latency across processes (trigger=measurement, {len(lat)} samples): "
              f"p50 {np.percentile(lat_a, 50):.0f} us, p99 {np.percentile(lat_a, 99):.0f} us")
    finally:
        for p in procs:
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
                try:
                    p.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    p.kill()
        node.destroy_node()
        rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
