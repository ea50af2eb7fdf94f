# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""QoS profiles of the escvs_ros topics.

All data topics are **reliable and volatile**; the command keeps the last 10 samples, the
measurement chain and the telemetry the last 1000:

``J`` chain (``J_true``, ``J_delayed``, ``J``) and ``command`` -- :data:`J_QOS`, :data:`COMMAND_QOS`
    *Reliable*: in the lockstep simulation every sample is one step of the closed loop; a
    dropped J is a missed control step and a dropped command stalls the plant until it
    re-publishes. On loopback/shared memory reliability costs nothing measurable. A reliable
    publisher also matches both reliable and best-effort subscribers (``ros2 topic echo``,
    rqt, a best-effort recorder), whereas a best-effort publisher is *incompatible* with a
    reliable subscriber (no data, only a QoS warning).
    *keep_last*: bounded memory and bounded staleness. The command *reader* keeps 10 (an actuator
    must never work through a backlog of old commands); the command *writer* keeps 1000
    (:data:`COMMAND_PUB_QOS`): over Fast DDS shared memory a stalled reader (a recorder) can only
    recover samples still in the writer's history. The J topics keep 1000 (1 s at 1 kHz): a
    recorder that stalls for up to about a second still gets every sample (measured: with
    depth 10 a 100 ms recorder stall lost ~40 samples per topic), and the controller only
    ever uses the latest J anyway.
    *Volatile*: a late joiner must not receive old samples: a replayed old command would be
    applied at the wrong time, a replayed old J would be integrated with a wrong dt.

``~/state`` (controller telemetry) -- :data:`STATE_QOS`
    Reliable, depth 1000, so a recorder gets every step through stalls of up to ~1 s;
    volatile (telemetry of the past is the recorder's job, not the publisher's).

``/clock`` -- :data:`CLOCK_QOS`
    rclpy's TimeSource subscribes ``/clock`` best-effort with depth 1 (fixed in rclpy, not
    configurable). A plant publishing /clock may use any reliability (reliable is compatible
    with that subscriber); what matters is that it publishes Clock(t) *before* the J of step t
    and waits for the command stamped t (lockstep), because a depth-1 best-effort reader keeps
    only the latest clock. :data:`CLOCK_QOS` mirrors rclcpp's ``ClockQoS`` (best effort, depth 1).
"""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

#: Depth of the command topic (an actuator never works through a backlog).
DEPTH = 10
#: Depth of the measurement and telemetry topics (a recorder survives ~1 s stalls at 1 kHz).
DEEP = 1000


def reliable_volatile(depth: int = DEPTH) -> QoSProfile:
    """A new reliable, keep_last(depth), volatile profile."""
    return QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST,
                      depth=depth, durability=DurabilityPolicy.VOLATILE)


#: Objective J topics (std_msgs/Float64): J_true, J_delayed, J.
def sensor_volatile(depth: int = DEPTH) -> QoSProfile:
    """A new best-effort, keep_last(depth), volatile profile: a real-time reader of measurements
    (rclcpp's SensorDataQoS shape). It matches the reliable J publishers; a sample lost or late is
    skipped instead of holding back every newer one until it is repaired (a reliable reader
    delivers in order: on a loaded machine a repair waits for both processes to be scheduled,
    measured 100-300 ms of J delay on a 2-core machine with a busy loop)."""
    return QoSProfile(reliability=ReliabilityPolicy.BEST_EFFORT, history=HistoryPolicy.KEEP_LAST,
                      depth=depth, durability=DurabilityPolicy.VOLATILE)


J_QOS = reliable_volatile(DEEP)
#: Controller command, reader side (the plant): an actuator never works through a backlog.
COMMAND_QOS = reliable_volatile()
#: Controller command, writer side: a deep *writer* history, so a reader that stalls (a recorder)
#: recovers every command of the last DEEP steps; the readers' depth (COMMAND_QOS) is unchanged.
COMMAND_PUB_QOS = reliable_volatile(DEEP)
#: Controller command, monitor side: a reader that must see every command (a test probe, a
#: logger, a monitor) and may fall behind for a while. Its *reader* history is deep too: with
#: COMMAND_QOS, a monitor that stalls for more than DEPTH periods loses the oldest commands.
COMMAND_MONITOR_QOS = reliable_volatile(DEEP)
#: Controller state ``~/state`` (sensor_msgs/JointState).
STATE_QOS = reliable_volatile(DEEP)
#: Other telemetry (plant state, diagnostics).
TELEMETRY_QOS = reliable_volatile(DEEP)
#: /clock as rclcpp's ClockQoS (best effort, keep_last 1, volatile).
CLOCK_QOS = QoSProfile(reliability=ReliabilityPolicy.BEST_EFFORT, history=HistoryPolicy.KEEP_LAST,
                       depth=1, durability=DurabilityPolicy.VOLATILE)
