"""QoS profiles of the escvs_ros topics.

All data topics are **reliable, keep_last(10), volatile**:

``J`` chain (``J_true``, ``J_delayed``, ``J``) and ``command`` -- :data:`J_QOS`, :data:`COMMAND_QOS`
    *Reliable*: in the lockstep simulation every sample is one step of the closed loop; a
    dropped J is a missed control step and a dropped command stalls the plant until it
    re-publishes. On loopback/shared memory reliability costs nothing measurable. A reliable
    publisher also matches both reliable and best-effort subscribers (``ros2 topic echo``,
    rqt, a best-effort recorder), whereas a best-effort publisher is *incompatible* with a
    reliable subscriber (no data, only a QoS warning).
    *keep_last(10)*: bounded memory and bounded staleness. If a consumer falls more than 10
    samples behind, the oldest samples are dropped instead of queueing unboundedly; the
    controller only ever uses the latest J anyway.
    *Volatile*: a late joiner must not receive old samples: a replayed old command would be
    applied at the wrong time, a replayed old J would be integrated with a wrong dt.

``~/state`` (controller telemetry) -- :data:`STATE_QOS`
    Reliable depth 10 as well, so a recorder gets every step when it keeps up; volatile for
    the same reason (telemetry of the past is the recorder's job, not the publisher's).

``/clock`` -- :data:`CLOCK_QOS`
    rclpy's TimeSource subscribes ``/clock`` best-effort with depth 1 (fixed in rclpy, not
    configurable). A plant publishing /clock may use any reliability (reliable is compatible
    with that subscriber); what matters is that it publishes Clock(t) *before* the J of step t
    and waits for the command stamped t (lockstep), because a depth-1 best-effort reader keeps
    only the latest clock. :data:`CLOCK_QOS` mirrors rclcpp's ``ClockQoS`` (best effort, depth 1).
"""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

#: Depth of every data topic.
DEPTH = 10


def reliable_volatile(depth: int = DEPTH) -> QoSProfile:
    """A new reliable, keep_last(depth), volatile profile."""
    return QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST,
                      depth=depth, durability=DurabilityPolicy.VOLATILE)


#: Objective J topics (std_msgs/Float64): J_true, J_delayed, J.
J_QOS = reliable_volatile()
#: Controller command (WrenchStamped / Vector3Stamped).
COMMAND_QOS = reliable_volatile()
#: Controller state ``~/state`` (sensor_msgs/JointState).
STATE_QOS = reliable_volatile()
#: Other telemetry (plant state, diagnostics).
TELEMETRY_QOS = reliable_volatile()
#: /clock as rclcpp's ClockQoS (best effort, keep_last 1, volatile).
CLOCK_QOS = QoSProfile(reliability=ReliabilityPolicy.BEST_EFFORT, history=HistoryPolicy.KEEP_LAST,
                       depth=1, durability=DurabilityPolicy.VOLATILE)
