# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The escvs_controller node in the tests: its module and name, ``~/state`` as a dict, and
"publish J until it answers"."""

from __future__ import annotations

from collections.abc import Callable

from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

from escvs_ros.ros.clock import stamp_to_ns

from .feed import feed_until_answered
from .harness import Collector, RosProbe

MODULE = "escvs_ros.nodes.controller"
NODE = "escvs_controller"
#: Relative step between the J values of successive warm-up samples (tells their answers apart).
WARM_UP_STEP = 2.0 ** -40


def state_dict(msg: JointState) -> dict[str, float]:
    """``~/state`` as {name: value}."""
    return dict(zip(msg.name, msg.position))


def stamped_answer(cmd: Collector) -> Callable[[JointState], bool]:
    """``answer(state_msg)``: the (stamped) command of that step has arrived on ``cmd``."""
    return lambda st: any(stamp_to_ns(c.header.stamp) == stamp_to_ns(st.header.stamp) for c in cmd.msgs)


def connect(probe: RosProbe, jpub, state: Collector, *, value: float = 1.0,
            cmd_answered: Callable[[JointState], bool] | None = None, wait: float = 0.5) -> int:
    """Publish J until the controller has answered the last sample sent on ``~/state`` (its
    ``J_used``) and, with ``cmd_answered``, with the command of that step too.

    Successive samples differ by :data:`WARM_UP_STEP` (relative; the first is ``value``), so
    the answer to the last one is known. Each stream is in order, so once it has arrived every
    answer to an earlier sample has too: nothing of the warm-up arrives afterwards (measurement
    trigger: one output per J). Returns the number of samples sent.
    """
    sent: list[float] = []

    def send() -> None:
        sent.append(value + len(sent) * WARM_UP_STEP * max(1.0, abs(value)))
        jpub.publish(Float64(data=sent[-1]))

    def answered() -> bool:
        for m in reversed(state.msgs):
            if state_dict(m)["J_used"] == sent[-1]:
                return cmd_answered is None or cmd_answered(m)
        return False

    return feed_until_answered(probe, send, answered, wait=wait, what="the controller never answered J")
