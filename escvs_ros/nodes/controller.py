"""ESC-VS controller node ``escvs_controller``.

Parameters: :data:`escvs_ros.controller_config.CONTROLLER_SCHEMA` (declared with descriptors
by :func:`escvs_ros.ros.node_params.declare_schema`). All numerics are in
:class:`escvs_ros.law.EscVsLaw`; this node only moves data between topics and the law.

Topics (relative names, remappable)
    ``j_topic`` (default ``J``, std_msgs/Float64, in)
        The objective. The latest value and its node-clock arrival time are stored.
    ``command_topic`` (default ``command``, out)
        geometry_msgs/WrenchStamped (``command_type: wrench``) or geometry_msgs/Vector3Stamped
        (``command_type: vector3``, torque axes only). ``header.stamp`` = node-clock time of the
        step (the exact integer-ns time the law was evaluated at), ``header.frame_id`` =
        ``frame_id``. Entry ``i`` of :attr:`EscVsLaw.command` goes to component ``axes[i]``;
        entries with axis ``none`` and unmapped components are 0.
    ``~/state`` (sensor_msgs/JointState, out)
        One message per step, same stamp as the command. ``velocity`` and ``effort`` are empty;
        ``name[i]`` labels ``position[i]``:

        ============== ============================================================
        ``J_used``     J sample the law used (a non-finite J is replaced by the last good one)
        ``J_filtered`` high-pass filtered J, ``J_used - e*h`` (= J_used when e = 0)
        ``uhat``       control estimate uhat
        ``h``          high-pass filter state h
        ``phase``      dither phase omega*(t - t0) of this step, wrapped to [0, 2 pi) [rad]
        ``flags``      bit flags of the step (float): 1 non-finite J rejected, 2 uhat clamped,
                       4 command saturated, 8 time went backwards, 16 not started (no J yet)
        ``u.<label>``  generalized input u_i of this step (EscVsLaw.u): C_i*uhat + A_i*omega*cos(phase),
                       or, with ``hold_compensation`` (default), the law averaged over the
                       coming hold interval 1/rate_hz (see escvs_ros/law.py), one per entry
        ``cmd.<label>`` physical command clip(B_i*u_i, +-command_limit_i), one per entry
        ============== ============================================================

        ``<label>`` is the entry's axis name (``torque.x`` ...), or its index (``2``) for an
        entry whose axis is ``none``. The names are fixed for the life of the node.

Triggers
    ``timer``: a timer at ``rate_hz`` on the node clock (wall or sim time) runs one step at the
    node-clock time with the latest J; the law integrates over the measured dt (rcl timers
    skip missed periods). Before the first J arrives the law is not stepped (its time origin
    is the first step with a J) and a *zero command* is published each tick with state flag 16,
    so downstream sees the controller alive and the plant holds zero input.
    ``measurement``: each J message runs one step at the node-clock time of its arrival and
    publishes one command (deterministic lockstep). In sim time the plant must publish
    ``/clock`` = t *before* the J of time t; the command is then stamped t. A repeated J at
    the same t (plant re-publishing after a timeout) re-runs the step without integrating
    (dt = 0) and re-publishes the same command. ``rate_hz`` should still be the plant's step
    rate: it sets the hold-compensation horizon.

Run-time parameters
    ``k, e, C, A, uhat_limit, command_limit`` may be changed while running (validated as a
    whole with the full controller config; EscVsLaw.set_params keeps the state). Other
    parameters are refused with a reason.

Shutdown
    :meth:`ControllerNode.on_shutdown` (called by ``run_node`` before the context goes down)
    publishes one zero command and waits up to 0.5 s for it to be acknowledged.
"""

from __future__ import annotations

import math
import sys
from typing import Sequence

from geometry_msgs.msg import Vector3Stamped, WrenchStamped
from rclpy.duration import Duration
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

from ..controller_config import CONTROLLER_SCHEMA, NODE_NAME, ControllerConfig
from ..law import FLAG_NOT_STARTED, EscVsLaw
from ..ros.clock import set_stamp
from ..ros.node_params import ParamUpdate, add_validated_param_callback, declare_schema
from ..ros.qos import COMMAND_QOS, J_QOS, STATE_QOS
from ..ros.spin import run_node
from ..ros.wrench import AxisWriter
from ..timeconv import ns_to_s

#: Fixed leading entries of ``~/state``.
STATE_HEAD = ("J_used", "J_filtered", "uhat", "h", "phase", "flags")


def state_names(axes: Sequence[str]) -> list[str]:
    """``name[]`` of the ``~/state`` JointState for a controller with these axes."""
    labels = [a if a != "none" else str(i) for i, a in enumerate(axes)]
    return [*STATE_HEAD, *(f"u.{lb}" for lb in labels), *(f"cmd.{lb}" for lb in labels)]


