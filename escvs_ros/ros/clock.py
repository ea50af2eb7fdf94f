"""Node-clock time in seconds and builtin_interfaces/Time conversions.

Seconds are computed only through :func:`escvs_ros.timeconv.ns_to_s`, so a node and the
offline simulator see the same float for the same integer-nanosecond time.
"""

from __future__ import annotations

from builtin_interfaces.msg import Time as TimeMsg

from ..timeconv import join_ns, ns_to_s, split_ns


def now_ns(node) -> int:
    """Current time of the node's clock [ns] (ROS time: sim time if ``use_sim_time``)."""
    return node.get_clock().now().nanoseconds


def now_s(node) -> float:
    """Current time of the node's clock [s]."""
    return ns_to_s(node.get_clock().now().nanoseconds)


def stamp_to_ns(stamp) -> int:
    """builtin_interfaces/Time -> integer nanoseconds."""
    return join_ns(stamp.sec, stamp.nanosec)


def stamp_to_s(stamp) -> float:
    """builtin_interfaces/Time -> seconds (via ns_to_s)."""
    return ns_to_s(join_ns(stamp.sec, stamp.nanosec))


def set_stamp(stamp, ns: int) -> None:
    """Write integer nanoseconds into an existing builtin_interfaces/Time in place."""
    stamp.sec, stamp.nanosec = split_ns(ns)


def ns_to_stamp(ns: int) -> TimeMsg:
    """Integer nanoseconds -> new builtin_interfaces/Time."""
    sec, nsec = split_ns(ns)
    return TimeMsg(sec=sec, nanosec=nsec)
