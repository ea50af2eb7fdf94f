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
import shlex
import sys
from pathlib import Path
from types import SimpleNamespace

import pytest
import yaml
from support.harness import REPO

from escvs_ros.cli import run_launch as rl
from escvs_ros.cli.run_plan import RECORD_WINDOW, make_plan
from escvs_ros.offline.sim import Experiment, simulate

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


def test_mujoco_launch_file_and_config_names():
    from escvs_ros.schemas.files import find_config

    for name in ("quad", "satellite", "unicycle", "mujoco_quad", "mujoco_satellite", "mujoco_quad_composed"):
        assert find_config(name).name == f"{name}.yaml"
    src = (LAUNCH_DIR / "mujoco.launch.py").read_text()
    assert "'escvs.launch.py'" in src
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


# ---------------------------------------------------------------- the run behind the launch files
# (escvs_ros.cli.run_launch: plan, arguments, verdicts; launch itself is not on PyPI)


def _params(setup) -> dict:
    return {k: v["ros__parameters"] for k, v in yaml.safe_load(setup.params_file.read_text()).items()}


def test_config_argument_selects_the_plant_and_every_argument_is_used(tmp_path):
    sat = rl.launch_setup({"config": "satellite", "duration": "3"}, params_dir=tmp_path)
    assert [n.executable for n in sat.nodes] == ["controller", "satellite_sim"]
    p = _params(sat)
    assert p["satellite_sim"]["duration_s"] == 3.0 and p["satellite_sim"]["mode"] == "lockstep"
    assert p["escvs_controller"]["trigger"] == "measurement" and p["escvs_controller"]["use_sim_time"]
    chain = rl.launch_setup({"config": "quad", "delay": "0.004", "noise_std": "0.002", "noise_dist": "gaussian",
                             "seed": "7"}, params_dir=tmp_path)
    p = _params(chain)
    assert [n.name for n in chain.nodes] == ["delay_injector", "noise_injector", "escvs_controller",
                                             "quadcopter_sim"]
    assert p["delay_injector"]["delay_s"] == 0.004
    assert (p["noise_injector"]["std"], p["noise_injector"]["distribution"], p["noise_injector"]["seed"]) == \
        (0.002, "gaussian", 7)
    full = rl.launch_setup({"config": "quad", "full_chain": "true"}, params_dir=tmp_path)
    assert {"delay_injector", "noise_injector"} <= {n.name for n in full.nodes}
    rt = rl.launch_setup({"config": "quad", "mode": "realtime", "duration": "4"}, params_dir=tmp_path)
    p = _params(rt)
    assert p["quadcopter_sim"]["mode"] == "realtime" and p["quadcopter_sim"]["duration_s"] == 4.0
    assert "use_sim_time" not in p["escvs_controller"] and rt.bounded
    assert not rl.launch_setup({"config": "quad", "mode": "realtime"}, params_dir=tmp_path).bounded
    assert "200 s of simulated time" in rl.launch_setup({"config": "mujoco_satellite"}, params_dir=tmp_path).summary
    # every declared argument is read by launch_setup (none is advertised and ignored)
    src = Path(rl.__file__).read_text().split("def launch_setup", 1)[1].split("\n@dataclass", 1)[0]
    for name, _, _ in rl.LAUNCH_ARGUMENTS:
        assert f'"{name}"' in src, name
    from escvs_ros.errors import ConfigError

    # sched_priority:=N reaches every node (escvs-run --sched-priority's plan); a config's own wins
    fifo = _params(rl.launch_setup({"config": "quad", "record": "true", "bag": str(tmp_path / "b"),
                                    "sched_priority": "40"}, params_dir=tmp_path))
    assert {n: v.get("sched_priority") for n, v in fifo.items()} == dict.fromkeys(fifo, 40)
    assert "sched_priority" not in _params(rl.launch_setup({"config": "quad"}, params_dir=tmp_path))["quadcopter_sim"]
    for bad in ({"mode": "fast"}, {"storage": "zip"}, {"record": "maybe"}, {"duration": "ten"},
                {"sched_priority": "100"}, {"sched_priority": "high"}):
        with pytest.raises(ConfigError):
            rl.launch_setup({"config": "quad", **bad}, params_dir=tmp_path)


def test_record_goes_through_the_start_gate_and_credit_window_of_escvs_run(tmp_path):
    setup = rl.launch_setup({"config": "quad", "duration": "2", "record": "true", "bag": str(tmp_path / "b"),
                             "storage": "sqlite3"}, params_dir=tmp_path)
    p = _params(setup)
    assert setup.nodes[0].name == "recorder" and setup.bag_dir.parent == tmp_path / "b"
    exp = Experiment.from_files([REPO / "config" / "quad.yaml"], duration_s=2.0)
    ref = make_plan(exp, lockstep=True, record_dir=str(tmp_path / "b"), probe=False).params
    for node in ("quadcopter_sim", "escvs_controller"):
        assert p[node] == ref[node], node
    pv = p["quadcopter_sim"]
    assert pv["record_window"] == RECORD_WINDOW and pv["record_ack_topic"] == ref["quadcopter_sim"]["record_ack_topic"]
    assert pv["start_clock_subscribers"] == 2 and pv["start_j_subscribers"] == 2      # controller + recorder
    rec = p["recorder"]
    assert rec["storage"] == "sqlite3" and rec["use_sim_time"] and rec["ack_topics"] == ref["recorder"]["ack_topics"]
    assert rec["output_dir"] == str(tmp_path / "b") and rec["bag_name"] == setup.bag_dir.name


def _setup(tmp_path, **args):
    return rl.launch_setup({"config": "quad", "duration": "1", **args}, params_dir=tmp_path)


def test_verdicts_completed_failed_interrupted(tmp_path):
    run = rl.LaunchRun(_setup(tmp_path))
    v = run.on_exit("quadcopter_sim", 0, False)
    assert v.shutdown and not v.fail and "run completed" in v.message and run.outcome == "completed"
    assert run.on_exit("escvs_controller", 0, True) == rl.Verdict()       # stopped by the shutdown
    v = rl.LaunchRun(_setup(tmp_path)).on_exit("quadcopter_sim", 3, False)
    assert v.fail and "plant error (exit code 3)" in v.message and "completed" not in v.message
    v = rl.LaunchRun(_setup(tmp_path)).on_exit("quadcopter_sim", 1, False)
    assert v.fail and "code 1" in v.message
    dead = rl.LaunchRun(_setup(tmp_path))
    v = dead.on_exit("escvs_controller", -11, False)
    assert v.fail and "escvs_controller exited with code -11 before the run ended" in v.message
    assert dead.on_exit("quadcopter_sim", 0, True) == rl.Verdict()        # reported once
    # Ctrl-C: the plant stops by SIGINT with code 0 while the launch shuts down -> interrupted
    intr = rl.LaunchRun(_setup(tmp_path))
    v = intr.on_exit("quadcopter_sim", 0, True)
    assert v.fail and "INTERRUPTED" in v.message and "completed" not in v.message.replace("not completed", "")
    # an unbounded realtime run ends only by Ctrl-C: stopped, not a failure
    rt = rl.LaunchRun(_setup(tmp_path, mode="realtime", duration=""))
    v = rt.on_exit("quadcopter_sim", 0, True)
    assert not v.fail and "stopped" in v.message


def test_recorded_launch_writes_the_run_end_when_the_recorder_stops(tmp_path):
    from escvs_ros.analysis.runs import read_run_end

    for plant_rc, shutting, completed in ((0, False, True), (3, False, False), (0, True, False)):
        setup = _setup(tmp_path, record="true", bag=str(tmp_path / f"b{plant_rc}{shutting}"))
        setup.bag_dir.mkdir(parents=True)          # the recorder made it
        run = rl.LaunchRun(setup)
        run.on_exit("quadcopter_sim", plant_rc, shutting)
        assert run.on_exit("recorder", 0, True) == rl.Verdict()
        end = read_run_end(setup.bag_dir)
        assert end["completed"] is completed and end["tool"] == "ros2 launch"
        assert end["steps_expected"] == 1000 and end["plant_exit_code"] == plant_rc


