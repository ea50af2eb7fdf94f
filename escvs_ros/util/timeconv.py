# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Time conversions shared by the offline simulator and the ROS nodes.

Time on the wire (ROS messages, the lockstep clock) is an integer number of nanoseconds.
Seconds as float are computed only by :func:`ns_to_s`, so that the offline simulator and a
lockstep run over DDS see bit-identical time values.
"""

from __future__ import annotations

NS_PER_S = 1_000_000_000


def ns_to_s(ns: int) -> float:
    """Convert integer nanoseconds to float seconds (correctly rounded division)."""
    return ns / 1e9


def s_to_ns(t_s: float) -> int:
    """Convert float seconds to the nearest integer nanoseconds."""
    return int(round(t_s * 1e9))


def split_ns(ns: int) -> tuple[int, int]:
    """Split nanoseconds into (sec, nanosec) as used by builtin_interfaces/Time."""
    sec, nsec = divmod(int(ns), NS_PER_S)
    return sec, nsec


def join_ns(sec: int, nanosec: int) -> int:
    """Join builtin_interfaces/Time fields into integer nanoseconds."""
    return int(sec) * NS_PER_S + int(nanosec)
