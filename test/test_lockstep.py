# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The closed loop over real DDS, across processes: lockstep equivalence with the offline simulator,
determinism, the realtime plant, and the plant's standard topics.

Every node runs as its own process (``python -m ...``) in this test's namespace with ``/clock``
remapped into it (conftest), on the session's ROS_DOMAIN_ID with LOCALHOST discovery.

Lockstep runs: the controller and the injectors are started first; the test probe subscribes
the plant's and the controller's ``~/state`` (deep reliable queues, so nothing is dropped when
the probe lags) and waits until the controller's state publisher is matched; then the plant is
started with ``start_state_subscribers: 1`` and ``start_clock_subscribers`` = the number of
sim-time nodes, so it does not leave t = 0 before every endpoint is matched. The samples are
keyed by ``header.stamp`` (lockstep re-sends give duplicates, which must be identical).

Expected equivalence: **bit-for-bit**. Both sides evaluate the same compiled kernels
(plant_sims.kernels.rk4_step / objective, escvs_ros.core.law.law_step, delay_push/delay_query, the
noise blocks) on the same float64 inputs in the same order: times are k * dt_ns / 1e9 on both
sides (integer ns on the wire), J and the command travel as IEEE doubles (CDR keeps them
exact), the command is held over each step. So the tests use exact equality; a difference
would be a protocol bug (e.g. a J processed at the wrong clock time), not round-off.
"""

from __future__ import annotations

import math
import re
import time

import numpy as np
import pytest
from support.harness import REPO
from support.lockstep import DEEP, assert_same_as_offline, run_lockstep
from support.params import QUAD_YAML as QUAD
from support.params import write_params

rclpy = pytest.importorskip("rclpy")

from geometry_msgs.msg import Vector3Stamped, WrenchStamped  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from escvs_ros.offline.sim import Experiment, simulate  # noqa: E402
from plant_sims.nodes import euler321_to_quaternion  # noqa: E402


# --------------------------------------------------------------------------- lockstep
def test_lockstep_quadcopter_equals_offline_and_is_deterministic(spawn, ros_probe, tmp_path):
    """Two lockstep runs of the same experiment: each equals the offline loop bit for bit, and
    the two equal each other (new processes, new DDS participants, the same samples)."""
    exp = Experiment.from_files([QUAD], duration_s=2.5)
    a = run_lockstep(spawn, ros_probe, tmp_path, exp, delay=False, noise=False, tag="a")
    b = run_lockstep(spawn, ros_probe, tmp_path, exp, delay=False, noise=False, tag="b")
    off = simulate(exp)
    assert_same_as_offline(a, off)
    assert_same_as_offline(b, off)
    for key in ("J", "x", "uhat", "h", "command"):
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)
    # the loop did move (not a trivially constant J)
    assert a["J"][-1] < 0.5 * a["J"][0]


def test_lockstep_channels_law_equals_offline(spawn, ros_probe, tmp_path):
    """The channels law (one estimate and one dither frequency per wheel) over DDS, with a delay
    and noise: bit for bit the offline loop, and ``~/state`` carries every channel's estimate."""
    exp = Experiment.from_files([REPO / "config" / "satellite_channels.yaml"], duration_s=2.0,
                                delay_s=0.008, noise_std=1e-4, seed=5)
    assert exp.controller.law.n_channels == 3
    online = run_lockstep(spawn, ros_probe, tmp_path, exp, delay=True, noise=True)
    assert_same_as_offline(online, simulate(exp))
    names = online["names"]
    assert names[-2:] == ["uhat.1", "uhat.2"]
    est = online["state"][:, [names.index("uhat"), names.index("uhat.1"), names.index("uhat.2")]]
    assert np.all(np.abs(est[-1]) > 0) and len({float(v) for v in est[-1]}) == 3   # three estimates


@pytest.mark.parametrize("dist", ["uniform", "gaussian"])
def test_lockstep_with_delay_and_noise_equals_offline(spawn, ros_probe, tmp_path, dist):
    exp = Experiment.from_files([QUAD], duration_s=1.0, delay_s=0.02, noise_std=2e-3,
                                noise_distribution=dist, seed=11)
    online = run_lockstep(spawn, ros_probe, tmp_path, exp, delay=True, noise=True)
    off = simulate(exp)
    assert_same_as_offline(online, off)
    # the chain really acted: the measured J is the delayed, noisy clean J
    assert not np.array_equal(online["J_used"], online["J"])


