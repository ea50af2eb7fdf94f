# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The plant node's outputs: J, ``~/state``, ``~/state_batch`` and the telemetry topics.

Topics (relative names, remappable)
    ``command_topic`` (default ``command``, in): geometry_msgs/WrenchStamped (``command_type:
        wrench``) or geometry_msgs/Vector3Stamped (``vector3``: ``vector`` = torque). Plant input
        ``i`` is the wrench component ``INPUT_AXES[i]`` (satellite/quadcopter ``torque.x/y/z``,
        unicycle ``torque.z`` = angular and ``force.x`` = linear acceleration command).
    ``j_topic`` (default ``J_true``, out): std_msgs/Float64, the clean objective J(x).
    ``~/state`` (out): sensor_msgs/JointState, ``name`` = ``STATE_NAMES``, ``position`` = the
        full state, ``header.stamp`` = simulation time of that state. Exact (float64) values:
        the analysis tools read the state (and J = objective(state)) from here.
    ``odom`` (out): nav_msgs/Odometry. header.frame_id = ``frame_id`` (default ``world``),
        child_frame_id = ``child_frame_id`` (default ``base_link``); the twist is in the child
        (body) frame.
        * satellite: orientation = (Q1, Q2, Q3, Q4) (the state's quaternion is scalar last, like
          ROS' (x, y, z, w)), twist.angular = body rates W, position 0.
        * quadcopter: orientation = quaternion of the 3-2-1 Euler angles
          (q = q_z(psi) q_y(theta) q_x(phi)), twist.angular = body rates (p, q, r), position 0.
        * unicycle: position (x, y, 0), orientation = yaw(heading), twist.linear.x = v,
          twist.angular.z = W.
    ``euler`` (quadcopter, out): geometry_msgs/Vector3Stamped, x = phi (roll), y = theta
        (pitch), z = psi (yaw) [rad] -- note the order is x/y/z = roll/pitch/yaw, the reverse
        of the state's (psi, theta, phi).
    ``wheel_speeds`` (satellite, out): sensor_msgs/JointState, name wheel_x/y/z,
        velocity = wheel speeds W_RW [rad/s].
    ``/clock`` (lockstep only, out): rosgraph_msgs/Clock (absolute name; remap it with
        ``-r /clock:=...``).

    QoS: :mod:`escvs_ros.ros.qos` (reliable, keep_last 10, volatile); /clock reliable
    keep_last 1 volatile (compatible with rclpy's best-effort depth-1 TimeSource reader and with
    a reliable recorder).

The optional outputs (``~/state``, odom / euler / wheel_speeds) are serialized only while they
have subscribers. With the hand-serialized CDR of :mod:`plant_sims.nodes.cdr` (checked against
rclpy at start-up) Clock, J and the state are published without Python message objects.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from geometry_msgs.msg import Vector3Stamped
from nav_msgs.msg import Odometry
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

from escvs_ros.ros.cdr import CDR_LE
from escvs_ros.ros.cdr import F64 as _F64
from escvs_ros.ros.cdr import TIME as _TIME
from escvs_ros.ros.qos import TELEMETRY_QOS
from escvs_ros.ros.state_batch import StateBatch, state_readers
from plant_sims import Quadcopter, Satellite
from plant_sims.nodes.cdr import JointStateCdr

#: J and ~/state publishers: reliable, keep_last(1000), volatile -- like J_QOS / TELEMETRY_QOS
#: but a deep *writer* history: over Fast DDS shared memory a reader that stalls (a recorder,
#: escvs-run's probe) can only catch up on samples still in the publisher's history, and a
#: lockstep plant publishes several thousand per second. (Compatible with every reader; the
#: readers' own depth still bounds what they queue.)
DEEP_PUB_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST,
                          depth=1000, durability=DurabilityPolicy.VOLATILE)


