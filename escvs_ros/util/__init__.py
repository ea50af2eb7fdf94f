# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Small helpers used by every wing: time conversion, numba cache keys."""
