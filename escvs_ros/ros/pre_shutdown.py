# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Callbacks that run *before* an rclpy Context shuts down (rclpy 7.1.6 has none).

``Context.on_shutdown`` callbacks run after ``rcl_shutdown``: by then a publisher is invalid
and a node cannot publish a last message. The controller must publish one zero command
when its context is shut down by someone else, e.g. ``rclpy.shutdown()`` /
``context.try_shutdown()`` called by another node of the same process (``escvs-run
--single-process`` ends its run that way) -- SIGINT/SIGTERM are handled by
:func:`escvs_ros.ros.spin.run_nodes`, which calls ``node.on_shutdown()`` while the context is
still valid.

:func:`add_pre_shutdown_callback` wraps the context *instance*'s ``shutdown`` and
``try_shutdown`` (once per context) so that the registered callbacks run first, while the
context is still valid. Every public shutdown path of rclpy (``rclpy.shutdown``,
``rclpy.try_shutdown``, ``Context.shutdown/try_shutdown``) goes through these two methods.
Not covered: rclpy's own C++ signal handler (``SignalHandlerOptions.ALL``), which shuts
contexts down without calling them -- ``run_nodes`` disables it.
"""

from __future__ import annotations

import traceback
import weakref
from collections.abc import Callable
from inspect import ismethod

_ATTR = "_escvs_pre_shutdown_callbacks"


def _ref(cb: Callable[[], None]):
    return weakref.WeakMethod(cb) if ismethod(cb) else (lambda: cb)


def add_pre_shutdown_callback(context, callback: Callable[[], None]) -> None:
    """Run ``callback()`` right before ``context`` shuts down (while it is still valid).

    Bound methods are held weakly (a destroyed node does not stay alive). Exceptions in a
    callback are printed and do not stop the shutdown.
    """
    cbs = context.__dict__.get(_ATTR)
    if cbs is None:
        cbs = []
        setattr(context, _ATTR, cbs)
        orig_shutdown = context.shutdown
        orig_try = context.try_shutdown

        def run() -> None:
            current = list(cbs)
            cbs.clear()
            for ref in current:
                cb = ref()
                if cb is None:
                    continue
                try:
                    cb()
                except Exception:  # noqa: BLE001 - a failing hook must not block shutdown
                    traceback.print_exc()

        def shutdown() -> None:
            if context.ok():
                run()
            orig_shutdown()

        def try_shutdown() -> None:
            if context.ok():
                run()
            orig_try()

        context.shutdown = shutdown
        context.try_shutdown = try_shutdown
    cbs.append(_ref(callback))


def remove_pre_shutdown_callback(context, callback: Callable[[], None]) -> None:
    """Unregister a callback added with :func:`add_pre_shutdown_callback` (no-op if absent)."""
    cbs = context.__dict__.get(_ATTR)
    if not cbs:
        return
    for ref in list(cbs):
        if ref() == callback:
            cbs.remove(ref)
