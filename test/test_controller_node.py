# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The escvs_controller node in a separate process over real DDS.

Speed is measured in the benchmarks; here the timer rate is only checked against a broad band.
"""

from __future__ import annotations

import math
import signal

import pytest
from geometry_msgs.msg import Vector3Stamped, WrenchStamped
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray
from support.controller import MODULE, NODE, connect, stamped_answer
from support.controller import state_dict as _state
from support.harness import REPO
from support.params import QUAD_AXES, QUAD_CONTROLLER, QUAD_SCALE

from escvs_ros.core.law import FLAG_NOT_STARTED, FLAG_UHAT_CLAMPED
from escvs_ros.core.safety import FLAG_STALE
from escvs_ros.nodes.controller import state_names
from escvs_ros.ros.clock import stamp_to_ns
from escvs_ros.ros.qos import COMMAND_MONITOR_QOS, STATE_QOS
from escvs_ros.ros.wrench import AxisReader

AXES = QUAD_AXES
SCALE = QUAD_SCALE
QUAD = QUAD_CONTROLLER


def _check_state_consistent(st: dict[str, float]) -> None:
    """Cmd = B * u (no command limit configured) on every axis."""
    for ax, b in zip(AXES, SCALE):
        assert st[f"cmd.{ax}"] == pytest.approx(b * st[f"u.{ax}"], rel=1e-12, abs=1e-300)


def test_timer_rate_idle_reaction_to_j_and_final_zero(spawn, ros_probe, params_file):
    pf = params_file(NODE, {**QUAD, "rate_hz": 1000.0, "frame_id": "body"})
    p = spawn.node(MODULE, "--params-file", str(pf))
    cmd = ros_probe.subscribe(WrenchStamped, "command", COMMAND_MONITOR_QOS)
    assert ros_probe.spin_until(lambda: len(cmd) >= 5), spawn.stderr(p)
    reader = AxisReader(AXES)

    # before any J: zero commands, stamped, frame_id from the params file
    for m in cmd.msgs:
        assert m.header.frame_id == "body"
        assert reader.read(m.wrench) == [0.0, 0.0, 0.0]
        assert [m.wrench.force.x, m.wrench.force.y, m.wrench.force.z] == [0.0, 0.0, 0.0]

    # rate over 300 periods (broad band: speed is benchmarked elsewhere)
    cmd.clear()
    assert ros_probe.spin_until(lambda: len(cmd) >= 300, 20.0), len(cmd)
    n = len(cmd)
    stamps = [stamp_to_ns(m.header.stamp) for m in cmd.msgs]
    assert all(b > a for a, b in zip(stamps, stamps[1:])), "command stamps not increasing"
    span_s = (stamps[-1] - stamps[0]) / 1e9
    rate = (n - 1) / span_s
    # the timer's grid, not a speed: rcl timers skip missed periods, so on a loaded machine the
    # rate drops but the typical (median) period stays 1/rate_hz = 1 ms; a wrong rate would not
    per = sorted(b - a for a, b in zip(stamps, stamps[1:]))
    med_ms = per[len(per) // 2] / 1e6
    assert n > 10 and 0.8 < med_ms < 1.2, \
        f"{n} commands over {span_s:.3f} s ({rate:.0f} Hz), median period {med_ms:.3f} ms"

    # ~/state layout; idle flag before the first J
    state = ros_probe.subscribe(JointState, f"{NODE}/state", STATE_QOS)
    assert ros_probe.spin_until(lambda: len(state) >= 3), "no ~/state"
    assert list(state.last.name) == state_names(AXES)
    assert list(state.last.name)[:6] == ["J_used", "J_filtered", "uhat", "h", "phase", "flags"]
    assert len(state.last.velocity) == 0 and len(state.last.effort) == 0
    # not started (16); stale (32) as well once j_timeout_s (0.5 s) passed without any J
    assert int(_state(state.last)["flags"]) & ~FLAG_STALE == FLAG_NOT_STARTED
    assert _state(state.last)["stale"] == float(bool(int(_state(state.last)["flags"]) & FLAG_STALE))

    # reaction to J: uhat moves away from uhat0 = 0, J_used follows, commands become nonzero
    jpub = ros_probe.publisher(Float64, "J")
    assert ros_probe.wait_matched(jpub)
    connect(ros_probe, jpub, state, value=2.0)
    last_j = None
    for i in range(60):
        last_j = 2.0 + math.sin(0.3 * i)
        jpub.publish(Float64(data=last_j))
        ros_probe.spin_for(0.005)
    # the timer's next step after the last J's arrival uses it (an event, not a fixed delay)
    assert ros_probe.spin_until(lambda: _state(state.last)["J_used"] == last_j, 5.0), _state(state.last)
    st = _state(state.last)
    assert st["uhat"] != 0.0
    assert int(st["flags"]) & FLAG_NOT_STARTED == 0
    assert st["J_filtered"] == pytest.approx(st["J_used"] - QUAD["e"] * st["h"], rel=1e-12)
    assert 0.0 <= st["phase"] < 2 * math.pi
    _check_state_consistent(st)
    assert any(reader.read(m.wrench) != [0.0, 0.0, 0.0] for m in cmd.msgs[-50:])

    # state and command of the same step agree (same stamp, same values)
    by_stamp = {stamp_to_ns(m.header.stamp): m for m in cmd.msgs}
    matched = 0
    for s in state.msgs[-20:]:
        c = by_stamp.get(stamp_to_ns(s.header.stamp))
        if c is not None:
            matched += 1
            sd = _state(s)
            assert reader.read(c.wrench) == [sd[f"cmd.{a}"] for a in AXES]
    assert matched > 0

    # SIGINT: on_shutdown publishes one final zero command, exit code 0
    n_before = len(cmd)
    p.send_signal(signal.SIGINT)
    assert p.wait(timeout=10) == 0, spawn.stderr(p)
    # the node waited for the final command's acknowledgement before it exited: it is here
    assert ros_probe.spin_until(lambda: len(cmd) > n_before and reader.read(cmd.last.wrench) == [0.0, 0.0, 0.0],
                                5.0), (len(cmd), n_before)
    assert stamp_to_ns(cmd.last.header.stamp) >= stamp_to_ns(cmd.msgs[-2].header.stamp)
    assert "Traceback" not in spawn.stderr(p)


def test_timer_trigger_j_through_remaps_and_a_nonfinite_burst(spawn, ros_probe, params_file):
    """Timer trigger: the J subscription honours the node's remaps (``-r J:=...``) and
    namespace, every J of a burst is classified (the non-finite ones rejected, never used)."""
    pf = params_file(NODE, {**QUAD, "rate_hz": 500.0})
    p = spawn.node(MODULE, "--params-file", str(pf), "-r", "J:=J_remapped")
    state = ros_probe.subscribe(JointState, f"{NODE}/state", STATE_QOS)
    assert ros_probe.spin_until(lambda: len(state) >= 3), spawn.stderr(p)
    jpub = ros_probe.publisher(Float64, "J_remapped")
    assert ros_probe.wait_matched(jpub), spawn.stderr(p)
    connect(ros_probe, jpub, state, value=3.0)
    subs = ros_probe.node.get_subscriptions_info_by_topic(f"{ros_probe.namespace}/J_remapped")
    assert [s.node_name for s in subs] == [NODE], [s.node_name for s in subs]
    assert subs[0].node_namespace == ros_probe.namespace
    for v in (math.nan, math.inf, 2.5):          # in one burst: taken together at one step
        jpub.publish(Float64(data=v))
    assert ros_probe.spin_until(lambda: _state(state.last)["J_used"] == 2.5, 10.0), _state(state.last)
    # the non-finite samples were classified and rejected, although the step used the last one
    assert spawn.wait_stderr(p, "non-finite J (nan) rejected", timeout=10.0), spawn.stderr(p)[-2000:]
    assert all(math.isfinite(_state(m)["J_used"]) for m in state.msgs)
    assert spawn.stop(p) == 0, spawn.stderr(p)[-2000:]


def test_measurement_trigger_vector3_one_command_per_j(spawn, ros_probe, params_file):
    pf = params_file(NODE, {**QUAD, "trigger": "measurement", "command_type": "vector3",
                            "command_topic": "torque_cmd"})
    p = spawn.node(MODULE, "--params-file", str(pf))
    cmd = ros_probe.subscribe(Vector3Stamped, "torque_cmd", COMMAND_MONITOR_QOS)
    state = ros_probe.subscribe(JointState, f"{NODE}/state", STATE_QOS)
    jpub = ros_probe.publisher(Float64, "J")
    assert ros_probe.wait_matched(jpub, cmd, state), spawn.stderr(p)
    ros_probe.spin_for(0.3)                 # an absence: no command within 0.3 s without a J
    assert len(cmd) == 0, "measurement trigger published without a J"

    # warm-up until the controller's reader has matched, then exactly one command per J
    connect(ros_probe, jpub, state, cmd_answered=stamped_answer(cmd))
    cmd.clear()
    state.clear()
    n = 50
    for i in range(n):
        jpub.publish(Float64(data=1.0 + 0.01 * i))
        assert ros_probe.spin_until(lambda i=i: len(cmd) > i and len(state) > i, 3.0), f"step {i}"
    ros_probe.spin_for(0.3)
    assert len(cmd) == n and len(state) == n
    reader = AxisReader(AXES, "vector3")
    for c, s in zip(cmd.msgs, state.msgs):
        assert c.header.frame_id == "base_link"
        assert stamp_to_ns(c.header.stamp) == stamp_to_ns(s.header.stamp)
        sd = _state(s)
        assert reader.read(c.vector) == [sd[f"cmd.{a}"] for a in AXES]
        _check_state_consistent(sd)
    assert _state(state.last)["J_used"] == 1.0 + 0.01 * (n - 1)
    assert spawn.stop(p) == 0


def test_float64_multi_array_entries_in_joint_order(spawn, ros_probe, params_file):
    """ros2_control shape: std_msgs/Float64MultiArray, one entry per joint, entries with axis
    'none' left out, in entry order (= the order of ``joints``)."""
    axes = ["torque.z", "none", "torque.x"]
    pf = params_file(NODE, {**QUAD, "axes": axes, "trigger": "measurement",
                            "command_type": "float64_multi_array", "joints": ["rotor_a", "rotor_b"],
                            "command_topic": "effort_controller/commands"})
    p = spawn.node(MODULE, "--params-file", str(pf))
    cmd = ros_probe.subscribe(Float64MultiArray, "effort_controller/commands", COMMAND_MONITOR_QOS)
    state = ros_probe.subscribe(JointState, f"{NODE}/state", STATE_QOS)
    jpub = ros_probe.publisher(Float64, "J")
    assert ros_probe.wait_matched(jpub, cmd, state), spawn.stderr(p)
    connect(ros_probe, jpub, state, cmd_answered=lambda st: any(
        list(c.data) == [_state(st)["cmd.torque.z"], _state(st)["cmd.torque.x"]] for c in cmd.msgs))
    cmd.clear()
    state.clear()
    n = 30
    for i in range(n):
        jpub.publish(Float64(data=0.5 + 0.02 * i))
        assert ros_probe.spin_until(lambda i=i: len(cmd) > i and len(state) > i, 3.0), f"step {i}"
    ros_probe.spin_for(0.3)
    assert len(cmd) == n and len(state) == n
    nonzero = 0
    for c, s in zip(cmd.msgs, state.msgs):
        sd = _state(s)
        assert list(c.data) == [sd["cmd.torque.z"], sd["cmd.torque.x"]]
        assert len(c.layout.dim) == 0 and c.layout.data_offset == 0
        nonzero += any(v != 0.0 for v in c.data)
    assert nonzero == n
    assert spawn.stop(p) == 0
    # the final zero command on shutdown has the same shape
    assert ros_probe.spin_until(lambda: list(cmd.last.data) == [0.0, 0.0], 5.0), list(cmd.last.data)


def test_ros2_control_example_drops_into_a_forward_command_controller(spawn, ros_probe, tmp_path):
    """config/ros2_control_example.yaml: our joints = the forward_command_controller's joints, the
    command goes to /<controller>/commands, one entry per joint, over DDS."""
    import yaml

    from escvs_ros.schemas.controller import ControllerConfig

    path = REPO / "config" / "ros2_control_example.yaml"
    doc = yaml.safe_load(path.read_text())
    fcc = doc["wheel_effort_controller"]["ros__parameters"]
    cm = doc["controller_manager"]["ros__parameters"]
    assert cm["wheel_effort_controller"]["type"] == "forward_command_controller/ForwardCommandController"
    assert fcc["interface_name"] == "effort"
    cfg = ControllerConfig.from_values(doc[NODE]["ros__parameters"])
    assert cfg.command_type == "float64_multi_array"
    assert list(cfg.joints) == fcc["joints"]
    assert cfg.command_topic == "/wheel_effort_controller/commands"
    # the node, from that very file (absolute command topic: outside the test namespace)
    pf = spawn.ns_params(path)
    p = spawn.node(MODULE, "--params-file", str(pf), "-p", "trigger:=measurement")
    cmd = ros_probe.subscribe(Float64MultiArray, "/wheel_effort_controller/commands", COMMAND_MONITOR_QOS)
    state = ros_probe.subscribe(JointState, f"{NODE}/state", STATE_QOS)
    jpub = ros_probe.publisher(Float64, "J")
    assert ros_probe.wait_matched(jpub, cmd, state), spawn.stderr(p)
    connect(ros_probe, jpub, state, value=0.3, cmd_answered=lambda st: any(
        list(c.data) == [_state(st)[f"cmd.{a}"] for a in ("torque.x", "torque.y", "torque.z")] for c in cmd.msgs))
    cmd.clear()
    state.clear()
    jpub.publish(Float64(data=0.31))
    assert ros_probe.spin_until(lambda: len(cmd) > 0 and len(state) > 0, 5.0)
    sd = _state(state.last)
    assert len(cmd.last.data) == len(fcc["joints"]) == 3
    assert list(cmd.last.data) == [sd[f"cmd.{a}"] for a in ("torque.x", "torque.y", "torque.z")]
    assert spawn.stop(p) == 0


def test_runtime_parameters(spawn, ros_probe, params_file):
    pf = params_file(NODE, {**QUAD, "trigger": "measurement"})
    p = spawn.node(MODULE, "--params-file", str(pf))
    state = ros_probe.subscribe(JointState, f"{NODE}/state", STATE_QOS)
    jpub = ros_probe.publisher(Float64, "J")
    assert ros_probe.wait_matched(jpub, state), spawn.stderr(p)

    # dynamic parameter: accepted
    res = ros_probe.set_parameters(NODE, {"k": 5.0})
    assert res[0].successful, res[0].reason
    assert ros_probe.get_parameters(NODE, ["k"])["k"] == 5.0
    # non-dynamic parameter: refused with the reason
    res = ros_probe.set_parameters(NODE, {"omega": 30.0})
    assert not res[0].successful
    assert "omega" in res[0].reason and "run time" in res[0].reason
    # same value of a non-dynamic parameter is a no-op, not an error
    assert ros_probe.set_parameters(NODE, {"omega": 25.0})[0].successful
    # out of range / invalid: refused
    assert not ros_probe.set_parameters(NODE, {"k": -1.0})[0].successful
    res = ros_probe.set_parameters(NODE, {"k": 0.0})
    assert not res[0].successful and "k" in res[0].reason
    # atomic request with one bad entry: nothing is applied
    res = ros_probe.set_parameters(NODE, {"k": 6.0, "C": [1.0, 2.0]}, atomic=True)
    assert not res[0].successful and "same length" in res[0].reason
    assert ros_probe.get_parameters(NODE, ["k"])["k"] == 5.0

    # an accepted change is applied to the running law: a tiny uhat_limit clamps uhat
    res = ros_probe.set_parameters(NODE, {"uhat_limit": 1e-6})
    assert res[0].successful, res[0].reason
    connect(ros_probe, jpub, state)
    state.clear()
    for i in range(40):
        jpub.publish(Float64(data=50.0))
        assert ros_probe.spin_until(lambda i=i: len(state) > i, 5.0), f"step {i}"
    ros_probe.spin_for(0.1)
    assert len(state) == 40
    st = _state(state.last)
    assert abs(st["uhat"]) <= 1e-6
    assert any(int(_state(m)["flags"]) & FLAG_UHAT_CLAMPED for m in state.msgs)
    assert "parameter change refused" in spawn.stderr(p)
    assert spawn.stop(p) == 0


@pytest.mark.parametrize("change, words", [
    ({"k": -1.0}, ["'escvs_controller.k'", "-1.0", "allowed"]),
    ({"k": 3}, ["'escvs_controller.k'", "integer", "decimal point"]),
    ({"A": [6.6667e-4, 1.0e-3]}, ["same length", "C has 3", "A has 2"]),
    ({"omega": None}, ["'escvs_controller.omega'", "required"]),
    ({"axes": ["torque.x", "torque.y", "torque.w"]}, ["axes", "torque.w"]),
    ({"command_type": "float64_multi_array", "joints": ["j1", "j2"]},
     ["'escvs_controller.joints'", "2 joints for 3 published entries"]),
    ({"command_type": "float64_multi_array"}, ["'escvs_controller.joints'", "0 joints"]),
    ({"joints": ["j1", "j2", "j3"]}, ["'escvs_controller.joints'", "only used with command_type"]),
], ids=["k_negative", "k_integer", "C_A_lengths", "omega_missing", "bad_axis", "joints_count",
        "joints_missing", "joints_without_array"])
def test_bad_params_file_fails_with_one_line(spawn, params_file, change, words):
    params = {**QUAD, **change}
    params = {k: v for k, v in params.items() if v is not None}
    pf = params_file(NODE, params)
    spawn.assert_config_error(spawn.node(MODULE, "--params-file", str(pf)), words)


def test_unknown_keys_are_reported(spawn, params_file):
    pf = params_file(NODE, {**QUAD, "kk": 2.0, "rate": 500.0, "sub": {"x": 1}})
    p = spawn.node(MODULE, "--params-file", str(pf))
    assert spawn.wait_stderr(p, "ESC-VS controller:"), spawn.stderr(p)
    err = spawn.stderr(p)
    warn = [ln for ln in err.splitlines() if "unknown parameter" in ln]
    assert len(warn) == 1, err
    for key in ("kk", "rate", "sub.x"):
        assert key in warn[0]
    assert "use_sim_time" not in warn[0].split("(known")[0]
    assert p.poll() is None, "unknown keys must not stop the node"
    assert spawn.stop(p) == 0


def test_state_batch_rows_match_commands_and_state(spawn, ros_probe, params_file):
    """``~/state_batch``: every control step exactly once, the same values as ``~/state`` and the
    command of that step; a partly filled batch arrives (after 0.1 s) without more J."""
    pf = params_file(NODE, {**QUAD, "trigger": "measurement", "state_batch": 7})
    p = spawn.node(MODULE, "--params-file", str(pf))
    cmd = ros_probe.subscribe(WrenchStamped, "command", COMMAND_MONITOR_QOS)
    batch = ros_probe.subscribe(Float64MultiArray, f"{NODE}/state_batch", STATE_QOS)
    state = ros_probe.subscribe(JointState, f"{NODE}/state", STATE_QOS)
    jpub = ros_probe.publisher(Float64, "J")
    assert ros_probe.wait_matched(jpub, cmd, batch, state), spawn.stderr(p)
    # the controller's side of the match too: a ~/state and a command answer the same J
    connect(ros_probe, jpub, state, cmd_answered=stamped_answer(cmd))
    cmd.clear()
    state.clear()
    n = 30
    for i in range(n):
        jpub.publish(Float64(data=1.0 + 0.01 * i))
        assert ros_probe.spin_until(lambda i=i: len(cmd) > i, 3.0), f"step {i}"
    stamps = [stamp_to_ns(m.header.stamp) for m in cmd.msgs]
    rows: dict[int, list[float]] = {}

    def collect() -> bool:
        rows.clear()
        for m in batch.msgs:
            w, k = m.layout.dim[1].size, m.layout.dim[0].size
            assert len(m.data) == w * k
            for r in range(k):
                row = list(m.data[r * w:(r + 1) * w])
                ns = int(row[0]) * 1_000_000_000 + int(row[1])
                assert ns not in rows, "a step appears twice in the batches"
                rows[ns] = row[2:]
        return all(s in rows for s in stamps)

    assert ros_probe.spin_until(collect, 5.0), (len(rows), stamps[-1])      # last partial batch too
    assert batch.last.layout.dim[1].label.split(",") == ["sec", "nanosec", *state_names(AXES)]
    names = state_names(AXES)
    reader = AxisReader(AXES, "wrench")
    by_state: dict[int, list[float]] = {}

    def have_states() -> bool:
        by_state.update({stamp_to_ns(m.header.stamp): list(m.position) for m in state.msgs})
        return all(s in by_state for s in stamps)

    assert ros_probe.spin_until(have_states, 3.0)
    for c, ns in zip(cmd.msgs, stamps):
        row = dict(zip(names, rows[ns]))
        assert reader.read(c.wrench) == [row[f"cmd.{a}"] for a in AXES]
        assert by_state[ns] == rows[ns]                  # ~/state and the batch row agree exactly
    p.send_signal(signal.SIGINT)
    assert p.wait(timeout=10) == 0, spawn.stderr(p)


def test_start_gate_counts_state_batch_readers(spawn, ros_probe, params_file):
    """The ~/state part of the start gate counts ``~/state_batch`` readers too (escvs-run's probe
    reads the batches in real time): with only the command and the batches read, the gate opens
    and the batches hold the outputs from the first (flag 16 before the first J)."""
    pf = params_file(NODE, {**QUAD, "start_command_subscribers": 1, "start_state_subscribers": 1,
                            "state_batch": 20})
    p = spawn.node(MODULE, "--params-file", str(pf))
    assert spawn.wait_stderr(p, "start gate: waiting for 1 command and 1 ~/state", timeout=30.0), spawn.stderr(p)
    cmd = ros_probe.subscribe(WrenchStamped, "command", COMMAND_MONITOR_QOS)
    batch = ros_probe.subscribe(Float64MultiArray, f"{NODE}/state_batch", STATE_QOS)
    j_topic = f"{ros_probe.namespace}/J"
    assert ros_probe.spin_until(
        lambda: len(ros_probe.node.get_subscriptions_info_by_topic(j_topic)) == 1 and len(batch) >= 2), \
        (len(cmd), len(batch), spawn.stderr(p)[-1500:])
    assert "start gate open" in spawn.stderr(p)
    first = batch.msgs[0]
    width = first.layout.dim[1].size
    names = first.layout.dim[1].label.split(",")
    assert first.layout.dim[0].size == 20 and len(first.data) == 20 * width
    assert first.data[names.index("flags")] == FLAG_NOT_STARTED
    assert spawn.stop(p) == 0, spawn.stderr(p)[-2000:]


def test_start_gate_subscribes_j_only_once_the_outputs_are_read(spawn, ros_probe, params_file):
    """``start_command_subscribers`` / ``start_state_subscribers``: the controller subscribes J
    (and the plant, waiting for its J readers, starts) only once its command and ~/state have that
    many matched readers, so a recorder subscribing on discovery holds every output from the first
    (escvs-run sets both in real time). With only ~/state read the gate stays shut: no J
    subscription, no output; once the command is read too, the outputs start from their first."""
    pf = params_file(NODE, {**QUAD, "start_command_subscribers": 1, "start_state_subscribers": 1})
    p = spawn.node(MODULE, "--params-file", str(pf))
    assert spawn.wait_stderr(p, "start gate: waiting for 1 command and 1 ~/state", timeout=30.0), spawn.stderr(p)
    state = ros_probe.subscribe(JointState, f"{NODE}/state", STATE_QOS)
    assert ros_probe.wait_matched(state), spawn.stderr(p)
    j_topic = f"{ros_probe.namespace}/J"

    def j_readers() -> int:
        return len(ros_probe.node.get_subscriptions_info_by_topic(j_topic))

    # the gate checks every 20 ms: a second with ~/state matched and the command unread opens nothing
    assert not ros_probe.spin_until(lambda: j_readers() > 0 or len(state) > 0, 1.0), \
        (j_readers(), len(state), spawn.stderr(p)[-1500:])
    cmd = ros_probe.subscribe(WrenchStamped, "command", COMMAND_MONITOR_QOS)
    assert ros_probe.spin_until(lambda: j_readers() == 1 and len(cmd) >= 3 and len(state) >= 3), \
        (j_readers(), len(cmd), spawn.stderr(p)[-1500:])
    assert "start gate open" in spawn.stderr(p)
    assert _state(state.msgs[0])["flags"] == FLAG_NOT_STARTED      # no J yet: zero commands, flag 16
    assert spawn.stop(p) == 0, spawn.stderr(p)[-2000:]
