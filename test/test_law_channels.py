# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The law's channels (one estimate and one dither frequency per group of entries): one channel
is the paper's single estimate bit for bit; several are independent copies of the law on their
own entries, driven by the same J; validation names the parameter; the averaged system of the
satellite loses the neutral directions of the single estimate. ROS-free."""

from __future__ import annotations

import math

import numpy as np
import pytest

from escvs_ros.core.law import STATE_SIZE, EscVsLaw, EscVsParams
from escvs_ros.core.safety import GuardedLaw, safe_output
from escvs_ros.errors import ConfigError
from escvs_ros.offline.averaging import linearise_at_optimum, predictor_hessian
from escvs_ros.offline.sim import Experiment, simulate
from escvs_ros.schemas.controller import ControllerConfig
from escvs_ros.tuning.space import default_space, make_dimension

C = np.array([2.0, -1.5, 0.7, 3.0])
A = np.array([0.01, 0.02, -0.015, 0.005])
CHANNELS = [0, 1, 0, 2]
RATIOS = [1.0, 1.23, 1.41]
OPTIONS = {"kp": 1.5, "lpf_stages": 2, "lpf_cutoff": 0.8, "leak": 0.05, "bias": np.array([0.1, 0.0, -0.2, 0.3])}


def j_of(t: float) -> float:
    return 1.0 + 0.4 * math.sin(0.9 * t) + 0.03 * math.cos(40.0 * t + 0.2)


def _params(**kw) -> EscVsParams:
    base = dict(C=C, A=A, k=2.0, omega=30.0, e=0.5, hold_s=1e-3, uhat_limit=5.0,
                command_limit=np.array([10.0, 10.0, 0.05, 10.0]), scale=np.array([1.0, 2.0, 0.5, 1.0]))
    base.update(kw)
    return EscVsParams(**base)


@pytest.mark.parametrize("opts", [{}, OPTIONS], ids=["paper", "options"])
def test_one_channel_is_the_single_estimate_bit_for_bit(opts):
    """All entries in channel 0 with ratio 1 is the law without channels: same outputs and state."""
    a = EscVsLaw(_params(**opts))
    b = EscVsLaw(_params(channels=[0, 0, 0, 0], channel_ratios=[1.0], **opts))
    assert b.params.n_channels == 1
    for i in range(2000):
        t = i * 1e-3
        np.testing.assert_array_equal(a.step(t, j_of(t)), b.step(t, j_of(t)))
        np.testing.assert_array_equal(a.command, b.command)
    np.testing.assert_array_equal(a.raw_state, b.raw_state)


@pytest.mark.parametrize("opts", [{}, OPTIONS], ids=["paper", "options"])
def test_channels_are_independent_laws_on_their_entries(opts):
    """Each channel equals a single-estimate law with C, A (and bias) only on its entries and
    omega * ratio, fed the same J: bit for bit, at every step, including the saturated entry."""
    multi = EscVsLaw(_params(channels=CHANNELS, channel_ratios=RATIOS, **opts))
    p = multi.params
    assert p.n_channels == 3 and np.allclose(p.omegas, 30.0 * np.array(RATIOS))
    singles = []
    for g, r in enumerate(RATIOS):
        mask = np.array([c == g for c in CHANNELS], dtype=float)
        o = dict(opts)
        if "bias" in o:
            o["bias"] = o["bias"] * mask
        singles.append(EscVsLaw(_params(C=C * mask, A=A * mask, omega=30.0 * r, **o)))
    saw_sat = False
    for i in range(3000):
        t = i * 1e-3
        jt = j_of(t) if i != 700 else math.nan          # one non-finite sample: held in every channel
        u = multi.step(t, jt)
        saw_sat |= bool(multi.last_flags & 4)
        for g, s in enumerate(singles):
            us = s.step(t, jt)
            own = [i_ for i_, c in enumerate(CHANNELS) if c == g]
            np.testing.assert_array_equal(u[own], us[own], err_msg=f"step {i} channel {g}")
            np.testing.assert_array_equal(multi.command[own], s.command[own])
            assert multi.uhat_channels[g] == s.uhat
    assert saw_sat
    np.testing.assert_array_equal(multi.uhat_axis, multi.uhat_channels[CHANNELS])
    # counters count steps over all channels: the saturating entry is in channel 0 only
    assert multi.counters["saturated"] == singles[0].counters["saturated"] > 0
    assert multi.counters["nonfinite_j"] == 1


def test_channels_hold_estimate_safe_output_uses_each_entry_estimate():
    law = EscVsLaw(_params(channels=CHANNELS, channel_ratios=RATIOS))
    for i in range(500):
        law.step(i * 1e-3, j_of(i * 1e-3))
    u = np.zeros(4)
    cmd = np.zeros(4)
    safe_output("hold_estimate", law.params, law.uhat_axis, u, cmd)
    np.testing.assert_array_equal(u, C * law.uhat_channels[CHANNELS])
    g = GuardedLaw(law.params, j_timeout_s=0.01, timeout_action="hold_estimate", now_ns=0)
    for i in range(100):
        g.on_j(j_of(i * 1e-3), i * 1_000_000)
        g.step(i * 1_000_000)
    frozen = g.law.uhat_axis.copy()
    g.step(200_000_000)                                   # 100 ms without J: stale
    np.testing.assert_array_equal(g.u, C * frozen)


def test_law_resume_and_reset_act_on_every_channel():
    law = EscVsLaw(_params(channels=CHANNELS, channel_ratios=RATIOS, uhat0=0.25, h0=0.1))
    assert np.all(law.uhat_channels == 0.25)
    for i in range(100):
        law.step(i * 1e-3, j_of(i * 1e-3))
    law.resume(5.0, 2.0)
    st = np.asarray(law.raw_state).reshape(3, STATE_SIZE)
    assert np.all(st[:, 2] == 5.0) and np.all(st[:, 3] == 2.0) and np.allclose(st[:, 5], 2.0 / 0.5)
    law.reset()
    assert np.all(law.uhat_channels == 0.25) and not law.started


def test_channels_cannot_change_at_run_time():
    law = EscVsLaw(_params(channels=CHANNELS, channel_ratios=RATIOS))
    with pytest.raises(ConfigError, match="channels at run time") as ei:
        law.set_params(_params(channels=CHANNELS, channel_ratios=[1.0, 1.3, 1.45]))
    assert ei.value.parameter == "channels"
    law.set_params(_params(channels=CHANNELS, channel_ratios=RATIOS, k=3.0))     # gains may change


@pytest.mark.parametrize("channels,ratios,param,text", [
    ([0, 1, 0], RATIOS[:2], "channels", "length 3, expected 4"),
    ([0, 2, 0, 2], [1.0, 1.3], "channels", "missing: [1]"),
    ([0, -1, 0, 1], [1.0, 1.3], "channels", "integers >= 0"),
    ([0, 1, 0, 1], [], "channel_ratios", "one dither ratio per channel"),
    ([0, 1, 0, 1], [1.0], "channel_ratios", "length 1, expected 2"),
    ([0, 1, 0, 1], [1.0, 1.005], "channel_ratios", "share a dither frequency"),
    ([0, 1, 0, 1], [1.0, 2.01], "channel_ratios", "is twice ratio"),
    (CHANNELS, [1.0, 1.3, 2.3], "channel_ratios", "is the sum of channels"),
    (CHANNELS, [1.0, 1.3, 1.6], "channel_ratios", "twice ratio 1.3 .* is the sum"),
    ([0, 1, 0, 1], [1.0, -1.3], "channel_ratios", "finite and > 0"),
])
def test_bad_channels_are_refused_with_the_parameter_named(channels, ratios, param, text):
    with pytest.raises(ConfigError, match=text.replace("[", r"\[").replace("]", r"\]")) as ei:
        _params(channels=channels, channel_ratios=ratios)
    assert ei.value.parameter == param


def test_controller_config_checks_the_highest_channel_frequency_against_the_rate():
    vals = {"C": [1.0, 1.0], "A": [0.1, 0.1], "k": 1.0, "omega": 60.0, "axes": ["torque.x", "torque.y"],
            "rate_hz": 100.0, "channels": [0, 1], "channel_ratios": [1.0, 1.1]}
    with pytest.raises(ConfigError, match="highest channel frequency") as ei:
        ControllerConfig.from_values(vals)                # 66 rad/s at 100 Hz: 9.5 samples per period
    assert ei.value.parameter == "rate_hz"
    cfg = ControllerConfig.from_values({**vals, "channel_ratios": [1.0, 0.9]})
    assert cfg.law.n_channels == 2 and cfg.law.omega_max == 60.0


def test_channel_structure_is_not_tunable():
    base = {"C": [1.0, 1.0], "A": [0.1, 0.1], "k": 1.0, "omega": 10.0, "axes": ["torque.x", "torque.y"]}
    for name in ("channels", "channel_ratios"):
        with pytest.raises(ConfigError, match="not tunable.*channel structure"):
            make_dimension(name, {"low": 0.5, "high": 2.0}, base, where="test")
    multi = {**base, "omega": 200.0, "channels": [0, 1], "channel_ratios": [1.0, 1.3]}
    with pytest.raises(ConfigError, match="--paper-law.*one estimate"):
        default_space(multi, paper_law=True)
    # the omega bound of the default space keeps the highest channel at the sampling limit
    top = [d for d in default_space(multi).dims if d.name == "omega"][0].high
    assert top == pytest.approx(2 * math.pi * 1000.0 / 10 / 1.3)        # 800 rad/s capped at 483
    ControllerConfig.from_values({**multi, "omega": top})                # the controller takes it


def test_satellite_channels_remove_the_neutral_directions_of_the_single_estimate():
    """Averaged and linearised at the optimum: the single estimate leaves 5 zero eigenvalues
    (the 2 attitude directions with grad J . A = 0, and the 3 wheel speeds); one estimate per
    wheel leaves only the 3 wheel speeds (every wheel speed is an equilibrium), none unstable."""
    single = linearise_at_optimum(Experiment.from_files("docs/tuning/satellite_hpf/best.yaml"))
    multi = linearise_at_optimum(Experiment.from_files("config/satellite_channels.yaml"))
    assert (single.n_zero, single.n_unstable) == (5, 0)
    assert (multi.n_zero, multi.n_unstable) == (3, 0)
    assert multi.coordinates[-3:] == ["uhat.0", "uhat.1", "uhat.2"]
    with pytest.raises(ValueError, match="one channel"):
        predictor_hessian(Experiment.from_files("config/satellite_channels.yaml"))


def test_satellite_channels_config_converges_offline():
    """The shipped config, 200 s on the nominal plant: below 1 % of J0, wheels far from 600 rad/s."""
    r = simulate(Experiment.from_files("config/satellite_channels.yaml"), record_every=50)
    assert r.completed, r.error
    assert r.J[-1] < 0.01 * r.J[0]
    wheels = np.abs(r.x[:, 7:10]).max()
    assert wheels < 600.0
