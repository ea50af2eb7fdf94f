# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Physical parameters and initial states of an MJCF model set by element name (ROS-free).

Parameters of the ``mujoco_sim`` node (and so of an :class:`escvs_ros.offline.sim.Experiment`
and of scenario files, which override plant parameters). Each value array is empty by default
(the model's own values); otherwise it has one entry (or one block) per named element:

``bodies`` + ``body_mass`` [kg] (one per body) and / or ``body_inertia`` [kg m^2] (3 per body:
    the principal inertia, ``MjModel.body_inertia``; > 0). The triangle inequality that MuJoCo's
    compiler enforces is not required: the equations of motion hold for any positive principal
    inertia, and a scenario's independent factors on a near-flat body (the paper's quadcopter:
    0.0075 + 0.0075 vs 0.013) would break it, as they do for the plant_sims ``inertia``.
``damping_joints`` + ``joint_damping`` [N m s/rad or N s/m]: one value per degree of freedom of
    each named joint in order (free joint 6, ball 3, hinge / slide 1), ``MjModel.dof_damping``.
``gain_actuators`` + ``actuator_gain``: ``MjModel.actuator_gainprm[:, 0]`` of each named actuator
    (a motor's scale from ctrl to force).
``initial_joints`` + ``initial_qpos`` / ``initial_qvel``: the initial qpos (free 7, ball 4,
    hinge / slide 1 per joint) / qvel (6, 3, 1) of each named joint, applied after ``keyframe``,
    ``qpos0`` and ``qvel0``; quaternions are normalised.
``random_orientation_joints`` + ``random_orientation_seed``: the quaternion of each named free
    or ball joint drawn uniformly over the rotations (:func:`uniform_quat_wxyz`) from the seed
    (joint i uses the i-th draw), applied last.

A name that is not an element of the model is refused with one :class:`ConfigError` line that
lists the valid names. After a change of mass or inertia the derived constants are recomputed
(``mj_setConst``); an unperturbed model is not touched.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from escvs_ros.errors import ConfigError
from escvs_ros.schemas.params import ParamSpec


def _finite(v: list[float]) -> str | None:
    return None if all(math.isfinite(x) for x in v) else "every entry must be finite"


def _nonneg(v: list[float]) -> str | None:
    return None if all(math.isfinite(x) and x >= 0 for x in v) else "every entry must be finite and >= 0"


def _distinct(v: list[str]) -> str | None:
    return None if len(set(v)) == len(v) else "entries must be distinct"


#: The parameters (appended to the ``mujoco_sim`` schema).
SPECS: tuple[ParamSpec, ...] = (
    ParamSpec("bodies", "string_array", [], "bodies of body_mass / body_inertia, in order", allow_empty=True,
              check=_distinct),
    ParamSpec("body_mass", "double_array", [], "mass of each body of 'bodies' [kg] (empty: the model's)",
              allow_empty=True, check=_nonneg),
    ParamSpec("body_inertia", "double_array", [], "principal inertia of each body of 'bodies', 3 per body "
              "[kg m^2] (empty: the model's)", allow_empty=True, check=_nonneg),
    ParamSpec("damping_joints", "string_array", [], "joints of joint_damping, in order", allow_empty=True,
              check=_distinct),
    ParamSpec("joint_damping", "double_array", [], "damping of each degree of freedom of the joints of "
              "'damping_joints' (free 6, ball 3, hinge/slide 1 each; empty: the model's)", allow_empty=True,
              check=_nonneg),
    ParamSpec("gain_actuators", "string_array", [], "actuators of actuator_gain, in order", allow_empty=True,
              check=_distinct),
    ParamSpec("actuator_gain", "double_array", [], "gainprm[0] of each actuator of 'gain_actuators' (empty: "
              "the model's)", allow_empty=True, check=_finite),
    ParamSpec("initial_joints", "string_array", [], "joints of initial_qpos / initial_qvel, in order",
              allow_empty=True, check=_distinct),
    ParamSpec("initial_qpos", "double_array", [], "initial qpos of each joint of 'initial_joints' (free 7, "
              "ball 4, hinge/slide 1 each; after keyframe/qpos0; empty: unchanged)", allow_empty=True,
              check=_finite),
    ParamSpec("initial_qvel", "double_array", [], "initial qvel of each joint of 'initial_joints' (free 6, "
              "ball 3, hinge/slide 1 each; empty: unchanged)", allow_empty=True, check=_finite),
    ParamSpec("random_orientation_joints", "string_array", [], "free or ball joints whose initial "
              "quaternion is drawn uniformly over the rotations from random_orientation_seed", allow_empty=True,
              check=_distinct),
    ParamSpec("random_orientation_seed", "integer", 0, "seed of the random initial orientations", min=0),
)


def uniform_quat_wxyz(u1: float, u2: float, u3: float) -> np.ndarray:
    """A unit quaternion (scalar first) uniform over the rotations for u1, u2, u3 uniform in [0, 1)
    (K. Shoemake, "Uniform random rotations", Graphics Gems III, 1992)."""
    a, b = math.sqrt(1.0 - u1), math.sqrt(u1)
    x, y = a * math.sin(2 * math.pi * u2), a * math.cos(2 * math.pi * u2)
    z, w = b * math.sin(2 * math.pi * u3), b * math.cos(2 * math.pi * u3)
    return np.array([w, x, y, z])


def random_quats_wxyz(seed: int, count: int) -> np.ndarray:
    """``count`` quaternions uniform over the rotations from ``seed`` (row i: joint i)."""
    u = np.random.default_rng(int(seed)).random((count, 3))
    return np.array([uniform_quat_wxyz(*row) for row in u]).reshape(count, 4)


def _sizes(mj: Any, jtype: int) -> tuple[int, int]:
    """(qpos size, qvel size) of a joint type."""
    if jtype == mj.mjtJoint.mjJNT_FREE:
        return 7, 6
    if jtype == mj.mjtJoint.mjJNT_BALL:
        return 4, 3
    return 1, 1


def _blocks(values: Sequence[float], sizes: Sequence[int], param: str, names_param: str, node: str,
            names: Sequence[str], unit: str) -> list[list[float]]:
    want = sum(sizes)
    if len(values) != want:
        raise ConfigError(f"parameter '{node}.{param}': {len(values)} entries, the {len(names)} {names_param} "
                          f"{list(names)} need {want} ({unit})", parameter=param)
    out, i = [], 0
    for s in sizes:
        out.append([float(v) for v in values[i:i + s]])
        i += s
    return out


def apply_model(plant: Any, v: Mapping[str, Any]) -> bool:
    """Set masses, inertias, damping and gains of ``plant.model``; True if anything was set
    (the caller then runs ``mj_setConst``)."""
    mj, m, node = plant._mj, plant.model, plant.NODE_NAME
    changed = False
    bodies = list(v["bodies"])
    ids = [plant._id("body", b, "bodies") for b in bodies]
    if (v["body_mass"] or v["body_inertia"]) and not bodies:
        raise ConfigError(f"parameter '{node}.bodies' is empty: body_mass / body_inertia need the bodies they "
                          "set", parameter="bodies")
    if v["body_mass"]:
        for b, (mass,) in zip(ids, _blocks(v["body_mass"], [1] * len(ids), "body_mass", "bodies", node, bodies,
                                           "one mass per body")):
            m.body_mass[b] = mass
        changed = True
    if v["body_inertia"]:
        blocks = _blocks(v["body_inertia"], [3] * len(ids), "body_inertia", "bodies", node, bodies,
                         "3 principal inertias per body")
        for name, b, (a1, a2, a3) in zip(bodies, ids, blocks):
            if min(a1, a2, a3) <= 0:
                raise ConfigError(f"parameter '{node}.body_inertia': {[a1, a2, a3]} of body {name!r}: every "
                                  "principal inertia must be > 0", parameter="body_inertia")
            m.body_inertia[b] = (a1, a2, a3)
        changed = True
    joints = list(v["damping_joints"])
    jids = [plant._id("joint", j, "damping_joints") for j in joints]
    if v["joint_damping"]:
        if not joints:
            raise ConfigError(f"parameter '{node}.damping_joints' is empty: joint_damping needs the joints it "
                              "sets", parameter="damping_joints")
        sizes = [_sizes(mj, int(m.jnt_type[j]))[1] for j in jids]
        for j, vals in zip(jids, _blocks(v["joint_damping"], sizes, "joint_damping", "damping_joints", node, joints,
                                         "one value per degree of freedom")):
            a = int(m.jnt_dofadr[j])
            m.dof_damping[a:a + len(vals)] = vals
    acts = list(v["gain_actuators"])
    aids = [plant._id("actuator", a, "gain_actuators") for a in acts]
    if v["actuator_gain"]:
        if not acts:
            raise ConfigError(f"parameter '{node}.gain_actuators' is empty: actuator_gain needs the actuators "
                              "it sets", parameter="gain_actuators")
        for a, (g,) in zip(aids, _blocks(v["actuator_gain"], [1] * len(aids), "actuator_gain", "gain_actuators",
                                         node, acts, "one gain per actuator")):
            m.actuator_gainprm[a, 0] = g
    return changed


def apply_initial(plant: Any, v: Mapping[str, Any]) -> None:
    """Set the initial qpos / qvel of named joints, then the random orientations, into ``plant.data``."""
    mj, m, d, node = plant._mj, plant.model, plant.data, plant.NODE_NAME
    joints = list(v["initial_joints"])
    jids = [plant._id("joint", j, "initial_joints") for j in joints]
    if (v["initial_qpos"] or v["initial_qvel"]) and not joints:
        raise ConfigError(f"parameter '{node}.initial_joints' is empty: initial_qpos / initial_qvel need the "
                          "joints they set", parameter="initial_joints")
    sizes = [_sizes(mj, int(m.jnt_type[j])) for j in jids]
    if v["initial_qpos"]:
        for j, vals in zip(jids, _blocks(v["initial_qpos"], [s[0] for s in sizes], "initial_qpos", "initial_joints",
                                         node, joints, "free 7, ball 4, hinge/slide 1 per joint")):
            a = int(m.jnt_qposadr[j])
            d.qpos[a:a + len(vals)] = vals
    if v["initial_qvel"]:
        for j, vals in zip(jids, _blocks(v["initial_qvel"], [s[1] for s in sizes], "initial_qvel", "initial_joints",
                                         node, joints, "free 6, ball 3, hinge/slide 1 per joint")):
            a = int(m.jnt_dofadr[j])
            d.qvel[a:a + len(vals)] = vals
    rj = list(v["random_orientation_joints"])
    if rj:
        rids = [plant._id("joint", j, "random_orientation_joints") for j in rj]
        quats = random_quats_wxyz(v["random_orientation_seed"], len(rids))
        for name, j, q in zip(rj, rids, quats):
            t = int(m.jnt_type[j])
            if t not in (mj.mjtJoint.mjJNT_FREE, mj.mjtJoint.mjJNT_BALL):
                raise ConfigError(f"parameter '{node}.random_orientation_joints': joint {name!r} is not a free or "
                                  "ball joint (it has no quaternion)", parameter="random_orientation_joints")
            a = int(m.jnt_qposadr[j]) + (3 if t == mj.mjtJoint.mjJNT_FREE else 0)
            d.qpos[a:a + 4] = q
