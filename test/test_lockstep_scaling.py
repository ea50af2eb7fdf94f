# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The law's J-scaling options (gain schedule, normalised update, bounded update and its phase-rate
limit) over real DDS: the lockstep loop stays bit-identical to the offline simulator with them on."""

from __future__ import annotations

import math

import pytest

pytest.importorskip("rclpy")

from support.lockstep import assert_same_as_offline, run_lockstep  # noqa: E402
from support.params import QUAD_YAML as QUAD  # noqa: E402

from escvs_ros.offline.sim import Experiment, simulate  # noqa: E402


@pytest.mark.parametrize("opts", [
    # the bounded update (its phase rate-limited: the noise on J makes psi fast) with the normalised
    # update on a slow mean, delay and noise in the chain
    {"bounded_ref": 0.05, "bounded_rate": 0.3, "gain_ref": 0.1, "gain_tau_s": 0.5},
    # the gain schedule on J itself (p = 1/2) with the proportional path and a leak
    {"gain_ref": 0.05, "gain_power": 0.5, "kp": 10.0, "lpf_stages": 2, "lpf_cutoff": 1.0, "leak": 0.01},
], ids=["bounded+normalised", "schedule+kp"])
def test_lockstep_with_scaling_options_equals_offline(spawn, ros_probe, tmp_path, opts):
    exp = Experiment.from_files([QUAD], duration_s=1.0, delay_s=0.01, noise_std=1e-3, seed=5, controller=opts)
    law = exp.controller.law
    assert law.robust and (law.gain_ref > 0 or law.bounded_ref > 0)
    online = run_lockstep(spawn, ros_probe, tmp_path, exp, delay=True, noise=True)
    off = simulate(exp)
    assert_same_as_offline(online, off)
    # the options acted: without them the same run gives a different command
    scaling = ("bounded_ref", "bounded_rate", "gain_ref", "gain_power", "gain_tau_s")
    rest = {k: v for k, v in opts.items() if k not in scaling}
    without = simulate(Experiment.from_files([QUAD], duration_s=1.0, delay_s=0.01, noise_std=1e-3, seed=5,
                                             controller=rest))
    n = min(len(without.command), len(off.command))
    assert not (without.command[:n] == off.command[:n]).all()
    if opts.get("bounded_rate"):
        # the phase-rate limit acted too
        free = simulate(Experiment.from_files([QUAD], duration_s=1.0, delay_s=0.01, noise_std=1e-3, seed=5,
                                              controller={**opts, "bounded_rate": 0.0}))
        assert not (free.command[:n] == off.command[:n]).all()
    assert math.isfinite(float(off.J[-1]))