def test_lockstep_stale_controller_equals_offline(spawn, ros_probe, tmp_path):
    """A run whose J becomes infinite (unicycle, k = 1000, 50 ms delay: from 0.9 s): the controller goes stale
    after j_timeout_s (law frozen, zero output) and stays so; lockstep equals the offline
    simulator bit for bit through it (one output per J, the same input guard in both)."""
    import yaml

    f = tmp_path / "diverge.yaml"
    f.write_text(yaml.safe_dump({"escvs_controller": {"ros__parameters": {"k": 1000.0, "j_timeout_s": 0.1}}}))
    exp = Experiment.from_files([REPO / "config" / "unicycle.yaml", f], duration_s=1.5, delay_s=0.05)
    off = simulate(exp)
    bad = ~np.isfinite(off.J_measured)
    assert bad.any() and bad[-1]
    online = run_lockstep(spawn, ros_probe, tmp_path, exp, delay=True, noise=False)
    # J_used is the law's held sample: the measured J where finite, else the last finite one
    held = off.J_measured.copy()
    for k in np.flatnonzero(bad):
        held[k] = held[k - 1]
    np.testing.assert_array_equal(online["J_used"], held)
    assert_same_as_offline({**online, "J_used": off.J_measured}, off)   # every other column
    i = int(np.argmax(bad)) + 101                     # j_timeout_s (100 steps) after the last finite J
    assert np.all(online["command"][i:] == 0.0) and np.all(online["uhat"][i:] == online["uhat"][i])


def test_lockstep_survives_stalled_nodes(spawn, ros_probe, tmp_path):
    """Freeze the controller and the noise injector (SIGSTOP) longer than lockstep_resend_s: the
    plant re-sends Clock(t_k)/J_k, the duplicates travel the chain, the drain rule waits for
    all of them -- and J(t) is still bit-for-bit the offline one."""
    exp = Experiment.from_files([QUAD], duration_s=1.8, delay_s=0.01, noise_std=1e-3, seed=2)
    online = run_lockstep(spawn, ros_probe, tmp_path, exp, delay=True, noise=True,
                          stalls=[("controller", 0.3, 0.25), ("noise", 0.8, 0.2), ("delay", 1.2, 0.15)])
    resends = int(re.search(r"re-sends (\d+)", online["log"]).group(1))
    drains = int(re.search(r"drain timeouts (\d+)", online["log"]).group(1))
    assert resends >= 3, online["log"]            # each stall forced at least one re-send
    assert drains == 0, online["log"]
    assert sum(online["duplicates"]) > 0           # duplicates reached the probe, all identical
    assert_same_as_offline(online, simulate(exp))


def test_lockstep_identity_injectors_equal_direct(spawn, ros_probe, tmp_path):
    """Delay 0 / noise std 0 injectors in the chain change nothing (escvs-run may skip them)."""
    exp = Experiment.from_files([QUAD], duration_s=1.0)
    online = run_lockstep(spawn, ros_probe, tmp_path, exp, delay=True, noise=True)
    assert_same_as_offline(online, simulate(exp))


