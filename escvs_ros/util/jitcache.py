# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Keep numba's on-disk cache honest across modules.

numba invalidates a cached function when *its own* source file changes, but not when a
function it calls from *another* module changes: the stale machine code of the callee stays
linked into the caller's cache entry. (Seen here: after an edit of ``plant_sims/kernels.py``
the offline simulator kept the old singularity check while the plant nodes had the new one.)
:func:`depend_on` adds a hash of the callee modules' sources to the caller's cache key.
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from types import ModuleType
from typing import Any


def source_hash(*modules: ModuleType) -> str:
    """SHA-256 over the source files of ``modules``."""
    h = hashlib.sha256()
    for m in modules:
        if m.__file__ is None:
            raise ValueError(f"module {m.__name__} has no source file")
        h.update(Path(m.__file__).read_bytes())
    return h.hexdigest()


def depend_on(dispatcher: Any, *modules: ModuleType) -> Any:
    """Make a cached numba dispatcher's cache key depend on the sources of ``modules``.

    Call right after defining the function (before its first call). Returns the dispatcher.
    """
    cache = getattr(dispatcher, "_cache", None)
    if cache is None or not hasattr(cache, "_index_key"):
        return dispatcher
    salt = source_hash(*modules)
    original = cache._index_key

    def index_key(sig, codegen):  # noqa: ANN001 - numba internals
        return (original(sig, codegen), salt)

    cache._index_key = index_key
    return dispatcher
