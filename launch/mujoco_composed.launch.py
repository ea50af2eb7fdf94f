# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The composed MuJoCo example: the plant publishes only odometry/IMU, the objective node builds J,
the controller commands Float64MultiArray as a ros2_control forward_command_controller takes it
(config/mujoco_quad_composed.yaml; real time only).

    ros2 launch escvs_ros mujoco_composed.launch.py                       # 20 s, real time
    ros2 launch escvs_ros mujoco_composed.launch.py record:=true bag:=/tmp/bags

Every argument of escvs.launch.py but ``config`` passes through; ``mode`` defaults to realtime,
``duration`` to 20 s.
"""

import os


def generate_launch_description():
    here = os.path.dirname(os.path.abspath(__file__))
    main = _load(os.path.join(here, 'escvs.launch.py'))
    return main.launch_description(fixed={'config': 'mujoco_quad_composed'},
                                   defaults={'mode': 'realtime', 'duration': '20'})


def _load(path):
    import importlib.util

    spec = importlib.util.spec_from_file_location('escvs_launch_main', path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod
