# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Parameters shared by the tests: the quadcopter's (read from ``config/quad.yaml``, the one
copy of the paper's Table 2) and the writer of ROS params files."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml

from escvs_ros.schemas.files import load_params_files, node_params

from .harness import REPO

QUAD_YAML = REPO / "config" / "quad.yaml"
_QUAD = load_params_files([QUAD_YAML])

#: Controller parameters of the paper's quadcopter (Table 2): the law's part of quad.yaml's
#: ``escvs_controller`` section (rate, frame and initial values left to each test).
QUAD_CONTROLLER: dict[str, Any] = {k: node_params(_QUAD, "escvs_controller")[k]
                                   for k in ("C", "A", "k", "omega", "e", "axes", "input_scale")}
QUAD_AXES: list[str] = list(QUAD_CONTROLLER["axes"])
QUAD_SCALE: list[float] = list(QUAD_CONTROLLER["input_scale"])
#: The plant's model part of quad.yaml's ``quadcopter_sim`` section (mode, dt, duration left out).
QUAD_PLANT: dict[str, Any] = {k: node_params(_QUAD, "quadcopter_sim")[k]
                              for k in ("inertia", "k_r", "euler0", "euler_desired", "omega0")}


def write_params(path: Path, sections: Mapping[str, Mapping[str, Any]]) -> Path:
    """Write a ROS params file with one ``ros__parameters`` section per node name.

    A plain ``name`` key becomes ``/**/name`` so that it applies in the test's namespace (rcl
    matches ``name:`` only against a node in the root namespace); keys starting with ``/`` are
    kept.
    """
    doc = {(k if k.startswith("/") else f"/**/{k}"): {"ros__parameters": dict(v)} for k, v in sections.items()}
    path.write_text(yaml.safe_dump(doc, default_flow_style=None, sort_keys=False))
    return path


def section_values(path: Path, node: str, **over: Any) -> dict[str, Any]:
    """The ``node`` section of a params file as a dict, with ``over`` replacing some values
    (e.g. a MuJoCo plant's values for :class:`plant_sims.MujocoPlant`)."""
    v = dict(node_params(load_params_files([path]), node))
    v.update(over)
    return v


def mj_values(path: Path, **over: Any) -> dict[str, Any]:
    """The ``mujoco_sim`` section of a params file, with ``over`` replacing some values."""
    return section_values(path, "mujoco_sim", **over)