# --------------------------------------------------------------------------- realtime
@pytest.mark.parametrize("system,command_type", [("unicycle", "wrench"), ("quadcopter", "vector3")])
def test_realtime_plant_holds_command_then_zero_after_timeout(spawn, ros_probe, tmp_path, system,
                                                              command_type):
    """Realtime: the latest command is held; after input_timeout_s without one, the input is 0."""
    timeout = 0.3
    if system == "unicycle":
        node = "unicycle_sim"
        params = {"d_omega": 0.5, "d_v": 0.2, "position0": [0.0, 0.0], "target": [1.0, 1.0],
                  "omega0": 0.0, "v0": 0.0}
        rate_i, damp = 3, 0.5                       # W = state[3], W' = -d_W W + tau
        cmd_type = WrenchStamped
    else:
        node = "quadcopter_sim"
        params = {"inertia": [0.0075, 0.0075, 0.013], "k_r": [0.00375, 0.1, 0.15],
                  "euler0": [0.0, 0.0, 0.0], "omega0": [0.0, 0.0, 0.0]}
        rate_i, damp = 3, 0.00375 / 0.0075          # p' = -(kr1/Ixx) p + tau/Ixx (q = r = 0)
        cmd_type = Vector3Stamped
    params.update(mode="realtime", input_timeout_s=timeout, command_type=command_type, dt=0.001)
    pf = write_params(tmp_path / "rt.yaml", {node: params})
    state = ros_probe.subscribe(JointState, f"{node}/state", DEEP)
    cmd_pub = ros_probe.publisher(cmd_type, "command")
    plant = spawn.plant(system, "--params-file", str(pf), name=f"rt_{system}")
    assert ros_probe.spin_until(lambda: len(state) > 20, 30.0), spawn.stderr(plant)

    def rate_at(i):
        return state.msgs[i].position[rate_i]

    # 1) no command yet: zero input -> the rate stays 0
    ros_probe.spin_for(0.2)
    assert abs(rate_at(-1)) < 1e-12
    # 2) command torque held: the rate grows like (tau/d)(1 - exp(-d t))
    tau = 0.5 if system == "unicycle" else 0.5 * 0.0075          # unicycle: accel; quad: torque
    acc = 0.5                                                       # resulting d(rate)/dt at rate 0
    m = cmd_type()
    if command_type == "wrench":
        m.wrench.torque.z = tau
    else:
        m.vector.x = tau
    t_start = time.monotonic()
    i_start = len(state)
    while time.monotonic() - t_start < 1.0:
        m.header.stamp = ros_probe.node.get_clock().now().to_msg()
        cmd_pub.publish(m)
        ros_probe.spin_for(0.02)
    i_stop = len(state)
    r_peak = rate_at(i_stop - 1)
    assert r_peak > 0.25 * acc, f"rate {r_peak} did not grow under the held command"
    # 3) after the timeout the input is zero: pure decay r' = -d r. Wait for the plant's own
    # stamps to pass the timeout (not a fixed wall time: on a loaded machine delivery lags).
    def stamps():
        return np.array([s.header.stamp.sec + s.header.stamp.nanosec * 1e-9 for s in state.msgs[i_stop:]])

    def n_late():
        t = stamps()
        return int(np.sum(t > t[0] + timeout + 0.1)) if t.size else 0

    ros_probe.spin_until(lambda: n_late() > 200, 10.0)
    seg = state.msgs[i_stop:]
    t_s = stamps()[:len(seg)]
    r = np.array([s.position[rate_i] for s in seg])
    late = t_s > t_s[0] + timeout + 0.1
    assert late.sum() > 50
    tl, rl = t_s[late], r[late]
    # exact zero-input solution between the first and the last late sample (sim time = wall time)
    want = rl[0] * math.exp(-damp * (tl[-1] - tl[0]))
    assert abs(rl[-1] - want) < 0.02 * abs(rl[0]) + 1e-6, (rl[0], rl[-1], want)
    # while the command was held (before the timeout) the rate was still growing
    assert r.max() >= r_peak
    err = spawn.stderr(plant)
    assert err.count("applying zero input") >= 2, err        # at start and after the timeout
    assert "commands received again" in err
    assert plant.poll() is None
    assert spawn.stop(plant) == 0
    assert i_stop > i_start


def test_realtime_start_gate_holds_the_initial_state_until_the_readers_match(spawn, ros_probe, tmp_path):
    """Realtime with start_j/state_subscribers: nothing is published and no time is integrated
    until both outputs have their readers; then the first sample is the initial state (J0 is
    the initial objective, although the body spins from the start and no command comes)."""
    from std_msgs.msg import Float64

    from escvs_ros.schemas.files import load_params_files, node_params
    from plant_sims import PLANTS

    cls = next(c for c in PLANTS.values() if c.NAME == "quadcopter")
    values = node_params(load_params_files([REPO / "config" / "quad.yaml"]), cls.NODE_NAME)
    values.update(mode="realtime", omega0=[0.5, -0.3, 0.2], start_j_subscribers=1,
                  start_state_subscribers=1, start_settle_s=0.1)
    plant_obj = cls(values)
    pf = write_params(tmp_path / "rt_gate.yaml", {cls.NODE_NAME: values})
    st = ros_probe.subscribe(JointState, f"{cls.NODE_NAME}/state", DEEP)
    plant = spawn.plant("quadcopter", "--params-file", str(pf), name="rt_gate")
    assert ros_probe.spin_until(lambda: "holding the initial state" in spawn.stderr(plant), 30.0), \
        spawn.stderr(plant)
    ros_probe.spin_for(1.0)                  # an absence: ~/state matched, J not: still holding
    assert len(st) == 0, [m.header.stamp for m in st.msgs[:3]]
    j = ros_probe.subscribe(Float64, "J_true", DEEP)
    assert ros_probe.spin_until(lambda: len(j) > 20 and len(st) > 20, 30.0), spawn.stderr(plant)
    assert "realtime: started" in spawn.stderr(plant)
    assert j.msgs[0].data == plant_obj.objective()
    assert list(st.msgs[0].position) == plant_obj.x0.tolist()
    assert st.msgs[-1].position[3] != plant_obj.x0[3]       # then it runs: the rates change
    assert spawn.stop(plant) == 0


