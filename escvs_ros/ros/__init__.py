# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Thin rclpy helpers shared by the escvs_ros and plant_sims nodes.

* :mod:`.qos` -- QoS profiles of every topic (and why).
* :mod:`.node_params` -- declare/validate node parameters from a core :class:`~escvs_ros.schemas.params.Schema`.
* :mod:`.spin` -- executor loop, signal handling, exit codes (:func:`~.spin.run_node`).
* :mod:`.wrench` -- wrench/vector3 components by axis name.
* :mod:`.clock` -- node-clock seconds and stamp conversions.

Importing this package imports rclpy; the core modules of ``escvs_ros`` stay ROS-free.
"""
