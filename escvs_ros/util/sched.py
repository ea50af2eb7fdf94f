# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Real-time scheduling of a node's process (Linux ``SCHED_FIFO``), ROS-free.

On a loaded machine a node on the default policy waits for a core behind every other runnable
process: measured here (docs/faults.md, one busy-loop process on a 2-core machine), the
controller's 1 kHz tick was later than 5 ms 36 times a minute and the plant applied a command
older than 5 ms 16 times a minute; with the nodes on ``SCHED_FIFO`` none was. This is what
ros2_control's controller manager does for its update thread (its ``thread_priority``), done
here for every thread of the process (the executor's and the middleware's: a J or a command
waits in a DDS receive thread before the executor sees it).

:func:`set_fifo_priority` sets every thread of a process that exists now; threads created
later inherit the policy of the thread that creates them. It needs ``CAP_SYS_NICE`` (root) or
an ``RLIMIT_RTPRIO`` of at least the priority (``ulimit -r``, ``rtprio`` in
``/etc/security/limits.conf``); without it :class:`SchedError` says so and nothing changes.
"""

from __future__ import annotations

import os
import sys

#: Highest SCHED_FIFO priority on Linux.
MAX_PRIORITY = 99


class SchedError(OSError):
    """The scheduling policy could not be set (the text says why, and what would allow it)."""


def _tids(pid: int) -> list[int]:
    try:
        return sorted(int(t) for t in os.listdir(f"/proc/{pid}/task"))
    except FileNotFoundError:
        raise SchedError(f"no /proc/{pid}/task: process {pid} is gone or this is not Linux") from None


def set_fifo_priority(priority: int, *, pid: int | None = None) -> int:
    """Put every thread of process ``pid`` (default: this one) on ``SCHED_FIFO`` at ``priority``.

    Args:
        priority: 1 .. :data:`MAX_PRIORITY` (higher runs first); 0 is not a FIFO priority.
        pid: the process (Linux thread ids from ``/proc/<pid>/task``).

    Returns:
        The number of threads set.

    Raises:
        ValueError: ``priority`` out of range.
        SchedError: not Linux, or the policy was refused (no permission, no RT budget); the
            threads set before the refusal are put back on the default policy.
    """
    if not 1 <= int(priority) <= MAX_PRIORITY:
        raise ValueError(f"SCHED_FIFO priority {priority}: allowed 1 .. {MAX_PRIORITY}")
    if not sys.platform.startswith("linux") or not hasattr(os, "sched_setscheduler"):
        raise SchedError(f"SCHED_FIFO is not available on {sys.platform}")
    pid = os.getpid() if pid is None else int(pid)
    done: list[int] = []
    try:
        for tid in _tids(pid):
            try:
                os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(int(priority)))
            except ProcessLookupError:
                continue                      # the thread ended meanwhile
            done.append(tid)
    except PermissionError as exc:
        for tid in done:
            try:
                os.sched_setscheduler(tid, os.SCHED_OTHER, os.sched_param(0))
            except OSError:
                pass
        raise SchedError(
            f"SCHED_FIFO priority {priority} refused ({exc.strerror}): it needs CAP_SYS_NICE or an "
            f"RLIMIT_RTPRIO of at least {priority} (ulimit -r; rtprio in /etc/security/limits.conf)"
        ) from None
    return len(done)


def thread_policies(pid: int | None = None) -> dict[int, tuple[int, int]]:
    """``{thread id: (policy, priority)}`` of every thread of process ``pid`` (default: this one)."""
    pid = os.getpid() if pid is None else int(pid)
    out: dict[int, tuple[int, int]] = {}
    for tid in _tids(pid):
        try:
            out[tid] = (os.sched_getscheduler(tid), os.sched_getparam(tid).sched_priority)
        except ProcessLookupError:
            continue
    return out