# --------------------------------------------------------------------------- topics
@pytest.mark.parametrize("system", ["quadcopter", "satellite", "unicycle"])
def test_plant_standard_topics_at_t0(spawn, ros_probe, tmp_path, system):
    """Lockstep without a controller: the plant re-sends step 0; check J, state, odom, extras."""
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import Float64

    from escvs_ros.schemas.files import load_params_files, node_params
    from plant_sims import PLANTS

    cls = next(c for c in PLANTS.values() if c.NAME == system)
    cfg = {"quadcopter": "quad.yaml", "satellite": "satellite.yaml", "unicycle": "unicycle.yaml"}[system]
    values = node_params(load_params_files([REPO / "config" / cfg]), cls.NODE_NAME)
    plant_obj = cls(values)
    j = ros_probe.subscribe(Float64, "J_true")
    st = ros_probe.subscribe(JointState, f"{cls.NODE_NAME}/state")
    od = ros_probe.subscribe(Odometry, "odom")
    clock = ros_probe.subscribe(Clock, f"{ros_probe.namespace}/clock",
                                QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT))
    extra = None
    if system == "quadcopter":
        extra = ros_probe.subscribe(Vector3Stamped, "euler")
    elif system == "satellite":
        extra = ros_probe.subscribe(JointState, "wheel_speeds")
    pf = write_params(tmp_path / "plant.yaml", {cls.NODE_NAME: values})
    plant = spawn.plant(system, "--params-file", str(pf), "-p", "lockstep_resend_s:=0.02", name=system)
    cols = [j, st, od, clock] + ([extra] if extra is not None else [])
    assert ros_probe.spin_until(lambda: all(len(c) for c in cols), 30.0), spawn.stderr(plant)
    x0 = plant_obj.x0
    assert clock.last.clock.sec == 0 and clock.last.clock.nanosec == 0
    assert j.last.data == plant_obj.objective()
    assert list(st.last.name) == list(cls.STATE_NAMES)
    assert list(st.last.position) == x0.tolist()
    assert st.last.header.stamp.sec == 0 and st.last.header.stamp.nanosec == 0
    o = od.last
    assert o.header.frame_id == "world" and o.child_frame_id == "base_link"
    q = (o.pose.pose.orientation.x, o.pose.pose.orientation.y, o.pose.pose.orientation.z,
         o.pose.pose.orientation.w)
    if system == "quadcopter":
        psi, theta, phi = x0[:3]
        np.testing.assert_allclose(q, euler321_to_quaternion(psi, theta, phi), rtol=0, atol=1e-15)
        e = extra.last.vector
        assert (e.x, e.y, e.z) == (phi, theta, psi)
        w = o.twist.twist.angular
        assert (w.x, w.y, w.z) == tuple(x0[3:6])
    elif system == "satellite":
        assert q == tuple(x0[:4])
        w = o.twist.twist.angular
        assert (w.x, w.y, w.z) == tuple(x0[4:7])
        assert list(extra.last.name) == ["wheel_x", "wheel_y", "wheel_z"]
        assert list(extra.last.velocity) == x0[7:10].tolist()
    else:
        p = o.pose.pose.position
        assert (p.x, p.y) == (x0[0], x0[1])
        assert q[0] == 0.0 and q[1] == 0.0
        assert math.isclose(2.0 * math.atan2(q[2], q[3]), x0[2], abs_tol=1e-15)
        assert o.twist.twist.linear.x == x0[4] and o.twist.twist.angular.z == x0[3]
    # still waiting at t = 0 (no controller), re-sending
    n = len(st)
    assert ros_probe.spin_until(lambda: len(st) > n + 2, 10.0), spawn.stderr(plant)     # re-sends (20 ms)
    assert all(m.header.stamp.nanosec == 0 and m.header.stamp.sec == 0 for m in st.msgs)
    assert spawn.stop(plant) == 0


def test_euler321_quaternion_matches_rotation_matrix():
    rng = np.random.default_rng(3)
    for psi, theta, phi in rng.uniform(-1.5, 1.5, size=(20, 3)):
        x, y, z, w = euler321_to_quaternion(psi, theta, phi)
        R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                      [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                      [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
        cz, sz, cy, sy, cx, sx = (math.cos(psi), math.sin(psi), math.cos(theta), math.sin(theta),
                                  math.cos(phi), math.sin(phi))
        Rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
        Ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
        Rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
        np.testing.assert_allclose(R, Rz @ Ry @ Rx, atol=1e-12)


def test_plant_error_exits_nonzero_with_one_clear_line(spawn, ros_probe, tmp_path):
    """A quadcopter driven into theta = 90 deg: one error line, exit code 3 (no traceback)."""
    values = {"inertia": [0.0075, 0.0075, 0.013], "k_r": [0.0, 0.0, 0.0], "euler0": [0.0, 1.5, 0.0],
              "omega0": [0.0, 2.0, 0.0], "mode": "realtime"}
    pf = write_params(tmp_path / "sing.yaml", {"quadcopter_sim": values})
    plant = spawn.plant("quadcopter", "--params-file", str(pf), name="sing")
    assert spawn.wait_exit(plant, 30.0) == 3
    err = spawn.stderr(plant)
    assert err.count("plant error:") == 1 and "singularity" in err and "Traceback" not in err, err
