# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Launch the quad closed loop: escvs.launch.py with the config fixed to ``quad``.

    ros2 launch escvs_ros quad.launch.py duration:=10
    ros2 launch escvs_ros quad.launch.py mode:=realtime duration:=20 record:=true bag:=/tmp/bags

Every other argument of escvs.launch.py is declared and passes through (``--show-args``);
``config`` is not an argument here (use escvs.launch.py config:=... for another config).
"""

import os


def generate_launch_description():
    here = os.path.dirname(os.path.abspath(__file__))
    main = _load(os.path.join(here, 'escvs.launch.py'))
    return main.launch_description(fixed={'config': 'quad'})


def _load(path):
    import importlib.util

    spec = importlib.util.spec_from_file_location('escvs_launch_main', path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod
