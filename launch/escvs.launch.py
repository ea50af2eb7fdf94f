# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Launch the ESC-VS closed loop with launch_ros: the run escvs-run starts, as a launch file.

    ros2 launch escvs_ros escvs.launch.py                          # quad, lockstep, 200 s simulated
    ros2 launch escvs_ros escvs.launch.py config:=quad duration:=10
    ros2 launch escvs_ros escvs.launch.py config:=satellite mode:=realtime duration:=20
    ros2 launch escvs_ros escvs.launch.py config:=satellite duration:=20 delay:=0.005 noise_std:=0.001 seed:=3
    ros2 launch escvs_ros escvs.launch.py config:=quad duration:=20 noise_std:=0.0002 seed:=3
    ros2 launch escvs_ros escvs.launch.py config:=quad duration:=10 record:=true bag:=/tmp/bags storage:=mcap

(The quadcopter with the paper's gains is sensitive to a measurement delay: ``delay:=0.05``
reaches the 3-2-1 singularity in 1.7 s, and 5 ms already slows it down to J = 0.06 after 20 s;
the satellite takes 5 ms of delay and noise 0.001 and still reaches 1 % of J0 in 4.2 s.)

Arguments (``--show-args``; one table, :data:`escvs_ros.cli.run_launch.LAUNCH_ARGUMENTS`)
    ``config``  a params file path, or a config name from this package's share/config; its plant
                section selects the plant executable; an ``objective`` section adds the objective
                node (J from the plant's odometry, config/mujoco_quad_composed.yaml).
    ``mode``    ``lockstep`` (default: the plant owns /clock, every other node on sim time, the
                controller with ``trigger: measurement``) or ``realtime`` (wall clock).
    ``duration`` simulated seconds ('' = the config's duration_s, logged at start; realtime: ''
                runs until Ctrl-C).
    ``delay``, ``noise_std``, ``noise_dist``, ``seed``: measurement-chain overrides ('' = config).
    ``full_chain`` ``true``: start both injectors even when they are the identity.
    ``record``  ``true``: the recorder joins the run through the plant's start gate and, in lockstep,
                its credit window (the plant never runs more than 500 steps ahead of what the
                recorder holds), exactly as ``escvs-run --record``: the bag is complete and gets the
                run-end record ``escvs_run_end.json`` when the recorder stops. ``bag`` = the
                directory for the bag (default ``bags``), ``storage`` = ``mcap`` | ``sqlite3``.

The nodes, their merged params file, remaps and start gate are escvs-run's run plan
(:func:`escvs_ros.cli.run_launch.launch_setup` over :func:`escvs_ros.cli.run_plan.make_plan`).

End of the run and exit code: every node has an OnProcessExit handler
(:class:`escvs_ros.cli.run_launch.LaunchRun`). The plant stopping after ``duration`` is a
completed run: one ``escvs: ... run completed`` line, then Shutdown, and ``ros2 launch`` exits 0.
A plant error (exit code 3, e.g. an Euler-angle singularity), any node exiting before the end,
and a Ctrl-C before the end of a bounded run are failures: one ``escvs: run FAILED: ...`` or
``escvs: run INTERRUPTED ...`` line and ``ros2 launch`` exits 1 (upstream launch's exit code is
non-zero only when an exception is raised while it runs, so the handler raises one; launch logs
it as ``Caught exception in launch ...`` and shuts every node down).
"""

import os

from launch.actions import DeclareLaunchArgument, LogInfo, OpaqueFunction, RegisterEventHandler, Shutdown
from launch.event_handlers import OnProcessExit, OnShutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from escvs_ros.cli.run_launch import CHOICES, LAUNCH_ARGUMENTS, LaunchRun, launch_setup
from launch import LaunchDescription

PACKAGE = 'escvs_ros'


class EscvsRunError(RuntimeError):
    """Raised in a process-exit handler: makes ``ros2 launch`` exit non-zero."""


def _exit_handler(run, name):
    def on_exit(event, context):
        v = run.on_exit(name, event.returncode, bool(context.is_shutdown))
        if v.fail:
            raise EscvsRunError(v.message)
        actions = [LogInfo(msg=v.message)] if v.message else []
        if v.shutdown:
            actions.append(Shutdown(reason=v.message))
        return actions or None
    return on_exit


def _launch_setup(context, fixed=None):
    fixed = dict(fixed or {})
    args = {name: LaunchConfiguration(name).perform(context) for name, _, _ in LAUNCH_ARGUMENTS
            if name not in fixed}
    args.update(fixed)
    setup = launch_setup(args)
    run = LaunchRun(setup)
    actions = [LogInfo(msg=setup.summary)]
    for spec in setup.nodes:
        node = Node(package=PACKAGE, executable=spec.executable, name=spec.name,
                    parameters=[str(setup.params_file)], remappings=spec.remappings, output='screen')
        actions.append(node)
        actions.append(RegisterEventHandler(OnProcessExit(target_action=node,
                                                          on_exit=_exit_handler(run, spec.name))))
    actions.append(RegisterEventHandler(OnShutdown(
        on_shutdown=lambda event, context: _remove(setup.params_file))))
    return actions


def _remove(path):
    try:
        os.remove(path)
    except OSError:
        pass


def launch_description(fixed=None, defaults=None):
    """The launch description, with some arguments ``fixed`` (not declared: the wrappers'
    ``config``) and other ``defaults``; every declared argument is honoured."""
    fixed = dict(fixed or {})
    defaults = dict(defaults or {})
    declared = []
    for name, default, description in LAUNCH_ARGUMENTS:
        if name in fixed:
            continue
        default = defaults.get(name, default)
        choices = [c for c in CHOICES.get(name, ()) if c] or None
        if choices is not None and default not in choices:
            choices = None
        declared.append(DeclareLaunchArgument(name, default_value=default, description=description,
                                              **({'choices': choices} if choices else {})))
    return LaunchDescription([*declared, OpaqueFunction(function=_launch_setup, kwargs={'fixed': fixed})])




def generate_launch_description():
    return launch_description()
