# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Recorder and bag-analysis benchmark.

    python bench/bench_recorder.py [--seconds 20] [--rate 1000] [--domain-id 96]
                                   [--analysis-duration 200] [--skip-record] [--skip-analysis]
                                   [--json FILE]

1. Recording: a publisher process sends, at ``--rate`` each, J_true, J_delayed, J (Float64),
   command (WrenchStamped), escvs_controller/state (JointState, 12 entries),
   quadcopter_sim/state (JointState, 6), odom (Odometry) and /clock -- 8 topics, 8 kHz at 1 kHz --
   to the ``recorder`` node (separate process, MCAP). For each publisher QoS (the project's
   keep_last(10) and keep_last(1000)) and each timestamp mode (reception time; sim time from
   /clock), it prints messages published vs recorded per topic and the recorder's CPU (user +
   sys from /proc over the publishing window, % of one core).
2. Analysis: a 200 s, 1 kHz quadcopter run (escvs_ros.offline.sim.simulate) written as a bag in the
   ros2-bag-record layout (test/support/bags.py; 8 topics, 1.6 M messages), then
   ``analyze_bag`` (all metrics) timed for MCAP and sqlite3, plus the plots and the CSV export.

Every ROS process: ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, its own ROS_DOMAIN_ID (default 96),
ROS_LOG_DIR in a temporary directory. Processes are stopped by PID.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "test"))

PUBLISHER = r'''
import json, sys, time
import rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, HistoryPolicy, DurabilityPolicy
from std_msgs.msg import Float64
from sensor_msgs.msg import JointState
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from rclpy.duration import Duration
seconds, rate, depth = float(sys.argv[1]), float(sys.argv[2]), int(sys.argv[3])
rclpy.init()
n = Node("bench_publisher")
q = QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST,
               durability=DurabilityPolicy.VOLATILE)
topics = {"J_true": Float64, "J_delayed": Float64, "J": Float64, "command": WrenchStamped,
          "escvs_controller/state": JointState, "quadcopter_sim/state": JointState, "odom": Odometry}
pubs = {t: n.create_publisher(c, t, q) for t, c in topics.items()}
clock = n.create_publisher(Clock, "/clock",
                           QoSProfile(depth=max(1, depth // 10), reliability=ReliabilityPolicy.RELIABLE))
allp = list(pubs.values()) + [clock]
t_end = time.monotonic() + 30.0
while time.monotonic() < t_end and any(p.get_subscription_count() < 1 for p in allp):
    time.sleep(0.05)
time.sleep(1.0)
f = Float64(); c = WrenchStamped(); s = JointState(); p = JointState(); o = Odometry(); ck = Clock()
s.name = (["J_used", "J_filtered", "uhat", "h", "phase", "flags"] + [f"u.torque.{a}" for a in "xyz"]
          + [f"cmd.torque.{a}" for a in "xyz"])
p.name = ["psi", "theta", "phi", "p", "q", "r"]
o.header.frame_id = "world"; o.child_frame_id = "base_link"; c.header.frame_id = "base_link"
count = {t: 0 for t in list(topics) + ["/clock"]}
print("START", time.monotonic(), flush=True)
n_steps = int(seconds * rate)
t0 = time.monotonic()
k = 0
while k < n_steps:
    sec, ns = divmod(k * 1_000_000, 1_000_000_000)
    ck.clock.sec, ck.clock.nanosec = sec, ns; clock.publish(ck); count["/clock"] += 1
    f.data = float(k)
    for t in ("J_true", "J_delayed", "J"):
        pubs[t].publish(f); count[t] += 1
    c.header.stamp.sec, c.header.stamp.nanosec = sec, ns; c.wrench.torque.x = float(k)
    pubs["command"].publish(c); count["command"] += 1
    s.header.stamp = c.header.stamp; s.position = [float(k)] * 12
    pubs["escvs_controller/state"].publish(s); count["escvs_controller/state"] += 1
    p.header.stamp = c.header.stamp; p.position = [float(k)] * 6
    pubs["quadcopter_sim/state"].publish(p); count["quadcopter_sim/state"] += 1
    o.header.stamp = c.header.stamp; pubs["odom"].publish(o); count["odom"] += 1
    k += 1
    d = t0 + k / rate - time.monotonic()
    if d > 0:
        time.sleep(d)
    elif d < -0.002:                      # behind: skip, like an rcl timer (no catch-up burst)
        t0 = time.monotonic() - k / rate
print("END", time.monotonic(), flush=True)
for pb in allp:
    pb.wait_for_all_acked(Duration(seconds=5.0))
print("COUNTS", json.dumps(count), flush=True)
time.sleep(0.5)
'''


