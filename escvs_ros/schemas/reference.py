# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""A node's parameters as text, from its :class:`~escvs_ros.schemas.params.Schema` (ROS-free).

One formatter for the two readers of a schema: a node's ``--help`` (:func:`schema_help`, plain
text for a terminal) and the generated parameter reference of the docs
(:func:`schema_markdown`, a Markdown table). Both read only the schema, so neither can drift
from what the node declares.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from typing import Any

from escvs_ros.schemas.params import ParamSpec, Schema

#: A unit in a description: a ``[...]`` group without a comma (``[rad/s]``, ``[kg m^2]``;
#: not ``[psi, theta, phi]``).
_UNIT = re.compile(r"\[([^\[\],]{1,24})\]")


def format_value(v: Any) -> str:
    """A parameter value as it is written in a params file (``true``, ``3.0``, ``[1.0, 2.0]``)."""
    if v is None:
        return "required"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        if math.isinf(v):
            return ".inf" if v > 0 else "-.inf"
        return repr(v)
    if isinstance(v, str):
        return repr(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(format_value(x) for x in v) + "]"
    return str(v)


def spec_range(s: ParamSpec) -> str:
    """The allowed values of ``s`` beyond its type (range, choices, length), or ``""``."""
    parts = []
    if s.min is not None or s.max is not None:
        lo = "-inf" if s.min is None else format_value(s.min)
        hi = "inf" if s.max is None else format_value(s.max)
        parts.append(f"[{lo}, {hi}]")
    if s.choices is not None:
        parts.append(" | ".join(s.choices))
    if s.length is not None:
        parts.append(f"length {s.length}")
    elif s.kind.endswith("_array"):
        parts.append("may be empty" if s.allow_empty else "non-empty")
    if s.check is not None:
        parts.append("checked")
    return ", ".join(parts)


def spec_unit(s: ParamSpec) -> str:
    """The unit(s) named in the description of ``s`` (its bracketed groups), or ``""``."""
    found: list[str] = []
    for u in _UNIT.findall(s.description):
        if re.search("[A-Za-z]", u) and u.strip() not in found:
            found.append(u.strip())
    return " or ".join(found)


def schema_help(schema: Schema, *, program: str, usage: str = "") -> str:
    """The ``--help`` text of a node: usage, then one block per parameter.

    Args:
        schema: The node's parameter schema.
        program: The executable's name (``controller``).
        usage: Extra usage lines (remaps, services); optional.
    """
    lines = [f"usage: {program} [--ros-args [--params-file FILE] [-p NAME:=VALUE] [-r FROM:=TO] ...]",
             "",
             f"Parameters of node '{schema.node}' (params-file section '{schema.node}:' -> "
             "'ros__parameters:'). 'required' ones have no default; 'run-time' ones may be changed "
             "with ros2 param set while the node runs.",
             ""]
    if usage:
        lines += [usage.rstrip(), ""]
    for s in schema.specs:
        extra = [x for x in (spec_range(s) and f"range {spec_range(s)}",
                             spec_unit(s) and f"unit {spec_unit(s)}",
                             "run-time" if s.dynamic else "") if x]
        dflt = "required" if s.default is None else f"default {format_value(s.default)}"
        lines.append(f"  {s.name} ({s.kind}, {dflt})"
                     + ("; " + "; ".join(extra) if extra else ""))
        lines.append(f"      {s.description}")
    return "\n".join(lines) + "\n"


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def schema_markdown(schema: Schema, *, executables: Sequence[str] = ()) -> str:
    """The parameters of ``schema`` as a Markdown table (one row per parameter)."""
    exe = f" (executables: {', '.join(f'`{e}`' for e in executables)})" if executables else ""
    out = [f"Node `{schema.node}`{exe}, {len(schema.specs)} parameters.", "",
           "| parameter | type | default | range | unit | run-time | description |",
           "|---|---|---|---|---|---|---|"]
    for s in schema.specs:
        out.append("| " + " | ".join(_cell(c) for c in (
            f"`{s.name}`", s.kind, f"`{format_value(s.default)}`", spec_range(s), spec_unit(s),
            "yes" if s.dynamic else "no", s.description)) + " |")
    return "\n".join(out) + "\n"


def wants_help(argv: Sequence[str]) -> bool:
    """True if the command line asks for ``-h``/``--help`` before any ``--ros-args``."""
    for a in list(argv)[1:]:
        if a == "--ros-args":
            return False
        if a in ("-h", "--help"):
            return True
    return False
