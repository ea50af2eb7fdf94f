# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""ament_python package definition for escvs_ros (layout of ros2/demos, ros2/examples).

Works with both build front ends used by this project:

* colcon (``colcon build``): colcon-ros runs setup.py; setup.cfg's ``[install]
  install_scripts`` puts the console scripts in ``<prefix>/lib/escvs_ros/`` where
  ``ros2 run`` / launch_ros look for executables.
* pip (``pip install -e .`` / ``pip install .``): pip builds a (PEP 660 editable) wheel and
  writes the console scripts itself into the environment's ``bin/``; setup.cfg is not
  consulted for script locations on that path.

Runtime dependencies are deliberately not in install_requires (ROS convention): they are
declared in package.xml (rosdep keys) and pinned in requirements.txt (pip).
"""
from glob import glob

from setuptools import find_packages, setup

package_name = 'escvs_ros'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    package_data={'plant_sims': ['models/*.xml']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config',
         sorted(glob('config/*.yaml') + glob('config/*.xml'))),
        ('share/' + package_name + '/config/regions', sorted(glob('config/regions/*.yaml'))),
        ('share/' + package_name + '/launch', sorted(glob('launch/*.launch.py'))),
        ('share/' + package_name + '/models', sorted(glob('plant_sims/models/*.xml'))),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='escvs_ros developers',
    maintainer_email='escvs@example.com',
    description=('Model-free extremum seeking control for vibrational stabilization '
                 '(ESC-VS) of rigid bodies'),
    license='Apache-2.0',
    python_requires='>=3.10',
    extras_require={
        'test': ['pytest', 'pytest-xdist', 'hypothesis', 'scipy'],
    },
    entry_points={
        'console_scripts': [
            'controller = escvs_ros.nodes.controller:main',
            'delay_injector = escvs_ros.nodes.delay_injector:main',
            'noise_injector = escvs_ros.nodes.noise_injector:main',
            'fault_injector = escvs_ros.nodes.fault_injector:main',
            'recorder = escvs_ros.nodes.recorder:main',
            'objective = escvs_ros.nodes.objective:main',
            'lifecycle_controller = escvs_ros.nodes.controller_lifecycle:main',
            'satellite_sim = plant_sims.nodes:satellite_main',
            'quadcopter_sim = plant_sims.nodes:quadcopter_main',
            'unicycle_sim = plant_sims.nodes:unicycle_main',
            'mujoco_sim = plant_sims.nodes:mujoco_main',
            'escvs-sim = escvs_ros.cli.sim:main',
            'escvs-run = escvs_ros.cli.run:main',
            'escvs-analyze = escvs_ros.cli.analyze:main',
            'escvs-sweep = escvs_ros.cli.sweep:main',
            'escvs-tune = escvs_ros.cli.tune:main',
            'escvs-verify = escvs_ros.cli.verify:main',
        ],
    },
)
