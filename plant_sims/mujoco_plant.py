# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""A plant on the MuJoCo physics engine, for any MJCF model (ROS-free).

:class:`MujocoPlant` implements the :class:`plant_sims.base.Plant` interface that
:class:`plant_sims.nodes.PlantNode` drives (``x``, ``dt_s``, ``step(tau, dt_s)``,
``objective(x)``, ``STATE_NAMES``, ``INPUT_AXES``), so the ``mujoco_sim`` node runs the same
lockstep protocol (it owns ``/clock``), the same real-time mode, ``J_true``, ``~/state``,
``~/state_batch``, start gate and re-send/drain as the other plant nodes.

Model and integration
    ``model`` is an MJCF file: a path as given (absolute or relative to the working
    directory), else a file of the package's ``plant_sims/models/`` (shipped:
    ``satellite_rw.xml``, ``quadcopter_attitude.xml``). The node always integrates with
    MuJoCo's RK4 (``mjINT_RK4``) at the config's ``dt`` (the MJCF's ``<option>`` integrator
    and timestep are overridden). Each step: inputs written, ``mj_step`` (RK4 with the
    inputs held over the step), ``mj_kinematics`` (J of the new state).

State (``~/state`` names)
    ``x = [qpos, qvel, act]``. Per joint (name ``j``; unnamed: ``joint<i>``): a free joint
    ``j.x j.y j.z j.qw j.qx j.qy j.qz`` and ``j.vx j.vy j.vz`` (world frame) ``j.wx j.wy j.wz``
    (body frame, MuJoCo's convention); a ball joint ``j.qw .. j.qz`` and ``j.wx .. j.wz``; a
    hinge or slide joint ``j`` and ``j.v``; then ``act.<actuator>`` for actuators with
    internal state.

Input (``input``)
    ``actuators``: plant input ``i`` (wrench component ``input_axes[i]`` of the command) is the
        ``ctrl`` of actuator ``actuators[i]``, held over the step; body-frame torques and motor
        torques are exact this way (a site or joint transmission is re-evaluated inside every
        RK4 stage).
        With a ``mixer`` (``len(actuators)`` x ``len(input_axes)``, row-major) and ``mixer_offset``,
        actuator ``j`` gets ``mixer_offset[j] + sum_i mixer[j, i] * input i`` instead (e.g. the four
        rotor thrusts of a body torque, :file:`models/quadcopter_rotors.xml`).
    ``body``: the command components ``input_axes`` (``force.*`` [N], ``torque.*`` [N m]) go
        to ``xfrc_applied`` of ``body`` (applied at its centre of mass). ``xfrc_frame: world``:
        the vectors are world-frame and exact. ``xfrc_frame: body``: the vectors are in the
        body frame at the *start* of the step, rotated to the world frame once per step and
        held in the world frame over the step (MuJoCo keeps ``xfrc_applied`` fixed during the
        RK4 stages): an O(dt |W|) error against a torque that turns with the body. Use a site
        actuator for an exact body-frame torque.

Objective: :mod:`plant_sims.mujoco_objectives` (``objective`` terms, ``objective_weights``).

Model values by element name (masses, inertias, joint damping, actuator gains, initial qpos /
qvel by joint, random orientations): :mod:`plant_sims.mujoco_perturb`. The compiled step of the
offline loop: :mod:`plant_sims.mujoco_kernels`.

Bad input fails in the constructor with one :class:`~escvs_ros.errors.ConfigError` line that
names it: an MJCF that does not load, a body, site, actuator or keyframe name that does not
exist, an objective that does not fit the model (a term on a body that cannot rotate or a
site that cannot move, wrong lengths), an initial state of the wrong size.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from escvs_ros.errors import ConfigError, NonFiniteStateError
from escvs_ros.schemas.params import ParamSpec, Schema
from plant_sims import mujoco_perturb
from plant_sims.base import COMMON_SPECS, Plant, finite
from plant_sims.mujoco_objectives import TERMS, Objective, Term

#: Directory of the MJCF models shipped with the package.
MODELS_DIR = Path(__file__).resolve().parent / "models"
NODE_NAME = "mujoco_sim"
_WRENCH = ("force.x", "force.y", "force.z", "torque.x", "torque.y", "torque.z")


def _unit_quat(v: list[float]) -> str | None:
    n = math.sqrt(sum(x * x for x in v))
    if not all(math.isfinite(x) for x in v) or n == 0.0:
        return "must be a finite nonzero quaternion"
    if abs(n - 1.0) > 1e-2:
        return f"norm {n:.4f} is not 1 within 1e-2"
    return None


def _distinct(v: list[str]) -> str | None:
    return None if len(set(v)) == len(v) else "entries must be distinct"


SCHEMA = Schema(
    node=NODE_NAME,
    specs=(
        ParamSpec("model", "string", None,
                  "MJCF file: a path (absolute or relative to the working directory) or the name "
                  "of a model shipped in plant_sims/models/ (satellite_rw.xml, quadcopter_attitude.xml)"),
        ParamSpec("input", "string", "actuators",
                  "how the command is applied: 'actuators' (ctrl of the named actuators) or "
                  "'body' (xfrc_applied of the named body)", choices=("actuators", "body")),
        ParamSpec("actuators", "string_array", [], "input 'actuators': actuator driven by each "
                  "entry of input_axes, same order (with a mixer: the mixer's actuators, one per row)",
                  allow_empty=True, check=_distinct),
        ParamSpec("mixer", "double_array", [], "input 'actuators': ctrl of actuator j = mixer_offset[j] + "
                  "sum_i mixer[j, i] * input i, row-major (len(actuators) x len(input_axes)); empty: "
                  "one actuator per input", allow_empty=True, check=finite),
        ParamSpec("mixer_offset", "double_array", [], "with a mixer: constant ctrl of each of its actuators "
                  "(e.g. the hover thrust of a rotor; empty: 0)", allow_empty=True, check=finite),
        ParamSpec("body", "string", "", "input 'body': the body that receives xfrc_applied"),
        ParamSpec("xfrc_frame", "string", "body",
                  "input 'body': frame of the command's vectors: 'world' (exact) or 'body' (the "
                  "body frame at the start of each step, held in the world frame over the step)",
                  choices=("world", "body")),
        ParamSpec("input_axes", "string_array", ["torque.x", "torque.y", "torque.z"],
                  "command component of each plant input (force.x .. torque.z; vector3 "
                  "commands carry only torque.*)", choices=_WRENCH, check=_distinct),
        ParamSpec("objective", "string_array", None,
                  "terms of J, summed with objective_weights: 'orientation' (|vec(conj(Qd) Q)|^2 "
                  "of objective_body), 'euler' (squared 3-2-1 Euler-angle error of "
                  "objective_body), 'site_distance' (squared distance of objective_site to "
                  "target_point [m^2])", choices=TERMS, check=_distinct),
        ParamSpec("objective_weights", "double_array", [],
                  "weight of each objective term (empty: all 1)", min=0.0, allow_empty=True, check=finite),
        ParamSpec("objective_body", "string", "", "body of the orientation / euler terms"),
        ParamSpec("target_quat", "double_array", [0.0, 0.0, 0.0, 1.0],
                  "orientation term: target Qd (x, y, z, w), scalar last like the satellite's "
                  "q_desired; normalised", length=4, check=_unit_quat),
        ParamSpec("target_euler", "double_array", [0.0, 0.0, 0.0],
                  "euler term: target [psi_d, theta_d, phi_d] [rad] (3-2-1)", length=3, check=finite),
        ParamSpec("objective_site", "string", "", "site of the site_distance term"),
        ParamSpec("target_point", "double_array", [0.0, 0.0, 0.0],
                  "site_distance term: target point in the world frame [m]", length=3, check=finite),
        ParamSpec("actuator_array_topic", "string", "",
                  "realtime mode: also take std_msgs/Float64MultiArray commands on this topic, one entry "
                  "per plant input (input_axes order), the shape of a ros2_control "
                  "forward_command_controller command ('' = off; lockstep needs stamped commands)"),
        ParamSpec("publish_j", "bool", True, "publish J on j_topic; false: only what a robot publishes "
                  "(odom, imu), J is then built from them (e.g. by the objective node); the start gate "
                  "counts the odom + imu readers instead of J's"),
        ParamSpec("odom_body", "string", "", "body published on odom ('' = objective_body, else the "
                  "input body, else the first body with a free joint)"),
        ParamSpec("keyframe", "string", "", "initial state from this MJCF keyframe ('' = the "
                  "model's qpos0, zero velocity)"),
        ParamSpec("qpos0", "double_array", [], "initial qpos (nq entries; quaternions normalised; "
                  "empty: from keyframe / model)", allow_empty=True, check=finite),
        ParamSpec("qvel0", "double_array", [], "initial qvel (nv entries; empty: from keyframe / "
                  "zero)", allow_empty=True, check=finite),
        *mujoco_perturb.SPECS,
        *COMMON_SPECS,
    ),
)


def resolve_model_path(name: str) -> Path:
    """The MJCF file of ``model``: the path as given, else a shipped model (ConfigError if none)."""
    p = Path(name).expanduser()
    if p.is_file():
        return p
    q = MODELS_DIR / name
    if not p.is_absolute() and q.is_file():
        return q
    shipped = ", ".join(sorted(f.name for f in MODELS_DIR.glob("*.xml")))
    raise ConfigError(f"parameter '{NODE_NAME}.model': MJCF file {name!r} not found (looked at "
                      f"{p.resolve()} and {q}; shipped models: {shipped})", parameter="model")


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())


