# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""rclpy plant simulator nodes: ``satellite_sim``, ``quadcopter_sim``, ``unicycle_sim``, ``mujoco_sim``.

One generic :class:`PlantNode` is parameterised by a plant class of :mod:`plant_sims`
(:class:`~plant_sims.Satellite`, :class:`~plant_sims.Quadcopter`, :class:`~plant_sims.Unicycle`,
:class:`~plant_sims.mujoco_plant.MujocoPlant`: any MJCF model; its odometry comes from
:mod:`plant_sims.nodes.mujoco`). The node reads the state names, input axes and J from the plant
instance (``plant.STATE_NAMES``, ``plant.INPUT_AXES``, ``plant.objective(x)``).

Run: ``quadcopter_sim --ros-args --params-file config/quad.yaml`` (console scripts) or
``python -m plant_sims.nodes quadcopter --ros-args ...`` (name: satellite | quadcopter | unicycle
| mujoco or the node name).

Modules, one concern each:

* :mod:`plant_sims.nodes.node`: :class:`PlantNode`, its parameters (:data:`NODE_SPECS`),
  stopping and errors, :func:`plant_node_class`, :func:`run_plant` and the console-script mains;
* :mod:`plant_sims.nodes.lockstep`: mode ``lockstep`` (the plant owns ``/clock``), the step
  handshake: start gate, re-send/drain rule, recorder credit window;
* :mod:`plant_sims.nodes.realtime`: mode ``realtime`` (timer, substeps, input timeout);
* :mod:`plant_sims.nodes.telemetry`: the topics, the optional outputs, ``~/state_batch``;
* :mod:`plant_sims.nodes.cdr`: the hand-serialized state / J / Clock / command encodings;
* :mod:`plant_sims.nodes.mujoco`: the ``mujoco_sim`` subclass (odometry of one MuJoCo body);
* ``__main__``: ``python -m plant_sims.nodes <system>``.
"""

from __future__ import annotations

from escvs_ros.ros.state_batch import BATCH_QOS
from plant_sims.nodes.cdr import CommandCdr, JointStateCdr
from plant_sims.nodes.lockstep import CLOCK_PUB_QOS, DRAIN_TIMEOUT_S, RECORD_ACK_QOS, RECORD_WAIT_S
from plant_sims.nodes.node import (
    EXIT_PLANT_ERROR,
    NODE_SPECS,
    PlantNode,
    dt_ns_of,
    main,
    mujoco_main,
    node_schema,
    plant_node_class,
    quadcopter_main,
    run_plant,
    satellite_main,
    unicycle_main,
)
from plant_sims.nodes.realtime import MAX_SUBSTEPS
from plant_sims.nodes.telemetry import DEEP_PUB_QOS, euler321_to_quaternion

__all__ = [
    "BATCH_QOS", "CLOCK_PUB_QOS", "DEEP_PUB_QOS", "DRAIN_TIMEOUT_S", "EXIT_PLANT_ERROR", "MAX_SUBSTEPS",
    "NODE_SPECS", "RECORD_ACK_QOS", "RECORD_WAIT_S", "CommandCdr", "JointStateCdr", "PlantNode",
    "dt_ns_of", "euler321_to_quaternion", "main", "mujoco_main", "node_schema", "plant_node_class",
    "quadcopter_main", "run_plant", "satellite_main", "unicycle_main",
]
