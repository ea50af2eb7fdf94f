# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""``python -m plant_sims.nodes {satellite|quadcopter|unicycle|mujoco} [--ros-args ...]``."""

from __future__ import annotations

import sys

from plant_sims.nodes.node import main

if __name__ == "__main__":
    sys.exit(main())
