# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Run-time rules of the robust law options on the escvs_controller node, over real DDS."""

from __future__ import annotations

from sensor_msgs.msg import JointState
from std_msgs.msg import Float64
from support.controller import MODULE, NODE, connect
from support.controller import state_dict as _state
from support.params import QUAD_AXES, QUAD_CONTROLLER

from escvs_ros.ros.qos import STATE_QOS


def test_robust_options_at_run_time(spawn, ros_probe, params_file):
    pf = params_file(NODE, {**QUAD_CONTROLLER, "trigger": "measurement"})
    p = spawn.node(MODULE, "--params-file", str(pf))
    state = ros_probe.subscribe(JointState, f"{NODE}/state", STATE_QOS)
    jpub = ros_probe.publisher(Float64, "J")
    assert ros_probe.wait_matched(jpub, state), spawn.stderr(p)
    # declared with their defaults (off)
    got = ros_probe.get_parameters(NODE, ["kp", "lpf_stages", "lpf_cutoff", "leak", "demod_phase"])
    assert got == {"kp": 0.0, "lpf_stages": 3, "lpf_cutoff": 0.5, "leak": 0.0, "demod_phase": 0.0}
    # dynamic options: accepted
    assert ros_probe.get_parameters(NODE, ["delay_comp_s", "delay_comp_hessian"]) == {
        "delay_comp_s": 0.0, "delay_comp_hessian": 0.0}
    for change in ({"kp": 10.0}, {"lpf_cutoff": 0.7}, {"leak": 0.1}, {"demod_phase": 3.0},
                   {"delay_comp_s": 0.05, "delay_comp_hessian": -0.02}):
        res = ros_probe.set_parameters(NODE, change)
        assert res[0].successful, (change, res[0].reason)
    # structural (filter size) and out of range / wrong length: refused with the reason
    res = ros_probe.set_parameters(NODE, {"lpf_stages": 2})
    assert not res[0].successful and "lpf_stages" in res[0].reason and "run time" in res[0].reason
    res = ros_probe.set_parameters(NODE, {"demod_phase": 4.0})
    assert not res[0].successful
    res = ros_probe.set_parameters(NODE, {"delay_comp_s": -0.1})
    assert not res[0].successful and "delay_comp_s" in res[0].reason
    res = ros_probe.set_parameters(NODE, {"bias": [0.1, 0.2]})
    assert not res[0].successful and "bias" in res[0].reason
    # an accepted bias reaches the running law: with C = A = 0 the output is the bias itself
    res = ros_probe.set_parameters(NODE, {"C": [0.0, 0.0, 0.0], "A": [0.0, 0.0, 0.0],
                                          "bias": [0.5, -0.25, 0.0]}, atomic=True)
    assert res[0].successful, res[0].reason
    connect(ros_probe, jpub, state)
    state.clear()
    for i in range(5):
        jpub.publish(Float64(data=1.0))
        assert ros_probe.spin_until(lambda i=i: len(state) > i, 5.0), f"step {i}"
    st = _state(state.last)
    assert [st[f"u.{ax}"] for ax in QUAD_AXES] == [0.5, -0.25, 0.0]
    assert spawn.stop(p) == 0
