# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Deprecated location of :mod:`support.bags` (kept only until test_bag_analysis.py imports
``support.bags``; remove it then)."""

from support.bags import *  # noqa: F401,F403
from support.bags import SIM_KEYS, run_info_of, run_streams, sim_metrics, typestore, write_bag  # noqa: F401