def test_launch_exit_handler_raises_on_failure_and_shuts_down_on_completion(tmp_path):
    class HandlerError(RuntimeError):
        pass

    ns = _function(ESCVS, "_exit_handler", {"LogInfo": lambda msg: ("log", msg),
                                            "Shutdown": lambda reason: ("shutdown", reason),
                                            "EscvsRunError": HandlerError})
    ok = ns["_exit_handler"](rl.LaunchRun(_setup(tmp_path)), "quadcopter_sim")
    out = ok(SimpleNamespace(returncode=0), SimpleNamespace(is_shutdown=False))
    assert out[0][0] == "log" and "run completed" in out[0][1] and out[1][0] == "shutdown"
    bad = ns["_exit_handler"](rl.LaunchRun(_setup(tmp_path)), "quadcopter_sim")
    with pytest.raises(HandlerError, match="plant error"):
        bad(SimpleNamespace(returncode=3), SimpleNamespace(is_shutdown=False))
    tree = _tree(ESCVS)
    setup_fn = next(n for n in tree.body if isinstance(n, ast.FunctionDef) and n.name == "_launch_setup")
    regs = [c for c in ast.walk(setup_fn) if isinstance(c, ast.Call) and getattr(c.func, "id", "") == "OnProcessExit"]
    assert len(regs) == 1 and "for spec in setup.nodes" in ast.unparse(setup_fn)     # one per node


def test_wrappers_fix_their_config_and_pass_every_other_argument():
    for name, cfg in (("quad", "quad"), ("satellite", "satellite"), ("unicycle", "unicycle"),
                      ("mujoco_composed", "mujoco_quad_composed")):
        src = (LAUNCH_DIR / f"{name}.launch.py").read_text()
        assert f"fixed={{'config': '{cfg}'}}" in src, name
        assert (REPO / "config" / f"{cfg}.yaml").is_file()
    assert "defaults={'config': 'mujoco_quad'}" in (LAUNCH_DIR / "mujoco.launch.py").read_text()
    fn = _function(ESCVS, "launch_description", {})    # compiles; the declared set is LAUNCH_ARGUMENTS
    assert "launch_description" in fn


def _documented_examples() -> list[tuple[str, dict]]:
    out = []
    for f in sorted(LAUNCH_DIR.glob("*.launch.py")):
        for line in ast.get_docstring(_tree(f)).splitlines():
            line = line.split("#", 1)[0].strip()
            if line.startswith("ros2 launch escvs_ros "):
                words = shlex.split(line)
                args = dict(w.split(":=", 1) for w in words[4:] if ":=" in w)
                out.append((f"{f.name} {' '.join(words[4:])}", {"file": words[3], **args}))
    return out


FIXED = {"quad.launch.py": {"config": "quad"}, "satellite.launch.py": {"config": "satellite"},
         "unicycle.launch.py": {"config": "unicycle"}, "mujoco.launch.py": {"config": "mujoco_quad"},
         "mujoco_composed.launch.py": {"config": "mujoco_quad_composed", "mode": "realtime", "duration": "20"},
         "escvs.launch.py": {}}


@pytest.mark.parametrize("label, example", _documented_examples(), ids=lambda x: x if isinstance(x, str) else "")
def test_documented_examples_are_valid_and_lockstep_ones_converge(tmp_path, label, example):
    args = {**FIXED[example.pop("file")], **example}
    setup = rl.launch_setup({**args, "bag": str(tmp_path / "bags")}, params_dir=tmp_path)
    exp = setup.plan.experiment
    if not setup.lockstep or "mujoco" in exp.system:
        return                                   # real time / MuJoCo: no offline twin to run here
    res = simulate(exp, record_every=10)
    m = res.metrics()
    assert m["completed"] and m["error"] is None, (label, m["error"])
    assert m["t_10pct_s"] is not None, (label, m["J_final"], m["J0"])   # below 10 % of J0 in the run
