# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Error classes of escvs_ros. Every error the package raises on purpose derives from EscVsError."""

from __future__ import annotations


class EscVsError(Exception):
    """Base class of all escvs_ros errors."""


class ConfigError(EscVsError, ValueError):
    """A parameter or configuration file is invalid.

    The message names the parameter, the offending value and what is allowed.
    """

    def __init__(self, message: str, *, parameter: str | None = None) -> None:
        super().__init__(message)
        self.parameter = parameter


class PlantError(EscVsError, RuntimeError):
    """A plant simulation cannot continue (singular kinematics, non-finite state)."""

    def __init__(self, message: str, *, t_s: float | None = None) -> None:
        super().__init__(message)
        self.t_s = t_s


class SingularityError(PlantError):
    """The plant's kinematics reached a singularity (e.g. Euler angles at theta = +-90 deg)."""


class NonFiniteStateError(PlantError):
    """The plant state became NaN or infinite."""
