# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The Optuna storage of ``escvs-tune``: opening it, its heartbeat, and riding out a server
that goes away.

Every study is stored in an RDB storage (SQLite file by default; PostgreSQL or MySQL through
SQLAlchemy for several machines). The storage records a heartbeat of each running trial every
``heartbeat_s``; a trial whose heartbeat is older than ``grace_s`` (its worker was killed, its
machine lost) is marked FAIL by the next worker that looks (Optuna's ``fail_stale_trials``),
and :class:`optuna.storages.RetryHeartbeatStaleTrialCallback` enqueues it again with the same
parameters (at most :data:`MAX_RETRY` times), so no trial is lost to a dead worker.

A worker that loses the server mid-study (:class:`StorageGuard`) retries with exponential
backoff (1 s doubling to 30 s) for at most ``patience_s`` seconds of outage, printing one line
when the outage starts and one when it ends; past that it stops with one line (an
:class:`~escvs_ros.errors.EscVsError`, exit 3), never a traceback. A storage that cannot be
opened at start-up (wrong URL, password, server down) is a one-line ConfigError at once.
"""

from __future__ import annotations

import datetime
import logging
import sys
import threading
import time
import warnings
from collections.abc import Callable
from typing import Any, TypeVar

from escvs_ros.errors import ConfigError, EscVsError

#: Defaults of ``--heartbeat`` and ``--grace`` [s] (Optuna takes whole seconds).
HEARTBEAT_S, GRACE_S = 10, 60
#: Default of ``--storage-patience`` [s]: how long a worker rides out a lost server.
PATIENCE_S = 300.0
#: A trial whose worker died is re-run at most this many times.
MAX_RETRY = 3
BACKOFF_FIRST_S, BACKOFF_MAX_S = 1.0, 30.0
#: Attempts to open a storage whose tables another worker is creating at the same moment.
CREATE_ATTEMPTS = 4
#: libpq's connect timeout on a PostgreSQL URL [s].
CONNECT_TIMEOUT_S = 10

T = TypeVar("T")


def redact(url: str) -> str:
    """``url`` with its password replaced by ``***`` (for messages)."""
    try:
        from sqlalchemy.engine import make_url

        return make_url(url).render_as_string(hide_password=True)
    except Exception:  # noqa: BLE001 - a URL SQLAlchemy cannot parse is shown as given
        return url


def _chain(exc: BaseException) -> list[BaseException]:
    out: list[BaseException] = []
    e: BaseException | None = exc
    while e is not None and e not in out:
        out.append(e)
        e = e.__cause__ or e.__context__
    return out


def storage_error(exc: BaseException) -> BaseException | None:
    """The storage (database) error behind ``exc`` (itself, or its cause or context), else None.

    Optuna wraps SQLAlchemy's errors in ``StorageInternalError``; an error while Optuna handles
    one (e.g. telling a trial's state while the server is gone) can hide it in its context."""
    import optuna
    from sqlalchemy.exc import DBAPIError, OperationalError

    for e in _chain(exc):
        if isinstance(e, (OperationalError, DBAPIError, optuna.exceptions.StorageInternalError)):
            return e
    return None


def describe(exc: BaseException) -> str:
    """One line naming a storage error: the driver's own message, first line."""
    for e in reversed(_chain(exc)):
        text = str(e).strip().splitlines()
        if text and not text[0].startswith("(Background on this error"):
            first = text[0]
            if first.startswith("(") and ")" in first:        # SQLAlchemy's "(psycopg.OperationalError) ..."
                first = first.split(")", 1)[1].strip()
            return f"{type(e).__name__}: {first}"
    return type(exc).__name__


def storage_for(url: str, *, heartbeat_s: int | None = HEARTBEAT_S, grace_s: int | None = GRACE_S):
    """Optuna RDB storage for ``url`` with the heartbeat (``heartbeat_s`` None: off) and the retry
    of stale trials. SQLite gets a generous lock timeout for parallel workers; a server URL gets
    ``pool_pre_ping`` (a connection that died with a server restart is replaced, not used).

    Raises:
        ConfigError: the storage cannot be opened (one line, password hidden).
    """
    import optuna

    kw: dict[str, Any] = {"pool_pre_ping": True}
    if url.startswith("sqlite"):
        kw = {"connect_args": {"timeout": 120}}
    elif url.startswith("postgresql"):
        kw["connect_args"] = {"connect_timeout": CONNECT_TIMEOUT_S}    # a lost machine: no endless connect
    from sqlalchemy.exc import IntegrityError, ProgrammingError

    for attempt in range(CREATE_ATTEMPTS):
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
                hb: dict[str, Any] = {}
                if heartbeat_s is not None:
                    hb = {"heartbeat_interval": int(heartbeat_s), "grace_period": int(grace_s or 2 * heartbeat_s),
                          "heartbeat_stale_trial_callback":
                              optuna.storages.RetryHeartbeatStaleTrialCallback(max_retry=MAX_RETRY)}
                return optuna.storages.RDBStorage(url, engine_kwargs=kw, **hb)
        except (IntegrityError, ProgrammingError) as exc:
            # workers started at once on an empty database race to create Optuna's tables: the
            # loser's CREATE fails ("already exists"); opening again finds them
            if attempt + 1 == CREATE_ATTEMPTS:
                raise ConfigError(f"--storage '{redact(url)}': cannot open: {describe(exc)}",
                                  parameter="storage") from None
            time.sleep(0.5 * (attempt + 1))
        except Exception as exc:  # noqa: BLE001 - any SQLAlchemy/driver error becomes one line
            raise ConfigError(f"--storage '{redact(url)}': cannot open: {describe(exc)}",
                              parameter="storage") from None
    raise AssertionError("unreachable")


def fail_stale(study) -> None:
    """Optuna's ``fail_stale_trials`` (fail the trials of dead workers and enqueue their retries),
    without its ExperimentalWarning, and the same for the orphans Optuna never finds stale
    (:func:`orphan_trial_ids`)."""
    import optuna

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        optuna.storages.fail_stale_trials(study)
        fail_orphans(study)


def orphan_trial_ids(study, *, now: datetime.datetime | None = None) -> list[int]:
    """RUNNING trials that never recorded a heartbeat and started more than the grace period ago.

    Optuna fails a running trial as stale only from its heartbeat row; a trial whose worker lost
    the server (or died) between creating it and its first heartbeat has none and would hold its
    place forever (a worker with --until-complete then waits for it without end: seen once in a
    fresh-clone run of the server-restart test). The first heartbeat is written as the trial
    starts, so a trial without one after ``grace_s`` is an orphan. Times are the workers'
    ``datetime_start`` clocks (Optuna's own), compared with this worker's: keep the machines'
    clocks within the grace period. [] without an RDB storage or a heartbeat."""
    import optuna

    storage = getattr(study._storage, "_backend", study._storage)
    if not isinstance(storage, optuna.storages.RDBStorage) or storage.heartbeat_interval is None:
        return []
    grace = storage.grace_period if storage.grace_period is not None else 2 * storage.heartbeat_interval
    limit = (now or datetime.datetime.now()) - datetime.timedelta(seconds=grace)
    running = [t for t in study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.RUNNING,))
               if t.datetime_start is not None and t.datetime_start < limit]
    if not running:
        return []
    from optuna.storages._rdb import models

    ids = [t._trial_id for t in running]
    session = storage.scoped_session()
    try:
        beating = {r[0] for r in session.query(models.TrialHeartbeatModel.trial_id)
                   .filter(models.TrialHeartbeatModel.trial_id.in_(ids)).all()}
    finally:
        storage.scoped_session.remove()
    return [i for i in ids if i not in beating]


