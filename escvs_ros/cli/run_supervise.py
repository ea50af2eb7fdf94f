# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""escvs-run, supervision: the nodes' environment, starting them as processes (or all in this
process on one executor), signals, waiting for the end, stopping them (SIGINT, SIGTERM, SIGKILL)."""

from __future__ import annotations

import gc
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from escvs_ros.cli.run_plan import CONTROLLER, PLANT_ERROR_CODE, PROG, RECORDER, RECORDER_MODULE, NodeSpec, RunPlan
from escvs_ros.cli.run_probe import Probe
from escvs_ros.cli.run_report import RunOutcome, _build_outcome
from escvs_ros.core.faults import Stall
from escvs_ros.errors import ConfigError

#: SIGINT grace period before SIGTERM, then SIGKILL [s].
STOP_GRACE_S = 10.0   # measured: a controller took 6.5-7.4 s from SIGINT to exit at load ~12 on 2 cores
#: How long to wait for the last samples after the plant finished [s].
DRAIN_S = 5.0
#: Real time, after the run's duration: the probe goes on reading this long [s, steady] before the
#: nodes are stopped, so the last state batches (run_plan.REALTIME_STATE_BATCH steps each) arrive.
REALTIME_DRAIN_S = 0.25


# ---------------------------------------------------------------------------------- helpers
def _package_root() -> Path:
    return Path(__file__).resolve().parents[2]


def _fastdds_profile() -> Path | None:
    try:
        from escvs_ros.schemas.files import find_config

        p = find_config("fastdds_profile.xml")
        return Path(p).resolve()
    except Exception:  # noqa: BLE001
        return None


def ros_environment(domain_id: int | None, log_dir: Path) -> dict[str, str]:
    """Environment of the node processes (and of this process's rclpy)."""
    env = dict(os.environ)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    if domain_id is not None:
        env["ROS_DOMAIN_ID"] = str(int(domain_id))
    env.setdefault("ROS_LOG_DIR", str(log_dir))
    prefixes = [p for p in env.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    if sys.prefix not in prefixes:
        prefixes.insert(0, sys.prefix)
    env["AMENT_PREFIX_PATH"] = os.pathsep.join(prefixes)
    prof = _fastdds_profile()
    if prof is not None:
        env.setdefault("FASTRTPS_DEFAULT_PROFILES_FILE", str(prof))
    root = str(_package_root())
    paths = [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p and p != root]
    env["PYTHONPATH"] = os.pathsep.join([root, *paths])
    env["PYTHONUNBUFFERED"] = "1"
    env.setdefault("RCUTILS_COLORIZED_OUTPUT", "0")
    return env


def _plant_error_line(path: Path) -> str | None:
    try:
        text = path.read_text(errors="replace")
    except OSError:
        return None
    for ln in reversed(text.splitlines()):
        if "plant error:" in ln:
            return ln.split("plant error:", 1)[1].strip()
    return None


def _describe_exit(rc: int) -> str:
    if rc < 0:
        try:
            return f"killed by signal {signal.Signals(-rc).name}"
        except ValueError:
            return f"killed by signal {-rc}"
    return {1: "exit code 1 (unexpected error)", 2: "exit code 2 (configuration error)",
            3: "exit code 3 (plant error)"}.get(rc, f"exit code {rc}")


class _Child:
    def __init__(self, spec: NodeSpec, proc: subprocess.Popen, out: Path, err: Path, files) -> None:
        self.spec = spec
        self.proc = proc
        self.stdout = out
        self.stderr = err
        self._files = files
        self.stopped_by_us = False

    def close(self) -> None:
        for f in self._files:
            f.close()


def _stop_children(children: Sequence[_Child]) -> None:
    """SIGINT all (by PID), wait STOP_GRACE_S; then SIGTERM, then SIGUSR1 (stack dump), then SIGKILL."""
    live = [c for c in children if c.proc.poll() is None]
    for sig, wait in ((signal.SIGINT, STOP_GRACE_S), (signal.SIGTERM, 3.0), (signal.SIGUSR1, 0.5),
                      (signal.SIGKILL, 3.0)):
        if not live:
            break
        # SIGUSR1: a node still alive after SIGINT and SIGTERM writes its threads' stacks to
        # its stderr log (escvs_ros.ros.spin) before it is killed: where it hung is on record
        for c in live:
            c.stopped_by_us = True
            try:
                c.proc.send_signal(sig)
            except ProcessLookupError:
                pass
        end = time.monotonic() + wait
        while live and time.monotonic() < end:
            live = [c for c in live if c.proc.poll() is None]
            if live:
                time.sleep(0.02)


def stall_targets(plan: RunPlan, stalls: Sequence[Stall]) -> list[str]:
    """The node name each stall stops (a stall names a node or a role); ConfigError if none matches."""
    out = []
    for s in stalls:
        match = [n.name for n in plan.nodes if s.node in (n.name, n.role)]
        if len(match) != 1:
            raise ConfigError(f"--stall {s.text()}: {s.node!r} is not a node of this run (nodes: "
                              f"{', '.join(n.name for n in plan.nodes)}; roles: "
                              f"{', '.join(n.role for n in plan.nodes)})", parameter="stall")
        out.append(match[0])
    return out


class _Stalls:
    """SIGSTOP / SIGCONT of child processes on a schedule counted from the first sample."""

    def __init__(self, stalls: Sequence[Stall], targets: Sequence[str], children: Sequence[_Child],
                 progress: Callable[[str], None]) -> None:
        by_name = {c.spec.name: c for c in children}
        self._items = [[s, by_name[n], None, None] for s, n in zip(stalls, targets)]
        self._progress = progress

    def poll(self, t0: float | None) -> None:
        """Stop or continue what is due at monotonic time now (``t0``: first sample's time)."""
        if t0 is None:
            return
        now = time.monotonic()
        for it in self._items:
            s, child, t_stop, t_cont = it
            if t_stop is None and now - t0 >= s.at_s and child.proc.poll() is None:
                os.kill(child.proc.pid, signal.SIGSTOP)
                it[2] = time.monotonic()
                self._progress(f"stall: SIGSTOP {child.spec.name} at {it[2] - t0:.3f} s")
            elif t_stop is not None and t_cont is None and now - t_stop >= s.duration_s:
                self._cont(it, t0)

    def _cont(self, it: list, t0: float | None) -> None:
        child = it[1]
        if child.proc.poll() is None:
            os.kill(child.proc.pid, signal.SIGCONT)
        it[3] = time.monotonic()
        if t0 is not None:
            self._progress(f"stall: SIGCONT {child.spec.name} at {it[3] - t0:.3f} s "
                           f"(stopped {it[3] - it[2]:.3f} s)")

    def release(self) -> None:
        """SIGCONT every process still stopped (before stopping the run)."""
        for it in self._items:
            if it[2] is not None and it[3] is None:
                self._cont(it, None)

    def report(self, t0: float | None) -> list[dict[str, Any]]:
        """What was done: node, planned and actual start/length [s from the first sample]."""
        rows = []
        for s, child, t_stop, t_cont in self._items:
            row: dict[str, Any] = {"node": child.spec.name, "at_s": s.at_s, "duration_s": s.duration_s}
            if t_stop is not None and t0 is not None:
                row["stopped_at_s"] = t_stop - t0
                row["stopped_for_s"] = (t_cont - t_stop) if t_cont is not None else None
            rows.append(row)
        return rows


def run_multiprocess(plan: RunPlan, *, params_file: Path, logs: Path, env: dict[str, str],
                     timeout_s: float, progress: Callable[[str], None],
                     stalls: Sequence[Stall] = ()) -> RunOutcome:
    """Start every node as a process, collect the probe's samples, stop everything.

    ``stalls``: processes to stop and continue (:class:`escvs_ros.core.faults.Stall`), timed
    from the probe's first sample."""
    import rclpy
    from rclpy.context import Context
    from rclpy.experimental import EventsExecutor

    exp = plan.experiment
    children: list[_Child] = []
    failures: list[tuple[str, str]] = []
    plant_error: str | None = None
    span_end_wall: float | None = None     # real time: when the run's duration was over
    stats: dict[str, Any] = {"processes": "multi"}
    ctx = Context()
    domain = int(env.get("ROS_DOMAIN_ID", "0") or 0)
    for k in ("ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_DOMAIN_ID", "FASTRTPS_DEFAULT_PROFILES_FILE",
              "ROS_LOG_DIR", "AMENT_PREFIX_PATH"):
        if k in env:
            os.environ[k] = env[k]
    rclpy.init(context=ctx, domain_id=domain, signal_handler_options=_no_signals())
    node = rclpy.create_node(f"escvs_run_probe_{os.getpid()}", context=ctx,
                             namespace=plan.namespace or None, use_global_arguments=False)
    ex = EventsExecutor(context=ctx)
    ex.add_node(node)
    # the states in batches where the plan has them (lockstep, and real time with the probe's states)
    topic = "batch" if plan.lockstep or plan.params[CONTROLLER].get("state_batch") else "state"
    probe = Probe(node, plan.plant.name, plan.namespace, plant_topic=topic, ctrl_topic=topic,
                  realtime=not plan.lockstep)
    interrupted = False
    targets = stall_targets(plan, stalls)
    stall_ctl: _Stalls | None = None

    def handler(signum, frame):  # noqa: ARG001
        nonlocal interrupted
        interrupted = True

    old = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
    # what exists now lives to the end of the run: out of the cyclic collector's walks, also
    # the full one at exit (escvs_ros.ros.spin's module docstring)
    gc.freeze()
    try:
        for spec in plan.nodes:
            out = logs / f"{spec.name}.stdout"
            err = logs / f"{spec.name}.stderr"
            fo, fe = open(out, "wb"), open(err, "wb")
            proc = subprocess.Popen(spec.command(params_file, plan.namespace), env=env, stdout=fo, stderr=fe,
                                    stdin=subprocess.DEVNULL, start_new_session=True)
            children.append(_Child(spec, proc, out, err, (fo, fe)))
            if spec.role == "recorder" and not plan.lockstep:
                # real time: started first, and given a moment to create its subscriptions (in
                # lockstep the plant holds step 0 until the recorder subscribed /clock, which it
                # does only after every topic it acknowledges: nothing to wait for here)
                end = time.monotonic() + 10.0
                while time.monotonic() < end and proc.poll() is None and \
                        RECORDER not in node.get_node_names():
                    ex.spin_once(timeout_sec=0.05)
        progress(f"started {', '.join(c.spec.name for c in children)} (pids "
                 f"{', '.join(str(c.proc.pid) for c in children)})")
        t_start = time.monotonic()
        plant_child = next(c for c in children if c.spec.role == "plant")
        stall_ctl = _Stalls(stalls, targets, children, progress)
        done = False
        last_poll = 0.0
        while not done:
            ex.spin_once(timeout_sec=0.005 if stalls else 0.02)
            stall_ctl.poll(probe.first_wall)
            now = time.monotonic()
            if now - last_poll < 0.05:
                continue
            last_poll = now
            probe.poll_ready()
            if interrupted:
                failures.append((PROG, "interrupted"))
                break
            for c in children:
                rc = c.proc.poll()
                if rc is None:
                    continue
                if c is plant_child and plan.lockstep and rc == 0:
                    done = True
                elif c is plant_child and rc == PLANT_ERROR_CODE:
                    plant_error = _plant_error_line(c.stderr) or "plant error"
                    done = True
                else:
                    failures.append((c.spec.name, f"exited early: {_describe_exit(rc)}"))
                    done = True
            if done:
                break
            if (not plan.lockstep and probe.first_wall is not None
                    and now - probe.first_wall >= exp.duration_s):
                break
            if now - t_start > timeout_s:
                failures.append((PROG, f"timeout: the run did not finish within {timeout_s:g} s "
                                       "of wall time"))
                break
        if not plan.lockstep and not failures and plant_error is None and topic == "batch":
            span_end_wall = time.monotonic()
            end = span_end_wall + REALTIME_DRAIN_S
            while time.monotonic() < end:
                ex.spin_once(timeout_sec=0.02)
        if plan.lockstep and not failures:
            end = time.monotonic() + DRAIN_S
            n = exp.n_steps if plant_error is None else 0
            while time.monotonic() < end and not (probe.complete(n, exp.dt_ns) if n else False):
                ex.spin_once(timeout_sec=0.02)
                if plant_error is not None:
                    break
            if plant_error is not None:
                t_end = time.monotonic() + 0.5
                while time.monotonic() < t_end:
                    ex.spin_once(timeout_sec=0.02)
    finally:
        if stall_ctl is not None:
            stall_ctl.release()
            if stalls:
                stats["stalls"] = stall_ctl.report(probe.first_wall)
        order = [c for c in reversed(children) if c.spec.role != "recorder"] + \
                [c for c in children if c.spec.role == "recorder"]
        _stop_children([c for c in order if c.spec.role != "recorder"])
        _stop_children([c for c in order if c.spec.role == "recorder"])
        for c in children:
            rc = c.proc.poll()
            if rc not in (None, 0) and not any(f[0] == c.spec.name for f in failures):
                if c.spec.role == "plant" and rc == PLANT_ERROR_CODE:
                    continue
                failures.append((c.spec.name,
                                 _describe_exit(rc) + (" while stopping" if c.stopped_by_us else "")))
            c.close()
        for s, h in old.items():
            signal.signal(s, h)
        try:
            ex.remove_node(node)
            ex.shutdown()
        except Exception:  # noqa: BLE001
            pass
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
    stats["nodes"] = {c.spec.name: {"pid": c.proc.pid, "exit_code": c.proc.returncode,
                                    "stderr": str(c.stderr)} for c in children}
    return _build_outcome(plan, probe, failures, plant_error, stats, span_end_wall=span_end_wall)


def _no_signals():
    from rclpy.signals import SignalHandlerOptions

    return SignalHandlerOptions.NO


def run_single_process(plan: RunPlan, *, params_file: Path, env: dict[str, str],
                       timeout_s: float, progress: Callable[[str], None]) -> RunOutcome:
    """All nodes in this process, one EventsExecutor (escvs_ros.ros.spin.run_nodes)."""
    from rclpy.node import Node

    from escvs_ros.ros.spin import run_nodes
    from plant_sims.nodes import plant_node_class

    exp = plan.experiment
    for k in ("ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_DOMAIN_ID", "FASTRTPS_DEFAULT_PROFILES_FILE",
              "ROS_LOG_DIR", "AMENT_PREFIX_PATH"):
        if k in env:
            os.environ[k] = env[k]
    created: dict[str, Any] = {}
    holder: dict[str, Any] = {}
    failures: list[tuple[str, str]] = []

    def cli(spec: NodeSpec) -> dict[str, Any]:
        return {"cli_args": spec.ros_args(params_file, plan.namespace), "use_global_arguments": False}

    def factory(spec: NodeSpec) -> Callable[[], Any]:
        def make():
            if spec.role == "plant":
                n = plant_node_class(exp.plant_cls)(exp.plant_cls, **cli(spec))
                n.shutdown_on_finish = False        # the probe ends the run once it has every sample
                n.on_state = holder["probe"].add_plant      # exact states, no DDS round trip
            elif spec.role == "controller":
                from escvs_ros.nodes.controller import ControllerNode
                n = ControllerNode(**cli(spec))
                n.on_state = holder["probe"].add_ctrl       # exact states, no DDS round trip
            elif spec.role == "delay":
                from escvs_ros.nodes.delay_injector import DelayInjectorNode
                n = DelayInjectorNode(**cli(spec))
            elif spec.role == "noise":
                from escvs_ros.nodes.noise_injector import NoiseInjectorNode
                n = NoiseInjectorNode(**cli(spec))
            elif spec.role == "objective":
                from escvs_ros.nodes.objective import ObjectiveNode
                n = ObjectiveNode(**cli(spec))
            else:
                import importlib
                mod = importlib.import_module(RECORDER_MODULE)
                cls = getattr(mod, "RecorderNode", None)
                if cls is None:
                    from escvs_ros.errors import ConfigError
                    raise ConfigError("recording not available in --single-process "
                                      f"({RECORDER_MODULE} has no RecorderNode class)")
                n = cls(**cli(spec))
            created[spec.name] = n
            return n
        return make

    def probe_factory():
        n = Node(f"escvs_run_probe_{os.getpid()}", namespace=plan.namespace or None,
                 use_global_arguments=False)
        holder["probe"] = Probe(n, plan.plant.name, plan.namespace, plant_topic=None, ctrl_topic=None)
        holder["t0"] = time.monotonic()

        def tick():
            probe: Probe = holder["probe"]
            probe.poll_ready()
            now = time.monotonic()
            plant = created.get(plan.plant.name)
            if plant is not None and plant.finished:
                holder.setdefault("t_fin", now)
                n_ok = plant.exit_code == 0 and probe.complete(exp.n_steps, exp.dt_ns)
                if n_ok or now - holder["t_fin"] > (DRAIN_S if plant.exit_code == 0 else 0.5):
                    n.context.try_shutdown()
                return
            if (not plan.lockstep and probe.first_wall is not None
                    and now - probe.first_wall >= exp.duration_s):
                n.context.try_shutdown()
            elif now - holder["t0"] > timeout_s:
                failures.append((PROG, f"timeout: the run did not finish within {timeout_s:g} s "
                                       "of wall time"))
                n.context.try_shutdown()

        holder["timer"] = n.create_timer(0.05, tick)
        return n

    # the probe first (its subscriptions exist before the plant starts), the plant last
    factories = [probe_factory] + [factory(s) for s in plan.nodes]
    code = run_nodes(factories, argv=[PROG])
    plant = created.get(plan.plant.name)
    plant_error = None
    if plant is not None and plant.exit_code == PLANT_ERROR_CODE:
        plant_error = getattr(plant, "error_message", None) or "plant error"
    if code != 0:
        missing = [s.name for s in plan.nodes if s.name not in created]
        who = missing[0] if missing else "single-process run"
        failures.append((who, _describe_exit(code)))
    elif plan.lockstep and plant is not None and not plant.finished and not failures:
        failures.append((PROG, "the run stopped before the plant finished"))
    probe = holder.get("probe")
    if probe is None:
        raise RuntimeError("probe node was not created")
    return _build_outcome(plan, probe, failures, plant_error, {"processes": "single"})


