# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The escvs_controller node in the tests: its module and name, ``~/state`` as a dict, and
"publish J until it answers"."""

from __future__ import annotations

from collections.abc import Callable

from sensor_msgs.msg import JointState

from .feed import answer_j
from .harness import Collector, RosProbe

MODULE = "escvs_ros.nodes.controller"
NODE = "escvs_controller"


def state_dict(msg: JointState) -> dict[str, float]:
    """``~/state`` as {name: value}."""
    return dict(zip(msg.name, msg.position))


def connect(probe: RosProbe, jpub, out: Collector, *, value: float = 1.0,
            done: Callable[[], bool] | None = None) -> int:
    """Publish J = ``value`` until the controller answers on ``out`` (and ``done()`` holds)."""
    cond = done or (lambda: True)
    return answer_j(probe, jpub, lambda: len(out) > 0 and cond(), value=value)
