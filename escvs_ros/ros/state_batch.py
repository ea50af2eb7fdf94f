# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""``~/state_batch``: per-step rows published many steps at a time (one implementation, used by
the controller and the plant nodes).

A batch is a ``std_msgs/Float64MultiArray``: ``layout.dim[0]`` = ``steps`` (size = rows in this
message), ``layout.dim[1].label`` = the column names joined by ``,`` (``sec,nanosec,...``),
``data`` = the rows, row-major. Every step has a row. A row whose time equals the previous row's
(a lockstep re-send) is not added while that row still waits in the batch, and is added again
once the batch went out: a reader that was not there yet (step 0, before the start gate let the
recorder in) still gets it; readers keep the first row per time. A batch is published when it holds
``n`` rows, when its oldest row is ``max_age_s`` old or no row came for ``idle_s`` (wall clock, if
a timer clock is given) and on :meth:`StateBatch.flush` (end of run, shutdown).

One sample per ``n`` steps instead of one per step: this is how a lockstep run is recorded
without a per-step ``~/state`` sample (docs/LOCKSTEP.md) and how escvs-run's probe reads states.
"""

from __future__ import annotations

import array
import time
from collections.abc import Sequence

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

#: ~/state_batch: reliable, keep_last(100) (100 batches), volatile.
BATCH_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=100,
                       durability=DurabilityPolicy.VOLATILE)


class StateBatch:
    """Rows ``[sec, nanosec, *columns]`` of a node, published ``n`` at a time on ``topic``."""

    def __init__(self, node, n: int, columns: Sequence[str], *, topic: str = "~/state_batch",
                 qos: QoSProfile = BATCH_QOS, max_age_s: float | None = None, idle_s: float | None = None,
                 timer_clock=None) -> None:
        """Create the publisher (and, with ``max_age_s`` and ``timer_clock``, the age timer).

        Args:
            node: the rclpy node that owns the publisher.
            n: rows per batch (> 0).
            columns: names of the values of a row after ``sec, nanosec``.
            topic, qos: where and how the batches are published.
            max_age_s: publish a partly filled batch once its oldest row is this old [s, wall].
            idle_s: ... or once no row was added for this long [s, wall] (a lockstep plant that
                waits for the recorder gets the rows of the steps before its wait at once).
            timer_clock: the (steady) clock of the age timer.
        """
        if n <= 0:
            raise ValueError(f"state batch size {n}: must be > 0")
        names = ["sec", "nanosec", *columns]
        self.n = int(n)
        self.width = len(names)
        self.columns = tuple(names)
        self._rows: list[float] = []
        self.count = 0
        self.last_ns: int | None = None
        self._first_wall_ns = 0
        self._max_age_ns = int(max_age_s * 1e9) if max_age_s else 0
        self._idle_ns = int(idle_s * 1e9) if idle_s else 0
        self._last_wall_ns = 0
        self._msg = Float64MultiArray()
        self._msg.layout.dim = [MultiArrayDimension(label="steps", size=0, stride=0),
                                MultiArrayDimension(label=",".join(names), size=len(names), stride=len(names))]
        self.publisher = node.create_publisher(Float64MultiArray, topic, qos)
        self.timer = None
        periods = [x / 2.0 for x in (max_age_s, idle_s) if x]
        if periods and timer_clock is not None:
            self.timer = node.create_timer(min(periods), self._on_timer, clock=timer_clock)

    def add(self, t_ns: int, sec: int, nsec: int, values: Sequence[float]) -> None:
        """Add the row of time ``t_ns`` (skipped if it repeats the time of a row not yet sent)."""
        if t_ns == self.last_ns and self.count:
            return
        if self.timer is not None:          # only the age timer reads the wall times
            now = time.monotonic_ns()
            if not self.count:
                self._first_wall_ns = now
            self._last_wall_ns = now
        self.last_ns = t_ns
        rows = self._rows
        rows.append(float(sec))
        rows.append(float(nsec))
        rows.extend(values)
        self.count += 1
        if self.count >= self.n:
            self.flush()

    def wants(self, t_ns: int) -> bool:
        """True when a row of time ``t_ns`` would be added (callers skip building it otherwise)."""
        return t_ns != self.last_ns or not self.count

    def flush(self) -> None:
        """Publish the rows held (if any)."""
        if not self.count:
            return
        m = self._msg
        m.layout.dim[0].size = self.count
        m.layout.dim[0].stride = self.count * self.width
        m.data = array.array("d", self._rows)
        self.publisher.publish(m)
        self._rows = []
        self.count = 0

    def _on_timer(self) -> None:
        if not self.count:
            return
        now = time.monotonic_ns()
        if (self._max_age_ns and now - self._first_wall_ns >= self._max_age_ns) or \
                (self._idle_ns and now - self._last_wall_ns >= self._idle_ns):
            self.flush()

    def cancel(self) -> None:
        """Stop the age timer (end of the run)."""
        if self.timer is not None:
            self.timer.cancel()


def state_readers(state_pub, batch: StateBatch | None) -> int:
    """Matched subscriptions of a node's ``~/state`` publisher and of its ``~/state_batch`` (if it
    has one) together: what the plant's and the controller's start gates count."""
    n = state_pub.get_subscription_count()
    return n + (batch.publisher.get_subscription_count() if batch is not None else 0)
