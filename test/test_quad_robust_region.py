# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""config/quad_robust.yaml, certified over config/regions/quad.yaml (issue 17): two of the
certification's own draws rerun to their recorded verdicts, and the quadcopter configs that are
not paper reproductions are bounded (finite uhat_limit and command_limit, item 4)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from escvs_ros.offline.sim import Experiment, simulate
from escvs_ros.verify.region import load_region
from escvs_ros.verify.runs import Plan, run_one

REPO = Path(__file__).resolve().parent.parent
QUAD_ROBUST = REPO / "config" / "quad_robust.yaml"
REGION = REPO / "config" / "regions" / "quad.yaml"


def test_certification_draws_rerun_to_their_verdicts():
    """Draws 1, 36 and 186 of the region's seed, as in docs/verify/quad_robust.md's 200-run
    certification: draw 1 passed (t_settle 1.54 s); draw 36 passed at 3.61 s (15.86 s before the
    bounded update's phase-rate limit); draw 186, the slowest (pitch 74.5 deg, at the chart's edge),
    tumbles to 21 J0 and settles at 19.81 s with finite states and the torques within their limit:
    the set's failures are slow, none diverges. A change of the set or of the sampler shows here."""
    plan = Plan.build([str(QUAD_ROBUST)], load_region(REGION).with_overrides(count=187))
    won, was_slow, slow = (run_one(plan, plan.scenarios[i]) for i in (1, 36, 186))
    assert won["kind"] == "pass" and won["t_settle_s"] == pytest.approx(1.541, abs=1e-9), won
    assert was_slow["kind"] == "pass" and was_slow["t_settle_s"] == pytest.approx(3.613, abs=1e-9), was_slow
    assert slow["kind"] == "not_settled" and slow["t_settle_s"] == pytest.approx(19.805, abs=1e-9), slow
    assert slow["J_peak_over_J0"] > 10.0 and math.isfinite(slow["J_final"]), slow
    assert slow["command_peak_max"] <= 1.0 + 1e-12, slow


@pytest.mark.parametrize("name", ["config/quad_robust", "docs/tuning/quad_channels"])
def test_quadcopter_configs_are_bounded(name):
    """Finite limits in the file, and from the paper's start (where quad_channels does not converge
    and without limits reached uhat 4.3e3) uhat and the torques stay within them."""
    exp = Experiment.from_files([REPO / f"{name}.yaml"], duration_s=5.0)
    lp = exp.controller.law
    lim = np.asarray(lp.command_limit, dtype=float)
    assert math.isfinite(lp.uhat_limit) and lim.size == 3 and np.all(np.isfinite(lim))
    r = simulate(exp, record_every=10)
    m = r.metrics()
    assert r.completed and np.all(np.isfinite(r.command)), m
    assert m["uhat_peak"] <= lp.uhat_limit + 1e-12
    assert np.max(np.abs(r.command)) <= np.max(lim) * (1.0 + 1e-9)
