# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Common base of the plant models (ROS-free).

A plant owns its parameters (a float array for the compiled kernels plus named values), its
state, and steps with a fixed-step RK4 under a zero-order-held physical input ``tau``
(torque/force vector: the controller's ``B * u``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np

from escvs_ros.errors import ConfigError, NonFiniteStateError, SingularityError
from escvs_ros.schemas.params import ParamSpec, Schema
from plant_sims import kernels

#: Parameters every plant simulator node has, besides its physical ones.
COMMON_SPECS: tuple[ParamSpec, ...] = (
    ParamSpec("dt", "double", 0.001, "fixed integration step [s] (RK4)", min=1e-6, max=1.0),
    ParamSpec("mode", "string", "lockstep",
              "'lockstep': the plant owns /clock and advances one dt per received command; "
              "'realtime': the plant integrates wall-clock time in fixed dt substeps",
              choices=("lockstep", "realtime")),
    ParamSpec("command_topic", "string", "command", "input command topic"),
    ParamSpec("command_type", "string", "wrench",
              "input message: 'wrench' (geometry_msgs/WrenchStamped) or 'vector3' (Vector3Stamped torque)",
              choices=("wrench", "vector3")),
    ParamSpec("j_topic", "string", "J_true", "output topic of the clean objective J (std_msgs/Float64)"),
    ParamSpec("input_timeout_s", "double", 0.5,
              "realtime mode: apply zero input when no command arrived for this long [s]", min=0.0),
    ParamSpec("lockstep_resend_s", "double", 0.05,
              "lockstep mode: re-publish /clock and J after this much wall time without the "
              "awaited command [s]", min=0.001),
    ParamSpec("duration_s", "double", 0.0,
              "stop after this much simulated time [s]; 0 = run until stopped", min=0.0),
)


def vec(values: Mapping[str, Any], name: str) -> np.ndarray:
    """Array parameter as float64 vector."""
    return np.asarray(values[name], dtype=np.float64)


def positive(v: list[float]) -> str | None:
    """Check: every element finite and > 0."""
    return None if all(math.isfinite(x) and x > 0 for x in v) else "every entry must be finite and > 0"


def nonneg(v: list[float]) -> str | None:
    """Check: every element finite and >= 0."""
    return None if all(math.isfinite(x) and x >= 0 for x in v) else "every entry must be finite and >= 0"


def finite(v: Any) -> str | None:
    """Check: finite number or array of finite numbers."""
    vals = v if isinstance(v, list) else [v]
    return None if all(math.isfinite(x) for x in vals) else "must be finite"


class Plant:
    """Base class: subclasses set the class attributes and implement ``_build``.

    Attributes:
        p: parameter array for the kernels.
        x: current state (see :data:`STATE_NAMES`).
        dt_s: integration step [s].
    """

    NAME: ClassVar[str]
    NODE_NAME: ClassVar[str]
    PLANT_ID: ClassVar[int]
    STATE_NAMES: tuple[str, ...]
    STATE_UNITS: tuple[str, ...]
    #: Wrench component of each physical input (same order as tau).
    INPUT_AXES: tuple[str, ...]
    SCHEMA: ClassVar[Schema]

    def __init__(self, values: Mapping[str, Any]) -> None:
        """Build from a params-file section (validated against :attr:`SCHEMA`)."""
        self.values = self.SCHEMA.resolve(values)
        self.dt_s = float(self.values["dt"])
        self.p, x0 = self._build(self.values)
        self.x0 = np.ascontiguousarray(x0, dtype=np.float64)
        self.x0.setflags(write=False)
        self.x = self.x0.copy()
        self.t_s = 0.0
        nx, ng, nu = kernels.DIMS[self.PLANT_ID]
        assert self.x.size == nx and len(self.INPUT_AXES) == nu
        self._work = np.zeros((5, nx))
        status = kernels.check_state(self.PLANT_ID, self.x)
        if status != kernels.OK:
            raise ConfigError(f"{self.NODE_NAME}: initial state {self.x.tolist()} is not valid "
                              f"({'singular kinematics' if status == kernels.SINGULAR else 'not finite'})")

    def _build(self, v: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray]:
        raise NotImplementedError

    # ------------------------------------------------------------------ dimensions
    @property
    def n_config(self) -> int:
        """Size of the configuration g."""
        return kernels.DIMS[self.PLANT_ID][1]

    @property
    def n_inputs(self) -> int:
        """Number of physical inputs."""
        return kernels.DIMS[self.PLANT_ID][2]

    def input_matrix(self) -> np.ndarray:
        """G (nqd x n_inputs): generalized acceleration per unit physical input."""
        nx, ng, nu = kernels.DIMS[self.PLANT_ID]
        G = np.zeros((nx - ng, nu))
        for j in range(nu):
            tau = np.zeros(nu)
            tau[j] = 1.0
            acc = np.zeros(nx - ng)
            kernels.add_input(self.PLANT_ID, tau, self.p, acc)
            G[:, j] = acc
        return G

    # ------------------------------------------------------------------ simulation
    def reset(self) -> None:
        """Return to the initial state at t = 0."""
        self.x = self.x0.copy()
        self.t_s = 0.0

    def warm_up(self) -> None:
        """Load the compiled step and objective (from the numba cache, or compile them) on a
        scratch copy of the state, so that a node's first step does not stall for it (up to
        about 0.5 s in a real-time loop, during which no J is published). The plant's state,
        time and counters are not touched."""
        x = self.x.copy()
        kernels.objective(self.PLANT_ID, x, self.p)
        kernels.rk4_step(self.PLANT_ID, x, np.zeros(self.n_inputs), self.p, self.dt_s, np.zeros_like(self._work))

    def step(self, tau: np.ndarray, dt_s: float | None = None) -> None:
        """Advance by one RK4 step with input tau held constant.

        Raises:
            SingularityError: the kinematics became singular (the state is kept at the last good value).
            NonFiniteStateError: the state became NaN/inf.
        """
        dt = self.dt_s if dt_s is None else float(dt_s)
        tau = np.ascontiguousarray(tau, dtype=np.float64)
        prev = self.x.copy()
        status = kernels.rk4_step(self.PLANT_ID, self.x, tau, self.p, dt, self._work)
        if status != kernels.OK:
            bad = self.x.copy()
            self.x = prev
            self.raise_status(status, self.t_s, bad)
        self.t_s += dt

    def raise_status(self, status: int, t_s: float, x: np.ndarray) -> None:
        """Raise the error matching a kernel status code."""
        if status == kernels.SINGULAR:
            raise SingularityError(self.singularity_message(x, t_s), t_s=t_s)
        raise NonFiniteStateError(f"{self.NAME}: state became non-finite at t = {t_s:.6f} s: "
                                  f"{dict(zip(self.STATE_NAMES, np.round(x, 6).tolist()))}", t_s=t_s)

    def singularity_message(self, x: np.ndarray, t_s: float) -> str:
        """Message for a kinematic singularity."""
        return f"{self.NAME}: singular kinematics at t = {t_s:.6f} s"

    def objective(self, x: np.ndarray | None = None) -> float:
        """J of the current (or given) state."""
        return float(kernels.objective(self.PLANT_ID, self.x if x is None else x, self.p))

    def deriv(self, x: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """State derivative (for tests and analysis)."""
        out = np.zeros_like(x, dtype=np.float64)
        kernels.deriv(self.PLANT_ID, np.ascontiguousarray(x, dtype=np.float64),
                      np.ascontiguousarray(tau, dtype=np.float64), self.p, out)
        return out

    def state_dict(self, x: np.ndarray | None = None) -> dict[str, float]:
        """Named state values."""
        xx = self.x if x is None else x
        return {n: float(v) for n, v in zip(self.STATE_NAMES, xx)}

    # hooks for the averaged system / linearisation ---------------------------------
    def to_chart(self, g: np.ndarray) -> np.ndarray:
        """Local coordinates of a configuration (identity unless the configuration is constrained)."""
        return np.asarray(g, dtype=np.float64).copy()

    def from_chart(self, z: np.ndarray) -> np.ndarray:
        """Inverse of :meth:`to_chart`."""
        return np.asarray(z, dtype=np.float64).copy()

    def optimum_config(self) -> np.ndarray:
        """The configuration minimising J (the desired attitude or target)."""
        raise NotImplementedError
