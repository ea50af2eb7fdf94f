# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""ROS-free control core: the ESC-VS law family, measurement models, input guard, health, metrics."""
