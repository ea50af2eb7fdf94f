# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Fault injector node ``fault_injector``: a seeded schedule of dropouts, frozen J, outliers and
late samples on a Float64 J topic.

Parameters: :data:`escvs_ros.schemas.injector.FAULT_SCHEMA` (none may change at run time).

Each message on ``input_topic`` goes through a :class:`escvs_ros.core.faults.FaultLine` at
``t`` = node-clock time of its arrival (periods counted from the first message, like the noise
injector) and the result is published on ``output_topic`` at once. A dropout publishes NaN in
sim time (``use_sim_time``: lockstep, where every step must be answered; the controller holds
its last good J and goes stale after ``j_timeout_s``, exactly as the offline simulator does)
and nothing in real time. In real time the input is read best effort, keep_last
``realtime_queue_depth``, and with ``start_output_subscribers`` it is subscribed only once the
output is read (:class:`escvs_ros.ros.injector.JInjectorNode`). Counters of each kind are
logged at shutdown; each dropout episode is logged once (start and length).
"""

from __future__ import annotations

import math
import sys
from collections.abc import Sequence

from escvs_ros.core.faults import F_DROP, FaultLine
from escvs_ros.ros.injector import JInjectorNode
from escvs_ros.ros.spin import run_node
from escvs_ros.schemas.injector import FAULT_NODE, FAULT_SCHEMA, fault_model_from_values
from escvs_ros.util.timeconv import ns_to_s


class FaultInjectorNode(JInjectorNode):
    """Seeded J faults on a Float64 topic."""

    def __init__(self, node_name: str = FAULT_NODE, **kwargs) -> None:
        super().__init__(node_name, FAULT_SCHEMA, **kwargs)

    def _setup(self, values) -> str:
        self.line = FaultLine(fault_model_from_values(values), capacity=values["capacity"])
        self.line.warm_up()             # the first J is not held for the kernel's load
        #: samples received, dropped (NaN or not published), and altered.
        self.counts = {"received": 0, "dropped": 0, "altered": 0}
        self._in_drop = False
        return f"faults (seed {values['seed']}, episodes {list(values['episodes'])})"

    def _process(self, value: float, t_ns: int) -> None:
        t = ns_to_s(t_ns)
        out = self.line(t, value)
        self.counts["received"] += 1
        dropped = self.line.code_at(t) == F_DROP
        if dropped != self._in_drop:
            self._in_drop = dropped
            self.get_logger().info(f"J dropout {'begins' if dropped else 'ends'} at {t:.3f} s")
        if dropped:
            self.counts["dropped"] += 1
            if not self.sim_time:
                return
        elif out != value and not (math.isnan(out) and math.isnan(value)):
            self.counts["altered"] += 1
        self._emit(out)

    def destroy_node(self) -> None:
        """Log the counts, then destroy."""
        counts = getattr(self, "counts", None)
        if counts is not None:
            self.get_logger().info(f"fault counts: {counts}")
        super().destroy_node()


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point: ``fault_injector --ros-args -p episodes:="['dropout@5+0.5']"``."""
    return run_node(FaultInjectorNode, argv=argv, schema=FAULT_SCHEMA)


if __name__ == "__main__":
    sys.exit(main())
