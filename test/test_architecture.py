# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The layering rule of docs/DESIGN.md, checked on the source: every module imports only
modules of its own wing or of wings below it, the import graph has no cycle, and the wings
below ``ros`` never import rclpy or ROS message packages.

Imports are read with :mod:`ast` (module level and function level alike), so a lazy import
inside a function counts as much as one at the top of the file.
"""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
PACKAGES = ("escvs_ros", "plant_sims")

# Wings from the bottom up. A module may import its own wing and any wing listed before it.
# The first matching prefix decides (longest prefixes first inside the table).
WINGS: list[tuple[str, tuple[str, ...]]] = [
    ("util", ("escvs_ros.util", "escvs_ros.errors", "escvs_ros")),
    ("core", ("escvs_ros.core",)),
    ("schemas", ("escvs_ros.schemas",)),
    ("plants", ("plant_sims",)),
    ("offline", ("escvs_ros.offline",)),
    ("analysis", ("escvs_ros.analysis", "escvs_ros.tuning", "escvs_ros.verify")),
    ("ros", ("escvs_ros.ros",)),
    ("nodes", ("escvs_ros.nodes", "plant_sims.nodes")),
    ("cli", ("escvs_ros.cli",)),
]
ROS_WINGS_FROM = "ros"          # this wing and those above it may use rclpy
ROS_MODULES = ("rclpy", "rosidl_runtime_py", "std_msgs", "geometry_msgs", "sensor_msgs",
               "nav_msgs", "rosgraph_msgs", "std_srvs", "diagnostic_msgs", "builtin_interfaces",
               "rcl_interfaces")


def wing_of(module: str) -> int:
    best, best_len = None, -1
    for i, (_, prefixes) in enumerate(WINGS):
        for p in prefixes:
            if (module == p or module.startswith(p + ".")) and len(p) > best_len:
                best, best_len = i, len(p)
    assert best is not None, f"{module}: in no wing of docs/DESIGN.md"
    return best


def modules() -> dict[str, Path]:
    out = {}
    for pkg in PACKAGES:
        for f in sorted((REPO / pkg).rglob("*.py")):
            parts = list(f.relative_to(REPO).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(parts)] = f
    return out


def imports_of(module: str, path: Path) -> set[str]:
    tree = ast.parse(path.read_text(), str(path))
    pkg = module.split(".") if path.name == "__init__.py" else module.split(".")[:-1]
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = ".".join(pkg[: len(pkg) - node.level + 1] + ([node.module] if node.module else []))
            else:
                base = node.module or ""
            found.add(base)
            for a in node.names:        # `from pkg import submodule`
                found.add(f"{base}.{a.name}")
    return found


MODS = modules()


def internal_edges() -> dict[str, set[str]]:
    edges: dict[str, set[str]] = {}
    for m, p in MODS.items():
        edges[m] = {i for i in imports_of(m, p) if i in MODS and i != m}
    return edges


def test_every_module_is_in_a_wing():
    for m in MODS:
        wing_of(m)


def test_no_upward_import():
    bad = []
    for m, deps in internal_edges().items():
        for d in deps:
            if d in ("escvs_ros", "plant_sims") and m.startswith(d):
                continue            # a package's own __init__ (names only)
            if wing_of(d) > wing_of(m):
                bad.append(f"{m} ({WINGS[wing_of(m)][0]}) imports {d} ({WINGS[wing_of(d)][0]})")
    assert not bad, "upward imports:\n" + "\n".join(sorted(bad))


def test_no_import_cycle():
    edges = internal_edges()
    # drop package __init__ edges (re-export hubs) to find real module cycles
    edges = {m: {d for d in ds if d not in PACKAGES} for m, ds in edges.items()}
    color: dict[str, int] = {}
    stack: list[str] = []

    def visit(m: str) -> None:
        color[m] = 1
        stack.append(m)
        for d in sorted(edges.get(m, ())):
            if color.get(d) == 1:
                cyc = stack[stack.index(d):] + [d]
                pytest.fail("import cycle: " + " -> ".join(cyc))
            if not color.get(d):
                visit(d)
        stack.pop()
        color[m] = 2

    for m in sorted(edges):
        if not color.get(m):
            visit(m)


def test_ros_free_wings_do_not_import_ros():
    limit = [w for w, _ in WINGS].index(ROS_WINGS_FROM)
    bad = []
    for m, p in MODS.items():
        if wing_of(m) >= limit:
            continue
        for i in imports_of(m, p):
            if i.split(".")[0] in ROS_MODULES:
                bad.append(f"{m} imports {i}")
    assert not bad, "ROS imports below the ros wing:\n" + "\n".join(bad)
