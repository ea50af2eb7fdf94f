# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""escvs_ros: model-free extremum seeking control for vibrational stabilization (ESC-VS).

The package is split into a ROS-free numerical core (this package's top-level modules and
:mod:`plant_sims`) and thin rclpy wrappers (:mod:`escvs_ros.nodes`, :mod:`escvs_ros.ros`).
"""

__version__ = "0.1.0"
