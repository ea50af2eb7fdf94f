# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Launch the closed loop on the MuJoCo plant: escvs.launch.py with config:=mujoco_quad by default.

    ros2 launch escvs_ros mujoco.launch.py [model_config:=mujoco_satellite] [duration:=20] ...

``model_config`` is a params file with a ``mujoco_sim`` section (a path, or ``mujoco_quad`` /
``mujoco_satellite`` from this package's share/config); every other argument passes through to
escvs.launch.py. A lockstep run ends the whole launch when the plant exits.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch.actions import DeclareLaunchArgument, IncludeLaunchDescription
from launch.launch_description_sources import PythonLaunchDescriptionSource
from launch.substitutions import LaunchConfiguration

from launch import LaunchDescription


def generate_launch_description():
    main = os.path.join(get_package_share_directory('escvs_ros'), 'launch', 'escvs.launch.py')
    return LaunchDescription([
        DeclareLaunchArgument('model_config', default_value='mujoco_quad',
                              description='params file with a mujoco_sim section, or '
                                          'mujoco_quad | mujoco_satellite'),
        IncludeLaunchDescription(PythonLaunchDescriptionSource(main),
                                 launch_arguments={'config': LaunchConfiguration('model_config')}.items()),
    ])
