# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The numba cache key of the compiled loops includes the sources of the modules they call."""

from __future__ import annotations

import ast
import importlib
import pkgutil
import types
from pathlib import Path

from numba import njit
from numba.core.dispatcher import Dispatcher

from escvs_ros.core import law
from escvs_ros.offline import mujoco_loop, sim
from escvs_ros.util.jitcache import depend_on, source_hash
from plant_sims import kernels


def test_simulator_loop_cache_key_depends_on_callee_sources():
    cache = sim._closed_loop._cache
    codegen = sim._closed_loop.targetctx.codegen()
    key = cache._index_key((), codegen)
    # the loop calls the shared controller step, the law, the delay/noise and J fault models and
    # the plant kernels: an edit of any of them must reach the loop's cache entry
    assert key[1] == source_hash(sim.ls, *law.KERNEL_MODULES, sim.measmod, kernels, sim.faultmod)
    step = sim.ls.controller_step
    assert step._cache._index_key((), step.targetctx.codegen())[1] == \
        source_hash(*law.KERNEL_MODULES, sim.measmod, sim.ls.faultmod)


def _salt(dispatcher) -> str:
    return dispatcher._cache._index_key((), dispatcher.targetctx.codegen())[1]


def _law_submodules() -> list[types.ModuleType]:
    return [importlib.import_module(f"{law.__name__}.{m.name}") for m in pkgutil.iter_modules(law.__path__)]


def test_law_package_kernel_modules_are_all_in_the_cache_keys():
    """The law is a package of several files (escvs_ros/core/law/): numba invalidates a kernel's
    cache entry only when the kernel's own file changes, so each kernel and each compiled loop
    that calls one must key on every file of the package that kernels are compiled from."""
    kernel_mods = set(law.KERNEL_MODULES)
    for mod in _law_submodules():
        defined = [v for v in vars(mod).values()
                   if isinstance(v, Dispatcher) and v.py_func.__module__ == mod.__name__]
        if defined:
            assert mod in kernel_mods, f"{mod.__name__} defines kernels but is not in law.KERNEL_MODULES"
        if mod in kernel_mods:
            # what a kernel module compiles in (callees, layout constants) is a kernel module too
            for node in ast.walk(ast.parse(Path(mod.__file__).read_text())):
                if isinstance(node, ast.ImportFrom) and (node.module or "").startswith(law.__name__ + "."):
                    dep = importlib.import_module(node.module)
                    assert dep in kernel_mods, f"{mod.__name__} imports {dep.__name__}, not in KERNEL_MODULES"
        for d in defined:
            assert _salt(d) == source_hash(*law.KERNEL_MODULES), f"{mod.__name__}.{d.py_func.__name__}"
    assert law.layout in kernel_mods and law.step in kernel_mods and law.channels in kernel_mods
    # the compiled loops outside the package: the ODE plants' (single and batch), the MuJoCo one
    # and the controller step they share
    assert _salt(sim._closed_loop) == source_hash(sim.ls, *law.KERNEL_MODULES, sim.measmod, kernels, sim.faultmod)
    assert _salt(sim._closed_loop_batch) == _salt(sim._closed_loop)
    assert _salt(mujoco_loop._mujoco_closed_loop) == source_hash(
        mujoco_loop.ls, *law.KERNEL_MODULES, mujoco_loop.measmod, mujoco_loop.mk, mujoco_loop.mo,
        mujoco_loop.faultmod)


def _project_modules() -> list[types.ModuleType]:
    import escvs_ros
    import plant_sims

    mods = []
    for pkg in (escvs_ros, plant_sims):
        for m in pkgutil.walk_packages(pkg.__path__, pkg.__name__ + "."):
            if m.name.startswith("escvs_ros.nodes") or m.name.startswith("escvs_ros.ros"):
                continue            # rclpy nodes: no kernels
            try:
                mods.append(importlib.import_module(m.name))
            except ImportError:     # an optional dependency (e.g. MuJoCo) missing
                continue
    return mods


def test_every_cached_kernel_that_calls_another_module_keys_on_it():
    """A cached kernel that calls a kernel (or reads constants) of another module is compiled with
    that module's code as it was: without a key on that module's source its cache entry survives
    an edit there. (Missed once: loop_step.resume_law, cached on its own with the law's old
    STATE_SIZE, wrote past the law's state after the layout grew, and corrupted the heap.)"""
    missing = []
    for mod in _project_modules():
        for name, d in vars(mod).items():
            if not (isinstance(d, Dispatcher) and d.py_func.__module__ == mod.__name__ and d._cache is not None
                    and hasattr(d._cache, "_index_key")):
                continue
            g = d.py_func.__globals__
            foreign = [n for n in d.py_func.__code__.co_names if n in g and (
                (isinstance(g[n], types.ModuleType) and g[n].__name__.startswith(("escvs_ros.", "plant_sims.")))
                or (isinstance(g[n], Dispatcher) and g[n].py_func.__module__ != mod.__name__))]
            if not foreign:
                continue
            key = d._cache._index_key((), d.targetctx.codegen())
            if not (isinstance(key, tuple) and len(key) == 2 and isinstance(key[1], str) and len(key[1]) == 64):
                missing.append(f"{mod.__name__}.{name} (calls {', '.join(foreign)})")
    assert not missing, "cached kernels without a key on the modules they call: " + "; ".join(missing)
    step = importlib.import_module("escvs_ros.offline.loop_step")
    assert _salt(step.resume_law) == source_hash(*law.KERNEL_MODULES)
    faults = importlib.import_module("escvs_ros.core.faults")
    assert _salt(faults.fault_apply) == source_hash(faults.measmod)


def test_depend_on_changes_key_with_the_dependency(tmp_path):
    mod_a = tmp_path / "dep_a.py"
    mod_a.write_text("X = 1\n")
    dep = types.ModuleType("dep_a")
    dep.__file__ = str(mod_a)

    @njit(cache=True)
    def f(x):
        return x + 1

    codegen = f.targetctx.codegen()
    plain = f._cache._index_key((), codegen)
    depend_on(f, dep)
    k1 = f._cache._index_key((), codegen)
    mod_a.write_text("X = 2\n")
    depend_on(f, dep)
    k2 = f._cache._index_key((), codegen)
    assert k1 != plain and k1[0] == plain and k1 != k2