def ros_env(domain_id: int, log_dir: str) -> dict[str, str]:
    env = dict(os.environ)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env["ROS_LOG_DIR"] = log_dir
    env["AMENT_PREFIX_PATH"] = os.pathsep.join(
        [sys.prefix] + [p for p in env.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p and p != sys.prefix])
    env["PYTHONPATH"] = os.pathsep.join([str(REPO), *[p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p]])
    env.setdefault("FASTRTPS_DEFAULT_PROFILES_FILE", str(REPO / "config" / "fastdds_profile.xml"))
    env["PYTHONUNBUFFERED"] = "1"
    return env


def _cpu_ticks(pid: int) -> int:
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return int(fields[11]) + int(fields[12])          # utime + stime


def _stop(p: subprocess.Popen, timeout: float = 10.0) -> int | None:
    for sig, wait in ((signal.SIGINT, timeout), (signal.SIGTERM, 3.0), (signal.SIGKILL, 3.0)):
        if p.poll() is not None:
            break
        p.send_signal(sig)
        try:
            return p.wait(timeout=wait)
        except subprocess.TimeoutExpired:
            continue
    return p.poll()


def record_once(tmp: Path, domain: int, seconds: float, rate: float, depth: int, sim_time: bool) -> dict:
    from escvs_ros.analysis import bag_analysis as ba

    env = ros_env(domain, str(tmp / "roslog"))
    name = f"bag_d{depth}_{'sim' if sim_time else 'recv'}"
    rec = subprocess.Popen([sys.executable, "-m", "escvs_ros.nodes.recorder", "--ros-args",
                            "-p", f"output_dir:={tmp}", "-p", f"bag_name:={name}",
                            "-p", f"use_sim_time:={'true' if sim_time else 'false'}"],
                           env=env, stdout=subprocess.DEVNULL, stderr=open(tmp / f"{name}.stderr", "wb"))
    pub = subprocess.Popen([sys.executable, "-c", PUBLISHER, str(seconds), str(rate), str(depth)], env=env,
                           stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    try:
        line = pub.stdout.readline()
        if not line.startswith("START"):
            raise RuntimeError(f"publisher did not start: {line!r}")
        c0, w0 = _cpu_ticks(rec.pid), time.monotonic()
        line = pub.stdout.readline()
        c1, w1 = _cpu_ticks(rec.pid), time.monotonic()
        counts = {}
        for line in pub.stdout:
            if line.startswith("COUNTS"):
                counts = json.loads(line.split(" ", 1)[1])
        pub.wait(timeout=30)
    finally:
        _stop(pub)
        time.sleep(0.3)
        _stop(rec)
    hz = os.sysconf("SC_CLK_TCK")
    cpu = 100.0 * (c1 - c0) / hz / (w1 - w0)
    reader = ba.BagReader(tmp / name)
    got = {t.lstrip("/"): ti.count for t, ti in reader.topics.items()}
    lost = json.loads(reader.custom_data.get("escvs_recorder_lost", "{}"))
    topics = {t if t == "/clock" else t: None for t in counts}
    rows = {t: {"published": counts[t], "recorded": got.get(t.lstrip("/"), 0)} for t in topics}
    # in sim-time mode, check the stamps: message k of J_true must be at k ms
    stamps_ok = None
    if sim_time:
        td = ba.read_topics(reader, ["/J_true"])["/J_true"]
        stamps_ok = bool((td.log_ns == (td.cols["data"] * 1e6).astype("int64")).all())
    shutil.rmtree(tmp / name, ignore_errors=True)
    return {"depth": depth, "sim_time": sim_time, "cpu_percent": cpu, "window_s": w1 - w0, "topics": rows,
            "published": sum(r["published"] for r in rows.values()),
            "recorded": sum(r["recorded"] for r in rows.values()), "lost_seq": lost, "stamps_ok": stamps_ok}


def bench_record(args, out: dict) -> None:
    tmp = Path(tempfile.mkdtemp(prefix="escvs_bench_rec_"))
    try:
        res = []
        for depth in (10, 1000):
            for sim in (False, True):
                r = record_once(tmp, args.domain_id, args.seconds, args.rate, depth, sim)
                res.append(r)
                print(f"record: publisher keep_last({depth:4d}), {'sim time ' if sim else 'recv time'}: "
                      f"{r['recorded']}/{r['published']} messages recorded ({r['published'] - r['recorded']} lost), "
                      f"recorder CPU {r['cpu_percent']:.1f} % of a core over {r['window_s']:.1f} s"
                      + (f", sim stamps exact: {r['stamps_ok']}" if sim else "")
                      + (f", sequence gaps {r['lost_seq']}" if r["lost_seq"] else ""), flush=True)
        out["record"] = res
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def bench_analysis(args, out: dict) -> None:
    from support.bags import run_info_of, run_streams, write_bag

    from escvs_ros.analysis import bag_analysis as ba
    from escvs_ros.offline.sim import Experiment, simulate

    tmp = Path(tempfile.mkdtemp(prefix="escvs_bench_ana_"))
    try:
        cfg = REPO / "config" / "quad.yaml"
        exp = Experiment.from_files([cfg], duration_s=args.analysis_duration, delay_s=0.02, noise_std=1e-4)
        t0 = time.perf_counter()
        res = simulate(exp)
        t_sim = time.perf_counter() - t0
        streams = run_streams(res)
        n_msgs = sum(s[2].size for s in streams)
        rows = []
        for storage in ("mcap", "sqlite3"):
            t0 = time.perf_counter()
            bag = write_bag(tmp / f"run_{storage}", streams, storage=storage, run_info=run_info_of(exp, [cfg]))
            t_write = time.perf_counter() - t0
            size = sum(f.stat().st_size for f in bag.iterdir())
            times = []
            for _ in range(args.repeat):
                t0 = time.perf_counter()
                run = ba.analyze_bag(bag)
                times.append(time.perf_counter() - t0)
            m = run.metrics
            sim_m = res.metrics()
            same = all(m[k] == sim_m[k] for k in ("J0", "J_tail_mean", "J_final", "uhat_peak", "final_state"))
            t0 = time.perf_counter()
            from escvs_ros.analysis.plotting import plot_run

            avg, _ = ba.averaged_prediction(run)
            plot_run(run, run.system, tmp / f"plots_{storage}", averaged=avg)
            t_plot = time.perf_counter() - t0
            row = {"storage": storage, "messages": n_msgs, "bag_mb": size / 1e6, "write_s": t_write,
                   "analyze_s": min(times), "analyze_all_s": times, "plots_s": t_plot, "metrics_equal": same,
                   "measured_delay_s": m["measured_delay_s"]}
            if storage == "mcap" and not args.skip_csv:
                from escvs_ros.cli.analyze import write_csv_tables

                t0 = time.perf_counter()
                write_csv_tables(run, tmp / "csv")
                row["csv_s"] = time.perf_counter() - t0
            rows.append(row)
            print(f"analysis: {args.analysis_duration:g} s at 1 kHz, {storage}: {n_msgs} messages, "
                  f"{size / 1e6:.0f} MB; "
                  f"analyze_bag {min(times):.2f} s (runs {', '.join(f'{x:.2f}' for x in times)}), "
                  f"plots {t_plot:.2f} s" + (f", CSV of all topics {row['csv_s']:.1f} s" if "csv_s" in row else "")
                  + f"; metrics == escvs-sim: {same}, measured delay {m['measured_delay_s']} s", flush=True)
            shutil.rmtree(bag, ignore_errors=True)
        out["analysis"] = {"sim_s": t_sim, "rows": rows}
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=20.0, help="publishing time per recording [s]")
    ap.add_argument("--rate", type=float, default=1000.0, help="rate of every topic [Hz]")
    ap.add_argument("--domain-id", type=int, default=96)
    ap.add_argument("--analysis-duration", type=float, default=200.0, help="simulated run length [s]")
    ap.add_argument("--repeat", type=int, default=3, help="analysis repetitions (best is reported)")
    ap.add_argument("--skip-record", action="store_true")
    ap.add_argument("--skip-analysis", action="store_true")
    ap.add_argument("--skip-csv", action="store_true")
    ap.add_argument("--json", metavar="FILE")
    args = ap.parse_args(argv)
    with open("/proc/loadavg") as f:
        print(f"load average: {f.read().split()[:3]}  (2-core machine: other busy processes slow everything)")
    out: dict = {}
    if not args.skip_record:
        bench_record(args, out)
    if not args.skip_analysis:
        bench_analysis(args, out)
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
