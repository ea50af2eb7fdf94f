# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The robust law options over real DDS: the lockstep loop (plant, delay, noise and controller
processes) stays bit-identical to the offline simulator with every option on."""

from __future__ import annotations

import math

from support.lockstep import assert_same_as_offline, run_lockstep
from support.params import QUAD_YAML as QUAD

from escvs_ros.offline.sim import Experiment, simulate

ROBUST = {"kp": 10.0, "lpf_stages": 3, "lpf_cutoff": 0.5, "leak": 0.01, "demod_phase": 0.1,
          "bias": [1e-3, -1e-3, 0.0]}


def test_lockstep_with_robust_options_equals_offline(spawn, ros_probe, tmp_path):
    exp = Experiment.from_files([QUAD], duration_s=1.0, delay_s=0.01, noise_std=1e-3, seed=5,
                                controller=ROBUST)
    assert exp.controller.law.robust
    online = run_lockstep(spawn, ros_probe, tmp_path, exp, delay=True, noise=True)
    off = simulate(exp)
    assert_same_as_offline(online, off)
    # the options acted: the paper's law gives a different command on the same run
    paper = simulate(Experiment.from_files([QUAD], duration_s=1.0, delay_s=0.01, noise_std=1e-3, seed=5))
    assert not (paper.command == off.command).all()
    assert math.isfinite(float(off.J[-1]))


def test_lockstep_with_the_delay_predictor_equals_offline(spawn, ros_probe, tmp_path):
    """The delay predictor is accepted by the controller node (params file) and used: the lockstep
    run with a measurement delay equals the offline run with the predictor, which differs from
    the same run without it."""
    pred = {**ROBUST, "delay_comp_s": 0.01, "delay_comp_hessian": -0.5}
    exp = Experiment.from_files([QUAD], duration_s=1.0, delay_s=0.01, controller=pred)
    assert exp.controller.law.delay_comp_s == 0.01
    online = run_lockstep(spawn, ros_probe, tmp_path, exp, delay=True, noise=False)
    off = simulate(exp)
    assert_same_as_offline(online, off)
    without = simulate(Experiment.from_files([QUAD], duration_s=1.0, delay_s=0.01, controller=ROBUST))
    assert not (without.command == off.command).all()
