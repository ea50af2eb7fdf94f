# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Delay and noise injector nodes in separate processes over real DDS, in lockstep sim time.

The probe plays the plant: for each step k it publishes ``/clock`` = t_k (remapped into the
test's namespace), then J_k, and waits for the injector's output before the next step (the
nodes' /clock subscription is best-effort depth 1, so a plant must not run ahead).

Step 0 is a warm-up at t = 0, repeated until an output arrives (discovery): a node that has
not received any /clock yet also reads t = 0, so a warm-up J that overtakes the first /clock
is still stamped exactly.
"""

from __future__ import annotations

import math

import numpy as np
from std_msgs.msg import Float64
from support.feed import answer_j

from escvs_ros.core.measurement import NoiseModel
from escvs_ros.util.timeconv import ns_to_s

DT_NS = 1_000_000          # 1 ms steps
STEP_TIMEOUT_S = 3.0
DELAY_MODULE = "escvs_ros.nodes.delay_injector"
NOISE_MODULE = "escvs_ros.nodes.noise_injector"


def lockstep(probe, pub, out, values, *, warm_value: float) -> list[float]:
    """Run steps k = 1..len(values) at t_k = k ms; return the outputs of steps 0..len(values).

    Output 0 is the answer to the warm-up sample ``warm_value`` at t = 0.
    """
    assert probe.wait_matched(pub, out, probe.clock_publisher), "injector did not appear"
    # warm-up at t = 0 until the injector answers (its readers may match a little later)
    def clock_at_zero() -> None:
        for _ in range(3):
            probe.publish_clock(0)
            probe.spin_for(0.02)

    answer_j(probe, pub, lambda: len(out) > 0, value=warm_value, before=clock_at_zero)
    result = [out.last.data]
    out.clear()
    for k, v in enumerate(values, start=1):
        probe.publish_clock(k * DT_NS)
        pub.publish(Float64(data=float(v)))
        assert probe.spin_until(lambda k=k: len(out) >= k, STEP_TIMEOUT_S), f"no output for step {k}"
    probe.spin_for(0.05)
    assert len(out) == len(values), f"{len(out)} outputs for {len(values)} inputs"
    result += [m.data for m in out.msgs]
    return result


def test_delay_injector_shifts_by_delay_in_sim_time(spawn, ros_probe):
    d = 5                                   # delay in steps
    n = 300
    p = spawn.node(DELAY_MODULE, "-p", "use_sim_time:=true", "-p", f"delay_s:={d * 1e-3}",
                   "-p", "input_topic:=J_true", "-p", "output_topic:=J_delayed")
    pub = ros_probe.publisher(Float64, "J_true")
    out = ros_probe.subscribe(Float64, "J_delayed")
    warm = -1.0
    values = [0.5 * k + 0.25 for k in range(1, n + 1)]
    nan_step = 150
    values[nan_step - 1] = math.nan
    got = lockstep(ros_probe, pub, out, values, warm_value=warm)

    inputs = [warm, *values]                 # input sample k (k = 0: warm-up at t = 0)
    for k in range(n + 1):
        want = inputs[max(k - d, 0)]
        if k - d == nan_step:
            assert math.isnan(got[k]), f"output {k}: NaN input not forwarded"
        else:
            assert got[k] == want, f"output {k} = {got[k]!r}, expected input {max(k - d, 0)} = {want!r}"

    # delay_s is fixed after start-up: a run-time change is refused with the reason
    res = ros_probe.set_parameters("delay_injector", {"delay_s": 0.01})
    assert not res[0].successful
    assert "delay_s" in res[0].reason and "run time" in res[0].reason
    assert spawn.stop(p) == 0


def _noise_run(spawn, probe, pub, out, *, seed: int, std: float, n: int,
               distribution: str = "uniform") -> tuple[np.ndarray, np.ndarray]:
    p = spawn.node(NOISE_MODULE, "-p", "use_sim_time:=true", "-p", f"std:={std}",
                   "-p", f"seed:={seed}", "-p", f"distribution:={distribution}",
                   "-p", "input_topic:=J_delayed", "-p", "output_topic:=J")
    out.clear()
    values = [1.0 + 1e-3 * k for k in range(1, n + 1)]
    got = lockstep(probe, pub, out, values, warm_value=0.0)
    assert spawn.stop(p) == 0
    return np.array(got[1:]), np.array(values)


def test_noise_injector_std_mean_and_exact_sequence(spawn, ros_probe):
    std, seed, n = 0.2, 7, 2000
    pub = ros_probe.publisher(Float64, "J_delayed")
    out = ros_probe.subscribe(Float64, "J")
    got, values = _noise_run(spawn, ros_probe, pub, out, seed=seed, std=std, n=n)
    noise = got - values
    # statistics: std within 10 %, mean within 4 standard errors of 0
    assert abs(noise.std() / std - 1.0) < 0.10, noise.std()
    assert abs(noise.mean()) < 4.0 * std / math.sqrt(n), noise.mean()
    assert np.all(np.abs(noise) <= math.sqrt(3.0) * std + 1e-12)      # uniform support
    # exact: the node's output is J + NoiseModel(t) at the sim time of the step
    model = NoiseModel(std, distribution="uniform", seed=seed)
    model(0.0)                                                          # warm-up sets t0 = 0
    want = np.array([v + model(ns_to_s(k * DT_NS)) for k, v in enumerate(values, start=1)])
    assert np.array_equal(got, want)


def test_noise_injector_seed_reproducible(spawn, ros_probe):
    pub = ros_probe.publisher(Float64, "J_delayed")
    out = ros_probe.subscribe(Float64, "J")
    a, _ = _noise_run(spawn, ros_probe, pub, out, seed=3, std=0.5, n=300, distribution="gaussian")
    b, _ = _noise_run(spawn, ros_probe, pub, out, seed=3, std=0.5, n=300, distribution="gaussian")
    c, _ = _noise_run(spawn, ros_probe, pub, out, seed=4, std=0.5, n=300, distribution="gaussian")
    assert np.array_equal(a, b), "same seed gave different sequences"
    assert np.count_nonzero(a != c) > 290, "different seeds gave (nearly) the same sequence"
