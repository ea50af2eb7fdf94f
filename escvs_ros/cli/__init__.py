# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Console tools of escvs_ros (escvs-sim, escvs-run, escvs-analyze, escvs-sweep)."""
