# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The offline closed-loop simulator (core + plants) and the averaged (VOC) system."""
