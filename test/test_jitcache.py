# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The numba cache key of the compiled loops includes the sources of the modules they call."""

from __future__ import annotations

import types

from numba import njit

from escvs_ros.core import law
from escvs_ros.offline import sim
from escvs_ros.util.jitcache import depend_on, source_hash
from plant_sims import kernels


def test_simulator_loop_cache_key_depends_on_callee_sources():
    cache = sim._closed_loop._cache
    codegen = sim._closed_loop.targetctx.codegen()
    key = cache._index_key((), codegen)
    # the loop calls the shared controller step, the law, the delay/noise and J fault models and
    # the plant kernels: an edit of any of them must reach the loop's cache entry
    assert key[1] == source_hash(sim.ls, law, sim.measmod, kernels, sim.faultmod)
    step = sim.ls.controller_step
    assert step._cache._index_key((), step.targetctx.codegen())[1] == \
        source_hash(law, sim.measmod, sim.ls.faultmod)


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
