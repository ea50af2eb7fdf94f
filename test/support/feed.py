# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The one "publish J until the node answers" feeder of the node tests.

Discovery is asymmetric: the probe may see a node's J reader as matched 0.5-0.8 s before the
node has matched the probe's writer. A reliable writer that has matched the reader keeps what
it publishes in that window (keep_last(10) history) and delivers it once the reader matches it
back -- seen as late answers to repeated warm-up samples. So a test publishes one sample and
waits for the node's answer (an event: a received sample, a log line); it publishes again only
if none came within ``wait`` (a sample that can be lost: a best-effort /clock before it, a
writer not yet matched), and then drains what the extra samples may still bring.

The wait grows with each repeat (x1.5, at most :data:`MAX_WAIT_S`): where the answer identifies
the last sample sent, a node and probe that answer later than ``wait`` (a loaded machine, two
test processes) would otherwise never see the answer to the sample they wait for.
"""

from __future__ import annotations

from collections.abc import Callable

from rclpy.duration import Duration
from std_msgs.msg import Float64

from .harness import RosProbe

#: Most samples sent before :func:`feed_until_answered` gives up.
MAX_ATTEMPTS = 60
#: Longest wait for the answer to one sample [s] (the waits grow to it from ``wait``).
MAX_WAIT_S = 4.0
#: Growth of the wait from one sample to the next.
WAIT_GROWTH = 1.5


def feed_until_answered(probe: RosProbe, send: Callable[[], None], answered: Callable[[], bool], *,
                        wait: float = 0.5, attempts: int = MAX_ATTEMPTS, pub=None,
                        what: str = "the node never answered") -> int:
    """Call ``send()`` (publish one sample), spin until ``answered()``; repeat, waiting longer
    each time, until it is.

    Returns the number of samples sent. When one sample was enough, nothing else can be answered
    later. When more were sent, some earlier one may have been delivered late and its answer may
    still be on the way: with ``pub`` given, wait until every sample of ``pub`` is acknowledged by
    its readers (delivered, or dropped by a reader that had not matched yet), then take what
    has arrived.
    """
    w = wait
    for i in range(1, attempts + 1):
        send()
        if probe.spin_until(answered, w):
            if i > 1 and pub is not None:
                pub.wait_for_all_acked(Duration(seconds=w))
                probe.spin_until(lambda: False, 0.1)
            return i
        w = min(w * WAIT_GROWTH, max(wait, MAX_WAIT_S))
    raise AssertionError(f"{what} ({attempts} samples sent)")


def answer_j(probe: RosProbe, jpub, answered: Callable[[], bool], *, value: float = 1.0,
             before: Callable[[], None] | None = None, wait: float = 0.5) -> int:
    """Publish ``J = value`` on ``jpub`` (after ``before()``, e.g. its /clock sample) until
    ``answered()``; see :func:`feed_until_answered`."""
    def send() -> None:
        if before is not None:
            before()
        jpub.publish(Float64(data=float(value)))

    return feed_until_answered(probe, send, answered, wait=wait, pub=jpub, what="the node never answered J")
