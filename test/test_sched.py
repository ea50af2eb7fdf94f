# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Real-time scheduling of a node's process (escvs_ros.util.sched, the nodes' sched_priority),
ROS-free: each case runs in a child process (the test process keeps its own policy)."""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys

import pytest

from escvs_ros.errors import ConfigError
from escvs_ros.schemas.controller import CONTROLLER_SCHEMA
from escvs_ros.schemas.injector import DELAY_SCHEMA, FAULT_SCHEMA, NOISE_SCHEMA
from escvs_ros.schemas.objective import OBJECTIVE_SCHEMA
from escvs_ros.schemas.recorder import RECORDER_SCHEMA
from escvs_ros.util.sched import set_fifo_priority
from plant_sims.nodes.node import NODE_SPECS

#: A child with one extra thread started before the call (threads that exist are set, not only
#: the caller), printing the call's result and every thread's (policy, priority).
CHILD = r"""
import json, os, resource, sys, threading
from escvs_ros.util.sched import SchedError, set_fifo_priority, thread_policies
if sys.argv[1] == "drop":
    if os.geteuid() == 0:
        os.setgid(65534); os.setuid(65534)      # no CAP_SYS_NICE any more
    resource.setrlimit(resource.RLIMIT_RTPRIO, (0, 0))
ev = threading.Event()
t = threading.Thread(target=ev.wait, daemon=True); t.start()
try:
    res = {"set": set_fifo_priority(3)}
except SchedError as exc:
    res = {"error": str(exc)}
res["policies"] = sorted(set(thread_policies().values()))
res["threads"] = len(thread_policies())
ev.set()
print(json.dumps(res))
"""


def _child(mode: str) -> dict:
    p = subprocess.run([sys.executable, "-c", CHILD, mode], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout)


def _fifo_allowed() -> bool:
    return os.geteuid() == 0 or resource.getrlimit(resource.RLIMIT_RTPRIO)[0] >= 3


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="SCHED_FIFO: Linux")
def test_fifo_sets_every_thread_or_says_why():
    res = _child("keep")
    if _fifo_allowed():
        assert res["set"] == res["threads"] >= 2, res
        assert res["policies"] == [[os.SCHED_FIFO, 3]], res
    else:
        assert "CAP_SYS_NICE" in res["error"] and "ulimit -r" in res["error"], res
        assert res["policies"] == [[os.SCHED_OTHER, 0]], res


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="SCHED_FIFO: Linux")
def test_fifo_refused_without_permission_changes_nothing():
    res = _child("drop")
    assert "SCHED_FIFO priority 3 refused" in res["error"] and "CAP_SYS_NICE" in res["error"], res
    assert res["policies"] == [[os.SCHED_OTHER, 0]], res      # nothing half set


def test_priority_range():
    for bad in (0, 100, -1):
        with pytest.raises(ValueError, match="allowed 1 .. 99"):
            set_fifo_priority(bad)


@pytest.mark.parametrize("schema", [CONTROLLER_SCHEMA, DELAY_SCHEMA, NOISE_SCHEMA, FAULT_SCHEMA,
                                    OBJECTIVE_SCHEMA, RECORDER_SCHEMA], ids=lambda s: s.node)
def test_every_node_has_sched_priority(schema):
    spec = next(s for s in schema.specs if s.name == "sched_priority")
    assert spec.default == 0 and (spec.min, spec.max) == (0, 99) and not spec.dynamic
    with pytest.raises(ConfigError, match="sched_priority.*above the maximum"):
        spec.coerce(100, node=schema.node)
    assert any(s.name == "sched_priority" for s in NODE_SPECS)          # the plant nodes