class ControllerNode(Node):
    """The ESC-VS controller (see the module docstring)."""

    def __init__(self, node_name: str = NODE_NAME, **kwargs) -> None:
        super().__init__(node_name, **kwargs)
        try:
            self._setup()
        except BaseException:
            self.destroy_node()
            raise

    def _setup(self) -> None:
        values = declare_schema(self, CONTROLLER_SCHEMA)
        cfg = ControllerConfig.from_values(values)
        self.config = cfg
        self.law = EscVsLaw(cfg.law)
        self._clock = self.get_clock()
        self._latest_j = math.nan
        self._latest_j_ns: int | None = None
        self._steps = 0

        if cfg.command_type == "vector3":
            self._cmd_msg = Vector3Stamped()
            self._cmd_payload = self._cmd_msg.vector
        else:
            self._cmd_msg = WrenchStamped()
            self._cmd_payload = self._cmd_msg.wrench
        self._cmd_msg.header.frame_id = cfg.frame_id
        self._writer = AxisWriter(cfg.axes, cfg.command_type)
        self._cmd_pub = self.create_publisher(type(self._cmd_msg), cfg.command_topic, COMMAND_QOS)

        self._state_msg = JointState()
        self._state_msg.name = state_names(cfg.axes)
        self._state_msg.header.frame_id = cfg.frame_id
        self._state_pub = self.create_publisher(JointState, "~/state", STATE_QOS)

        if cfg.trigger == "measurement":
            self._j_sub = self.create_subscription(Float64, cfg.j_topic, self._on_j_step, J_QOS)
            self._timer = None
        else:
            self._j_sub = self.create_subscription(Float64, cfg.j_topic, self._on_j_store, J_QOS)
            self._timer = self.create_timer(1.0 / cfg.rate_hz, self._on_timer)

        self._params = add_validated_param_callback(
            self, CONTROLLER_SCHEMA, self._apply_params, ControllerConfig.from_values, values=values)
        self.get_logger().info(
            f"ESC-VS controller: {cfg.n} axes {list(cfg.axes)}, trigger={cfg.trigger}"
            + (f" at {cfg.rate_hz:g} Hz" if cfg.trigger == "timer" else "")
            + f", {cfg.j_topic} -> {cfg.command_topic} ({cfg.command_type})")

    # ------------------------------------------------------------------ callbacks
    def _on_j_store(self, msg: Float64) -> None:
        self._latest_j = msg.data
        self._latest_j_ns = self._clock.now().nanoseconds

    def _on_j_step(self, msg: Float64) -> None:
        t_ns = self._clock.now().nanoseconds
        self._latest_j = msg.data
        self._latest_j_ns = t_ns
        self._step(t_ns, msg.data)

    def _on_timer(self) -> None:
        t_ns = self._clock.now().nanoseconds
        if self._latest_j_ns is None:
            self._publish_idle(t_ns)
            return
        self._step(t_ns, self._latest_j)

    # ------------------------------------------------------------------ stepping
    def _step(self, t_ns: int, j: float) -> None:
        law = self.law
        law.step(ns_to_s(t_ns), j)
        cmd = law.command.tolist()
        self._publish(t_ns, cmd, law.u.tolist(), float(law.last_flags))

    def _publish(self, t_ns: int, cmd: list[float], u: list[float], flags: float) -> None:
        law = self.law
        set_stamp(self._cmd_msg.header.stamp, t_ns)
        self._writer.write(self._cmd_payload, cmd)
        self._cmd_pub.publish(self._cmd_msg)
        st = self._state_msg
        set_stamp(st.header.stamp, t_ns)
        st.position = [law.j_used, law.j_filtered, law.uhat, law.h, law.phase_rad, flags, *u, *cmd]
        self._state_pub.publish(st)
        self._steps += 1

    def _publish_idle(self, t_ns: int) -> None:
        zeros = [0.0] * self.config.n
        self._publish(t_ns, zeros, zeros, float(FLAG_NOT_STARTED))

    def _apply_params(self, upd: ParamUpdate) -> None:
        cfg: ControllerConfig = upd.checked
        self.law.set_params(cfg.law)
        self.config = cfg

    # ------------------------------------------------------------------ shutdown
    def on_shutdown(self) -> None:
        """Publish one zero command (stamped now) and wait briefly for it to be acknowledged."""
        t_ns = self._clock.now().nanoseconds
        set_stamp(self._cmd_msg.header.stamp, t_ns)
        self._writer.zero(self._cmd_payload)
        self._cmd_pub.publish(self._cmd_msg)
        self._cmd_pub.wait_for_all_acked(Duration(seconds=0.5))


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point: ``controller --ros-args --params-file config/quad.yaml``."""
    return run_node(ControllerNode, argv=argv)


if __name__ == "__main__":
    sys.exit(main())
