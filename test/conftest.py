# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The fixtures of the suite; their machinery lives in the ``test/support`` package.

Importing :mod:`support.harness` sets the session's ROS environment (LOCALHOST discovery, one
ROS_DOMAIN_ID per test process: the environment's, else 57, plus a block per pytest-xdist
worker; a temporary ROS_LOG_DIR; the venv as
ament prefix; the Fast DDS profile) before any rclpy.init in this process. On top of the
domain, each test gets its own ROS namespace (fixture ``ros_ns``): nodes are started with
``-r __ns:=<ns>`` and ``-r /clock:=<ns>/clock``, the probe lives in the same namespace, so
leftovers of another test can never feed a test.

Fixtures
    ``ros_env``   -- ``ros_env(domain_id=None) -> dict``: environment for a child process.
    ``spawn``     -- :class:`support.harness.ProcessHarness`: ``spawn(args, env=None) -> Popen``;
                     every process it started is stopped at teardown (SIGINT, then SIGTERM, then
                     SIGKILL, by PID), also when the test fails. ``spawn.node(module, *ros_args)``
                     and ``spawn.plant(system, *ros_args)`` build the node command lines;
                     ``spawn.ns_params(path)`` rewrites a params file's ``name:`` keys to
                     ``/**/name:`` so that they apply inside the test's namespace.
    ``ros_probe`` -- :class:`support.harness.RosProbe`: a node in the test process (own rclpy
                     Context) with publish/subscribe helpers, ``spin_until(cond, timeout)``,
                     ``wait_matched`` and ``call`` (spin_once loops only, never spin()).
    ``params_file`` -- ``params_file(node_name, params, name=None) -> Path`` writes a params YAML.
    ``postgres``  -- :class:`support.servers.PostgresServer`: a started throwaway PostgreSQL
                     server (``.url()``: its SQLAlchemy URL; ``stop()``/``start()``: a restart);
                     skipped, naming the package, where PostgreSQL is not installed.
    ``dask_cluster`` -- :class:`support.servers.DaskCluster`: a dask scheduler (``.address``) and
                     two worker processes (``.kill(name)``: SIGKILL one).
    Both are stopped by PID and removed at teardown, also when the test fails.

Other shared pieces (import them from ``support``, never from another test module): the
quadcopter's parameters (:mod:`support.params`), the J feeder (:mod:`support.feed`), the
escvs-run wrapper (:mod:`support.escvs`), the controller's names (:mod:`support.controller`),
the safety helpers (:mod:`support.safety`), the lockstep loop (:mod:`support.lockstep`) and
synthetic bags (:mod:`support.bags`).
"""

from __future__ import annotations

import itertools
import os
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import Any

import pytest
from support.harness import ProcessHarness, RosProbe, make_ros_env
from support.params import write_params
from support.servers import PG_MISSING, DaskCluster, PostgresServer, pg_bindir


@pytest.fixture(scope="session")
def ros_env() -> Callable[..., dict[str, str]]:
    """``ros_env(domain_id=None) -> dict``: environment for ROS child processes."""
    return make_ros_env


_NS_COUNTER = itertools.count()


@pytest.fixture
def ros_ns() -> str:
    """A ROS namespace unique to this test (and this test process)."""
    return f"/escvs_t{os.getpid()}_{next(_NS_COUNTER)}"


@pytest.fixture
def spawn(tmp_path: Path, ros_ns: str) -> Iterable[ProcessHarness]:
    """Process harness of this test; stops every process it started at teardown."""
    h = ProcessHarness(tmp_path, ros_ns, make_ros_env())
    try:
        yield h
    finally:
        h.cleanup()


@pytest.fixture
def params_file(tmp_path: Path) -> Callable[..., Path]:
    """``params_file(node_name, params, name=None) -> Path``: write a ROS params YAML file.

    The section key is ``/**/<node_name>`` so that it applies in the test's namespace (a plain
    ``node_name:`` key only matches a node in the root namespace).
    """
    def write(node_name: str, params: Mapping[str, Any], name: str | None = None) -> Path:
        return write_params(tmp_path / (name or f"{node_name}.params.yaml"), {node_name: params})

    return write


@pytest.fixture
def ros_probe(ros_ns: str) -> Iterable[RosProbe]:
    """A probe node in this test's namespace (own Context, session domain)."""
    probe = RosProbe(ros_ns)
    try:
        yield probe
    finally:
        probe.close()


@pytest.fixture
def postgres() -> Iterable[PostgresServer]:
    """A started PostgreSQL server of this test (see :mod:`support.servers`)."""
    bindir = pg_bindir()
    if bindir is None:
        pytest.skip(PG_MISSING)
    server = PostgresServer(bindir)
    try:
        yield server.start()
    finally:
        server.close()


@pytest.fixture
def dask_cluster() -> Iterable[DaskCluster]:
    """A dask scheduler and two worker processes of this test (see :mod:`support.servers`)."""
    cluster = DaskCluster(2)
    try:
        yield cluster
    finally:
        cluster.close()
