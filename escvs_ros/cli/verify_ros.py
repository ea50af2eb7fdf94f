# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""``escvs-verify --ros``: each scenario as a real-time run over DDS.

The nodes, their merged params and the probe are escvs-run's (:func:`escvs_ros.cli.run_plan.make_plan`
with ``lockstep=False``, :func:`escvs_ros.cli.run_supervise.run_multiprocess`): the plant
integrates wall-clock time, the controller runs on its timer at ``rate_hz``. The run's samples
(plant state at its publish stamps, controller state at its own) make the result that
:func:`escvs_ros.verify.runs.record` turns into the same record and verdict as offline. Runs go
one at a time (real time: they must not compete for the cores); each keeps its merged params
and node logs in ``DIR/ros/sNNNN/``.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from escvs_ros.tuning.scenarios import Scenario
from escvs_ros.verify.runs import Plan, record


def ros_runner(out: Path, domain_id: int | None = None) -> Callable[[Plan, Scenario], dict[str, Any]]:
    """A runner for :func:`escvs_ros.verify.runs.run_all` that runs each scenario over DDS."""
    from escvs_ros.cli.run_plan import make_plan
    from escvs_ros.cli.run_supervise import ros_environment, run_multiprocess

    def run(plan: Plan, sc: Scenario) -> dict[str, Any]:
        exp = plan.experiment(sc)
        rp = make_plan(exp, lockstep=False)
        wd = out / "ros" / f"s{sc.index:04d}"
        logs = wd / "logs"
        logs.mkdir(parents=True, exist_ok=True)
        params = wd / "params.yaml"
        params.write_text(rp.params_yaml)
        env = ros_environment(domain_id, logs)
        t0 = time.perf_counter()
        outcome = run_multiprocess(rp, params_file=params, logs=logs, env=env,
                                   timeout_s=60.0 + 20.0 * exp.duration_s, progress=lambda msg: None)
        wall = time.perf_counter() - t0
        res = outcome.result
        if outcome.plant_error is not None and res.error is None:
            res.error = str(outcome.plant_error)
        failed = "; ".join(f"{n}: {r}" for n, r in outcome.failures) or None
        if res.error is not None and failed is not None and outcome.plant_error is not None:
            failed = None          # the plant stopping is the run's verdict, not a failure of the run
        if not len(res.t):
            failed = failed or "no samples received from the plant"
        return record(plan, sc, exp, res, wall, run_error=failed)

    return run
