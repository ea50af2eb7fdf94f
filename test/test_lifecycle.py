# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The lifecycle controller (``lifecycle_controller``) over DDS, driven from a probe node through
the standard lifecycle services (lifecycle_msgs ChangeState / GetState), as ``ros2 lifecycle
set`` or a lifecycle manager does: no command before ``activate``, commands while active, the
zero command exactly once on ``deactivate`` and nothing after it, ``cleanup`` releasing the
publishers, refused transitions (an invalid one, a configure with a bad parameter, with its
reason in ``/diagnostics``), re-configure after fixing the parameter, and ``shutdown``.
"""

from __future__ import annotations

import math
import os
import resource

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetState
from std_msgs.msg import Float64
from support.harness import REPO

MODULE = "escvs_ros.nodes.controller_lifecycle"
NODE = "escvs_controller"


def is_zero(msg: WrenchStamped) -> bool:
    f, t = msg.wrench.force, msg.wrench.torque
    return all(v == 0.0 for v in (f.x, f.y, f.z, t.x, t.y, t.z))


class Driver:
    """The probe's side: J publisher, command / diagnostics collectors, lifecycle calls."""

    def __init__(self, probe) -> None:
        self.probe = probe
        self.j = probe.publisher(Float64, "J")
        self.cmd = probe.subscribe(WrenchStamped, "command")
        self.diag = probe.subscribe(DiagnosticArray, "/diagnostics")
        self.k = 0

    def feed(self) -> None:
        """One J sample (a bowl the controller can descend: its value does not matter here)."""
        self.k += 1
        self.j.publish(Float64(data=1.0 + 0.1 * math.sin(0.05 * self.k)))

    def spin(self, seconds: float) -> None:
        import time

        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.feed()
            self.probe.spin_for(0.005)

    def change(self, transition_id: int) -> bool:
        req = ChangeState.Request()
        req.transition = Transition(id=transition_id)
        return self.probe.call(ChangeState, f"{NODE}/change_state", req, 20.0).success

    def state(self) -> str:
        return self.probe.call(GetState, f"{NODE}/get_state", GetState.Request(), 10.0).current_state.label

    def lifecycle_status(self) -> list:
        name = f"{self.probe.namespace}/{NODE}: lifecycle"
        return [s for m in self.diag.msgs for s in m.status if s.name == name]


def test_lifecycle_transitions_over_dds(spawn, ros_probe):
    params = spawn.ns_params(REPO / "config" / "quad.yaml")
    node = spawn.node(MODULE, "--params-file", str(params), "-p", "rate_hz:=200.0", "-p", "sched_priority:=1",
                      clock=False)
    d = Driver(ros_probe)
    assert d.state() == "unconfigured"
    assert "sched_priority" not in spawn.stderr(node)      # its parameters exist from configure on
    # unconfigured: no command publisher at all, J is not read
    d.spin(0.5)
    assert len(d.cmd) == 0 and d.j.get_subscription_count() == 0
    # a transition that does not exist from here is refused (by id: rclpy 7.1.6 alone would die)
    assert not d.change(Transition.TRANSITION_ACTIVATE)
    assert d.state() == "unconfigured"
    assert node.poll() is None
    assert ros_probe.spin_until(lambda: any("not a transition from state 'unconfigured'" in s.message
                                            for s in d.lifecycle_status()), 5.0)

    assert d.change(Transition.TRANSITION_CONFIGURE)
    assert d.state() == "inactive"
    # the process's threads on SCHED_FIFO from the first configure (or the OS's refusal, logged)
    fifo_ok = os.geteuid() == 0 or resource.getrlimit(resource.RLIMIT_RTPRIO)[0] >= 1
    assert spawn.wait_stderr(node, "threads on SCHED_FIFO priority 1" if fifo_ok else "SCHED_FIFO priority 1 refused",
                             10.0), spawn.stderr(node)
    assert ros_probe.wait_matched(d.cmd)              # the publisher exists ...
    d.spin(0.5)
    assert len(d.cmd) == 0                            # ... but nothing is commanded before activate
    assert ros_probe.spin_until(lambda: any("configure" in s.message for s in d.lifecycle_status()), 5.0)

    assert d.change(Transition.TRANSITION_ACTIVATE)
    assert d.state() == "active"
    assert ros_probe.wait_matched(d.j)
    assert ros_probe.spin_until(lambda: sum(not is_zero(m) for m in d.cmd.msgs) >= 50, 20.0, poll=d.feed), \
        "no law output while active"

    assert d.change(Transition.TRANSITION_DEACTIVATE)
    assert d.state() == "inactive"
    d.spin(0.6)                                       # J keeps coming: nothing may answer it
    msgs = d.cmd.msgs
    last_active = max(i for i, m in enumerate(msgs) if not is_zero(m))
    tail = msgs[last_active + 1:]
    assert len(tail) == 1 and is_zero(tail[0]), f"{len(tail)} commands after the last law output"
    n = len(d.cmd)
    d.spin(0.3)
    assert len(d.cmd) == n
    status = d.lifecycle_status()
    for word in ("configure", "activate", "deactivate"):
        assert any(s.message.startswith(word) and s.level == b"\x00" for s in status), word

    # cleanup releases the command publisher; a bad parameter set while unconfigured makes
    # configure fail with the reason (in /diagnostics), the node stays unconfigured
    assert d.change(Transition.TRANSITION_CLEANUP)
    assert d.state() == "unconfigured"
    assert ros_probe.spin_until(lambda: d.cmd.sub.get_publisher_count() == 0, 10.0)
    res = ros_probe.set_parameters(NODE, {"C": [1.0, 2.0]})
    assert res[0].successful, res[0].reason
    assert not d.change(Transition.TRANSITION_CONFIGURE)
    assert d.state() == "unconfigured"
    assert ros_probe.spin_until(
        lambda: any(s.message.startswith("configure refused") and "C" in s.message and s.level == b"\x02"
                    for s in d.lifecycle_status()), 5.0), [s.message for s in d.lifecycle_status()]
    refused = next(s for s in d.lifecycle_status() if s.message.startswith("configure refused"))
    assert "same length" in refused.message and "stays unconfigured" in refused.message
    assert "lifecycle configure refused" in spawn.stderr(node)
    # fixed: configure works again; shutdown from inactive finalizes the node
    assert ros_probe.set_parameters(NODE, {"C": [20.5333, 31.6, 14.2308]})[0].successful
    assert d.change(Transition.TRANSITION_CONFIGURE)
    assert d.state() == "inactive"
    assert d.change(Transition.TRANSITION_INACTIVE_SHUTDOWN)
    assert d.state() == "finalized"
    assert len(d.cmd) == n                            # never active again: no command
    assert spawn.stop(node) == 0


def test_configure_with_a_bad_start_parameter_fails_with_the_reason(spawn, ros_probe):
    node = spawn.node(MODULE, "-p", "C:=[1.0, 2.0]", "-p", "A:=[0.1]", "-p", "k:=1.0", "-p", "omega:=10.0",
                      "-p", "e:=1.0", "-p", "axes:=[torque.x]", clock=False)
    d = Driver(ros_probe)
    assert d.state() == "unconfigured"
    assert not d.change(Transition.TRANSITION_CONFIGURE)
    assert d.state() == "unconfigured"
    assert ros_probe.spin_until(lambda: any(s.message.startswith("configure refused")
                                            for s in d.lifecycle_status()), 5.0)
    msg = next(s.message for s in d.lifecycle_status() if s.message.startswith("configure refused"))
    assert "same length" in msg, msg
    assert node.poll() is None                        # the node lives on, unconfigured
    assert spawn.stop(node) == 0
