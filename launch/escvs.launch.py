# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Launch the ESC-VS closed loop with launch_ros -- the same nodes, params and remaps as escvs-run.

    ros2 launch escvs_ros escvs.launch.py config:=quad                     # lockstep (default)
    ros2 launch escvs_ros escvs.launch.py config:=satellite mode:=realtime
    ros2 launch escvs_ros escvs.launch.py config:=/path/to/my.yaml delay:=0.05 noise_std:=0.001 seed:=3

Arguments
    ``config``     params file: a path, or a name (``quad``, ``satellite``, ``unicycle``,
                   ``mujoco_quad``, ``mujoco_satellite``) looked up in this package's share/config.
                   Its plant section (``satellite_sim``, ``quadcopter_sim``, ``unicycle_sim`` or
                   ``mujoco_sim``) selects the plant executable.
    ``mode``       ``lockstep`` (default: the plant owns /clock, every other node on sim time, the
                   controller with ``trigger: measurement``) or ``realtime`` (wall clock).
    ``duration``   lockstep: stop the plant after this much simulated time [s] ('' = the config's
                   duration_s). When the plant exits (the run completed, or a plant error) the
                   whole launch is shut down (OnProcessExit -> Shutdown): every other node gets
                   SIGINT; a Shutdown is a normal end, so a completed run should exit 0 (not
                   run in this project's tests: launch is not on PyPI).
    ``delay``, ``noise_std``, ``noise_dist``, ``seed``: measurement-chain overrides ('' = config).
    ``full_chain`` ``true``: start both injectors even when they are the identity.

As in escvs-run, the chain is ``plant J_true -> delay_injector -> J_delayed -> noise_injector ->
J -> controller``; an injector that would be the identity (delay 0 / noise std 0) is not started
and the topics around it are remapped (``_chain_remaps`` below is the same table as
``escvs_ros.cli.run.chain_remaps``; test/test_launch.py checks that they agree). The plant's
start gate waits for one /clock subscription per sim-time node.

This file needs a full ROS 2 install (launch, launch_ros); it is only byte-compiled and
parsed in this project's tests.
"""

import os

import yaml
from launch.actions import DeclareLaunchArgument, LogInfo, OpaqueFunction, RegisterEventHandler, Shutdown
from launch.event_handlers import OnProcessExit
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from launch import LaunchDescription

PACKAGE = 'escvs_ros'
PLANT_EXECUTABLES = {
    'satellite_sim': 'satellite_sim',
    'quadcopter_sim': 'quadcopter_sim',
    'unicycle_sim': 'unicycle_sim',
    'mujoco_sim': 'mujoco_sim',
}
CONFIG_NAMES = {'quad': 'quad.yaml', 'quadcopter': 'quad.yaml', 'satellite': 'satellite.yaml',
                'unicycle': 'unicycle.yaml', 'mujoco_quad': 'mujoco_quad.yaml',
                'mujoco_satellite': 'mujoco_satellite.yaml'}


def _chain_remaps(delay, noise):
    """Remaps per node (same table as escvs_ros.cli.run.chain_remaps)."""
    if delay and noise:
        return {'plant': [], 'delay_injector': [], 'noise_injector': []}
    if delay:
        return {'plant': [], 'delay_injector': [('J_delayed', 'J')]}
    if noise:
        return {'plant': [], 'noise_injector': [('J_delayed', 'J_true')]}
    return {'plant': [('J_true', 'J')]}


def _config_path(name):
    if os.path.exists(name):
        return os.path.abspath(name)
    from ament_index_python.packages import get_package_share_directory

    fname = CONFIG_NAMES.get(name, name if name.endswith('.yaml') else name + '.yaml')
    return os.path.join(get_package_share_directory(PACKAGE), 'config', fname)


def _section(doc, node):
    merged = {}
    for key in ('/**', '**', node, '/' + node):
        sec = (doc.get(key) or {}).get('ros__parameters') or {}
        merged.update(sec)
    return merged


def _launch_setup(context):
    arg = lambda name: LaunchConfiguration(name).perform(context)  # noqa: E731
    config = _config_path(arg('config'))
    with open(config) as f:
        doc = yaml.safe_load(f) or {}
    plants = [n for n in PLANT_EXECUTABLES if n in doc or '/' + n in doc]
    if len(plants) != 1:
        raise RuntimeError(f'{config}: need exactly one plant section out of {list(PLANT_EXECUTABLES)}')
    plant = plants[0]
    lockstep = arg('mode') == 'lockstep'
    full = arg('full_chain').lower() in ('true', '1', 'yes')

    delay_over = {'delay_s': float(arg('delay'))} if arg('delay') else {}
    noise_over = {}
    if arg('noise_std'):
        noise_over['std'] = float(arg('noise_std'))
    if arg('noise_dist'):
        noise_over['distribution'] = arg('noise_dist')
    if arg('seed'):
        noise_over['seed'] = int(arg('seed'))
    delay_s = delay_over.get('delay_s', float(_section(doc, 'delay_injector').get('delay_s', 0.0)))
    noise_std = noise_over.get('std', float(_section(doc, 'noise_injector').get('std', 0.0)))
    use_delay = full or delay_s > 0.0
    use_noise = full or noise_std > 0.0
    remaps = _chain_remaps(use_delay, use_noise)

    sim = {'use_sim_time': True} if lockstep else {}
    actions = []
    if use_delay:
        actions.append(Node(package=PACKAGE, executable='delay_injector', name='delay_injector',
                            parameters=[config, {**delay_over, **sim}],
                            remappings=remaps['delay_injector'], output='screen'))
    if use_noise:
        actions.append(Node(package=PACKAGE, executable='noise_injector', name='noise_injector',
                            parameters=[config, {**noise_over, **sim}],
                            remappings=remaps['noise_injector'], output='screen'))
    ctrl = {'trigger': 'measurement', 'use_sim_time': True} if lockstep else {}
    actions.append(Node(package=PACKAGE, executable='controller', name='escvs_controller',
                        parameters=[config, ctrl], output='screen'))
    plant_over = {'mode': 'lockstep' if lockstep else 'realtime'}
    if lockstep:
        plant_over['start_clock_subscribers'] = len(actions)      # every node above is on sim time
        if arg('duration'):
            plant_over['duration_s'] = float(arg('duration'))
    else:
        plant_over['duration_s'] = 0.0
        plant_over['start_j_subscribers'] = 1     # hold the initial state until the chain's head reads J
    plant_node = Node(package=PACKAGE, executable=PLANT_EXECUTABLES[plant], name=plant,
                      parameters=[config, plant_over], remappings=remaps['plant'], output='screen')
    actions.append(plant_node)
    if lockstep and _lockstep_duration(arg('duration'), _section(doc, plant)) > 0.0:
        # the run ends with the plant: shut the whole launch down (controller, injectors too)
        actions.append(RegisterEventHandler(OnProcessExit(target_action=plant_node,
                                                          on_exit=_on_plant_exit)))
    return actions


def _lockstep_duration(arg_duration, plant_section):
    """Simulated run length [s] of a lockstep launch (0: runs until stopped)."""
    if arg_duration:
        return float(arg_duration)
    return float(plant_section.get('duration_s', 0.0) or 0.0)


def _on_plant_exit(event, context):
    """OnProcessExit of the lockstep plant: log its exit code, then Shutdown the launch."""
    rc = event.returncode
    what = 'run completed' if rc == 0 else f'plant exited with code {rc} (3: plant error, see its log)'
    return [LogInfo(msg=f'escvs: lockstep {what}; shutting the launch down'),
            Shutdown(reason=f'lockstep plant exited ({rc})')]


def generate_launch_description():
    return LaunchDescription([
        DeclareLaunchArgument('config', default_value='quad',
                              description='params file path, or quad | satellite | unicycle | '
                                          'mujoco_quad | mujoco_satellite'),
        DeclareLaunchArgument('mode', default_value='lockstep', choices=['lockstep', 'realtime'],
                              description='lockstep (plant owns /clock) or realtime (wall clock)'),
        DeclareLaunchArgument('duration', default_value='',
                              description="lockstep: simulated seconds before the plant stops ('' = config)"),
        DeclareLaunchArgument('delay', default_value='', description="measurement delay [s] ('' = config)"),
        DeclareLaunchArgument('noise_std', default_value='', description="noise std ('' = config)"),
        DeclareLaunchArgument('noise_dist', default_value='', description="uniform | gaussian ('' = config)"),
        DeclareLaunchArgument('seed', default_value='', description="noise seed ('' = config)"),
        DeclareLaunchArgument('full_chain', default_value='false',
                              description='start both injectors even when they are the identity'),
        OpaqueFunction(function=_launch_setup),
    ])
