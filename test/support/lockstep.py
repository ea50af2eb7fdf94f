# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""A closed loop across processes in lockstep (test_lockstep.py, test_lockstep_robust.py).

:func:`run_lockstep` starts the controller and the injectors first, subscribes the plant's and
the controller's ``~/state`` (deep reliable queues, so nothing is dropped when the probe lags),
waits until the controller's state publisher is matched, then starts the plant with
``start_state_subscribers: 1`` and ``start_clock_subscribers`` = the number of sim-time nodes,
so it does not leave t = 0 before every endpoint is matched. Samples are keyed by
``header.stamp`` (lockstep re-sends give duplicates, which must be identical).
:func:`assert_same_as_offline` holds the result to the offline simulator bit for bit.
"""

from __future__ import annotations

import os
import signal
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from escvs_ros.offline.sim import Experiment

from .controller import MODULE as CONTROLLER
from .params import write_params

DELAY = "escvs_ros.nodes.delay_injector"
NOISE = "escvs_ros.nodes.noise_injector"
FAULT = "escvs_ros.nodes.fault_injector"
DEEP = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST,
                  depth=20000, durability=DurabilityPolicy.VOLATILE)
RUN_TIMEOUT_S = 120.0


def _by_stamp(collector) -> tuple[dict[int, tuple], int]:
    """{stamp_ns: position tuple} and the number of duplicates (asserted identical)."""
    out: dict[int, tuple] = {}
    dups = 0
    for m in collector.msgs:
        ns = m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec
        vals = tuple(m.position)
        if ns in out:
            dups += 1
            assert out[ns] == vals, f"duplicate sample at {ns} ns differs: {out[ns]} != {vals}"
        else:
            out[ns] = vals
    return out, dups


def run_lockstep(spawn, probe, tmp_path: Path, exp: Experiment, *, delay: bool, noise: bool,
                 tag: str = "run", stalls: Sequence[tuple[str, float, float]] = (),
                 faults: bool = False) -> dict:
    """Run ``exp`` across processes in lockstep; return t, J, uhat, x, command, J_used arrays.

    ``faults``: start the fault injector (``exp.fault_values``) between the chain and the
    controller (J -> J_faulty), as escvs-run does.

    ``stalls``: (node, after_s, for_s): freeze that node's process (SIGSTOP/SIGCONT, by PID)
    ``after_s`` seconds after the plant left t = 0, for ``for_s`` seconds.
    """
    pcls = exp.plant_cls
    sim = {"use_sim_time": True}
    sections = {
        "escvs_controller": {**exp.controller_values, "trigger": "measurement", **sim},
        pcls.NODE_NAME: {**exp.plant_values, "mode": "lockstep", "duration_s": float(exp.duration_s),
                         "start_state_subscribers": 1,
                         "start_clock_subscribers": 1 + int(delay) + int(noise) + int(faults)},
    }
    if faults:
        sections["fault_injector"] = {**exp.fault_values, "input_topic": "J", "output_topic": "J_faulty", **sim}
        sections["escvs_controller"]["j_topic"] = "J_faulty"
    if delay:
        sections["delay_injector"] = {**exp.delay_values, "delay_s": float(exp.delay_s), **sim}
    if noise:
        nz = exp.noise
        sections["noise_injector"] = {"std": float(nz["std"]), "distribution": nz["distribution"],
                                      "seed": int(nz["seed"]), **sim}
    params = write_params(tmp_path / f"{tag}.params.yaml", sections)
    # chain J_true -> [delay] -> [noise] -> J (remaps as escvs-run's chain_remaps)
    from escvs_ros.cli.run import chain_remaps

    remaps = chain_remaps(delay, noise)

    def ras(key):
        out = []
        for a, b in remaps.get(key, []):
            out += ["-r", f"{a}:={b}"]
        return out

    plant_state = probe.subscribe(JointState, f"{pcls.NODE_NAME}/state", DEEP)
    ctrl_state = probe.subscribe(JointState, "escvs_controller/state", DEEP)
    procs = []
    if delay:
        procs.append(spawn.node(DELAY, "--params-file", str(params), *ras("delay_injector")))
    if noise:
        procs.append(spawn.node(NOISE, "--params-file", str(params), *ras("noise_injector")))
    if faults:
        procs.append(spawn.node(FAULT, "--params-file", str(params)))
    ctrl = spawn.node(CONTROLLER, "--params-file", str(params))
    procs.append(ctrl)
    assert probe.spin_until(lambda: ctrl_state.sub.get_publisher_count() > 0, 30.0), \
        "controller did not come up:\n" + spawn.stderr(ctrl)
    plant = spawn.plant(pcls.NAME, "--params-file", str(params), *ras("plant"), name=f"{tag}_plant")
    t0 = time.monotonic()
    by_role = {"plant": plant, "controller": ctrl}
    if delay:
        by_role["delay"] = procs[0]
    if noise:
        by_role["noise"] = procs[1 if delay else 0]
    if faults:
        by_role["fault"] = procs[int(delay) + int(noise)]
    if stalls:
        started = lambda: "lockstep: started" in spawn.stderr(plant)  # noqa: E731
        assert probe.spin_until(started, 60.0), spawn.stderr(plant)
        t_start = time.monotonic()
        for role, after, dur in sorted(stalls, key=lambda s: s[1]):
            probe.spin_for(max(0.0, t_start + after - time.monotonic()))
            assert plant.poll() is None, "run ended before the stall; use a longer duration"
            pid = by_role[role].pid
            os.kill(pid, signal.SIGSTOP)
            try:
                probe.spin_for(dur)
            finally:
                os.kill(pid, signal.SIGCONT)
    ok = probe.spin_until(lambda: plant.poll() is not None, RUN_TIMEOUT_S)
    assert ok, "plant did not finish:\n" + spawn.stderr(plant)
    assert plant.returncode == 0, f"plant exit {plant.returncode}:\n" + spawn.stderr(plant)
    wall = time.monotonic() - t0
    n = exp.n_steps
    last = (n - 1) * exp.dt_ns

    def has_last(c) -> bool:
        """The last step's sample has arrived on ``c`` (each stream is in order; re-sent earlier
        steps can follow it, and a count of messages would count the re-sends)."""
        return any(m.header.stamp.sec * 10**9 + m.header.stamp.nanosec == last for m in c.msgs[-20:])

    done = lambda: has_last(ctrl_state) and has_last(plant_state)  # noqa: E731
    assert probe.spin_until(done, 10.0), "last samples did not arrive"
    for p in procs:
        assert p.poll() is None, f"node exited early ({p.returncode}):\n" + spawn.stderr(p)
    for p in procs:                       # a second run in this namespace must not see them
        assert spawn.stop(p) == 0, spawn.stderr(p)
    probe.node.destroy_subscription(plant_state.sub)
    probe.node.destroy_subscription(ctrl_state.sub)
    ps, pdup = _by_stamp(plant_state)
    cs, cdup = _by_stamp(ctrl_state)
    stamps = [k * exp.dt_ns for k in range(n)]
    missing = [s for s in stamps if s not in ps or s not in cs]
    assert not missing, f"{len(missing)} samples missing, first at {missing[0]} ns"
    assert max(ps) == last, "the plant published a sample past the duration"
    names = ctrl_state.msgs[0].name
    X = np.array([ps[s] for s in stamps])
    C = np.array([cs[s] for s in stamps])
    plant_obj = exp.plant()
    J = np.array([plant_obj.objective(np.ascontiguousarray(x)) for x in X])
    cmd_idx = [i for i, nm in enumerate(names) if nm.startswith("cmd.")]
    log = spawn.stderr(plant)
    return {"t": np.array(stamps) / 1e9, "J": J, "x": X, "uhat": C[:, names.index("uhat")],
            "h": C[:, names.index("h")], "J_used": C[:, names.index("J_used")],
            "command": C[:, cmd_idx], "duplicates": (pdup, cdup), "wall_s": wall, "log": log,
            "names": list(names), "state": C}


def assert_same_as_offline(online: dict, offline) -> None:
    assert offline.completed, offline.error
    assert len(online["J"]) == len(offline.J)
    np.testing.assert_array_equal(online["t"], offline.t)
    # bit-for-bit: same kernels, same inputs, same order (see the module docstring)
    np.testing.assert_array_equal(online["x"], offline.x)
    np.testing.assert_array_equal(online["J"], offline.J)
    np.testing.assert_array_equal(online["J_used"], offline.J_measured)
    np.testing.assert_array_equal(online["uhat"], offline.uhat)
    np.testing.assert_array_equal(online["h"], offline.h)
    np.testing.assert_array_equal(online["command"], offline.command)
