# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The servers some tests start and stop themselves: a PostgreSQL cluster (escvs-tune's shared
storage) and a dask.distributed scheduler with worker processes (escvs-verify --scheduler).

PostgreSQL: ``initdb`` + ``postgres`` in a fresh temporary directory, listening on a Unix socket
in that directory only (no TCP port: parallel sessions cannot collide), trust authentication,
superuser ``escvs``, database ``escvs``. PostgreSQL refuses to run as root: as root, the server
runs as the ``postgres`` system user (Debian's package creates it), else as ``escvs-pg``, created
once with ``useradd --system``. The binaries are looked up on PATH, then in Debian's
``/usr/lib/postgresql/<version>/bin``; without them the test is skipped, naming the package
(``.ci/run`` installs it, so CI never skips).

Dask: ``python -m distributed.cli.dask_scheduler`` and ``...dask_worker`` (one process and one
thread per worker, no nanny: a killed worker stays dead) on 127.0.0.1 with random ports, no
dashboard, this interpreter and this checkout on PYTHONPATH.

Every process is stopped by its PID (SIGINT or SIGTERM, then SIGKILL) by ``close()``, which the
fixtures call in a finalizer, also when the test fails.
"""

from __future__ import annotations

import glob
import os
import pwd
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parent.parent.parent
#: Bounds of a server's start-up and shutdown [s] (bounds, not expected durations).
START_TIMEOUT_S, STOP_TIMEOUT_S = 60.0, 30.0
PG_SUPERUSER, PG_DATABASE = "escvs", "escvs"
PG_OS_USERS = ("postgres", "escvs-pg")
PG_MISSING = ("PostgreSQL server binaries (initdb, postgres) not found on PATH or in /usr/lib/postgresql/*/bin: "
              "install Debian's 'postgresql' package (apt-get install -y postgresql; .ci/run does)")


def pg_bindir() -> Path | None:
    """The directory of ``initdb`` and ``postgres``, or None."""
    found = shutil.which("initdb")
    if found and shutil.which("postgres", path=str(Path(found).parent)):
        return Path(found).parent
    for d in sorted(glob.glob("/usr/lib/postgresql/*/bin"), reverse=True):
        if (Path(d) / "initdb").is_file() and (Path(d) / "postgres").is_file():
            return Path(d)
    return None


def pg_os_user() -> pwd.struct_passwd | None:
    """The unprivileged user the server runs as when we are root (created if needed); None if
    we are not root (the server then runs as ourselves)."""
    if os.geteuid() != 0:
        return None
    for name in PG_OS_USERS:
        try:
            return pwd.getpwnam(name)
        except KeyError:
            continue
    subprocess.run(["useradd", "--system", "--no-create-home", "--shell", "/usr/sbin/nologin", PG_OS_USERS[-1]],
                   check=True, capture_output=True)
    return pwd.getpwnam(PG_OS_USERS[-1])


def _stop(p: subprocess.Popen, sig: int) -> None:
    """Stop ``p`` by its PID: ``sig``, then SIGKILL after :data:`STOP_TIMEOUT_S`."""
    if p.poll() is not None:
        return
    try:
        os.kill(p.pid, sig)
        p.wait(timeout=STOP_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        os.kill(p.pid, signal.SIGKILL)
        p.wait(timeout=STOP_TIMEOUT_S)
    except ProcessLookupError:
        p.wait(timeout=STOP_TIMEOUT_S)


class PostgresServer:
    """A throwaway PostgreSQL cluster (see the module docstring). ``start()`` / ``stop()`` may be
    called again (a server restart on the same data); ``close()`` stops it and removes it all."""

    def __init__(self, bindir: Path) -> None:
        self.bindir = bindir
        self.user = pg_os_user()
        # short (a socket path has ~100 bytes); as root in /tmp, which the server's user can enter
        # (a TMPDIR under /root could not be)
        self.root = Path(tempfile.mkdtemp(prefix="escvs_pg_", dir="/tmp" if self.user is not None else None))
        if self.user is not None:
            os.chown(self.root, self.user.pw_uid, self.user.pw_gid)
        self.data = self.root / "data"
        self.log = self.root / "postgres.log"
        self.proc: subprocess.Popen | None = None
        self._run([str(bindir / "initdb"), "-D", str(self.data), "-U", PG_SUPERUSER, "--auth=trust",
                   "-E", "UTF8", "--no-sync"])

    def _as_user(self) -> dict[str, Any]:
        if self.user is None:
            return {}
        return {"user": self.user.pw_uid, "group": self.user.pw_gid, "extra_groups": []}

    def _run(self, cmd: list[str]) -> None:
        r = subprocess.run(cmd, cwd=self.root, capture_output=True, text=True, timeout=START_TIMEOUT_S,
                           **self._as_user())
        if r.returncode != 0:
            raise RuntimeError(f"{' '.join(cmd)} failed ({r.returncode}): {r.stderr.strip()[-2000:]}")

    @property
    def socket_dir(self) -> Path:
        return self.root

    def url(self, database: str = PG_DATABASE) -> str:
        """SQLAlchemy URL of ``database`` (psycopg 3 driver, over the Unix socket)."""
        return f"postgresql+psycopg://{PG_SUPERUSER}@/{database}?host={self.socket_dir}"

    def _connect(self, database: str):
        import psycopg

        return psycopg.connect(host=str(self.socket_dir), user=PG_SUPERUSER, dbname=database, autocommit=True,
                               connect_timeout=5)

    def start(self) -> PostgresServer:
        """Start the server and wait until it accepts connections (creates the database once)."""
        import psycopg

        assert self.proc is None or self.proc.poll() is not None
        with open(self.log, "ab") as log:
            self.proc = subprocess.Popen(
                [str(self.bindir / "postgres"), "-D", str(self.data), "-k", str(self.socket_dir),
                 "-c", "listen_addresses=", "-c", "fsync=off", "-c", "synchronous_commit=off",
                 "-c", "full_page_writes=off"],
                cwd=self.root, stdout=log, stderr=subprocess.STDOUT, **self._as_user())
        deadline = time.monotonic() + START_TIMEOUT_S
        while True:
            if self.proc.poll() is not None:
                raise RuntimeError(f"postgres exited ({self.proc.returncode}) at start-up:\n{self.log_text()}")
            try:
                with self._connect("postgres") as con:
                    if not con.execute("SELECT 1 FROM pg_database WHERE datname = %s", (PG_DATABASE,)).fetchone():
                        con.execute(f"CREATE DATABASE {PG_DATABASE}")
                return self
            except psycopg.OperationalError:
                if time.monotonic() > deadline:
                    raise RuntimeError(f"postgres not ready in {START_TIMEOUT_S:g} s:\n{self.log_text()}") from None
                time.sleep(0.05)

    def stop(self) -> None:
        """Fast shutdown (SIGINT: open sessions are cut), SIGKILL if it hangs; by PID."""
        if self.proc is not None:
            _stop(self.proc, signal.SIGINT)

    def log_text(self) -> str:
        return self.log.read_text(errors="replace")[-3000:] if self.log.exists() else ""

    def close(self) -> None:
        """Stop the server and remove its directory."""
        try:
            self.stop()
        finally:
            shutil.rmtree(self.root, ignore_errors=True)


def child_env(extra: Mapping[str, str] | None = None) -> dict[str, str]:
    """Environment of a Python child that imports this checkout's escvs_ros."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(REPO), env.get("PYTHONPATH", "")) if p)
    env.update(extra or {})
    return env


class DaskCluster:
    """A dask.distributed scheduler and ``n_workers`` single-threaded worker processes."""

    def __init__(self, n_workers: int) -> None:
        self.root = Path(tempfile.mkdtemp(prefix="escvs_dask_"))
        self.scheduler_file = self.root / "scheduler.json"
        self.procs: list[subprocess.Popen] = []
        self.workers: dict[str, subprocess.Popen] = {}      # worker name -> process
        self.address = ""
        try:
            self._start(n_workers)
        except BaseException:
            self.close()
            raise

    def _spawn(self, args: list[str], name: str) -> subprocess.Popen:
        log = open(self.root / f"{name}.log", "wb")
        try:
            p = subprocess.Popen([sys.executable, "-m", *args], cwd=self.root, env=child_env(),
                                 stdout=log, stderr=subprocess.STDOUT)
        finally:
            log.close()
        self.procs.append(p)
        return p

    def _start(self, n_workers: int) -> None:
        import json

        from distributed import Client

        sched = self._spawn(["distributed.cli.dask_scheduler", "--host", "127.0.0.1", "--port", "0",
                             "--no-dashboard", "--scheduler-file", str(self.scheduler_file)], "scheduler")
        deadline = time.monotonic() + START_TIMEOUT_S
        while not self.address:
            if sched.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f"dask scheduler did not start:\n{self.log_text('scheduler')}")
            try:
                self.address = json.loads(self.scheduler_file.read_text())["address"]
            except (OSError, ValueError, KeyError):
                time.sleep(0.05)
        for i in range(n_workers):
            name = f"w{i}"
            self.workers[name] = self._spawn(
                ["distributed.cli.dask_worker", self.address, "--name", name, "--nthreads", "1", "--no-nanny",
                 "--host", "127.0.0.1", "--no-dashboard", "--local-directory", str(self.root / name)], name)
        with Client(self.address, timeout=START_TIMEOUT_S, set_as_default=False) as c:
            c.wait_for_workers(n_workers, timeout=START_TIMEOUT_S)

    def log_text(self, name: str) -> str:
        p = self.root / f"{name}.log"
        return p.read_text(errors="replace")[-3000:] if p.exists() else ""

    def kill(self, name: str) -> None:
        """SIGKILL worker ``name`` (by its PID) and reap it."""
        p = self.workers[name]
        os.kill(p.pid, signal.SIGKILL)
        p.wait(timeout=STOP_TIMEOUT_S)

    def close(self) -> None:
        """Stop the workers, then the scheduler (SIGTERM, then SIGKILL), and remove the directory."""
        try:
            for p in reversed(self.procs):
                _stop(p, signal.SIGTERM)
        finally:
            shutil.rmtree(self.root, ignore_errors=True)
