# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Launch files: registration in the venv's ament index, package-relative lookup, and the
structure of the launch descriptions.

``launch``/``launch_ros``/``ros2cli`` are not on PyPI, so ``ros2 launch`` itself cannot run
here. What is tested instead:

* the venv registration made by ``make setup`` (``share/escvs_ros/{config,launch,models}`` real
  directories with one link per file), found through ``ament_index_python`` and through the
  same os.walk search that ``ros2 launch <package> <file>`` does (which does not enter
  symlinked directories: the old directory link is shown to fail);
* the launch files' structure: imported when ``launch`` is importable, else statically (AST),
  and the plant-exit handler (``_on_plant_exit``) executed with recording stand-ins for
  ``LogInfo``/``Shutdown``.
"""

from __future__ import annotations

import ast
import importlib
import importlib.util
import os
import sys
from pathlib import Path
from types import SimpleNamespace

import pytest
from support.harness import REPO

LAUNCH_DIR = REPO / "launch"
ESCVS = LAUNCH_DIR / "escvs.launch.py"


def find_in_share(share: Path, file_name: str) -> list[str]:
    """The files named ``file_name`` under ``share``, searched like ``ros2 launch <pkg> <file>``
    (os.walk of the package's share directory, symlinked directories not followed)."""
    return [os.path.join(root, n) for root, _dirs, files in os.walk(share) for n in files if n == file_name]


def _share() -> Path:
    from ament_index_python.packages import get_package_share_directory

    return Path(get_package_share_directory("escvs_ros"))


def _venv_registered() -> bool:
    try:
        return _share().resolve().is_relative_to(Path(sys.prefix).resolve())
    except Exception:  # noqa: BLE001
        return False


@pytest.mark.skipif(not _venv_registered(), reason="escvs_ros not registered in this venv (make setup)")
def test_every_launch_config_and_model_file_is_found_package_relative():
    share = _share()
    for d in ("config", "launch", "models"):
        assert (share / d).is_dir() and not (share / d).is_symlink(), d
    wanted = ([f.name for f in LAUNCH_DIR.glob("*.launch.py")] + [f.name for f in (REPO / "config").glob("*.yaml")]
              + [f.name for f in (REPO / "plant_sims" / "models").glob("*.xml")])
    assert "quad.launch.py" in wanted and "mujoco.launch.py" in wanted and "mujoco_quad.yaml" in wanted
    for name in wanted:
        hits = find_in_share(share, name)
        assert len(hits) == 1, (name, hits)
        assert Path(hits[0]).resolve().read_bytes() == next(REPO.rglob(name)).read_bytes()
    # the config lookup of the launch files and of escvs_ros.schemas.files.find_config
    from escvs_ros.schemas.files import find_config

    assert find_config("mujoco_quad").resolve() == (REPO / "config" / "mujoco_quad.yaml").resolve()


def test_a_symlinked_launch_directory_is_not_found(tmp_path):
    """The old registration (share/escvs_ros/launch -> source launch/) fails the package lookup."""
    share = tmp_path / "share" / "escvs_ros"
    share.mkdir(parents=True)
    (share / "launch").symlink_to(LAUNCH_DIR, target_is_directory=True)
    assert find_in_share(share, "quad.launch.py") == []


def _tree(path: Path) -> ast.Module:
    return ast.parse(path.read_text(), filename=str(path))


def _function(path: Path, name: str, ns: dict) -> dict:
    fn = next(n for n in _tree(path).body if isinstance(n, ast.FunctionDef) and n.name == name)
    exec(compile(ast.Module(body=[fn], type_ignores=[]), str(path), "exec"), ns)
    return ns


def test_lockstep_launch_shuts_down_when_the_plant_exits():
    src = ESCVS.read_text()
    tree = _tree(ESCVS)
    # RegisterEventHandler(OnProcessExit(target_action=plant_node, on_exit=_on_plant_exit)) in
    # _launch_setup, under a lockstep-with-duration condition
    setup = next(n for n in tree.body if isinstance(n, ast.FunctionDef) and n.name == "_launch_setup")
    regs = [c for c in ast.walk(setup)
            if isinstance(c, ast.Call) and getattr(c.func, "id", "") == "RegisterEventHandler"]
    assert len(regs) == 1
    inner = regs[0].args[0]
    assert getattr(inner.func, "id", "") == "OnProcessExit"
    kw = {k.arg: ast.unparse(k.value) for k in inner.keywords}
    assert kw == {"target_action": "plant_node", "on_exit": "_on_plant_exit"}
    guard = next(n for n in ast.walk(setup) if isinstance(n, ast.If) and regs[0] in list(ast.walk(n)))
    assert "lockstep" in ast.unparse(guard.test) and "_lockstep_duration" in ast.unparse(guard.test)
    assert "from launch.event_handlers import OnProcessExit" in src
    assert "Shutdown" in src.split("from launch.actions import", 1)[1].splitlines()[0]

    # the handler: log + Shutdown, for a completed run and for a plant error
    ns = _function(ESCVS, "_on_plant_exit", {"LogInfo": lambda msg: ("log", msg),
                                             "Shutdown": lambda reason: ("shutdown", reason)})
    done = ns["_on_plant_exit"](SimpleNamespace(returncode=0), None)
    assert done[0][0] == "log" and "run completed" in done[0][1]
    assert done[-1] == ("shutdown", "lockstep plant exited (0)")
    err = ns["_on_plant_exit"](SimpleNamespace(returncode=3), None)
    assert "code 3" in err[0][1] and err[-1][0] == "shutdown"
    dur = _function(ESCVS, "_lockstep_duration", {})["_lockstep_duration"]
    assert dur("5", {"duration_s": 200.0}) == 5.0
    assert dur("", {"duration_s": 200.0}) == 200.0
    assert dur("", {}) == 0.0


def test_mujoco_launch_file_and_config_names():
    tree = _tree(ESCVS)
    names = next(n for n in tree.body
                 if isinstance(n, ast.Assign) and getattr(n.targets[0], "id", "") == "CONFIG_NAMES")
    table = ast.literal_eval(names.value)
    for v in table.values():
        assert (REPO / "config" / v).is_file(), v
    assert table["mujoco_quad"] == "mujoco_quad.yaml"
    src = (LAUNCH_DIR / "mujoco.launch.py").read_text()
    assert "default_value='mujoco_quad'" in src and "'escvs.launch.py'" in src
    compile(src, "mujoco.launch.py", "exec")


def upstream_package(name: str, attribute: str) -> bool:
    """True if ``name`` is the installed ROS package (it has ``attribute``), not the repo's own
    folder of that name: ``launch/`` here has no ``__init__.py``, so with the repo on sys.path
    ``find_spec("launch")`` finds it as a namespace package (origin None)."""
    try:
        spec = importlib.util.find_spec(name)
    except (ImportError, ValueError):
        return False
    if spec is None or spec.origin in (None, "namespace"):
        return False
    if Path(spec.origin).resolve().is_relative_to(REPO.resolve()):
        return False
    try:
        mod = importlib.import_module(name)
    except Exception:  # noqa: BLE001 - a broken install is not an install
        return False
    return hasattr(mod, attribute)


def launch_available() -> bool:
    """The upstream ``launch`` and ``launch_ros`` packages are installed (not on PyPI)."""
    return upstream_package("launch", "LaunchDescription") and upstream_package("launch_ros", "actions")


def test_launch_check_is_not_fooled_by_the_repo_folder(tmp_path, monkeypatch):
    """The repo's ``launch/`` folder is found by ``find_spec("launch")`` but is not the package;
    a real package (origin outside the repo, with the attribute) is."""
    assert upstream_package("launch_files_of_no_one", "LaunchDescription") is False
    monkeypatch.syspath_prepend(str(REPO))
    for mod in [m for m in sys.modules if m == "launch" or m.startswith("launch.")]:
        monkeypatch.delitem(sys.modules, mod)
    spec = importlib.util.find_spec("launch")
    if spec is not None and spec.origin in (None, "namespace"):      # no upstream launch installed
        assert LAUNCH_DIR.resolve() in {Path(p).resolve() for p in spec.submodule_search_locations}
        assert upstream_package("launch", "LaunchDescription") is False
    fake = tmp_path / "site" / "fake_launch_pkg"
    fake.mkdir(parents=True)
    (fake / "__init__.py").write_text("class LaunchDescription:\n    pass\n")
    monkeypatch.syspath_prepend(str(tmp_path / "site"))
    importlib.invalidate_caches()
    assert upstream_package("fake_launch_pkg", "LaunchDescription") is True
    assert upstream_package("fake_launch_pkg", "NoSuchThing") is False


@pytest.mark.skipif(not launch_available(), reason="launch / launch_ros are not installed (not on PyPI)")
def test_launch_descriptions_import():  # pragma: no cover - needs a full ROS 2 install
    for f in sorted(LAUNCH_DIR.glob("*.launch.py")):
        spec = importlib.util.spec_from_file_location(f.stem.replace(".", "_"), f)
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        assert mod.generate_launch_description() is not None
