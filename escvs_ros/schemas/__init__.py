# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Parameter schemas shared by params files, the offline tools and the ROS nodes."""
