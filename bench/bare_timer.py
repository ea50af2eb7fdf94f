#!/usr/bin/env python3
# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Reference for bench_controller.py: a bare rclpy timer publishing WrenchStamped at a rate.

Same executor and loop as the escvs_ros nodes (escvs_ros.ros.spin.run_node), so the difference
to the controller is the controller's own work. With a third argument J_TOPIC it also keeps a
raw std_msgs/Float64 subscription on that topic: the bare node of the controller's *shape* (a
timer and a J subscription, same QoS), so that the cost of receiving J at all is measured apart
from the controller's work. MODE ``callback`` (default): the executor calls back per J, which
only stores the value, as the controller does. MODE ``take``: the subscription sits on a helper
node that no executor spins and each tick takes what arrived (no executor event per J; the DDS
receive is left).
Usage: python bench/bare_timer.py RATE_HZ TOPIC [J_TOPIC [callback|take]]
"""

from __future__ import annotations

import sys

import rclpy
from geometry_msgs.msg import WrenchStamped
from rclpy.node import Node
from std_msgs.msg import Float64

from escvs_ros.ros.qos import COMMAND_PUB_QOS, J_QOS
from escvs_ros.ros.spin import run_node


class BareTimer(Node):
    """Publishes a WrenchStamped stamped with the node clock from a timer."""

    def __init__(self, rate_hz: float, topic: str, j_topic: str | None = None, mode: str = "callback") -> None:
        super().__init__("bare_timer" if j_topic is None else f"bare_timer_j_{mode}")
        self._pub = self.create_publisher(WrenchStamped, topic, COMMAND_PUB_QOS)
        self._msg = WrenchStamped()
        self.latest: bytes | None = None
        self._take = None
        if j_topic is not None and mode == "take":
            self._reader = rclpy.create_node(f"_{self.get_name()}_reader", context=self.context,
                                             use_global_arguments=False, start_parameter_services=False,
                                             enable_rosout=False)
            self._sub = self._reader.create_subscription(Float64, j_topic, self._on_j, J_QOS, raw=True)
            self._take = self._sub.handle.take_message
        elif j_topic is not None:
            self.create_subscription(Float64, j_topic, self._on_j, J_QOS, raw=True)
        self.create_timer(1.0 / rate_hz, self._tick)

    def _on_j(self, raw: bytes) -> None:
        self.latest = raw

    def _tick(self) -> None:
        if self._take is not None:
            with self._sub.handle:
                while (got := self._take(Float64, True)) is not None:
                    self.latest = got[0]
        self._msg.header.stamp = self.get_clock().now().to_msg()
        self._msg.wrench.torque.x = 0.0
        self._pub.publish(self._msg)


if __name__ == "__main__":
    rate, topic = float(sys.argv[1]), sys.argv[2]
    j = sys.argv[3] if len(sys.argv) > 3 else None
    mode = sys.argv[4] if len(sys.argv) > 4 else "callback"
    sys.exit(run_node(lambda: BareTimer(rate, topic, j, mode), argv=[sys.argv[0]]))
