# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Delay injector node ``delay_injector``: ``J_out(t) = J_in(t - delay_s)``.

Parameters: :data:`escvs_ros.schemas.injector.DELAY_SCHEMA` (none may change at run time; a
change is refused with the reason).

Each message on ``input_topic`` (std_msgs/Float64) is pushed into a
:class:`escvs_ros.core.measurement.DelayLine` at ``t`` = node-clock time of its arrival, and the
delay line's output at ``t`` is published on ``output_topic`` immediately (one output per
input; the latest sample at or before ``t - delay_s``, the oldest sample until the delay has
elapsed). Non-finite inputs are forwarded as-is (the controller rejects them). Nothing is
logged per message.

Sim time: with ``use_sim_time:=true`` and a plant that publishes ``/clock`` = t before the J of
time t (lockstep), ``t`` is exactly the plant's time, so the delay is exact and identical to
the offline simulator's.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

from escvs_ros.ros.injector import JInjectorNode
from escvs_ros.ros.spin import run_node
from escvs_ros.schemas.injector import DELAY_NODE, DELAY_SCHEMA, delay_line_from_values
from escvs_ros.util.timeconv import ns_to_s


class DelayInjectorNode(JInjectorNode):
    """Fixed measurement delay on a Float64 topic."""

    def __init__(self, node_name: str = DELAY_NODE, **kwargs) -> None:
        super().__init__(node_name, DELAY_SCHEMA, **kwargs)

    def _setup(self, values) -> str:
        self.line = delay_line_from_values(values)
        self.line.warm_up()             # the first J is not held for the kernel's load
        self._capacity = values["capacity"]
        self._full_warned = False
        return f"delay {values['delay_s']:g} s"

    def _process(self, value: float, t_ns: int) -> None:
        self._emit(self.line(ns_to_s(t_ns), value))
        if not self._full_warned and len(self.line) >= self._capacity:
            self._full_warned = True
            self.get_logger().warning(
                f"delay buffer full ({self._capacity} samples): the delay is shorter than "
                f"delay_s = {self.line.delay_s} s; increase 'capacity'")


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point: ``delay_injector --ros-args -p delay_s:=0.05``."""
    return run_node(DelayInjectorNode, argv=argv, schema=DELAY_SCHEMA)


if __name__ == "__main__":
    sys.exit(main())