def euler321_to_quaternion(psi: float, theta: float, phi: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of q = q_z(psi) q_y(theta) q_x(phi) (3-2-1 yaw-pitch-roll, body -> world)."""
    cy, sy = math.cos(0.5 * psi), math.sin(0.5 * psi)
    cp, sp = math.cos(0.5 * theta), math.sin(0.5 * theta)
    cr, sr = math.cos(0.5 * phi), math.sin(0.5 * phi)
    return (sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
            cr * cp * cy + sr * sp * sy)


class TelemetryMixin:
    """Outputs of :class:`plant_sims.nodes.node.PlantNode`: publishers, the listener cache, the
    per-step publication and the state batches. Mixed into an rclpy ``Node`` that has
    ``plant``, ``plant_cls``, ``k``, ``telemetry_every`` and (lockstep) ``_clock_pub`` /
    ``_clock_msg``."""

    plant: Any
    plant_cls: type
    k: int
    telemetry_every: int

    def _setup_outputs(self, values: dict[str, Any]) -> None:
        """Create J, ~/state, telemetry and batch publishers (after /clock, in this order)."""
        # messages are allocated once and mutated
        self._j_msg = Float64()
        self._state_msg = JointState()
        self._state_msg.name = list(self.plant.STATE_NAMES)
        #: a robot-like plant (mujoco_sim publish_j: false) has no J output at all
        self._publish_j = bool(values.get("publish_j", True))
        self._j_pub = (self.create_publisher(Float64, values["j_topic"], DEEP_PUB_QOS) if self._publish_j
                       else None)
        self._state_pub = self.create_publisher(JointState, "~/state", DEEP_PUB_QOS)
        self._setup_telemetry(values["frame_id"], values["child_frame_id"])
        #: In-process consumer of every published state: ``on_state(stamp_ns, x_list)``
        #: (escvs-run --single-process reads the exact states without a DDS round trip).
        self.on_state: Callable[[int, list[float]], None] | None = None
        self._state_cdr = JointStateCdr(self.plant.STATE_NAMES, "", self.plant.x.size)
        self._raw = self._state_cdr.check(self.plant.x.tolist())
        if not self._raw:
            self.get_logger().warning("hand-serialized CDR does not round-trip here; publishing "
                                      "messages (slower)")
        self._setup_batch(values["state_batch"])
        self._refresh_listeners()

    def _setup_odom(self, frame_id: str, child: str) -> None:
        """The ``odom`` publisher and its message (every plant node has one)."""
        self._odom_msg = Odometry()
        self._odom_msg.header.frame_id = frame_id
        self._odom_msg.child_frame_id = child
        self._odom_pub = self.create_publisher(Odometry, "odom", TELEMETRY_QOS)
        self._euler_pub = self._wheel_pub = None

    def _setup_telemetry(self, frame_id: str, child: str) -> None:
        self._setup_odom(frame_id, child)
        if self.plant_cls is Quadcopter:
            self._euler_msg = Vector3Stamped()
            self._euler_msg.header.frame_id = frame_id
            self._euler_pub = self.create_publisher(Vector3Stamped, "euler", TELEMETRY_QOS)
        elif self.plant_cls is Satellite:
            self._wheel_msg = JointState()
            self._wheel_msg.header.frame_id = child
            self._wheel_msg.name = ["wheel_x", "wheel_y", "wheel_z"]
            self._wheel_pub = self.create_publisher(JointState, "wheel_speeds", TELEMETRY_QOS)

    def _state_subscribers(self) -> int:
        """Matched subscriptions of ``~/state`` and ``~/state_batch`` together."""
        return state_readers(self._state_pub, self._batch)

    def _readers_status(self, need_j: int, need_state: int) -> str:
        """The start gate's output part for a log line: matched / needed readers."""
        return (f"J subscribers {self._j_pub.get_subscription_count()}/{need_j}, "
                f"~/state(+_batch) subscribers {self._state_subscribers()}/{need_state}")

    def _readers_matched(self, need_j: int, need_state: int) -> bool:
        """The start gate's output part: the J output and ``~/state(+_batch)`` have at least
        ``need_j`` / ``need_state`` matched subscriptions."""
        return self._j_pub.get_subscription_count() >= need_j and self._state_subscribers() >= need_state

    def _setup_batch(self, n: int) -> None:
        self._batch = StateBatch(self, n, ["J", *self.plant.STATE_NAMES]) if n else None

    def _flush_batch(self) -> None:
        if self._batch is not None:
            self._batch.flush()

    def _refresh_listeners(self) -> None:
        """Cache whether the optional outputs have subscribers (refreshed every watchdog tick,
        i.e. at least every lockstep_resend_s / 2, and every 50 realtime ticks): nobody
        listening, nothing serialized."""
        self._listen_state = self._state_pub.get_subscription_count() > 0
        self._listen_odom = self._odom_pub.get_subscription_count() > 0
        extra = self._euler_pub or self._wheel_pub
        self._listen_extra = extra is not None and extra.get_subscription_count() > 0
        self._listen_telemetry = self._listen_odom or self._listen_extra

    def _publish_clock(self, sec: int, nsec: int) -> None:
        """Publish ``Clock(sec, nsec)`` on /clock (lockstep)."""
        if self._raw:
            self._clock_pub.publish(CDR_LE + _TIME.pack(sec, nsec))
        else:
            c = self._clock_msg.clock
            c.sec, c.nanosec = sec, nsec
            self._clock_pub.publish(self._clock_msg)

    def _publish_outputs(self, stamp_ns: int, *, clock: bool) -> None:
        """Publish Clock (lockstep) first, then J, then the state and the telemetry."""
        sec, nsec = divmod(stamp_ns, 1_000_000_000)
        x = self.plant.x
        j = self.plant.objective(x)
        if clock:
            self._publish_clock(sec, nsec)
        if self._j_pub is None:  # a robot-like plant (mujoco_sim publish_j: false): J is not an output
            pass
        elif self._raw:          # hand-serialized CDR: no Python -> C message conversion
            self._j_pub.publish(CDR_LE + _F64.pack(j))
        else:
            self._j_msg.data = j
            self._j_pub.publish(self._j_msg)
        te = self.telemetry_every
        tel = self._listen_telemetry and te and self.k % te == 0
        batch = self._batch is not None and self._batch.wants(stamp_ns)
        if not (self._listen_state or tel or batch or self.on_state is not None):
            return
        xs = x.tolist()
        if batch:
            self._batch.add(stamp_ns, sec, nsec, [j, *xs])
        if self._listen_state:
            if self._raw:
                self._state_pub.publish(self._state_cdr.encode(sec, nsec, xs))
            else:
                st = self._state_msg
                st.header.stamp.sec, st.header.stamp.nanosec = sec, nsec
                st.position = xs
                self._state_pub.publish(st)
        if self.on_state is not None:
            self.on_state(stamp_ns, xs)
        if tel:
            self._publish_telemetry(sec, nsec, xs)

    def _publish_telemetry(self, sec: int, nsec: int, x: list[float]) -> None:
        od = self._odom_msg
        od.header.stamp.sec, od.header.stamp.nanosec = sec, nsec
        pose = od.pose.pose
        tw = od.twist.twist
        cls = self.plant_cls
        if cls is Quadcopter:
            psi, theta, phi, p, q, r = x
            o = pose.orientation
            o.x, o.y, o.z, o.w = euler321_to_quaternion(psi, theta, phi)
            a = tw.angular
            a.x, a.y, a.z = p, q, r
            if self._listen_extra:
                e = self._euler_msg
                e.header.stamp.sec, e.header.stamp.nanosec = sec, nsec
                v = e.vector
                v.x, v.y, v.z = phi, theta, psi
                self._euler_pub.publish(e)
        elif cls is Satellite:
            o = pose.orientation
            o.x, o.y, o.z, o.w = x[0], x[1], x[2], x[3]
            a = tw.angular
            a.x, a.y, a.z = x[4], x[5], x[6]
            if self._listen_extra:
                w = self._wheel_msg
                w.header.stamp.sec, w.header.stamp.nanosec = sec, nsec
                w.velocity = x[7:10]
                self._wheel_pub.publish(w)
        else:                                        # unicycle
            px, py, hd, om, v = x
            pose.position.x, pose.position.y = px, py
            o = pose.orientation
            o.z, o.w = math.sin(0.5 * hd), math.cos(0.5 * hd)
            tw.linear.x = v
            tw.angular.z = om
        if self._listen_odom:
            self._odom_pub.publish(od)
