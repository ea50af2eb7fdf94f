# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""What the launch files run, ROS- and launch-free: escvs-run's plan, and the verdict of a run.

``launch/escvs.launch.py`` is a thin adapter over this module, so that a launched run is the
run escvs-run starts and so that its logic is tested without ``launch`` (not on PyPI):

* :data:`LAUNCH_ARGUMENTS`: every argument the launch file declares (name, default, help);
* :func:`launch_setup`: the run plan of :func:`escvs_ros.cli.run_plan.make_plan` for the
  arguments (same nodes, merged params, remaps, start gate; with ``record:=true`` the recorder
  in the start gate and, in lockstep, the credit window, exactly as ``escvs-run --record``),
  written to one params file;
* :class:`LaunchRun`: the verdict of every node exit -- a completed run shuts the launch down
  normally; a plant error, a node that dies or exits early, and an interrupted bounded run are
  failures, which the launch file turns into a non-zero exit of ``ros2 launch`` (upstream
  launch returns non-zero only for an exception raised while it runs: ``LaunchService.run``);
  with ``record:=true`` it writes the bag's run-end record (``escvs_run_end.json``) once the
  recorder has stopped, as escvs-run does.
"""

from __future__ import annotations

import tempfile
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from escvs_ros.cli.run_plan import PLANT_ERROR_CODE, RECORDER, RunPlan, make_plan

TOOL = "ros2 launch"

#: (name, default, description) of every launch argument, in declaration order.
LAUNCH_ARGUMENTS: tuple[tuple[str, str, str], ...] = (
    ("config", "quad", "params file path, or a config name from this package's share/config "
                       "(quad, satellite, unicycle, mujoco_quad, mujoco_satellite, quad_robust, ...)"),
    ("mode", "lockstep", "lockstep (the plant owns /clock, ends after duration) or realtime (wall clock)"),
    ("duration", "", "simulated seconds before the plant stops ('' = the config's duration_s; "
                     "realtime: '' runs until stopped)"),
    ("delay", "", "measurement delay [s] ('' = config)"),
    ("noise_std", "", "measurement noise std ('' = config)"),
    ("noise_dist", "", "uniform | gaussian ('' = config)"),
    ("seed", "", "noise seed ('' = config)"),
    ("full_chain", "false", "start both injectors even when they are the identity"),
    ("record", "false", "record the run to a rosbag2 bag through the plant's start gate (and, in "
                        "lockstep, its credit window), as escvs-run --record"),
    ("bag", "bags", "record:=true: directory under which the run's bag directory is created"),
    ("storage", "mcap", "record:=true: rosbag2 storage plugin, mcap | sqlite3"),
    ("sched_priority", "0", "every node's sched_priority: SCHED_FIFO at this priority (1-99) for each "
                            "node's process, as escvs-run --sched-priority; 0 = the default policy"),
)

CHOICES = {"mode": ("lockstep", "realtime"), "noise_dist": ("", "uniform", "gaussian"),
           "storage": ("mcap", "sqlite3"), "full_chain": ("true", "false"), "record": ("true", "false")}


def _sched_priority(text: str) -> int:
    from escvs_ros.schemas.process import SCHED_PRIORITY

    s = text.strip() or "0"
    try:
        v: int | str = int(s)
    except ValueError:
        v = s   # not an integer: the spec's own error says so
    return SCHED_PRIORITY.coerce(v, node="launch argument")   # the nodes' own type and range check


@dataclass
class LaunchNode:
    """One node of a launched run (what ``launch_ros.actions.Node`` gets)."""

    name: str
    executable: str
    role: str
    remappings: list[tuple[str, str]]


@dataclass
class LaunchSetup:
    """A launched run: the plan, its params file and its nodes in start order."""

    plan: RunPlan
    params_file: Path
    nodes: list[LaunchNode]
    bag_dir: Path | None
    bounded: bool                     # the plant stops by itself after duration_s
    summary: str                      # one line for the log at start

    @property
    def lockstep(self) -> bool:
        """True for a lockstep run."""
        return self.plan.lockstep


def _flag(v: str, name: str) -> bool:
    from escvs_ros.errors import ConfigError

    s = str(v).strip().lower()
    if s in ("true", "1", "yes"):
        return True
    if s in ("false", "0", "no", ""):
        return False
    raise ConfigError(f"launch argument {name}:={v!r}: expected true or false")


def _number(args: Mapping[str, str], name: str, kind: type = float) -> Any:
    from escvs_ros.errors import ConfigError

    v = str(args.get(name, "") or "").strip()
    if not v:
        return None
    try:
        return kind(v)
    except ValueError:
        raise ConfigError(f"launch argument {name}:={v!r}: not a{'n integer' if kind is int else ' number'}") \
            from None


def launch_setup(args: Mapping[str, str], *, params_dir: str | Path | None = None) -> LaunchSetup:
    """The run plan for the launch arguments ``args`` (missing ones take their defaults).

    Raises:
        ConfigError: a bad argument or config (one line, as escvs-run's).
    """
    from escvs_ros.errors import ConfigError
    from escvs_ros.offline.sim import Experiment
    from escvs_ros.schemas.files import find_config

    a = {name: default for name, default, _ in LAUNCH_ARGUMENTS}
    a.update({k: str(v) for k, v in args.items()})
    for name, allowed in CHOICES.items():
        if a[name].strip().lower() not in allowed:
            raise ConfigError(f"launch argument {name}:={a[name]!r}: allowed {', '.join(x for x in allowed if x)}")
    lockstep = a["mode"] == "lockstep"
    duration = _number(a, "duration")
    path = find_config(a["config"])
    exp = Experiment.from_files([path], duration_s=duration, delay_s=_number(a, "delay"),
                                noise_std=_number(a, "noise_std"),
                                noise_distribution=a["noise_dist"] or None, seed=_number(a, "seed", int))
    if lockstep and exp.n_steps < 1:
        raise ConfigError(f"duration {exp.duration_s:g} s is shorter than one step dt = {exp.dt_s:g} s")
    record = _flag(a["record"], "record")
    plan = make_plan(exp, lockstep=lockstep, record_dir=str(Path(a["bag"]).resolve()) if record else None,
                     full_chain=_flag(a["full_chain"], "full_chain"), probe=False,
                     sched_priority=_sched_priority(a["sched_priority"]))
    bounded = lockstep or duration is not None
    if not lockstep and duration is not None:
        plan.params[plan.plant.name]["duration_s"] = float(duration)   # the plant stops itself
    bag_dir = None
    if record:
        rec = plan.params[RECORDER]
        rec["storage"] = a["storage"]
        bag_dir = Path(rec["output_dir"]) / rec["bag_name"]
    d = Path(params_dir) if params_dir is not None else Path(tempfile.gettempdir())
    d.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(prefix="escvs_launch_", suffix=".yaml", dir=d)
    with open(fd, "w") as f:
        f.write(plan.params_yaml)
    nodes = [LaunchNode(s.name, s.executable, s.role, list(s.remaps)) for s in plan.nodes]
    if lockstep:
        origin = (f"duration:={a['duration']}" if duration is not None
                  else "the config duration_s; duration:=S to change")
        length = (f"lockstep, {exp.duration_s:g} s of simulated time ({exp.n_steps} steps of {exp.dt_s:g} s; "
                  f"{origin})")
    elif duration is not None:
        length = f"realtime, {duration:g} s"
    else:
        length = "realtime, until stopped (Ctrl-C; duration:=S to bound it)"
    summary = (f"escvs: {exp.system} from {path}: {length}; nodes "
               + " -> ".join(n.name for n in nodes) + (f"; recording to {bag_dir}" if bag_dir else ""))
    return LaunchSetup(plan=plan, params_file=Path(name), nodes=nodes, bag_dir=bag_dir, bounded=bounded,
                       summary=summary)


@dataclass
class Verdict:
    """What the launch file does after a node exit."""

    message: str | None = None        # log line (None: nothing to say)
    shutdown: bool = False            # end the launch normally (launch.actions.Shutdown)
    fail: bool = False                # end the launch as failed (non-zero exit of ros2 launch)


@dataclass
class LaunchRun:
    """The verdict of a launched run, fed with every node exit (:meth:`on_exit`)."""

    setup: LaunchSetup
    outcome: str | None = None                      # None while running; completed / failed / interrupted
    failures: list[tuple[str, str]] = field(default_factory=list)
    plant_exit_code: int | None = None
    t0: float = field(default_factory=time.monotonic)

    def on_exit(self, name: str, returncode: int | None, shutting_down: bool) -> Verdict:
        """The verdict after node ``name`` exited with ``returncode``; ``shutting_down``: the launch
        was already shutting down (Ctrl-C, or after a failure or the end of the run)."""
        node = next((n for n in self.setup.nodes if n.name == name), None)
        role = node.role if node is not None else ""
        rc = returncode
        if role == "plant":
            self.plant_exit_code = rc
        verdict = self._verdict(name, role, rc, shutting_down)
        if role == "recorder" and self.setup.bag_dir is not None:
            self.write_run_end()
        return verdict

    def _verdict(self, name: str, role: str, rc: int | None, shutting_down: bool) -> Verdict:
        wall = time.monotonic() - self.t0
        if self.outcome is not None:
            if role == "recorder" and rc not in (0, None):
                return Verdict(f"escvs: the recorder exited with code {rc} while stopping", fail=True)
            return Verdict()                            # the run's end was reported already
        if shutting_down:
            if not self.setup.bounded:
                self.outcome = "stopped"
                return Verdict(f"escvs: realtime run stopped after {wall:.1f} s (it runs until stopped)")
            self.outcome = "interrupted"
            return Verdict(f"escvs: run INTERRUPTED after {wall:.1f} s of wall time, before its end (Ctrl-C "
                           f"or an external shutdown; {name} stopped): not completed", fail=True)
        if role == "plant":
            if rc == 0:
                self.outcome = "completed"
                return Verdict(f"escvs: {'lockstep' if self.setup.lockstep else 'realtime'} run completed "
                               f"in {wall:.1f} s of wall time; shutting the launch down", shutdown=True)
            self.outcome = "failed"
            why = ("plant error (exit code 3): the simulation stopped, see the plant's log above"
                   if rc == PLANT_ERROR_CODE else f"the plant exited with code {rc}")
            self.failures.append((name, why))
            return Verdict(f"escvs: run FAILED: {why}", fail=True)
        self.outcome = "failed"
        why = f"{name} exited with code {rc} before the run ended"
        self.failures.append((name, why))
        return Verdict(f"escvs: run FAILED: {why}", fail=True)

    def run_end(self) -> dict[str, Any]:
        """The bag's run-end record (the fields escvs-run writes)."""
        plan = self.setup.plan
        exp = plan.experiment
        completed = self.outcome == "completed"
        return {
            "tool": TOOL, "mode": "lockstep" if plan.lockstep else "realtime", "completed": completed,
            "outcome": self.outcome or "running",
            "steps_expected": int(exp.n_steps) if plan.lockstep else None,
            "duration_s": float(exp.duration_s), "dt_s": float(exp.dt_s),
            "plant_exit_code": self.plant_exit_code,
            "plant_error": (self.failures[0][1] if self.plant_exit_code == PLANT_ERROR_CODE else None),
            "plant_summary": None,
            "failures": [{"node": n, "reason": r} for n, r in self.failures],
            "wall_time_s": time.monotonic() - self.t0, "realtime_factor": None,
        }

    def write_run_end(self) -> Path | None:
        """Write the run-end record into the bag (after the recorder stopped)."""
        from escvs_ros.cli.run_report import write_run_end

        if self.setup.bag_dir is None:
            return None
        return write_run_end(self.setup.bag_dir, self.run_end())