#: Compiled models by (file, size, mtime): a plant gets a copy (mj_copyModel, exact), so the
#: offline tools, which build many plants of one model, compile each MJCF once per process.
_MODELS: dict[tuple[str, int, int], Any] = {}


def _load_model(mujoco: Any, path: Path) -> Any:
    """A fresh ``MjModel`` of the MJCF ``path`` (ConfigError if it does not load)."""
    st = path.stat()
    key = (str(path.resolve()), st.st_size, st.st_mtime_ns)
    m = _MODELS.get(key)
    if m is None:
        try:
            m = mujoco.MjModel.from_xml_path(str(path))
        except Exception as exc:  # noqa: BLE001 - every load failure is a config error
            raise ConfigError(f"parameter '{NODE_NAME}.model': MJCF {str(path)!r} does not "
                              f"load: {_one_line(exc)}", parameter="model") from None
        if len(_MODELS) > 16:
            _MODELS.clear()
        _MODELS[key] = m
    return copy.copy(m)


class MujocoPlant(Plant):
    """A plant on a MuJoCo model (see the module docstring).

    ``STATE_NAMES`` and ``INPUT_AXES`` are per instance (they depend on the model and the
    config); the class attributes are empty.
    """

    NAME = "mujoco"
    NODE_NAME = NODE_NAME
    PLANT_ID = -1                                     # no compiled kernel: escvs-sim refuses it
    STATE_NAMES: tuple[str, ...] = ()
    STATE_UNITS: tuple[str, ...] = ()
    INPUT_AXES: tuple[str, ...] = ()
    SCHEMA = SCHEMA
    #: The PlantNode subclass that publishes this plant's odometry (plant_sims.nodes.plant_node_class).
    NODE_CLASS = "plant_sims.nodes.mujoco:MujocoPlantNode"

    def __init__(self, values: Mapping[str, Any]) -> None:
        import mujoco

        self._mj = mujoco
        self.values = self.SCHEMA.resolve(values)
        v = self.values
        self.dt_s = float(v["dt"])
        self.model_path = resolve_model_path(v["model"])
        m = _load_model(mujoco, self.model_path)
        m.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
        m.opt.timestep = self.dt_s
        self.model = m
        self.data = mujoco.MjData(m)
        if mujoco_perturb.apply_model(self, v):     # masses, inertias, damping, gains by name
            mujoco.mj_setConst(m, self.data)
        self._scratch: Any = None                  # MjData for objective(x), made on first use
        self.STATE_NAMES = self._state_names()
        self.STATE_UNITS = tuple("" for _ in self.STATE_NAMES)
        self._setup_input(v)
        self.objective_fn = Objective(self._terms(v))
        self._set_initial(v)
        self._warn = [int(mujoco.mjtWarning.mjWARN_BADQACC), int(mujoco.mjtWarning.mjWARN_BADQPOS),
                      int(mujoco.mjtWarning.mjWARN_BADQVEL)]
        self._warn_counts = self._warnings()
        j0 = self.objective()
        if not math.isfinite(j0):
            raise ConfigError(f"{NODE_NAME}: J of the initial state is not finite ({j0!r})",
                              parameter="objective")

    # ------------------------------------------------------------------ set-up
    def _id(self, kind: str, name: str, param: str) -> int:
        mj = self._mj
        obj = {"body": mj.mjtObj.mjOBJ_BODY, "site": mj.mjtObj.mjOBJ_SITE, "joint": mj.mjtObj.mjOBJ_JOINT,
               "actuator": mj.mjtObj.mjOBJ_ACTUATOR, "keyframe": mj.mjtObj.mjOBJ_KEY}[kind]
        i = mj.mj_name2id(self.model, obj, name) if name else -1
        if i < 0:
            count = {"body": self.model.nbody, "site": self.model.nsite, "joint": self.model.njnt,
                     "actuator": self.model.nu, "keyframe": self.model.nkey}[kind]
            names = [mj.mj_id2name(self.model, obj, k) for k in range(count)]
            names = [n for n in names if n]
            raise ConfigError(f"parameter '{NODE_NAME}.{param}': {kind} {name!r} does not exist in "
                              f"{self.model_path.name} ({'bodies' if kind == 'body' else kind + 's'}: "
                              f"{', '.join(names) or 'none'})",
                              parameter=param)
        return i

    def _state_names(self) -> tuple[str, ...]:
        mj, m = self._mj, self.model
        pos: list[str] = []
        vel: list[str] = []
        for j in range(m.njnt):
            nm = mj.mj_id2name(m, mj.mjtObj.mjOBJ_JOINT, j) or f"joint{j}"
            t = int(m.jnt_type[j])
            if t == mj.mjtJoint.mjJNT_FREE:
                pos += [f"{nm}.{c}" for c in ("x", "y", "z", "qw", "qx", "qy", "qz")]
                vel += [f"{nm}.{c}" for c in ("vx", "vy", "vz", "wx", "wy", "wz")]
            elif t == mj.mjtJoint.mjJNT_BALL:
                pos += [f"{nm}.{c}" for c in ("qw", "qx", "qy", "qz")]
                vel += [f"{nm}.{c}" for c in ("wx", "wy", "wz")]
            else:
                pos.append(nm)
                vel.append(f"{nm}.v")
        act = [f"act.{mj.mj_id2name(m, mj.mjtObj.mjOBJ_ACTUATOR, a) or a}"
               for a in range(m.nu) if m.actuator_actadr[a] >= 0 for _ in range(int(m.actuator_actnum[a]))]
        names = tuple(pos + vel + act)
        assert len(names) == m.nq + m.nv + m.na
        return names

    def _setup_input(self, v: Mapping[str, Any]) -> None:
        axes = tuple(v["input_axes"])
        if v["command_type"] == "vector3" and any(not a.startswith("torque.") for a in axes):
            raise ConfigError(f"parameter '{NODE_NAME}.input_axes': {list(axes)}: a vector3 command "
                              "carries only torque.x/y/z", parameter="input_axes")
        self.INPUT_AXES = axes
        self.input_mode = v["input"]
        if self.input_mode == "actuators":
            names = list(v["actuators"])
            if not names:
                raise ConfigError(f"parameter '{NODE_NAME}.actuators' is empty: input 'actuators' "
                                  "needs one actuator per entry of input_axes", parameter="actuators")
            self._mixer: np.ndarray | None = None
            if v["mixer"]:
                self._setup_mixer(v, len(names), len(axes))
            elif v["mixer_offset"]:
                raise ConfigError(f"parameter '{NODE_NAME}.mixer_offset' is set without a mixer",
                                  parameter="mixer_offset")
            elif len(names) != len(axes):
                raise ConfigError(f"parameter '{NODE_NAME}.actuators': {len(names)} actuators for "
                                  f"{len(axes)} input_axes {list(axes)}: one actuator per axis",
                                  parameter="actuators")
            self._act_ids = np.array([self._id("actuator", n, "actuators") for n in names], dtype=np.int64)
            self.input_names = tuple(names)
        else:
            b = self._id("body", v["body"], "body")
            self._check_moves(b, "body", rotational=False)
            self._body = b
            self._xfrc_cols = np.array([_WRENCH.index(a) for a in axes], dtype=np.int64)
            self._xfrc_world = v["xfrc_frame"] == "world"
            self._f6 = np.zeros(6)
            self.input_names = tuple(f"{v['body']}.{a}" for a in axes)

    def _setup_mixer(self, v: Mapping[str, Any], n_act: int, n_in: int) -> None:
        mix, off = list(v["mixer"]), list(v["mixer_offset"]) or [0.0] * n_act
        if len(mix) != n_act * n_in:
            raise ConfigError(f"parameter '{NODE_NAME}.mixer': {len(mix)} entries, {n_act} actuators x {n_in} "
                              f"input_axes need {n_act * n_in}", parameter="mixer")
        if len(off) != n_act:
            raise ConfigError(f"parameter '{NODE_NAME}.mixer_offset': {len(off)} entries for {n_act} actuators",
                              parameter="mixer_offset")
        self._mixer = np.array(mix, dtype=np.float64).reshape(n_act, n_in)
        self._mix_off = np.array(off, dtype=np.float64)
        self._tau = np.zeros(n_in)
        self._mix_ints = np.array([0, 0, 0, 0, 2, -1, 0], dtype=np.int64)    # mujoco_kernels.MODE_MIXER
        self._f6 = np.zeros(6)

    def _check_moves(self, body: int, param: str, *, rotational: bool) -> None:
        """ConfigError unless ``body`` can move (rotate, if ``rotational``) relative to the world."""
        mj, m = self._mj, self.model
        name = mj.mj_id2name(m, mj.mjtObj.mjOBJ_BODY, body) or str(body)
        rot = (mj.mjtJoint.mjJNT_FREE, mj.mjtJoint.mjJNT_BALL, mj.mjtJoint.mjJNT_HINGE)
        b = body
        while b > 0:
            for j in range(m.body_jntadr[b], m.body_jntadr[b] + m.body_jntnum[b]):
                if not rotational or int(m.jnt_type[j]) in rot:
                    return
            b = int(m.body_parentid[b])
        what = "rotate" if rotational else "move"
        raise ConfigError(f"parameter '{NODE_NAME}.{param}': body {name!r} cannot {what} in "
                          f"{self.model_path.name} (no {'rotational ' if rotational else ''}joint "
                          "between it and the world): the term would be constant", parameter=param)

    def _terms(self, v: Mapping[str, Any]) -> list[Term]:
        kinds = list(v["objective"])
        weights = list(v["objective_weights"]) or [1.0] * len(kinds)
        if len(weights) != len(kinds):
            raise ConfigError(f"parameter '{NODE_NAME}.objective_weights': {len(weights)} weights for "
                              f"{len(kinds)} objective terms {kinds}", parameter="objective_weights")
        terms = []
        for kind, w in zip(kinds, weights):
            if kind in ("orientation", "euler"):
                if not v["objective_body"]:
                    raise ConfigError(f"parameter '{NODE_NAME}.objective_body' is empty: the "
                                      f"'{kind}' term needs a body", parameter="objective_body")
                b = self._id("body", v["objective_body"], "objective_body")
                self._check_moves(b, "objective_body", rotational=True)
                if kind == "orientation":
                    q = np.asarray(v["target_quat"], dtype=np.float64)
                    target = tuple((q / np.linalg.norm(q)).tolist())
                else:
                    target = tuple(float(a) for a in v["target_euler"])
                terms.append(Term(kind, float(w), b, target))
            else:
                if not v["objective_site"]:
                    raise ConfigError(f"parameter '{NODE_NAME}.objective_site' is empty: the "
                                      "'site_distance' term needs a site", parameter="objective_site")
                s = self._id("site", v["objective_site"], "objective_site")
                self._check_moves(int(self.model.site_bodyid[s]), "objective_site", rotational=False)
                terms.append(Term(kind, float(w), s, tuple(float(a) for a in v["target_point"])))
        if not any(t.weight > 0 for t in terms):
            raise ConfigError(f"parameter '{NODE_NAME}.objective_weights': every weight is 0",
                              parameter="objective_weights")
        return terms

    def _set_initial(self, v: Mapping[str, Any]) -> None:
        mj, m, d = self._mj, self.model, self.data
        if v["keyframe"]:
            mj.mj_resetDataKeyframe(m, d, self._id("keyframe", v["keyframe"], "keyframe"))
        else:
            mj.mj_resetData(m, d)
        for key, size, arr in (("qpos0", m.nq, d.qpos), ("qvel0", m.nv, d.qvel)):
            if v[key]:
                if len(v[key]) != size:
                    raise ConfigError(f"parameter '{NODE_NAME}.{key}': {len(v[key])} entries, the model "
                                      f"{self.model_path.name} has {size}", parameter=key)
                arr[:] = v[key]
        mujoco_perturb.apply_initial(self, v)       # initial qpos / qvel by joint name
        mj.mj_normalizeQuat(m, d.qpos)
        d.time = 0.0
        mj.mj_kinematics(m, d)
        self.x0 = self._read_state()
        self.x0.setflags(write=False)
        self.x = self.x0.copy()
        self.t_s = 0.0

    # ------------------------------------------------------------------ state
    def _read_state(self) -> np.ndarray:
        d = self.data
        return np.concatenate((d.qpos, d.qvel, d.act))

    def _write_state(self, data: Any, x: np.ndarray) -> None:
        m = self.model
        data.qpos[:] = x[:m.nq]
        data.qvel[:] = x[m.nq:m.nq + m.nv]
        data.act[:] = x[m.nq + m.nv:]

    def _warnings(self) -> list[int]:
        return [int(self.data.warning[w].number) for w in self._warn]

    @property
    def n_config(self) -> int:
        """Size of qpos."""
        return int(self.model.nq)

    @property
    def n_inputs(self) -> int:
        """Number of physical inputs."""
        return len(self.INPUT_AXES)

    def input_matrix(self) -> np.ndarray:
        raise ConfigError("the averaged system needs a plant_sims kernel plant; not available for mujoco")

    # ------------------------------------------------------------------ simulation
    def reset(self) -> None:
        """Return to the initial state at t = 0."""
        self._mj.mj_resetData(self.model, self.data)
        self._write_state(self.data, self.x0)
        self._mj.mj_kinematics(self.model, self.data)
        self.x = self.x0.copy()
        self.t_s = 0.0
        self._warn_counts = self._warnings()

    def apply_input(self, tau: Sequence[float] | np.ndarray) -> None:
        """Write the physical inputs (``INPUT_AXES`` order) into ctrl or xfrc_applied."""
        d = self.data
        if self.input_mode == "actuators":
            if self._mixer is not None:          # the compiled loop's kernel, same rounding
                from plant_sims.mujoco_kernels import apply_input

                self._tau[:] = tau
                apply_input(self._mix_ints, self._act_ids, self._tau, d.ctrl, d.xfrc_applied, d.xmat, self._f6,
                            self._mixer, self._mix_off)
                return
            d.ctrl[self._act_ids] = tau
            return
        f6 = self._f6
        f6[:] = 0.0
        f6[self._xfrc_cols] = tau
        if not self._xfrc_world:
            # body -> world with xmat at the start of the step (the compiled loop's kernel)
            from plant_sims.mujoco_kernels import rotate_to_world

            rotate_to_world(d.xmat[self._body], f6)
        d.xfrc_applied[self._body] = f6

    def warm_up(self) -> None:
        """Load the compiled (numba) kernels the node's step and objective call, on scratch data
        (MuJoCo's own step is compiled C): J's terms and, by input mode, the mixer or the
        body-to-world rotation of the applied force. The plant's state, time and data are not
        touched."""
        self.objective(self.x.copy())                   # J's terms, on the scratch MjData
        s = self._scratch
        f6 = np.zeros(6)                                # a scratch wrench (force, torque)
        if self.input_mode == "actuators":
            if self._mixer is not None:
                from plant_sims.mujoco_kernels import apply_input

                apply_input(self._mix_ints, self._act_ids, self._tau.copy(), s.ctrl, s.xfrc_applied, s.xmat, f6,
                            self._mixer, self._mix_off)
        elif not self._xfrc_world:
            from plant_sims.mujoco_kernels import rotate_to_world

            rotate_to_world(s.xmat[self._body], f6)

    def step(self, tau: np.ndarray, dt_s: float | None = None) -> None:
        """One MuJoCo RK4 step of ``dt_s`` with ``tau`` held.

        Raises:
            NonFiniteStateError: MuJoCo flagged a bad qpos/qvel/qacc or the state became
                NaN/inf (the state is kept at the last good value).
        """
        mj, m, d = self._mj, self.model, self.data
        dt = self.dt_s if dt_s is None else float(dt_s)
        if m.opt.timestep != dt:
            m.opt.timestep = dt
        self.apply_input(tau)
        mj.mj_step(m, d)
        counts = self._warnings()
        x = self._read_state()
        if counts != self._warn_counts or not np.all(np.isfinite(x)):
            self._warn_counts = counts
            bad = x
            self._write_state(d, self.x)
            mj.mj_kinematics(m, d)
            raise self.nonfinite_error(self.t_s, bad)
        mj.mj_kinematics(m, d)
        self.x = x
        self.t_s += dt

    def nonfinite_error(self, t_s: float, bad: np.ndarray) -> NonFiniteStateError:
        """The error of a bad step starting at ``t_s`` that gave the state ``bad``."""
        return NonFiniteStateError(
            f"mujoco: the state became non-finite (or MuJoCo flagged a bad qpos/qvel/qacc) in the "
            f"step starting at t = {t_s:.6f} s: "
            f"{dict(zip(self.STATE_NAMES, np.round(bad, 6).tolist()))}", t_s=t_s)

    def objective(self, x: np.ndarray | None = None) -> float:
        """J of the current state (or of ``x``, computed on a scratch copy)."""
        if x is None or x is self.x:
            return self.objective_fn(self.data)
        if self._scratch is None:
            self._scratch = self._mj.MjData(self.model)
        s = self._scratch
        self._write_state(s, np.asarray(x, dtype=np.float64))
        self._mj.mj_kinematics(self.model, s)
        return self.objective_fn(s)

    def deriv(self, x: np.ndarray, tau: np.ndarray) -> np.ndarray:
        raise ConfigError("mujoco plant: deriv is not available (integrated by MuJoCo)")

    def optimum_config(self) -> np.ndarray:
        raise ConfigError("mujoco plant: the optimum configuration is not defined for a general model")
