# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Run rclpy nodes: init, executor loop, signals, shutdown hook, exit codes.

:func:`run_node` / :func:`run_nodes` are the ``main()`` of every escvs_ros node::

    def main(argv=None):
        return run_node(ControllerNode, argv=argv)

Behaviour (rclpy 7.1.6 from PyPI):

* ``rclpy.init(args=argv)`` with rclpy's own signal handlers **disabled**: rclpy's handler
  shuts the context down on SIGINT, after which a node can no longer publish -- the controller
  must publish a final zero command first. SIGINT/SIGTERM instead set a stop flag (a second
  signal raises KeyboardInterrupt).
* The executor (``rclpy.experimental.EventsExecutor`` by default) is driven by
  ``while rclpy.ok(): executor.spin_until_future_complete(never_done, timeout_sec=0.1)``
  (events handled in the C++ loop; ``spin_once`` per event for the other executors):
  ``EventsExecutor.spin()`` never returns, ignores signals and burns a core in this rclpy.
  The stop flag is seen within 0.1 s.
* On stop: ``node.on_shutdown()`` (if the node defines it) runs while the context is still
  valid, then the nodes are destroyed and the context shut down.
* Once the nodes exist, everything allocated so far (modules, numba's compiled kernels, the
  nodes) is moved out of the cyclic garbage collector's reach (``gc.freeze()``): those objects
  live as long as the process, and the collector no longer walks them, neither in the
  generation-2 collections during the control loop nor in the full collection Python runs at
  exit (measured: the controller's exit after SIGINT took 0.5-1.2 s, almost all of it that
  final collection over numba's and LLVM's objects).
* Once the nodes and the executor exist, a ``sched_priority`` > 0 on any node puts every thread
  of the process on ``SCHED_FIFO`` (:func:`apply_sched_priority`).
* Exit codes: 0 clean stop (signal, or external shutdown); 2 configuration error
  (:class:`~escvs_ros.errors.ConfigError`, also invalid ROS arguments/params files): exactly one
  line ``error: <message>`` on stderr, no traceback; 1 any other exception (traceback).
