#!/usr/bin/env python3
# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Reference for bench_lockstep.py: a bare lockstep loop of the same shape, doing no work.

Same processes, message types, QoS and executor loop as ``escvs-run`` in lockstep, but no
physics, no control law, no bookkeeping: the floor that DDS + rclpy put under our loop.

* ``plant`` node (``bare_plant``): publishes ``/clock`` (rosgraph_msgs/Clock) then ``J``
  (std_msgs/Float64), both hand-serialized CDR, waits for a geometry_msgs/WrenchStamped on
  ``command`` stamped t_k (raw subscription, stamp read with struct), then k += 1. Re-sends
  after 50 ms of silence (steady-clock timer), like the plant node.
* ``controller`` node (``bare_controller``): ``use_sim_time: true`` (rclpy's own /clock
  reader, as the real controller), raw J subscription; per J it reads the node clock and
  publishes one WrenchStamped stamped with it (hand-serialized).

Usage::

    python bench/bare_lockstep.py plant --steps N        # prints {"steps":..,"wall_s":..,"factor":..}
    python bench/bare_lockstep.py controller
    python bench/bare_lockstep.py single --steps N       # both nodes in one process (run_nodes)

Both nodes are driven by :func:`escvs_ros.ros.spin.run_nodes` (the loop of every escvs_ros
node). DDS stays on loopback: the caller sets ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST.
"""

from __future__ import annotations

import argparse
import json
import struct
import sys
import time

from geometry_msgs.msg import WrenchStamped
from rclpy.clock import Clock as RclpyClock
from rclpy.clock_type import ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64

from escvs_ros.ros.qos import COMMAND_PUB_QOS, J_QOS
from escvs_ros.ros.spin import run_nodes

DT_NS = 1_000_000
CDR_LE = b"\x00\x01\x00\x00"
_TIME = struct.Struct("<iI")
_F64 = struct.Struct("<d")
#: WrenchStamped: stamp, frame_id "" (len 1 + NUL), pad to 8, 6 doubles.
_WRENCH = struct.Struct("<iII4x6d")


class BarePlant(Node):
    """Clock + J out, command in; steps when the command stamped t_k is back."""

    def __init__(self, steps: int) -> None:
        super().__init__("bare_plant")
        from plant_sims.nodes import CLOCK_PUB_QOS, DEEP_PUB_QOS

        self.steps = steps
        self.k = 0
        self.started = False
        self.finished = False
        self.result: dict | None = None
        self._clock_pub = self.create_publisher(Clock, "/clock", CLOCK_PUB_QOS)
        self._j_pub = self.create_publisher(Float64, "J", DEEP_PUB_QOS)
        self.create_subscription(WrenchStamped, "command", self._on_cmd, J_QOS, raw=True)
        self._last_pub = 0
        self._acked0 = 0
        self._t0 = 0
        self._cpu0 = 0.0
        self.create_timer(0.025, self._on_watchdog, clock=RclpyClock(clock_type=ClockType.STEADY_TIME))
        self._publish()

    def _publish(self) -> None:
        sec, nsec = divmod(self.k * DT_NS, 1_000_000_000)
        self._clock_pub.publish(CDR_LE + _TIME.pack(sec, nsec))
        self._j_pub.publish(CDR_LE + _F64.pack(0.1))
        self._last_pub = time.monotonic_ns()

    def _on_cmd(self, raw: bytes) -> None:
        sec, nsec = _TIME.unpack_from(raw, 4)
        if sec * 1_000_000_000 + nsec != self.k * DT_NS or self.finished:
            return
        if not self.started:
            self._acked0 += 1
            return
        self.k += 1
        if self.k >= self.steps:
            wall = (time.monotonic_ns() - self._t0) / 1e9
            self.finished = True
            cpu = time.process_time() - self._cpu0
            self.result = {"steps": self.k, "wall_s": wall, "factor": self.k * DT_NS / 1e9 / wall,
                           "cpu_us_per_step": cpu / self.k * 1e6}
            self.context.try_shutdown()
            return
        self._publish()

    def _on_watchdog(self) -> None:
        if self.finished:
            return
        now = time.monotonic_ns()
        if not self.started:
            # start gate: a command stamped 0 came back and the controller's J reader matched
            if self._acked0 and self._j_pub.get_subscription_count() > 0 and now - self._last_pub > 200_000_000:
                self.started = True
                self._t0 = now
                self._cpu0 = time.process_time()
                self.k = 1
                self._publish()
            elif now - self._last_pub > 50_000_000 and not self._acked0:
                self._publish()
            return
        if now - self._last_pub > 50_000_000:
            self._publish()


class BareController(Node):
    """Sim-time node: one WrenchStamped per J, stamped with the node clock."""

    def __init__(self) -> None:
        super().__init__("bare_controller", parameter_overrides=[Parameter("use_sim_time", value=True)])
        self._clock = self.get_clock()
        self._pub = self.create_publisher(WrenchStamped, "command", COMMAND_PUB_QOS)
        self.create_subscription(Float64, "J", self._on_j, J_QOS, raw=True)

    def _on_j(self, raw: bytes) -> None:
        (j,) = _F64.unpack_from(raw, 4)
        sec, nsec = divmod(self._clock.now().nanoseconds, 1_000_000_000)
        self._pub.publish(CDR_LE + _WRENCH.pack(sec, nsec, 1, 0.0, 0.0, 0.0, j, j, j))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("role", choices=["plant", "controller", "single"])
    ap.add_argument("--steps", type=int, default=5000)
    a = ap.parse_args(argv)
    holder: list[BarePlant] = []

    def plant() -> BarePlant:
        holder.append(BarePlant(a.steps))
        return holder[-1]

    if a.role == "controller":
        return run_nodes([BareController], argv=[sys.argv[0]])
    factories = [BareController, plant] if a.role == "single" else [plant]
    code = run_nodes(factories, argv=[sys.argv[0]])
    if holder and holder[0].result is not None:
        print(json.dumps(holder[0].result), flush=True)
        return code
    return code or 1


if __name__ == "__main__":
    sys.exit(main())
