# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Reading ROS 2 params files (``--params-file`` YAML) without ROS.

The config files in ``config/`` are ordinary ROS 2 params files: one section per node name,
each with ``ros__parameters``. The offline tools read them here with the same section rules
as rcl (``/**`` applies to every node, ``name`` and ``/name`` to one node; later files and
later sections win).
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import Any

import yaml

from escvs_ros.errors import ConfigError


def _section_targets(key: str) -> str:
    key = key.strip()
    if key in ("/**", "**"):
        return "*"
    return key.lstrip("/")


def read_yaml(path: str | Path, where: str) -> Any:
    """The YAML document in ``path``; ``where`` names the file in the one-line errors.

    Raises:
        ConfigError: ``cannot read <where>: <reason>`` or ``<where> is not valid YAML: <error>``.
    """
    try:
        return yaml.safe_load(Path(path).read_text())
    except OSError as exc:
        raise ConfigError(f"cannot read {where}: {exc.strerror}") from None
    except yaml.YAMLError as exc:
        raise ConfigError(f"{where} is not valid YAML: {' '.join(str(exc).split())}") from None


def load_params_files(paths: Iterable[str | Path]) -> dict[str, dict[str, Any]]:
    """Load one or more params files into ``{node_name: {param: value}}``.

    Wildcard sections (``/**``) are stored under ``"*"``; use :func:`node_params` to get the
    merged view of one node.

    Raises:
        ConfigError: if a file is missing, is not valid YAML or lacks ``ros__parameters``.
    """
    out: dict[str, dict[str, Any]] = {}
    for path in paths:
        p = Path(path)
        try:
            text = p.read_text()
        except OSError as exc:
            raise ConfigError(f"cannot read params file '{p}': {exc.strerror}") from None
        try:
            doc = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            raise ConfigError(f"params file '{p}' is not valid YAML: {exc}") from None
        if doc is None:
            continue
        if not isinstance(doc, dict):
            raise ConfigError(f"params file '{p}': top level must map node names to sections")
        for key, section in doc.items():
            if not isinstance(section, dict) or "ros__parameters" not in section:
                raise ConfigError(f"params file '{p}': section '{key}' has no 'ros__parameters'")
            params = section["ros__parameters"] or {}
            if not isinstance(params, dict):
                raise ConfigError(f"params file '{p}': '{key}.ros__parameters' must be a mapping")
            flat: dict[str, Any] = {}
            _flatten(params, "", flat)
            out.setdefault(_section_targets(str(key)), {}).update(flat)
    return out


def _flatten(d: dict, prefix: str, out: dict[str, Any]) -> None:
    for k, v in d.items():
        name = f"{prefix}{k}"
        if isinstance(v, dict):
            _flatten(v, name + ".", out)
        else:
            out[name] = v


def node_params(sections: dict[str, dict[str, Any]], node: str) -> dict[str, Any]:
    """Merged parameters for ``node``: wildcard section first, then the node's own."""
    merged = dict(sections.get("*", {}))
    merged.update(sections.get(node, {}))
    return merged


def find_config(name: str) -> Path:
    """Resolve a config name (``quad`` or ``quad.yaml`` or a path) to a params file path.

    Looks at the path as given, then in the package's installed share directory (ament index),
    then in the source tree's ``config/``.
    """
    p = Path(name)
    if p.exists():
        return p
    fname = name if name.endswith(".yaml") else f"{name}.yaml"
    candidates = [Path(__file__).resolve().parents[2] / "config" / fname]    # the source tree
    try:
        from ament_index_python.packages import get_package_share_directory

        candidates.insert(0, Path(get_package_share_directory("escvs_ros")) / "config" / fname)
    except Exception:  # noqa: BLE001 - ament index not available offline
        pass
    for c in candidates:
        if c.exists():
            return c
    raise ConfigError(f"config '{name}' not found (looked at {', '.join(str(c) for c in [p, *candidates])})")