"""

from __future__ import annotations

import faulthandler
import gc
import os
import signal
import sys
import threading
import traceback
from collections.abc import Callable, Sequence

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future

from escvs_ros.errors import ConfigError
from escvs_ros.schemas.params import Schema
from escvs_ros.schemas.reference import schema_help, wants_help
from escvs_ros.util.sched import SchedError, set_fifo_priority

EXECUTORS = ("events", "single")
#: spin_once timeout [s]: upper bound of the reaction time to a stop signal.
SPIN_TIMEOUT_S = 0.1


def _one_line(msg: str) -> str:
    return " ".join(str(msg).split())


def print_error(message: str) -> None:
    """Print ``error: <message>`` as a single line on stderr."""
    print(f"error: {_one_line(message)}", file=sys.stderr, flush=True)


def _make_executor(kind: str, context):
    if kind == "events":
        from rclpy.experimental import EventsExecutor

        return EventsExecutor(context=context)
    if kind == "single":
        return SingleThreadedExecutor(context=context)
    raise ValueError(f"executor {kind!r}: allowed {EXECUTORS}")


class _StopFlag:
    """SIGINT/SIGTERM -> flag (second signal: KeyboardInterrupt)."""

    def __init__(self) -> None:
        self.signum: int | None = None
        self._old: dict[int, object] = {}

    def _handler(self, signum, frame) -> None:  # noqa: ARG002
        if self.signum is not None:
            raise KeyboardInterrupt
        self.signum = signum

    def install(self) -> None:
        if threading.current_thread() is not threading.main_thread():
            return                            # signals only work in the main thread
        for s in (signal.SIGINT, signal.SIGTERM):
            self._old[s] = signal.signal(s, self._handler)

    def restore(self) -> None:
        for s, h in self._old.items():
            signal.signal(s, h)
        self._old.clear()

    def __bool__(self) -> bool:
        return self.signum is not None


def _spin(ex, context, stop: _StopFlag) -> None:
    """Run the executor until the context is shut down or ``stop`` is set.

    EventsExecutor: ``spin_until_future_complete(never_done, timeout_sec=SPIN_TIMEOUT_S)``
    handles every event inside the C++ loop for up to SPIN_TIMEOUT_S before coming back to
    Python (measured in the bare lockstep loop, bench/bare_lockstep.py: 30-40 us of CPU per
    step instead of 40-60 us with one ``spin_once`` per event). Without a timeout it would never
    return (rclpy 7.1.6). Other executors: ``spin_once`` per event.
    """
    if type(ex).__name__ == "EventsExecutor":
        never = Future()
        while rclpy.ok(context=context) and not stop:
            ex.spin_until_future_complete(never, timeout_sec=SPIN_TIMEOUT_S)
    else:
        while rclpy.ok(context=context) and not stop:
            ex.spin_once(timeout_sec=SPIN_TIMEOUT_S)


def apply_sched_priority(nodes: Sequence[object]) -> int:
    """The process's scheduling from the nodes' ``sched_priority`` parameters (the highest; 0 or
    none declared: unchanged): every thread on ``SCHED_FIFO`` at it
    (:func:`escvs_ros.util.sched.set_fifo_priority`). Logged on the first node; a refusal is a
    warning and the default policy stays (as ros2_control's controller manager does).

    Returns:
        The priority in effect (0: the default policy).
    """
    prio = 0
    for n in nodes:
        has = getattr(n, "has_parameter", None)
        if has is not None and has("sched_priority"):
            prio = max(prio, int(n.get_parameter("sched_priority").value or 0))
    if prio <= 0 or not nodes:
        return 0
    log = nodes[0].get_logger()
    try:
        count = set_fifo_priority(prio)
    except SchedError as exc:
        log.warning(f"sched_priority: {exc}; running with the default policy")
        return 0
    log.info(f"sched_priority: {count} threads on SCHED_FIFO priority {prio}")
    return prio


def run_nodes(factories: Sequence[Callable[[], object]], *, argv: Sequence[str] | None = None,
              executor: str = "events", schemas: Sequence[Schema] = ()) -> int:
    """Create several nodes in one process and spin them in one executor.

    Args:
        factories: callables creating one node each (called after ``rclpy.init``, in order).
        argv: full command line (``argv[0]`` is the program); default ``sys.argv``.
        executor: ``'events'`` (EventsExecutor) or ``'single'`` (SingleThreadedExecutor).
        schemas: the parameter schemas of the nodes: ``-h``/``--help`` before any ``--ros-args``
            prints them (:func:`~escvs_ros.schemas.reference.schema_help`) and returns 0
            without starting ROS.

    Returns:
        Process exit code (0 clean stop, 1 unexpected error, 2 configuration error).
    """
    if executor not in EXECUTORS:
        raise ValueError(f"executor {executor!r}: allowed {EXECUTORS}")
    args = list(sys.argv if argv is None else argv)
    if schemas and wants_help(args):
        program = os.path.basename(args[0]) if args else "node"
        print("\n".join(schema_help(s, program=program) for s in schemas), end="")
        return 0
    if threading.current_thread() is threading.main_thread() and hasattr(signal, "SIGUSR1"):
        # a node that does not stop can be asked where it hangs: SIGUSR1 writes every thread's
        # Python stack to stderr (escvs-run sends it before it has to SIGKILL a node)
        faulthandler.register(signal.SIGUSR1, all_threads=True, chain=False)
    stop = _StopFlag()
    stop.install()
    context = rclpy.get_default_context()
    nodes: list = []
    ex = None
    code = 0
    try:
        try:
            rclpy.init(args=args, context=context,
                       signal_handler_options=SignalHandlerOptions.NO)
        except _rclpy.RCLError as exc:       # rcl argument / params-file parse errors
            raise ConfigError(f"invalid ROS arguments or params file: {exc}") from None
        for f in factories:
            nodes.append(f())
        ex = _make_executor(executor, context)
        for n in nodes:
            ex.add_node(n)
        apply_sched_priority(nodes)
        gc.freeze()                           # see the module docstring
        _spin(ex, context, stop)
    except (KeyboardInterrupt, ExternalShutdownException):
        code = 0
    except ConfigError as exc:
        print_error(str(exc))
        code = 2
    except Exception:  # noqa: BLE001
        traceback.print_exc()
        code = 1
    finally:
        for n in nodes:
            hook = getattr(n, "on_shutdown", None)
            if hook is not None and context.ok():
                try:
                    hook()
                except Exception:  # noqa: BLE001
                    traceback.print_exc()
                    code = code or 1
        if ex is not None:
            for n in nodes:
                try:
                    ex.remove_node(n)
                except Exception:  # noqa: BLE001
                    pass
            try:
                ex.shutdown()
            except Exception:  # noqa: BLE001
                pass
        for n in nodes:
            try:
                n.destroy_node()
            except Exception:  # noqa: BLE001
                pass
        try:
            rclpy.try_shutdown(context=context)
        except Exception:  # noqa: BLE001
            pass
        stop.restore()
    return code


def run_node(factory: Callable[[], object], *, argv: Sequence[str] | None = None,
             executor: str = "events", schema: Schema | None = None) -> int:
    """Create one node with ``factory()`` and spin it until SIGINT/SIGTERM; see :func:`run_nodes`
    (``schema``: the node's parameters, printed by ``--help``)."""
    return run_nodes([factory], argv=argv, executor=executor, schemas=() if schema is None else (schema,))
