# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The one skeleton of the J injector nodes (delay, noise, faults): Float64 in, Float64 out.

:class:`JInjectorNode` declares the node's schema, creates the publisher on ``output_topic``
and the subscription on ``input_topic`` (:data:`escvs_ros.ros.qos.J_QOS` both), routes every
sample through :class:`escvs_ros.ros.clock.SimTimeOrderGate` (in sim time each sample is
handled at the sim time it belongs to; lockstep) and refuses every run-time parameter change
with the reason (none of the injectors' parameters may change while running). A schema with
``realtime_queue_depth`` (the fault injector's) reads the input best effort, keep_last that
depth, in real time (:func:`escvs_ros.ros.qos.sensor_volatile`: a starved injector forwards the
newest J, not a backlog); one with ``start_output_subscribers`` = N > 0 subscribes the input
only once the output has N matched subscriptions (a plant holding its start until its J readers
are matched then waits for this node's readers too; escvs-run sets it for the fault injector
in real time). A subclass
builds its model in :meth:`JInjectorNode._setup` and handles one sample in
:meth:`JInjectorNode._process`; it publishes with :meth:`JInjectorNode._emit`.
"""

from __future__ import annotations

from typing import Any

from rclpy.node import Node
from std_msgs.msg import Float64

from escvs_ros.ros.clock import SimTimeOrderGate, late_duplicate_reporter
from escvs_ros.ros.node_params import add_validated_param_callback, declare_schema
from escvs_ros.ros.qos import J_QOS, sensor_volatile

#: ``start_output_subscribers``: period of the check for the output's readers [s].
GATE_PERIOD_S = 0.02


class JInjectorNode(Node):
    """Base of the injector nodes: one Float64 J in, one (or none) out per sample.

    Args:
        node_name: the node's name.
        schema: its parameter schema (:mod:`escvs_ros.schemas.injector`).
        **kwargs: passed to :class:`rclpy.node.Node`.
    """

    def __init__(self, node_name: str, schema, **kwargs) -> None:
        super().__init__(node_name, **kwargs)
        try:
            values = declare_schema(self, schema)
            self._clock = self.get_clock()
            #: True with ``use_sim_time`` (lockstep: every sample in its sim-time order).
            self.sim_time = bool(self.get_parameter("use_sim_time").value)
            self._out = Float64()
            what = self._setup(values)
            self._pub = self.create_publisher(Float64, values["output_topic"], J_QOS)
            self._order = SimTimeOrderGate(self._clock, self._process, enabled=self.sim_time,
                                           on_late_duplicate=late_duplicate_reporter(self.get_logger()))
            # real time, with a realtime_queue_depth in the schema: a shallow best-effort input
            # (a backlog of old J forwarded as fresh is a measurement delay)
            depth = values.get("realtime_queue_depth")
            self._in_qos = J_QOS if self.sim_time or depth is None else sensor_volatile(int(depth))
            self._in_topic = values["input_topic"]
            self._need_out = int(values.get("start_output_subscribers", 0))
            self._sub = None
            self._gate = None
            if self._pub.get_subscription_count() >= self._need_out:
                self._subscribe()
            else:
                # the input is subscribed once the output has its readers: a plant that waits
                # for its J readers then waits for this node's readers too
                self._gate = self.create_timer(GATE_PERIOD_S, self._check_gate)
            self._params = add_validated_param_callback(self, schema, lambda upd: None, values=values)
            self.get_logger().info(f"{what}: {values['input_topic']} -> {values['output_topic']}")
        except BaseException:
            self.destroy_node()
            raise

    def _setup(self, values: dict[str, Any]) -> str:
        """Build the model from the validated parameters; return the start-up log's description."""
        raise NotImplementedError

    def _process(self, value: float, t_ns: int) -> None:
        """Handle one sample ``value`` at node-clock time ``t_ns`` [ns]."""
        raise NotImplementedError

    def _emit(self, value: float) -> None:
        """Publish ``value`` on the output topic."""
        self._out.data = value
        self._pub.publish(self._out)

    def _check_gate(self) -> None:
        if self._sub is None and self._pub.get_subscription_count() >= self._need_out:
            self.destroy_timer(self._gate)
            self._gate = None
            self._subscribe()

    def _subscribe(self) -> None:
        self._sub = self.create_subscription(Float64, self._in_topic, self._on_j, self._in_qos)

    def _on_j(self, msg: Float64) -> None:
        t_ns = self._clock.now().nanoseconds
        if self._order.offer(msg.data, t_ns):
            self._process(msg.data, t_ns)
