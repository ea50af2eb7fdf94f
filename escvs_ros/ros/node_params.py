# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Declare and validate rclpy node parameters from a core :class:`~escvs_ros.schemas.params.Schema`.

Start-up (:func:`declare_schema`)
    1. The values given to this node (params files, ``-p``) are read from the node's
       parameter overrides *before* anything is declared, and unknown keys are reported in
       one warning (rclpy silently ignores params-file keys that are never declared).
    2. The given values are validated with :meth:`Schema.resolve` -- the same code and the same
       messages as the offline params-file loader. A :class:`~escvs_ros.errors.ConfigError`
       propagates (``run_node`` turns it into one ``error: ...`` line and exit code 2). This
       runs before rclpy's own type check, which would otherwise raise an
       ``InvalidParameterTypeException`` with a less helpful message (e.g. for ``k: 3``).
    3. Every parameter is declared with a ``ParameterDescriptor``: description (with units),
       ``additional_constraints`` (allowed values, whether it may change at run time), and a
       ``FloatingPointRange``/``IntegerRange`` for scalar numbers with finite bounds (a missing
       bound is +-inf, or the int64 limit). Non-dynamic parameters are **not** read_only
       (read_only parameters could not be set from the params file in every tool chain and
       would give a generic reason); run-time changes are refused by
       :func:`add_validated_param_callback` with an explicit reason.

Run time (:func:`add_validated_param_callback`)
    A set-parameters request is validated as a whole: the current values updated with the
    requested ones go through the schema and an optional cross-check (e.g. building the
    controller config); any failure refuses the *whole* request with the ConfigError message.
    A request that changes a non-dynamic parameter is refused with the reason. Accepted
    values are applied in rclpy's post-set callback, i.e. only once rclpy has stored them;
    with a single-threaded executor that is between two ticks.

rclpy pitfalls handled here (rclpy 7.1.6):
    * An empty YAML array (``input_scale: []``) arrives as a NOT_SET override; it is read as
      an empty array for array parameters.
    * ``Parameter.Type.from_parameter_value([])`` is BYTE_ARRAY, so parameters whose value is
      an empty array are declared by type and then set to a typed empty array.
    * Arrays set at run time arrive as ``array.array``; they are converted to lists.
