# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The one escvs-run wrapper of the tests: ``python -m escvs_ros.cli.run`` on the session's
domain, in a namespace of the test's own, with escvs-run's own ``--timeout``; and the offline
metrics a lockstep escvs-run of the same experiment must print (:func:`offline_metrics`)."""

from __future__ import annotations

import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from .harness import SESSION_DOMAIN_ID, ProcessHarness

#: escvs-run's own wall-time limit of a test run [s] (its ``--timeout``).
RUN_TIMEOUT_S = 120.0
#: Wait beyond escvs-run's timeout for it to stop its nodes and exit [s] (a bound, not a speed).
EXIT_MARGIN_S = 60.0


def escvs_run(spawn: ProcessHarness, args: Sequence[str | Path], *, namespace: str | None = None,
              timeout_s: float = RUN_TIMEOUT_S, name: str = "escvs_run") -> subprocess.CompletedProcess:
    """Run escvs-run to its end; ``returncode``, ``stdout`` and ``stderr`` of the run.

    ``--domain-id`` (the session's), ``--namespace`` (``spawn``'s unless given) and ``--timeout
    timeout_s`` are appended. Started through ``spawn``, so it is stopped (SIGINT first) at the
    test's teardown if it is still running; it must exit by itself within ``timeout_s`` plus
    :data:`EXIT_MARGIN_S`.
    """
    cmd = [sys.executable, "-m", "escvs_ros.cli.run", *map(str, args), "--domain-id", str(SESSION_DOMAIN_ID),
           "--namespace", namespace or spawn.namespace, "--timeout", f"{timeout_s:g}"]
    p = spawn(cmd, name=name)
    try:
        rc = p.wait(timeout=timeout_s + EXIT_MARGIN_S)
    except subprocess.TimeoutExpired:
        spawn.stop(p)
        raise AssertionError(f"escvs-run did not exit within {timeout_s + EXIT_MARGIN_S:g} s:\n"
                             + spawn.stderr(p)[-3000:]) from None
    return subprocess.CompletedProcess(cmd, rc, spawn.stdout(p), spawn.stderr(p))


def offline_metrics(exp: Any) -> dict[str, Any]:
    """escvs-sim's metrics of ``exp`` (an :class:`escvs_ros.offline.sim.Experiment`), with the
    divergence flags: what escvs-run prints for the same experiment in lockstep, key for key
    (test_run_cli.py checks that equality exactly)."""
    from escvs_ros.analysis.results import flag_divergence
    from escvs_ros.offline.sim import simulate

    res = simulate(exp)
    m = res.metrics()
    flag_divergence(m, J=res.J)
    return m
