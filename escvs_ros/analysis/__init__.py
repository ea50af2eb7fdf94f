# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Offline analysis, ROS-free: rosbag2 bags, run segmentation, metrics, figures, result files."""