def fail_orphans(study, *, now: datetime.datetime | None = None) -> list[int]:
    """Fail the :func:`orphan_trial_ids` and enqueue their retries as for a stale trial; the ids."""
    import copy

    import optuna

    failed = []
    for tid in orphan_trial_ids(study, now=now):
        try:
            if study._storage.set_trial_state_values(tid, state=optuna.trial.TrialState.FAIL):
                failed.append(tid)
        except optuna.exceptions.UpdateFinishedTrialError:
            pass                      # another worker failed it first
    retry = study._storage.get_heartbeat_stale_trial_callback() if failed else None
    for tid in failed:
        if retry is not None:
            retry(study, copy.deepcopy(study._storage.get_trial(tid)))
    return failed


class StorageGuard:
    """Runs storage work, riding out an outage of the server for at most ``patience_s``.

    ``call(fn)`` returns ``fn()``; on a storage error it waits (1 s, doubling, at most 30 s) and
    calls ``fn`` again, until the outage (time since the first failure of this outage) exceeds
    ``patience_s``: then EscVsError. ``fn`` must be safe to call again (a trial cut short by the
    outage is left RUNNING; its heartbeat stops, so it is failed and retried by the study)."""

    def __init__(self, url: str, patience_s: float = PATIENCE_S, *, prefix: str = "escvs-tune",
                 log: Callable[[str], None] | None = None, sleep: Callable[[float], None] = time.sleep) -> None:
        self.url = redact(url)
        self.patience_s = float(patience_s)
        self.prefix = prefix
        self.log = log or (lambda s: print(s, file=sys.stderr, flush=True))
        self.sleep = sleep
        self.since: float | None = None
        self.n_outages = 0

    def call(self, fn: Callable[[], T]) -> T:
        """``fn()``, retried through a storage outage (see the class)."""
        delay = BACKOFF_FIRST_S
        while True:
            try:
                out = fn()
            except Exception as exc:
                err = storage_error(exc)
                if err is None:
                    raise
                now = time.monotonic()
                if self.since is None:
                    self.since = now
                    self.n_outages += 1
                    self.log(f"{self.prefix}: storage {self.url} unreachable ({describe(err)}); "
                             f"retrying for up to {self.patience_s:g} s")
                lost = now - self.since
                if lost >= self.patience_s:
                    raise EscVsError(f"storage {self.url} unreachable for {lost:.0f} s (--storage-patience "
                                     f"{self.patience_s:g}): {describe(err)}; the finished trials are in the "
                                     "study, run the same command to continue") from None
                self.sleep(min(delay, self.patience_s - lost))
                delay = min(2.0 * delay, BACKOFF_MAX_S)
                continue
            if self.since is not None:
                self.log(f"{self.prefix}: storage {self.url} back after {time.monotonic() - self.since:.0f} s; "
                         "continuing")
                self.since = None
            return out


class _NoStorageTracebacks(logging.Filter):
    """Drops the traceback of a log record caused by a storage error, and Optuna's own multi-line
    warning about one (the guard reports the outage in one line)."""

    def filter(self, record: logging.LogRecord) -> bool:
        if str(record.msg).startswith("Caught an error from sqlalchemy"):
            return False
        if record.exc_info and record.exc_info[1] is not None and storage_error(record.exc_info[1]) is not None:
            record.exc_info, record.exc_text = None, None
        return True


def quiet_storage_errors() -> None:
    """In a worker: Optuna's log and the heartbeat thread print no traceback for storage errors.

    The heartbeat thread dies on a lost server (its trial then goes stale and is retried); the
    worker's own loop (:class:`StorageGuard`) reports the outage in one line."""
    root = logging.getLogger("optuna")
    for h in root.handlers:          # a logger's own filters do not see its children's records
        if not any(isinstance(f, _NoStorageTracebacks) for f in h.filters):
            h.addFilter(_NoStorageTracebacks())
    previous = threading.excepthook

    def hook(args: threading.ExceptHookArgs) -> None:
        if args.exc_value is not None and storage_error(args.exc_value) is not None:
            return
        previous(args)

    threading.excepthook = hook
