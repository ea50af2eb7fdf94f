# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Set-up's precompile step (ROS-free): it fills numba's cache with every kernel the nodes and
the offline tools call, so that their first start after an install compiles nothing."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from escvs_ros.cli.precompile import DEFAULT_CONFIGS, main
from escvs_ros.errors import ConfigError
from escvs_ros.schemas.files import find_config

REPO = Path(__file__).resolve().parent.parent

#: What a controller node, a plant node and both injectors call at start and per step, and
#: escvs-sim's loop: run in a fresh process against the precompiled cache.
NODE_PATHS = """
import numpy as np
from escvs_ros.core.law import warm_up
from escvs_ros.core.measurement import DelayLine, NoiseModel
from escvs_ros.offline.averaging import simulate_averaged
from escvs_ros.offline.sim import Experiment, simulate
for name in ("quad", "satellite", "unicycle", "satellite_channels"):
    exp = Experiment.from_files(f"config/{name}.yaml", duration_s=0.01)
    warm_up(exp.controller.law)           # what the controller node runs at start
    plant = exp.plant()
    plant.step(np.zeros(plant.n_inputs))
    plant.objective()
    simulate(exp.with_overrides(delay_s=0.003, noise_std=1e-3, seed=4))
    simulate_averaged(exp)
DelayLine(0.02)(0.0, 2.0)
n = NoiseModel(0.2, seed=3)
n.value_at_index(n.index(0.0))
"""


def _cache_files(d: Path) -> set[str]:
    return {str(p.relative_to(d)) for p in d.rglob("*") if p.is_file()}


def test_precompiled_cache_serves_every_node_path(tmp_path):
    cache = tmp_path / "numba_cache"
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache)}
    r = subprocess.run([sys.executable, "-m", "escvs_ros.cli.precompile"], cwd=REPO, env=env,
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    assert "precompile: done" in r.stdout
    before = _cache_files(cache)
    # the kernels the nodes and the offline loop call are there
    for kernel in ("law_step_channels", "rk4_step", "objective", "delay_push", "delay_query",
                   "noise_index", "_closed_loop", "_closed_loop_batch", "averaged_rhs_opts", "_integrate"):
        assert any(f".{kernel}-" in f and f.endswith(".nbi") for f in before), (kernel, sorted(before))
    # a fresh process running the node paths (other configs, other values) compiles nothing new
    r = subprocess.run([sys.executable, "-c", NODE_PATHS], cwd=REPO, env=env, capture_output=True,
                       text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    assert _cache_files(cache) == before, sorted(_cache_files(cache) - before)


def test_find_config_resolves_a_shipped_name_without_an_ament_index(monkeypatch):
    monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)
    for name in DEFAULT_CONFIGS:
        assert find_config(name) == (REPO / "config" / f"{name}.yaml").resolve() or \
            find_config(name).read_bytes() == (REPO / "config" / f"{name}.yaml").read_bytes()
    with pytest.raises(ConfigError, match="no_such_config"):
        find_config("no_such_config")


def test_precompile_bad_config_is_one_line_error(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("escvs_controller:\n  ros__parameters:\n    k: -1.0\n")
    assert main([str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1
