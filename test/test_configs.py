# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The shipped configs are safe by default: every one but the three paper reproductions bounds
uhat and every command entry (finite ``uhat_limit`` and ``command_limit``) and says why in its
header; every one says on its first line what kind it is (paper reproduction, certified over a
region, converging, template or example), and every certified or converging one converges
offline as its ``# Converges ...`` header line claims (ROS-free)."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
from support.harness import REPO

from escvs_ros.offline.sim import Experiment, simulate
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


#: The first line of every shipped config: what it is (the one table of configs in the docs).
KINDS = ("paper reproduction", "certified over a region", "converging", "template", "example")
KIND = re.compile(r"^# Config kind: (" + "|".join(KINDS) + r")\b")
#: The convergence claim of a certified or converging config, checked below.
CLAIM = re.compile(r"^# Converges \(checked offline by test/test_configs\.py, from this file's initial "
                   r"state\): J (?:below (?P<lvl>[\d.]+) % of J0 from (?P<t0>[\d.]+) s to (?P<t1>[\d.]+) s"
                   r"|reaches (?P<rlvl>[\d.]+) % of J0 by (?P<rt>[\d.]+) s)\.$", re.M)
ALL = sorted((REPO / "config").glob("*.yaml"))


def _kind(path: Path) -> str:
    m = KIND.match(path.read_text())
    assert m, f"{path.name}: first line is not '# Config kind: <{'|'.join(KINDS)}> ...'"
    return m.group(1)


def test_every_config_says_what_it_is():
    kinds = {p.name: _kind(p) for p in ALL}
    assert {n for n, k in kinds.items() if k == "paper reproduction"} >= PAPER
    for p in ALL:
        claims = CLAIM.findall(p.read_text())
        needs = kinds[p.name] in ("certified over a region", "converging")
        assert len(claims) == (1 if needs else 0), f"{p.name} ({kinds[p.name]}): {len(claims)} convergence claims"


CONVERGING = [p for p in ALL if CLAIM.search(p.read_text())]


@pytest.mark.parametrize("path", CONVERGING, ids=lambda p: p.name)
def test_converging_configs_converge_offline_as_claimed(path: Path):
    """From the file's own initial state, through the compiled offline loop (escvs-sim's)."""
    m = CLAIM.search(path.read_text())
    assert m is not None
    if m.group("lvl"):
        level, t_from, t_end = float(m.group("lvl")) / 100, float(m.group("t0")), float(m.group("t1"))
    else:
        level, t_from, t_end = float(m.group("rlvl")) / 100, None, float(m.group("rt"))
    r = simulate(Experiment.from_files([path], duration_s=t_end))
    assert r.completed, f"{path.name}: {r.error}"
    assert np.all(np.isfinite(r.J)), f"{path.name}: J not finite"
    j0 = float(r.J[0])
    if t_from is None:
        below = r.J < level * j0
        assert below.any(), f"{path.name}: J never below {level:g} J0 in {t_end:g} s (min {r.J.min() / j0:.3g} J0)"
        return
    tail = r.J[r.t >= t_from]
    assert tail.size and tail.max() < level * j0, \
        f"{path.name}: J up to {tail.max() / j0:.3g} J0 between {t_from:g} s and {t_end:g} s (claim: < {level:g} J0)"
