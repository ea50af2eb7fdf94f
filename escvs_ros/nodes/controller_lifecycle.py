# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The ESC-VS controller as a managed (lifecycle) node: console script ``lifecycle_controller``.

Same node name (``escvs_controller``), parameters, topics, services and numerics as the plain
:class:`escvs_ros.nodes.controller.ControllerNode` (this class *is* one, built in two halves by
its ``_build`` and ``_start``), driven through the standard lifecycle services
(``~/change_state``, ``~/get_state``: ``ros2 lifecycle set /escvs_controller configure``, a
nav2 ``lifecycle_manager``, launch_ros' ``LifecycleNode``). The plain node stays the default
(``controller``); this one starts ``unconfigured`` and does nothing until told:

``configure``
    Reads and validates the parameters (declared at the first configure from the params file
    and ``-p``; after a ``cleanup`` the current values, which may then be changed freely with
    ``ros2 param set``: only the descriptors' ranges apply while unconfigured), builds the law,
    publishers, services and the parameter guard. A refused configuration fails the transition
    (the node stays ``unconfigured``) with the reason in the log and in ``/diagnostics``.
``activate``
    A fresh law and input guard (time origin now), the J subscription and the step, watchdog
    and diagnostics timers: the node commands from here on, exactly like the plain node. No
    command is published before it.
``deactivate``
    Stops the J input and the timers, then publishes the safe output once -- the zero command,
    as the plain node does when it stops -- and nothing after it (``~/enable`` publishes
    nothing while inactive).
``cleanup`` / ``shutdown``
    Release every publisher, subscription, service and timer made by configure/activate
    (shutdown from ``active`` deactivates first, zero command included). The parameters stay
    declared.

Every transition, and every refused one, is reported on ``/diagnostics`` as one status named
``<node fqn>: lifecycle`` (level OK, or ERROR with the reason; values ``state``,
``transition``); rcl also publishes ``~/transition_event`` (lifecycle_msgs/TransitionEvent).
SIGINT/SIGTERM while active publishes the final zero command, as the plain node does.
"""

from __future__ import annotations

import sys
import traceback
from collections.abc import Sequence
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.lifecycle.node import LifecycleNodeMixin

from escvs_ros.errors import ConfigError
from escvs_ros.nodes.controller import ControllerNode
from escvs_ros.ros.clock import set_stamp
from escvs_ros.ros.node_params import current_values, declare_schema
from escvs_ros.ros.pre_shutdown import remove_pre_shutdown_callback
from escvs_ros.ros.qos import TELEMETRY_QOS
from escvs_ros.ros.spin import apply_sched_priority, run_node
from escvs_ros.schemas.controller import CONTROLLER_SCHEMA, NODE_NAME


class LifecycleControllerNode(ControllerNode, LifecycleNode):
    """:class:`ControllerNode` whose set-up is split over the lifecycle transitions."""

    def __init__(self, node_name: str = NODE_NAME, **kwargs: Any) -> None:
        LifecycleNode.__init__(self, node_name, **kwargs)     # not ControllerNode's: nothing built yet
        self._finished = True            # nothing is published until activate
        self._configured = False
        self._declared = False
        self._track: list | None = None
        self._built: list = []
        self._started: list = []
        self._lc_pub = self.create_publisher(DiagnosticArray, "/diagnostics", TELEMETRY_QOS)
        self._lc_name = f"{self.get_fully_qualified_name()}: lifecycle"
        self.get_logger().info("ESC-VS controller (lifecycle): unconfigured; waiting for 'configure'")

    # ------------------------------------------------------------------ entity tracking
    def _tracked(self, entity: Any) -> Any:
        track = getattr(self, "_track", None)     # Node.__init__ creates its own entities first
        if track is not None:
            track.append(entity)
        return entity

    def create_publisher(self, *args: Any, **kwargs: Any) -> Any:  # noqa: D102
        return self._tracked(super().create_publisher(*args, **kwargs))

    def create_subscription(self, *args: Any, **kwargs: Any) -> Any:  # noqa: D102
        return self._tracked(super().create_subscription(*args, **kwargs))

    def create_service(self, *args: Any, **kwargs: Any) -> Any:  # noqa: D102
        return self._tracked(super().create_service(*args, **kwargs))

    def create_timer(self, *args: Any, **kwargs: Any) -> Any:  # noqa: D102
        return self._tracked(super().create_timer(*args, **kwargs))

    def _destroy(self, entities: list) -> None:
        for e in reversed(entities):
            for destroy in (self.destroy_timer, self.destroy_subscription, self.destroy_publisher,
                            self.destroy_service):
                if destroy(e):
                    break
        entities.clear()

    # ------------------------------------------------------------------ reporting
    def _report(self, transition: str, ok: bool, message: str, state: str) -> None:
        """Log a transition (or its refusal) and publish it on /diagnostics; ``state`` is the
        state the node ends in."""
        if ok:
            self.get_logger().info(f"lifecycle {transition}: {message}")
        else:
            self.get_logger().error(f"lifecycle {transition} refused: {message}")
        arr = DiagnosticArray()
        set_stamp(arr.header.stamp, self.get_clock().now().nanoseconds)
        st = DiagnosticStatus()
        st.level = DiagnosticStatus.OK if ok else DiagnosticStatus.ERROR
        st.name = self._lc_name
        st.hardware_id = self.get_fully_qualified_name()
        st.message = f"{transition}: {message}" if ok else f"{transition} refused: {message}"
        st.values = [KeyValue(key="transition", value=transition), KeyValue(key="state", value=state)]
        arr.status = [st]
        self._lc_pub.publish(arr)

    def _LifecycleNodeMixin__on_change_state(self, req: Any, resp: Any) -> Any:  # noqa: N802
        """The ``~/change_state`` service, refusing a transition that does not exist from the
        current state instead of dying: rclpy 7.1.6 raises RCLError out of the service callback
        for a transition *id* that is not registered (a label is checked, an id is not), which
        ends the process."""
        try:
            return LifecycleNodeMixin._LifecycleNodeMixin__on_change_state(self, req, resp)  # type: ignore[attr-defined]
        except _rclpy.RCLError:
            state = self._state_machine.current_state[1]
            what = req.transition.label or f"transition id {req.transition.id}"
            self._report(what, False, f"not a transition from state '{state}'", state)
            resp.success = False
            return resp

    # ------------------------------------------------------------------ halves
    def _release(self) -> None:
        """Undo configure (and activate): every entity made by them, the guards, the hooks."""
        self._stop(publish=False)
        self._destroy(self._built)
        guard = getattr(self, "_params", None)
        if guard is not None:
            guard.remove()
            self._params = None
        remove_pre_shutdown_callback(self.context, self._final_zero)
        self._configured = False

    def _stop(self, *, publish: bool) -> None:
        """Undo activate: J input and timers gone; the zero command once if ``publish``."""
        was_active = not self._finished
        self._finished = True
        order = getattr(self, "_order", None)
        if order is not None:
            order.close()
            self._order = None
        self._destroy(self._started)
        self._timer = self._watchdog = self._diag_timer = self._j_sub = None
        if was_active and publish:
            if self._batch is not None:
                self._batch.flush()
            self._publish_zero()

    # ------------------------------------------------------------------ transitions
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:  # noqa: ARG002
        """Validate the parameters and build (no J input, no timer, nothing published)."""
        self._track = self._built
        try:
            first = not self._declared
            values = (current_values(self, CONTROLLER_SCHEMA) if self._declared
                      else declare_schema(self, CONTROLLER_SCHEMA))
            self._declared = True
            if first:                    # the parameters exist from the first configure on
                apply_sched_priority([self])
            self._build(values)
            self._finished = True        # _build readies the plain node's outputs: not before activate
        except ConfigError as exc:
            self._track = None
            self._release()
            self._report("configure", False, f"{exc} (stays unconfigured)", "unconfigured")
            return TransitionCallbackReturn.FAILURE
        except Exception:  # noqa: BLE001 - the transition fails loudly, the node lives on
            self._track = None
            self._release()
            self._report("configure", False, "unexpected error (stays unconfigured):\n" + traceback.format_exc(),
                         "unconfigured")
            return TransitionCallbackReturn.FAILURE
        finally:
            self._track = None
        self._configured = True
        cfg = self.config
        self._report("configure", True, f"inactive: {cfg.n} axes {list(cfg.axes)}, {cfg.j_topic} -> "
                     f"{cfg.command_topic} ({cfg.command_type}), trigger={cfg.trigger}", "inactive")
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:  # noqa: ARG002
        """A fresh law; subscribe J and start the timers: commanding from now on."""
        self._track = self._started
        try:
            self._make_core()
            self._finished = False
            self._start()
        except Exception:  # noqa: BLE001
            self._track = None
            self._stop(publish=False)
            self._report("activate", False, "unexpected error (stays inactive):\n" + traceback.format_exc(),
                         "inactive")
            return TransitionCallbackReturn.FAILURE
        finally:
            self._track = None
        self._report("activate", True, "active: commanding", "active")
        return TransitionCallbackReturn.SUCCESS

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:  # noqa: ARG002
        """Stop, then publish the safe output (the zero command) once."""
        self._stop(publish=True)
        self._report("deactivate", True, "inactive: J input and timers stopped, zero command published once",
                     "inactive")
        return TransitionCallbackReturn.SUCCESS

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:  # noqa: ARG002
        """Release everything configure made (parameters stay declared)."""
        self._release()
        self._report("cleanup", True, "unconfigured: publishers, services and timers released", "unconfigured")
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: LifecycleState | None = None) -> TransitionCallbackReturn | None:
        """The ``shutdown`` transition (with ``state``), or the process stopping (run_node, no
        argument: the final zero command if active, as the plain node)."""
        if state is None:
            if not self._finished:
                self._final_zero()
            return None
        self._stop(publish=True)
        self._release()
        self._report("shutdown", True, "finalized: released", "finalized")
        return TransitionCallbackReturn.SUCCESS

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:  # noqa: ARG002
        """A transition raised: stop with the zero command, release, back to unconfigured."""
        self._stop(publish=True)
        self._release()
        self._report("error", False, "error processing: released, back to unconfigured", "unconfigured")
        return TransitionCallbackReturn.SUCCESS

    def _final_zero(self) -> None:
        if self._finished:
            return
        self._stop(publish=True)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point: ``lifecycle_controller --ros-args --params-file config/quad.yaml``, then
    ``ros2 lifecycle set /escvs_controller configure`` and ``... activate``."""
    return run_node(LifecycleControllerNode, argv=argv, schema=CONTROLLER_SCHEMA)


if __name__ == "__main__":
    sys.exit(main())
