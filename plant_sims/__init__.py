# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""plant_sims: ROS-free rigid-body plant models of the paper's three case studies, and a
plant on the MuJoCo physics engine for any MJCF model (:mod:`plant_sims.mujoco_plant`; the
``mujoco`` package is imported only when such a plant is built).

The rclpy simulator nodes live in :mod:`plant_sims.nodes`.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from escvs_ros.errors import ConfigError
from plant_sims.base import Plant
from plant_sims.mujoco_plant import MujocoPlant
from plant_sims.quadcopter import Quadcopter
from plant_sims.satellite import Satellite
from plant_sims.unicycle import Unicycle

PLANTS: dict[str, type[Plant]] = {c.NODE_NAME: c for c in (Satellite, Quadcopter, Unicycle, MujocoPlant)}


def plant_class_for_sections(sections: Mapping[str, Mapping[str, Any]]) -> type[Plant]:
    """The plant class whose node section is present in a params file (exactly one)."""
    found = [cls for name, cls in PLANTS.items() if name in sections]
    if len(found) != 1:
        raise ConfigError("a config must contain exactly one plant section out of "
                          f"{', '.join(PLANTS)}; found {[c.NODE_NAME for c in found] or 'none'}")
    return found[0]


__all__ = ["PLANTS", "MujocoPlant", "Plant", "Quadcopter", "Satellite", "Unicycle", "plant_class_for_sections"]
