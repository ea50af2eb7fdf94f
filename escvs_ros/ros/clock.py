"""Node-clock time in seconds and builtin_interfaces/Time conversions.

Seconds are computed only through :func:`escvs_ros.timeconv.ns_to_s`, so a node and the
offline simulator see the same float for the same integer-nanosecond time.
"""

from __future__ import annotations

from typing import Callable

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


def ns_reader(clock) -> Callable[[], int]:
    """A function returning ``clock.now().nanoseconds`` without building an rclpy ``Time``.

    ``Clock.now()`` wraps the rcl time in a new ``rclpy.time.Time`` (argument checks, a second
    C object) on every call: 2-7 us here, called once per control step. This reads the rcl
    clock through ``Clock.handle`` (under its lock, as ``Clock.now`` does): same value, same
    sim-time override, about a third of the cost. Falls back to ``clock.now()`` when the rclpy
    internals differ.
    """
    handle = getattr(clock, "handle", None)
    get_now = getattr(handle, "get_now", None)
    if get_now is None or not hasattr(handle, "__enter__"):
        return lambda: clock.now().nanoseconds

    def now_ns() -> int:
        with handle:
            return get_now().nanoseconds

    try:
        now_ns()
    except Exception:  # noqa: BLE001 - unexpected internals: the public path
        return lambda: clock.now().nanoseconds
    return now_ns
