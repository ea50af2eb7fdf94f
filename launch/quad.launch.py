# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Launch the quad closed loop: escvs.launch.py with config:=quad (other arguments pass through).

ros2 launch escvs_ros quad.launch.py [mode:=realtime] [duration:=30] [delay:=0.05] ...
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch.actions import IncludeLaunchDescription
from launch.launch_description_sources import PythonLaunchDescriptionSource

from launch import LaunchDescription


def generate_launch_description():
    main = os.path.join(get_package_share_directory('escvs_ros'), 'launch', 'escvs.launch.py')
    return LaunchDescription([
        IncludeLaunchDescription(PythonLaunchDescriptionSource(main),
                                 launch_arguments={'config': 'quad'}.items()),
    ])
