# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Run-time rules of the law's J-scaling options on the escvs_controller node, over real DDS:
the gain schedule's parameters and the bounded update's phase-rate limit change at run time, the
bounded update itself (it re-phases the dither) only at start-up, and bad values are refused with
the reason."""

from __future__ import annotations

import pytest

pytest.importorskip("rclpy")

from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64  # noqa: E402
from support.controller import MODULE, NODE, connect  # noqa: E402
from support.controller import state_dict as _state  # noqa: E402
from support.params import QUAD_CONTROLLER  # noqa: E402

from escvs_ros.ros.qos import STATE_QOS  # noqa: E402


def test_scaling_options_at_run_time(spawn, ros_probe, params_file):
    pf = params_file(NODE, {**QUAD_CONTROLLER, "trigger": "measurement", "bounded_ref": 0.05})
    p = spawn.node(MODULE, "--params-file", str(pf))
    state = ros_probe.subscribe(JointState, f"{NODE}/state", STATE_QOS)
    jpub = ros_probe.publisher(Float64, "J")
    assert ros_probe.wait_matched(jpub, state), spawn.stderr(p)
    assert ros_probe.get_parameters(NODE, ["gain_ref", "gain_power", "gain_tau_s", "bounded_ref"]) == {
        "gain_ref": 0.0, "gain_power": 1.0, "gain_tau_s": 0.0, "bounded_ref": 0.05}
    for change in ({"gain_ref": 0.2}, {"gain_power": 0.5}, {"gain_tau_s": 2.0}, {"gain_ref": 0.0},
                   {"bounded_rate": 0.5}, {"bounded_rate": 0.0}):
        res = ros_probe.set_parameters(NODE, change)
        assert res[0].successful, (change, res[0].reason)
    res = ros_probe.set_parameters(NODE, {"bounded_ref": 0.1})
    assert not res[0].successful and "bounded_ref" in res[0].reason and "run time" in res[0].reason
    for bad in ({"gain_power": 0.0}, {"gain_power": 3.0}, {"gain_ref": -1.0}, {"gain_tau_s": -1.0},
                {"bounded_rate": 0.99}):
        res = ros_probe.set_parameters(NODE, bad)
        assert not res[0].successful and next(iter(bad)) in res[0].reason, (bad, res[0].reason)
    # the bounded update is running: J jumping to 1e6 moves uhat by at most k J_s omega per second
    # (the paper's law would move it by ~k J = 4e6)
    connect(ros_probe, jpub, state)
    state.clear()
    for i in range(5):
        jpub.publish(Float64(data=1e6))
        assert ros_probe.spin_until(lambda i=i: len(state) > i, 5.0), f"step {i}"
    uhat = _state(state.last)["uhat"]
    assert abs(uhat) < 1e3, uhat
    assert spawn.stop(p) == 0
