# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Parameters of a node's process, in every escvs_ros node's schema (applied by
:func:`escvs_ros.ros.spin.run_nodes` once the nodes exist)."""

from __future__ import annotations

from escvs_ros.schemas.params import ParamSpec
from escvs_ros.util.sched import MAX_PRIORITY

SCHED_PRIORITY = ParamSpec(
    "sched_priority", "integer", 0,
    "real-time scheduling of the node's process: 0 = the default policy; 1-99 = SCHED_FIFO at that "
    "priority for every thread of the process (executor and middleware; as ros2_control's "
    "thread_priority), so a loaded machine does not make ticks, J or commands late. Needs "
    "CAP_SYS_NICE or an RLIMIT_RTPRIO of at least this (ulimit -r); if refused, a warning and the "
    "default policy. Several nodes in one process: the highest",
    min=0, max=MAX_PRIORITY)

#: Appended to every node schema.
PROCESS_SPECS: tuple[ParamSpec, ...] = (SCHED_PRIORITY,)
