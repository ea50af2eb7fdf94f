# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Set-up's precompile step: it fills numba's cache with every kernel the nodes and the offline
tools call, so that their first start after an install compiles nothing, however they are
started (console script, ``python -m``, the ``lib/escvs_ros/<exe>`` path that ``ros2 run`` uses),
with the caller's environment (no ``NUMBA_CACHE_DIR`` of the test's own)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from escvs_ros.cli.precompile import DEFAULT_CONFIGS, default_configs, main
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
for name in ("quad", "satellite", "unicycle", "satellite_channels", "quad_robust",
             "satellite_robust", "unicycle_robust"):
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


def test_default_configs_are_every_shipped_experiment():
    names = {p.name for p in default_configs()}
    shipped = {p.name for p in (REPO / "config").glob("*.yaml")}
    # every shipped config but the ros2_control example (no plant section) is compiled
    assert names == shipped - {"ros2_control_example.yaml"}, sorted(shipped ^ names)


def _default_cache_files() -> dict[str, tuple[int, int]]:
    """Numba's cache files where the README's commands look for them: NUMBA_CACHE_DIR when the
    caller's environment sets it, else the ``__pycache__`` folders beside the sources."""
    roots = [Path(os.environ["NUMBA_CACHE_DIR"])] if os.environ.get("NUMBA_CACHE_DIR") else \
        [REPO / "escvs_ros", REPO / "plant_sims"]
    out = {}
    for root in roots:
        for f in root.rglob("*"):
            if f.suffix in (".nbi", ".nbc"):
                st = f.stat()
                out[str(f)] = (st.st_size, st.st_mtime_ns)
    return out


def test_readme_commands_compile_nothing_after_setup(tmp_path, ros_env, spawn):
    """The way the README starts the tools, with the caller's environment: after the set-up's
    precompile step (run again here; it only loads what set-up compiled), an offline run by
    console script and by ``python -m``, a lockstep run over DDS (escvs-run's plant and
    controller nodes) and a controller started from ``lib/escvs_ros/controller`` (the file
    ``ros2 run escvs_ros controller`` executes) add nothing to the cache."""
    env = ros_env()
    bindir = Path(sys.executable).parent
    ros2_run_exe = Path(sys.prefix) / "lib" / "escvs_ros" / "controller"
    assert ros2_run_exe.exists(), f"{ros2_run_exe} missing: make setup registers the executables"
    r = subprocess.run([sys.executable, "-m", "escvs_ros.cli.precompile"], cwd=REPO, env=env,
                       capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr
    assert "precompile: done" in r.stdout
    before = _default_cache_files()
    # the kernels the nodes and the offline loops call are there (on a fresh clone, as in CI,
    # set-up's precompile compiled them all from an empty cache)
    for kernel in ("law_step_channels", "rk4_step", "objective", "delay_push", "delay_query",
                   "noise_index", "_closed_loop", "_closed_loop_batch", "controller_step", "averaged_rhs_opts",
                   "_integrate"):
        assert any(f".{kernel}-" in Path(f).name and f.endswith(".nbi") for f in before), kernel
    runs = [
        [sys.executable, "-c", NODE_PATHS],     # the node paths of more configs, other values
        [str(bindir / "escvs-sim"), "config/quad_robust.yaml", "--duration", "0.05", "--no-plots",
         "--out", str(tmp_path / "a")],
        [sys.executable, "-m", "escvs_ros.cli.sim", "config/satellite_robust.yaml", "--duration", "0.05",
         "--delay", "0.002", "--noise-std", "1e-4", "--seed", "3", "--no-plots", "--out", str(tmp_path / "b")],
        [str(bindir / "escvs-run"), "config/unicycle_robust.yaml", "--duration", "0.05", "--quiet",
         "--out", str(tmp_path / "c")],
    ]
    for cmd in runs:
        r = subprocess.run(cmd, cwd=REPO, env=env, capture_output=True, text=True, timeout=300)
        assert r.returncode == 0, (cmd, r.stdout[-2000:], r.stderr[-2000:])
    # the controller node warms its law up before it logs its start line
    ctrl = spawn([str(ros2_run_exe), "--ros-args", "-r", f"__ns:={spawn.namespace}",
                  "--params-file", str(spawn.ns_params(REPO / "config" / "quad_robust.yaml"))], env)
    assert spawn.wait_stderr(ctrl, "ESC-VS controller:", timeout=120), spawn.stderr(ctrl)
    spawn.stop(ctrl)
    after = _default_cache_files()
    changed = sorted(k for k in after if before.get(k) != after[k])
    assert not changed, f"compiled at first start after set-up: {changed}"


def test_make_and_ci_leave_the_cache_location_to_the_caller():
    """``make setup`` precompiles in make's environment and a user then runs the tools from a
    plain shell: a NUMBA_CACHE_DIR set by the Makefile or CI alone would send the two to
    different caches (every first start after set-up then compiled for 10-13 s)."""
    import re

    for f in ("Makefile", ".ci/run"):
        text = (REPO / f).read_text()
        sets = [ln for ln in text.splitlines()
                if re.match(r"\s*(export\s+)?NUMBA_CACHE_DIR\s*(:?=|\?=|\+=|=)", ln)]
        assert not sets, f"{f} sets NUMBA_CACHE_DIR: {sets}"