"""

from __future__ import annotations

import array
import math
import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import yaml
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.parameter import Parameter

from escvs_ros.errors import ConfigError
from escvs_ros.schemas.files import load_params_files, node_params
from escvs_ros.schemas.params import ParamSpec, Schema

ROS_TYPES = {
    "double": Parameter.Type.DOUBLE,
    "integer": Parameter.Type.INTEGER,
    "bool": Parameter.Type.BOOL,
    "string": Parameter.Type.STRING,
    "double_array": Parameter.Type.DOUBLE_ARRAY,
    "integer_array": Parameter.Type.INTEGER_ARRAY,
    "string_array": Parameter.Type.STRING_ARRAY,
}

INT64_MIN = -(2 ** 63)
INT64_MAX = 2 ** 63 - 1


def descriptor_for(spec: ParamSpec) -> ParameterDescriptor:
    """The ParameterDescriptor of one spec (type, description, constraints, range)."""
    d = ParameterDescriptor()
    d.name = spec.name
    d.type = ROS_TYPES[spec.kind].value
    d.description = spec.description
    when = "may be changed at run time" if spec.dynamic else "fixed after start-up (params file / -p only)"
    d.additional_constraints = f"{spec.allowed()}; {when}"
    d.read_only = False
    bounds = [b for b in (spec.min, spec.max) if b is not None]
    if bounds and all(math.isfinite(b) for b in bounds):
        if spec.kind == "double":
            lo = -math.inf if spec.min is None else float(spec.min)
            hi = math.inf if spec.max is None else float(spec.max)
            d.floating_point_range = [FloatingPointRange(from_value=lo, to_value=hi, step=0.0)]
        elif spec.kind == "integer":
            lo = INT64_MIN if spec.min is None else int(spec.min)
            hi = INT64_MAX if spec.max is None else int(spec.max)
            d.integer_range = [IntegerRange(from_value=lo, to_value=hi, step=0)]
    return d


def _to_python(value: Any) -> Any:
    if isinstance(value, array.array):
        return value.tolist()
    if isinstance(value, tuple):
        return list(value)
    return value


def _given_value(spec: ParamSpec, value: Any) -> Any:
    """A value as given to the node, in the form the schema expects."""
    value = _to_python(value)
    if value is None and spec.kind.endswith("_array"):
        return []          # YAML '[]' is parsed by rcl as NOT_SET
    return value


def _overrides_from_argv(node, argv: Sequence[str]) -> dict[str, Any]:
    """Fallback: parameter values for ``node`` from ``--params-file`` / ``-p`` in ``argv``."""
    files: list[str] = []
    cli: dict[str, Any] = {}
    in_ros = False
    it = iter(argv)
    for a in it:
        if a == "--ros-args":
            in_ros = True
        elif a == "--":
            in_ros = False
        elif in_ros and a == "--params-file":
            files.append(next(it, ""))
        elif in_ros and a in ("-p", "--param"):
            item = next(it, "")
            if ":=" in item:
                k, v = item.split(":=", 1)
                try:
                    cli[k] = yaml.safe_load(v)
                except yaml.YAMLError:
                    cli[k] = v
    sections = load_params_files(files)
    merged = node_params(sections, node.get_name())
    fqn = node.get_fully_qualified_name().lstrip("/")
    merged.update(sections.get(fqn, {}))
    merged.update(cli)
    return merged


def parameter_overrides(node) -> dict[str, Any]:
    """Values given to ``node`` by params files and ``-p`` (name -> Python value).

    rclpy 7.1.6 keeps them in the private ``Node._parameter_overrides`` (filled by rcl from
    the global arguments, already filtered by node name, namespace and ``/**`` sections);
    when that attribute is missing (other rclpy versions) ``sys.argv`` is parsed instead.
    NOT_SET values (YAML ``[]`` or ``~``) are returned as ``None``.
    """
    ov = getattr(node, "_parameter_overrides", None)
    if isinstance(ov, Mapping):
        return {name: _to_python(p.value) for name, p in ov.items()}
    return _overrides_from_argv(node, sys.argv)


def warn_unknown(node, schema: Schema, given: Mapping[str, Any]) -> list[str]:
    """Log one warning listing keys given to ``node`` that ``schema`` does not declare."""
    unk = schema.unknown(given)
    if unk:
        node.get_logger().warning(
            f"ignoring unknown parameter(s) for node '{node.get_name()}': {', '.join(unk)} "
            f"(known: {', '.join(schema.names)})")
    return unk


def declare_schema(node, schema: Schema) -> dict[str, Any]:
    """Declare every parameter of ``schema`` on ``node`` and return the validated values.

    Raises:
        ConfigError: a given value is invalid or a required parameter is missing; the message
            names the parameter, the value and what is allowed.
    """
    overrides = parameter_overrides(node)
    warn_unknown(node, schema, overrides)
    given = {s.name: _given_value(s, overrides[s.name]) for s in schema.specs if s.name in overrides}
    values = schema.resolve(given)
    for s in schema.specs:
        v = values[s.name]
        desc = descriptor_for(s)
        if isinstance(v, list) and not v:
            node.declare_parameter(s.name, ROS_TYPES[s.kind], desc, ignore_override=True)
            node.set_parameters([Parameter(s.name, ROS_TYPES[s.kind], [])])
        else:
            node.declare_parameter(s.name, v, desc, ignore_override=True)
    return values


def current_values(node, schema: Schema) -> dict[str, Any]:
    """The node's current values of the schema's parameters (validated)."""
    vals = {}
    for s in schema.specs:
        p = node.get_parameter(s.name)
        vals[s.name] = _given_value(s, p.value)
    return schema.resolve(vals)


@dataclass(frozen=True)
class ParamUpdate:
    """An accepted run-time parameter change.

    Attributes:
        values: all parameter values after the change (validated by the schema).
        changed: names of the parameters whose value changed.
        checked: what the cross-check returned (``None`` without a cross-check).
    """

    values: dict[str, Any]
    changed: frozenset[str]
    checked: Any


class ParamGuard:
    """Handle returned by :func:`add_validated_param_callback`."""

    def __init__(self, node, schema: Schema, apply_fn: Callable[[ParamUpdate], None],
                 cross_check: Callable[[dict[str, Any]], Any] | None, values: Mapping[str, Any]):
        self.node = node
        self.schema = schema
        self.values: dict[str, Any] = dict(values)
        self._apply_fn = apply_fn
        self._cross_check = cross_check
        self._pending: ParamUpdate | None = None
        self._names = set(schema.names)
        node.add_on_set_parameters_callback(self._on_set)
        node.add_post_set_parameters_callback(self._post_set)

    def _refuse(self, reason: str) -> SetParametersResult:
        self.node.get_logger().warning(f"parameter change refused: {reason}")
        return SetParametersResult(successful=False, reason=reason)

    def _on_set(self, params: list[Parameter]) -> SetParametersResult:
        self._pending = None
        changed: dict[str, Any] = {}
        for p in params:
            if p.name not in self._names:
                continue                      # builtin (use_sim_time, ...) or foreign
            spec = self.schema.spec(p.name)
            if p.type_ == Parameter.Type.NOT_SET:
                return self._refuse(f"parameter '{self.schema.node}.{p.name}' cannot be unset")
            v = _given_value(spec, p.value)
            if not spec.dynamic:
                try:
                    same = spec.coerce(v) == self.values[p.name]
                except ConfigError:
                    same = False
                if same:
                    continue
                return self._refuse(
                    f"parameter '{self.schema.node}.{p.name}' cannot be changed at run time "
                    f"(not dynamic; requested {v!r}, current {self.values[p.name]!r}): set it in "
                    "the params file and restart the node")
            changed[p.name] = v
        if not changed:
            return SetParametersResult(successful=True)
        candidate = dict(self.values)
        candidate.update(changed)
        try:
            resolved = self.schema.resolve(candidate)
            checked = self._cross_check(resolved) if self._cross_check is not None else None
        except ConfigError as exc:
            return self._refuse(str(exc))
        diff = frozenset(n for n in changed if resolved[n] != self.values[n])
        if not diff:
            return SetParametersResult(successful=True)
        self._pending = ParamUpdate(values=resolved, changed=diff, checked=checked)
        return SetParametersResult(successful=True)

    def _post_set(self, params: list[Parameter]) -> None:
        upd, self._pending = self._pending, None
        if upd is None:
            return
        names = {p.name for p in params}
        if not upd.changed <= names:
            return                            # stale (a later on-set callback refused it)
        try:
            self._apply_fn(upd)
        except Exception:  # noqa: BLE001 - keep the node alive, report loudly
            import traceback
            self.node.get_logger().error("applying parameters failed:\n" + traceback.format_exc())
            return
        self.values = dict(upd.values)
        if upd.changed:
            self.node.get_logger().info(
                "parameters changed: " + ", ".join(f"{n}={upd.values[n]!r}" for n in sorted(upd.changed)))

    def remove(self) -> None:
        """Unregister the callbacks."""
        self.node.remove_on_set_parameters_callback(self._on_set)
        self.node.remove_post_set_parameters_callback(self._post_set)


def add_validated_param_callback(node, schema: Schema, apply_fn: Callable[[ParamUpdate], None],
                                 cross_check: Callable[[dict[str, Any]], Any] | None = None, *,
                                 values: Mapping[str, Any] | None = None) -> ParamGuard:
    """Validate run-time parameter changes atomically and apply accepted ones.

    Args:
        node: the node (parameters already declared with :func:`declare_schema`).
        schema: its schema.
        apply_fn: called with a :class:`ParamUpdate` once rclpy has stored accepted values.
        cross_check: ``cross_check(values) -> object``; raise ConfigError to refuse the
            request (e.g. build the full node config from the values). Its result is passed on
            as ``ParamUpdate.checked``.
        values: the current values (as returned by :func:`declare_schema`); read from the
            node when omitted.

    Returns:
        The :class:`ParamGuard` (its ``values`` are the applied values).
    """
    vals = current_values(node, schema) if values is None else values
    return ParamGuard(node, schema, apply_fn, cross_check, vals)
