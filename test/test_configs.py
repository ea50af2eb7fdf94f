# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The shipped configs are safe by default: every one but the three paper reproductions bounds
uhat and every command entry (finite ``uhat_limit`` and ``command_limit``) and says why in its
header (ROS-free)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from support.harness import REPO

from escvs_ros.schemas.controller import NODE_NAME, ControllerConfig
from escvs_ros.schemas.files import load_params_files, node_params

#: The paper's case studies, kept exactly as the paper gives them (no limits there).
PAPER = {"quad.yaml", "satellite.yaml", "unicycle.yaml"}
CONFIGS = sorted(p for p in (REPO / "config").glob("*.yaml")
                 if p.name not in PAPER and NODE_NAME in load_params_files([p]))


def test_every_config_with_a_controller_is_checked():
    names = {p.name for p in CONFIGS}
    assert {"quad_robust.yaml", "satellite_robust.yaml", "unicycle_robust.yaml",
            "ros2_control_example.yaml", "mujoco_quad.yaml"} <= names, sorted(names)


@pytest.mark.parametrize("path", CONFIGS, ids=lambda p: p.name)
def test_non_paper_configs_bound_uhat_and_every_command(path: Path):
    cfg = ControllerConfig.from_values(node_params(load_params_files([path]), NODE_NAME))
    lp = cfg.law
    lim = np.asarray(lp.command_limit, dtype=float)
    assert math.isfinite(lp.uhat_limit), f"{path.name}: uhat_limit is not finite"
    assert lim.size == cfg.n and np.all(np.isfinite(lim)), f"{path.name}: command_limit {lim.tolist()}"
    header = "\n".join(ln for ln in path.read_text().splitlines() if ln.lstrip().startswith("#"))
    assert "limit" in header, f"{path.name}: its comments do not say why the limits are what they are"
