# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Launch the closed loop on the MuJoCo plant: escvs.launch.py with ``config`` defaulting to ``mujoco_quad``.

    ros2 launch escvs_ros mujoco.launch.py duration:=20
    ros2 launch escvs_ros mujoco.launch.py config:=mujoco_satellite duration:=20

``config`` is a params file with a ``mujoco_sim`` section (a path, or ``mujoco_quad`` /
``mujoco_satellite``); without ``duration`` a lockstep run lasts the config's duration_s
(200 s of simulated time for both shipped configs, logged at start).
"""

import os


def generate_launch_description():
    here = os.path.dirname(os.path.abspath(__file__))
    main = _load(os.path.join(here, 'escvs.launch.py'))
    return main.launch_description(defaults={'config': 'mujoco_quad'})


def _load(path):
    import importlib.util

    spec = importlib.util.spec_from_file_location('escvs_launch_main', path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod
