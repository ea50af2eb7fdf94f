# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Parameter schemas shared by the params-file loader and the ROS nodes.

A :class:`Schema` lists the parameters of one node (name, type, default, description with
units, range, whether it may change at run time). The offline tools validate a params file
against it with :meth:`Schema.resolve`; the ROS nodes declare their parameters from the same
schema (``escvs_ros.ros.node_params``), so both reject the same values with the same message.

Types follow ROS 2 parameter typing strictly: a ``double`` must be written ``3.0``, not ``3``
(rclpy refuses an integer for a double parameter at declare time; the loader does the same).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from escvs_ros.errors import ConfigError

KINDS = ("double", "integer", "bool", "string", "double_array", "string_array", "integer_array")


@dataclass(frozen=True)
class ParamSpec:
    """One parameter of a node.

    Attributes:
        name: Parameter name.
        kind: One of :data:`KINDS`.
        default: Default value (``None`` means the parameter is required).
        description: What it is, with its unit.
        min: Inclusive lower bound (numbers, or every element of a numeric array).
        max: Inclusive upper bound.
        choices: Allowed values for strings (or every element of a string array).
        length: Required array length (``None``: any non-empty length).
        dynamic: True if the parameter may be changed while the node runs.
        allow_empty: Arrays may be empty.
        check: Extra validation ``check(value) -> str | None`` returning a reason on failure.
    """

    name: str
    kind: str
    default: Any
    description: str
    min: float | None = None
    max: float | None = None
    choices: tuple[str, ...] | None = None
    length: int | None = None
    dynamic: bool = False
    allow_empty: bool = False
    check: Callable[[Any], str | None] | None = None

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"unknown parameter kind {self.kind!r} for {self.name!r}")

    # ----------------------------------------------------------------- validation
    def allowed(self) -> str:
        """Human-readable description of the allowed values."""
        parts = [self.kind.replace("_", " ")]
        if self.length is not None:
            parts.append(f"of length {self.length}")
        if self.min is not None or self.max is not None:
            lo = "-inf" if self.min is None else repr(self.min)
            hi = "inf" if self.max is None else repr(self.max)
            parts.append(f"in [{lo}, {hi}]")
        if self.choices is not None:
            parts.append("one of " + ", ".join(repr(c) for c in self.choices))
        return " ".join(parts)

    def coerce(self, value: Any, *, node: str = "") -> Any:
        """Validate ``value`` and return it in canonical Python form.

        Raises:
            ConfigError: naming the parameter, the value and what is allowed.
        """
        where = f"{node}.{self.name}" if node else self.name

        def fail(reason: str) -> ConfigError:
            return ConfigError(
                f"parameter '{where}' = {value!r}: {reason} (allowed: {self.allowed()})",
                parameter=self.name,
            )

        k = self.kind
        if k == "double":
            if isinstance(value, bool) or not isinstance(value, float):
                if isinstance(value, int) and not isinstance(value, bool):
                    raise fail("an integer where a double is required (write it with a decimal point)")
                raise fail("not a double")
            v: Any = float(value)
            self._check_number(v, fail)
        elif k == "integer":
            if isinstance(value, bool) or not isinstance(value, int):
                raise fail("not an integer")
            v = int(value)
            self._check_number(v, fail)
        elif k == "bool":
            if not isinstance(value, bool):
                raise fail("not a bool (write true or false)")
            v = value
        elif k == "string":
            if not isinstance(value, str):
                raise fail("not a string")
            v = value
            if self.choices is not None and v not in self.choices:
                raise fail("not an allowed value")
        else:
            if isinstance(value, (str, bytes)) or not isinstance(value, Iterable):
                raise fail("not an array")
            items = list(value)
            if not items and not self.allow_empty:
                raise fail("empty array")
            if self.length is not None and len(items) != self.length:
                raise fail(f"length {len(items)} instead of {self.length}")
            if k == "double_array":
                out = []
                for x in items:
                    if isinstance(x, bool) or not isinstance(x, float):
                        if isinstance(x, int) and not isinstance(x, bool):
                            raise fail(f"element {x!r} is an integer (write it with a decimal point)")
                        raise fail(f"element {x!r} is not a double")
                    self._check_number(float(x), fail)
                    out.append(float(x))
                v = out
            elif k == "integer_array":
                out_i = []
                for x in items:
                    if isinstance(x, bool) or not isinstance(x, int):
                        raise fail(f"element {x!r} is not an integer")
                    self._check_number(int(x), fail)
                    out_i.append(int(x))
                v = out_i
            else:
                out_s = []
                for x in items:
                    if not isinstance(x, str):
                        raise fail(f"element {x!r} is not a string")
                    if self.choices is not None and x not in self.choices:
                        raise fail(f"element {x!r} is not an allowed value")
                    out_s.append(x)
                v = out_s
        if self.check is not None:
            reason = self.check(v)
            if reason:
                raise fail(reason)
        return v

    def _check_number(self, v: float, fail: Callable[[str], ConfigError]) -> None:
        if isinstance(v, float) and math.isnan(v):
            raise fail("NaN is not allowed")
        if self.min is not None and v < self.min:
            raise fail("below the minimum")
        if self.max is not None and v > self.max:
            raise fail("above the maximum")


@dataclass(frozen=True)
class Schema:
    """The parameters of one node."""

    node: str
    specs: tuple[ParamSpec, ...]
    #: Parameters every rclpy node has; never reported as unknown.
    builtin: tuple[str, ...] = field(default=("use_sim_time", "start_type_description_service"))

    def __post_init__(self) -> None:
        names = [s.name for s in self.specs]
        if len(set(names)) != len(names):
            raise ValueError(f"duplicate parameter names in schema {self.node}")

    @property
    def names(self) -> tuple[str, ...]:
        """Parameter names in declaration order."""
        return tuple(s.name for s in self.specs)

    def spec(self, name: str) -> ParamSpec:
        """Return the spec of ``name`` (KeyError if unknown)."""
        for s in self.specs:
            if s.name == name:
                return s
        raise KeyError(name)

    def unknown(self, values: Mapping[str, Any]) -> list[str]:
        """Names in ``values`` that this schema does not declare."""
        known = set(self.names) | set(self.builtin)
        return sorted(k for k in values if k not in known)

    def resolve(self, values: Mapping[str, Any], *, strict_unknown: bool = False) -> dict[str, Any]:
        """Validate ``values`` against the schema and fill in defaults.

        Args:
            values: Parameter values as read from a params file (or set at run time).
            strict_unknown: Raise on unknown keys instead of ignoring them (callers that only
                warn use :meth:`unknown`).

        Raises:
            ConfigError: for the first invalid or missing parameter.
        """
        if strict_unknown:
            unk = self.unknown(values)
            if unk:
                raise ConfigError(
                    f"unknown parameter(s) for node '{self.node}': {', '.join(unk)} "
                    f"(known: {', '.join(self.names)})",
                    parameter=unk[0],
                )
        out: dict[str, Any] = {}
        for s in self.specs:
            if s.name in values:
                out[s.name] = s.coerce(values[s.name], node=self.node)
            elif s.default is None:
                raise ConfigError(
                    f"parameter '{self.node}.{s.name}' is required (allowed: {s.allowed()})",
                    parameter=s.name,
                )
            else:
                out[s.name] = s.coerce(s.default, node=self.node)
        return out


def same_length(values: Mapping[str, Any], names: Sequence[str], *, node: str) -> int:
    """Check that the arrays ``names`` in ``values`` have one common length and return it."""
    lengths = {n: len(values[n]) for n in names}
    if len(set(lengths.values())) != 1:
        desc = ", ".join(f"{n} has {ln}" for n, ln in lengths.items())
        raise ConfigError(
            f"parameters of '{node}' must have the same length: {desc}", parameter=names[0]
        )
    return next(iter(lengths.values()))


def finite_positive(v: float) -> str | None:
    """Check helper: value must be finite and > 0."""
    return None if (math.isfinite(v) and v > 0.0) else "must be finite and > 0"


def topic_check(v: str) -> str | None:
    """ROS 2 topic name rules (relative, absolute or private ``~/name``; no substitutions)."""
    if not v:
        return "must not be empty"
    allowed = set("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_/~")
    if any(ch not in allowed for ch in v):
        return "only letters, digits, '_', '/' and '~' are allowed in a ROS topic name"
    if "~" in v[1:] or (v.startswith("~") and len(v) > 1 and v[1] != "/"):
        return "'~' is only allowed at the start, as '~' or '~/name'"
    body = v[1:] if v.startswith("~") else v
    if v.endswith("/") or "//" in v or "__" in v:
        return "not a valid ROS topic name (trailing '/', '//' or '__')"
    tokens = [t for t in body.split("/") if t]
    if not tokens and v != "~":
        return "not a valid ROS topic name"
    if any(t[0].isdigit() for t in tokens):
        return "a name token must not start with a digit"
    return None
