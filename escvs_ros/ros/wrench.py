# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Wrench / Vector3 components addressed by axis name.

Axis names are those of :data:`escvs_ros.schemas.controller.AXIS_NAMES`:
``force.x force.y force.z torque.x torque.y torque.z`` (``none`` = not published).

* On a ``geometry_msgs/Wrench`` an axis ``group.c`` is ``wrench.<group>.<c>``.
* On a ``geometry_msgs/Vector3`` (the payload of ``Vector3Stamped`` commands) only the torque
  axes exist: ``torque.x`` is ``vector.x`` etc.

:class:`AxisWriter` / :class:`AxisReader` precompute the attribute path of each axis once, so
the per-message cost is one ``getattr``/``setattr`` pair per axis.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

from escvs_ros.errors import ConfigError

WRENCH_AXES = ("force.x", "force.y", "force.z", "torque.x", "torque.y", "torque.z")
VECTOR3_AXES = ("torque.x", "torque.y", "torque.z")
KINDS = ("wrench", "vector3")


def axis_path(axis: str, kind: str = "wrench") -> tuple[str | None, str]:
    """Return ``(group, component)`` of ``axis`` on a message of ``kind``.

    ``group`` is ``'force'``/``'torque'`` for a Wrench and ``None`` for a Vector3.

    Raises:
        ConfigError: unknown axis, or a force axis on a Vector3.
    """
    if kind not in KINDS:
        raise ConfigError(f"message kind {kind!r}: allowed {KINDS}")
    allowed = WRENCH_AXES if kind == "wrench" else VECTOR3_AXES
    if axis not in allowed:
        raise ConfigError(f"axis {axis!r} is not a component of a {kind} "
                          f"(allowed: {', '.join(allowed)})", parameter="axes")
    group, comp = axis.split(".")
    return (group if kind == "wrench" else None), comp


def _kind_of(msg) -> str:
    return "wrench" if hasattr(msg, "torque") and hasattr(msg, "force") else "vector3"


def set_axis(msg, axis: str, value: float) -> None:
    """Set one component of a Wrench or Vector3 (torque axes only) by axis name."""
    group, comp = axis_path(axis, _kind_of(msg))
    setattr(msg if group is None else getattr(msg, group), comp, float(value))


def get_axis(msg, axis: str) -> float:
    """Get one component of a Wrench or Vector3 (torque axes only) by axis name."""
    group, comp = axis_path(axis, _kind_of(msg))
    return float(getattr(msg if group is None else getattr(msg, group), comp))


class AxisWriter:
    """Write selected entries of a value vector into a Wrench or Vector3.

    Args:
        axes: axis name of each entry of the value vector (``none`` entries are skipped).
        kind: ``'wrench'`` or ``'vector3'``.

    Example::

        w = AxisWriter(['torque.x', 'none', 'torque.z'])
        w.write(msg.wrench, [0.1, 5.0, 0.3])     # sets torque.x = 0.1, torque.z = 0.3
    """

    def __init__(self, axes: Sequence[str], kind: str = "wrench") -> None:
        self.axes = tuple(axes)
        self.kind = kind
        plan = []
        for i, a in enumerate(self.axes):
            if a == "none":
                continue
            group, comp = axis_path(a, kind)
            plan.append((i, group, comp))
        self._plan = tuple(plan)

    def write(self, msg, values: Sequence[float]) -> None:
        """Set the mapped components of ``msg`` (Wrench or Vector3) from ``values``."""
        for i, group, comp in self._plan:
            setattr(msg if group is None else getattr(msg, group), comp, float(values[i]))

    def zero(self, msg) -> None:
        """Set every mapped component of ``msg`` to 0.0."""
        for _, group, comp in self._plan:
            setattr(msg if group is None else getattr(msg, group), comp, 0.0)


class ArrayWriter:
    """Write the published entries of a value vector into a std_msgs/Float64MultiArray.

    ``msg.data`` gets the entries whose axis is not ``none``, in entry order (one per joint of
    a ros2_control forward_command_controller); the layout stays empty, as that controller
    expects. Same ``write``/``zero`` interface as :class:`AxisWriter`.
    """

    def __init__(self, axes: Sequence[str]) -> None:
        self.axes = tuple(axes)
        self._idx = tuple(i for i, a in enumerate(self.axes) if a != "none")
        self._zeros = [0.0] * len(self._idx)

    def write(self, msg, values: Sequence[float]) -> None:
        """``msg.data`` = the published entries of ``values``."""
        msg.data = [float(values[i]) for i in self._idx]

    def zero(self, msg) -> None:
        """``msg.data`` = zeros."""
        msg.data = self._zeros


class AxisReader:
    """Read components of a Wrench or Vector3 into a list, by axis name (for plant nodes).

    Args:
        axes: axis names to read (``none`` reads 0.0).
        kind: ``'wrench'`` or ``'vector3'``.
    """

    def __init__(self, axes: Iterable[str], kind: str = "wrench") -> None:
        self.axes = tuple(axes)
        self.kind = kind
        self._plan = tuple(None if a == "none" else axis_path(a, kind) for a in self.axes)

    def read(self, msg) -> list[float]:
        """Return the components of ``msg`` in the order of ``axes``."""
        out = []
        for p in self._plan:
            if p is None:
                out.append(0.0)
            else:
                group, comp = p
                out.append(float(getattr(msg if group is None else getattr(msg, group), comp)))
        return out
