# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Delay line and noise model."""

from __future__ import annotations

import math

import numpy as np
import pytest

from escvs_ros.core.measurement import DelayLine, NoiseModel
from escvs_ros.errors import ConfigError


def test_delay_shifts_by_whole_samples():
    d = DelayLine(0.02)
    out = [d(k / 1000.0, float(k)) for k in range(200)]
    # J(t - 0.02): sample k outputs k - 20, the first 20 hold the first sample
    assert out[:21] == [0.0] * 21
    assert out[21:] == [float(k - 20) for k in range(21, 200)]


def test_delay_zero_is_identity_and_same_stamp_replaces():
    d = DelayLine(0.0)
    assert d(0.0, 1.0) == 1.0
    assert d(0.0, 2.0) == 2.0          # repeated stamp: replaced, not queued
    assert d(0.001, 3.0) == 3.0
    assert len(d) == 1


def test_delay_not_multiple_of_sample_is_zero_order_hold():
    d = DelayLine(0.0025)
    out = [d(k / 1000.0, float(k)) for k in range(10)]
    assert out[5:] == [2.0, 3.0, 4.0, 5.0, 6.0]


def test_noise_uniform_std_mean_and_bounds():
    n = NoiseModel(0.3, distribution="uniform", seed=7)
    v = np.array([n(k / 1000.0) for k in range(20000)])
    assert abs(v.std() - 0.3) < 0.3 * 0.03
    assert abs(v.mean()) < 4 * 0.3 / math.sqrt(20000)
    assert v.max() <= math.sqrt(3) * 0.3 and v.min() >= -math.sqrt(3) * 0.3


def test_noise_gaussian_std():
    n = NoiseModel(0.1, distribution="gaussian", seed=1)
    v = n.values(20000)
    assert abs(v.std() - 0.1) < 0.003


def test_noise_seeded_reproducible_and_query_order_independent():
    a = NoiseModel(0.1, seed=5)
    b = NoiseModel(0.1, seed=5)
    fwd = [a(k / 1000.0) for k in range(10000)]
    b(0.0)                             # the first query sets the time origin
    back = [b(k / 1000.0) for k in reversed(range(10000))][::-1]
    assert fwd == back
    assert fwd == NoiseModel(0.1, seed=5).values(10000).tolist()
    assert fwd != [NoiseModel(0.1, seed=6)(k / 1000.0) for k in range(10000)]


def test_noise_held_over_sample_period_and_time_origin():
    n = NoiseModel(0.1, seed=2, sample_period_s=0.01)
    base = 1000.0                     # time counts from the first query, not from 0
    v = [n(base + k / 1000.0) for k in range(30)]
    assert len(set(v[0:10])) == 1 and len(set(v[10:20])) == 1 and v[0] != v[10]
    assert v[0] == NoiseModel(0.1, seed=2, sample_period_s=0.01)(0.0)


@pytest.mark.parametrize("kw", [dict(std=-1.0), dict(std=0.1, distribution="pink"),
                                dict(std=0.1, sample_period_s=0.0), dict(std=0.1, seed=-1)])
def test_noise_invalid(kw):
    std = kw.pop("std")
    with pytest.raises(ConfigError):
        NoiseModel(std, **kw)


def test_delay_invalid():
    with pytest.raises(ConfigError):
        DelayLine(-0.1)


def test_warm_up_leaves_the_models_where_they_were():
    """The injector nodes load their kernels at start-up (warm_up, on scratch state), so their first
    J is not held for the load; the models' outputs are those of models never warmed up."""
    from escvs_ros.core.faults import FaultLine, FaultModel

    def run(warm: bool) -> list[float]:
        d, n = DelayLine(0.003), NoiseModel(0.01, seed=4)
        f = FaultLine(FaultModel(seed=2, dropout_prob=0.05, spike_prob=0.05, spike_size=1.0))
        out = []
        for i in range(50):
            t = 10.0 + 1e-3 * i
            if warm and i in (0, 20):           # at start, and again with samples in the line
                d.warm_up()
                n.warm_up()
                f.warm_up()
            out += [d(t, float(i)), n(t), f(t, float(i))]
        return out

    assert np.array_equal(np.array(run(True)), np.array(run(False)), equal_nan=True)
