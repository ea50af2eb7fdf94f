# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""rclpy nodes of escvs_ros (each module runs with ``python -m escvs_ros.nodes.<name>``)."""
