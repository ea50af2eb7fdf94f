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
# An entry ``pkg.*`` holds the package ``pkg`` and every module below it; any other entry is
# exactly one module (a package entry names its ``__init__``). The top-level packages hold only
# the modules listed, so a new module that fits no wing fails test_every_module_is_in_a_wing.
WINGS: list[tuple[str, tuple[str, ...]]] = [
    ("util", ("escvs_ros", "escvs_ros.errors", "escvs_ros.util.*")),
    ("core", ("escvs_ros.core.*",)),
    ("schemas", ("escvs_ros.schemas.*",)),
    ("plants", ("plant_sims", "plant_sims.base", "plant_sims.kernels", "plant_sims.satellite",
                "plant_sims.quadcopter", "plant_sims.unicycle", "plant_sims.mujoco_plant",
                "plant_sims.mujoco_objectives", "plant_sims.mujoco_kernels", "plant_sims.mujoco_perturb")),
    ("offline", ("escvs_ros.offline.*",)),
    ("analysis", ("escvs_ros.analysis.*", "escvs_ros.tuning.*", "escvs_ros.verify.*")),
    ("ros", ("escvs_ros.ros.*",)),
    ("nodes", ("escvs_ros.nodes.*", "plant_sims.nodes.*")),
    ("cli", ("escvs_ros.cli.*",)),
]
ROS_WINGS_FROM = "ros"          # this wing and those above it may use rclpy
ROS_MODULES = ("rclpy", "rosidl_runtime_py", "std_msgs", "geometry_msgs", "sensor_msgs",
               "nav_msgs", "rosgraph_msgs", "std_srvs", "diagnostic_msgs", "builtin_interfaces",
               "rcl_interfaces")


def find_wing(module: str) -> int | None:
    """Index in WINGS of the wing holding ``module`` (None: in no wing)."""
    found = []
    for i, (_, entries) in enumerate(WINGS):
        for e in entries:
            if e.endswith(".*"):
                pkg = e[:-2]
                if module == pkg or module.startswith(pkg + "."):
                    found.append(i)
            elif module == e:
                found.append(i)
    assert len(set(found)) <= 1, f"{module}: in several wings {[WINGS[i][0] for i in found]}"
    return found[0] if found else None


def wing_of(module: str) -> int:
    w = find_wing(module)
    assert w is not None, f"{module}: in no wing of docs/DESIGN.md"
    return w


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
    missing = [m for m in MODS if find_wing(m) is None]
    assert not missing, "modules in no wing of docs/DESIGN.md: " + ", ".join(missing)


@pytest.mark.parametrize("module", ["escvs_ros.stray", "escvs_ros.stray.sub", "plant_sims.stray",
                                    "plant_sims.nodesx", "escvs_ros.corex.law", "escvs_ros_extra"])
def test_a_module_outside_the_wings_is_in_none(module):
    """The wings are precise: a module the table does not list (a new file at a package's top,
    a look-alike package name) is in no wing, so test_every_module_is_in_a_wing would fail."""
    assert find_wing(module) is None


def test_each_listed_module_exists():
    """Every exact module of the table exists (no stale entry hides a renamed module)."""
    exact = [e for _, entries in WINGS for e in entries if not e.endswith(".*")]
    assert not [e for e in exact if e not in MODS], [e for e in exact if e not in MODS]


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


# ---------------------------------------------------------------------------------------------
# the test suite's own layering: shared code lives in test/support, never in a test module
TEST_DIR = REPO / "test"
#: Old helper locations kept as re-exports of a support module until their last user moves.
SHIMS: set[str] = set()


def imported_top_names(path: Path) -> set[str]:
    """Top-level names of the modules ``path`` imports (module and function level)."""
    tree = ast.parse(path.read_text(), str(path))
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(a.name.split(".")[0] for a in node.names)
        elif isinstance(node, ast.ImportFrom) and not node.level and node.module:
            names.add(node.module.split(".")[0])
    return names


def forbidden_test_imports(test_dir: Path) -> list[str]:
    """``file imports module`` for each import of a test module, conftest or another top-level
    helper of ``test_dir`` by any module there (test modules, conftest, support)."""
    forbidden = {f.stem for f in test_dir.glob("*.py")} - SHIMS
    bad = []
    for f in sorted(test_dir.rglob("*.py")):
        for name in sorted(imported_top_names(f) & forbidden):
            if name != f.stem:
                bad.append(f"{f.relative_to(test_dir)} imports {name}")
    return bad


def test_no_test_module_imports_another_test_module():
    bad = forbidden_test_imports(TEST_DIR)
    assert not bad, "shared test code belongs in test/support:\n" + "\n".join(bad)
    assert not [f.name for f in TEST_DIR.glob("*.py")
                if f.stem not in SHIMS and f.stem != "conftest" and not f.stem.startswith("test_")], \
        "helper modules belong in test/support"


def test_a_test_importing_another_is_found(tmp_path):
    (tmp_path / "conftest.py").write_text("X = 1\n")
    (tmp_path / "test_a.py").write_text("def helper():\n    return 1\n")
    (tmp_path / "test_b.py").write_text("def test_b():\n    from test_a import helper\n    assert helper()\n")
    (tmp_path / "test_c.py").write_text("from conftest import X\n")
    (tmp_path / "test_d.py").write_text("import support.params\n")
    assert forbidden_test_imports(tmp_path) == ["test_b.py imports test_a", "test_c.py imports conftest"]
