#!/usr/bin/env python3
# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Reference for bench_controller.py: a bare rclpy timer publishing WrenchStamped at a rate.

Same executor and loop as the escvs_ros nodes (EventsExecutor driven by spin_once), so the
difference to the controller is the controller's own work.
Usage: python bench/bare_timer.py RATE_HZ TOPIC
"""

from __future__ import annotations

import sys

from geometry_msgs.msg import WrenchStamped
from rclpy.node import Node

from escvs_ros.ros.qos import COMMAND_PUB_QOS
from escvs_ros.ros.spin import run_node


class BareTimer(Node):
    """Publishes a WrenchStamped stamped with the node clock from a timer."""

    def __init__(self, rate_hz: float, topic: str) -> None:
        super().__init__("bare_timer")
        self._pub = self.create_publisher(WrenchStamped, topic, COMMAND_PUB_QOS)
        self._msg = WrenchStamped()
        self.create_timer(1.0 / rate_hz, self._tick)

    def _tick(self) -> None:
        self._msg.header.stamp = self.get_clock().now().to_msg()
        self._msg.wrench.torque.x = 0.0
        self._pub.publish(self._msg)


if __name__ == "__main__":
    rate, topic = float(sys.argv[1]), sys.argv[2]
    sys.exit(run_node(lambda: BareTimer(rate, topic), argv=[sys.argv[0]]))
