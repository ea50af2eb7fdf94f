#!/usr/bin/env python3
# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
r"""ROS-free replay of a real-time plant stall or J dropout over the draws of a verification
region: which resume rule and which actuator timeout bring the loop back (issue 23).

A **plant stall** (``escvs-run --stall plant@T+D``, SIGSTOP of the plant process) as the real-time
plant node lives it: from T no J reaches the controller and no command the plant; the controller
keeps ticking (it holds the last J for ``j_timeout_s``, then publishes its safe output, which
reaches nobody); at SIGCONT the plant integrates the gap, at most 1 s (``MAX_SUBSTEPS``), holding
its last command up to ``command_timeout_s`` past that command's stamp and applying zero after;
then the loop goes on and the first J resumes the controller. A **J dropout** (the fault
injector): no J for D s while the plant keeps applying the controller's outputs (the hold, then
the safe output).

The controller is :class:`escvs_ros.core.safety.GuardedLaw` at the plant's dt, the plant its RK4
(``Experiment.plant()``), each draw's perturbed plant and its delay (whole steps); no noise.
Resume rules (``--rules``):

* ``keep``: the product's default (``resume_policy`` keep, ``resume_rephase`` with
  ``resume_phase`` last_step: the dither continues from the law's last step before the gap);
* ``last_j_wind``: the product's ``resume_phase`` last_j: the dither continues from the phase of
  the law's last step with a new J (the last command a stalled plant applied), and once no new
  J came for ``max_step_s`` (a J gap, even while J is held) each axis's dither winds down to a
  whole number of its channel's periods since that step, then zero, and the next new J
  resumes: a plant that applied the gap's outputs (a dropout) is then left with the dither
  velocity of one that did not (a stall);
* ``last_j_stale_wind``: the same with the wind-down only once J is stale (``j_timeout_s``), a
  gap inside the hold not resumed (diagnostic: the product's last_j before the J gap);
* ``last_j``: the same resume without any wind-down (diagnostic);
* ``rewind``: ``last_j`` with the law's whole state put back to that step's (diagnostic: with
  ``--coast-max 0``, a plant that does not move across the stall, a stall must cost nothing).

``--late-rate`` adds late commands outside the fault (:func:`late_steps`; then every run, the
fault-free one too, is made for each ``--command-timeouts``).

Each row: runs recovered below 1 % of J0 within ``--after`` s of the fault's end, and the
recovery time minus the fault-free run's (same draw, same T) in quantiles. Usage::

    python bench/plant_stall_replay.py config/satellite_robust.yaml --region config/regions/satellite.yaml \
        --count 30 --at 10 --lengths 0.5 2 --modes plant dropout --rules keep last_j \
        --command-timeouts 0.0377 0.005 --after 60 --jobs 2
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
from collections import defaultdict
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from escvs_ros.core.safety import GuardedLaw  # noqa: E402
from escvs_ros.offline.sim import Experiment  # noqa: E402

#: The real-time plant integrates at most this much of a stall (plant_sims.nodes.realtime).
COAST_MAX_S = 1.0
RULES = ("keep", "last_j", "last_j_stale_wind", "last_j_wind", "rewind")
MODES = ("plant", "dropout")


class ReplayLaw(GuardedLaw):
    """GuardedLaw with ``resume_phase`` last_j and the diagnostic rules: no J gap (the hold
    rides a gap shorter than ``j_timeout_s``); ``last_j_stale_wind`` winds a stale dither down,
    ``last_j`` and ``rewind`` do not (``rewind``: also the law's state put back to the last new
    J's step)."""

    def __init__(self, *args, rule: str, **kw) -> None:
        super().__init__(*args, **kw)
        self.rule = rule
        self.new_j = False           # set by the caller before each step
        self._snap: np.ndarray | None = None

    def _j_gap_ns(self, t_ns: int) -> int | None:
        return None                  # the hold rides J gaps up to j_timeout_s

    def _wind_down(self, t_ns: int, J: float) -> None:
        if self.rule == "last_j_stale_wind":
            super()._wind_down(t_ns, J)
        # else the outputs stay the safe output (zero)

    def _resume(self, t_s: float, J: float, gap_ns: int) -> None:
        if self.rule == "rewind" and self._snap is not None:
            self.law._state[:] = self._snap
        super()._resume(t_s, J, gap_ns)

    def step(self, t_ns: int) -> int:
        flags = super().step(t_ns)
        if self.rule == "rewind" and self.guard.usable and self.new_j:
            self._snap = self.law._state.copy()
        return flags


def make_law(cfg, rule: str) -> GuardedLaw:
    """The controller of one replay: the product's GuardedLaw for ``keep`` (its default) and
    ``last_j_wind`` (``resume_phase`` last_j), :class:`ReplayLaw` for the diagnostic rules."""
    gap = cfg.gap if rule == "keep" else dataclasses.replace(cfg.gap, resume_phase="last_j")
    kw = dict(j_timeout_s=cfg.j_timeout_s, timeout_action=cfg.timeout_action, now_ns=0, gap=gap)
    if rule in ("keep", "last_j_wind"):
        return GuardedLaw(cfg.law, **kw)
    return ReplayLaw(cfg.law, rule=rule, **kw)


def late_steps(n: int, dt: float, rate_hz: float, min_s: float, mean_s: float, seed: int) -> np.ndarray:
    """Steps whose command does not reach the plant in time (True): outages starting at Poisson
    times (``rate_hz``), each ``min_s`` plus an exponential of mean ``mean_s`` long; during one the
    plant holds its last command up to ``command_timeout_s``, then zero (the late commands of a
    loaded real-time loop, docs/faults.md)."""
    late = np.zeros(n, dtype=bool)
    if rate_hz <= 0.0:
        return late
    rng = np.random.default_rng(seed)
    t = rng.exponential(1.0 / rate_hz)
    while t < n * dt:
        d = min_s + rng.exponential(mean_s)
        late[int(t / dt):min(n, int((t + d) / dt) + 1)] = True
        t += d + rng.exponential(1.0 / rate_hz)
    return late


def replay(exp: Experiment, t_fault_s: float, length_s: float, rule: str, mode: str, *,
           command_timeout_s: float, after_s: float, coast_max_s: float = COAST_MAX_S,
           late: tuple[float, float, float] = (0.0, 0.0, 0.0), seed: int = 0) -> float | None:
    """Time from the fault's end to J below 1 % of J0 [s] (None: not within ``after_s``).
    ``late``: late commands, :func:`late_steps`'s (rate_hz, min_s, mean_s) with ``seed``
    (rate 0: none)."""
    cfg = exp.controller
    plant = exp.plant()
    dt = exp.dt_s
    dt_ns = int(round(dt * 1e9))
    core = make_law(cfg, rule)
    imap = exp.input_map
    n_delay = int(round(exp.delay_s / dt))
    hist: list[float] = []
    k0, k1 = int(round(t_fault_s / dt)), int(round((t_fault_s + length_s) / dt))
    n = k1 + int(round(after_s / dt))
    late_mask = late_steps(n, dt, *late, seed=seed)
    J0 = plant.objective()
    held = np.zeros(len(imap))
    zero = np.zeros(len(imap))
    k_rx = 0                                      # the step of the plant's last command received
    for kk in range(n):
        t_ns = kk * dt_ns
        in_fault = k0 <= kk < k1
        if in_fault and mode == "plant":
            core.new_j = False
            core.step(t_ns)                       # nothing reaches the stopped plant
            continue
        if kk == k1 and mode == "plant" and length_s > 0:
            for i in range(int(round(min(length_s, coast_max_s) / dt))):
                plant.step(held if i * dt < command_timeout_s else np.zeros_like(held), dt)
        j = plant.objective()
        if kk >= k1 and j < 0.01 * J0:
            return (kk - k1) * dt
        hist.append(j)
        core.new_j = not in_fault
        if not in_fault:
            core.on_j(hist[max(0, len(hist) - 1 - n_delay)], t_ns)
        core.step(t_ns)
        if late_mask[kk]:
            tau = held if (kk - k_rx) * dt <= command_timeout_s else zero
        else:
            held = np.array([core.cmd[i] if i >= 0 else 0.0 for i in imap])
            k_rx = kk
            tau = held
        plant.step(tau, dt)
    return None


def _task(args):
    configs, region, index, cases, after, coast_max, late_args = args
    from escvs_ros.verify.region import load_region
    from escvs_ros.verify.runs import Plan

    plan = Plan.build(configs, load_region(region))
    exp = plan.experiment(plan.scenarios[index])        # its noise is not replayed
    out = []
    for (t, d, mode, rule, cto) in cases:
        r = replay(exp, t, d, rule, mode, command_timeout_s=cto, after_s=after, coast_max_s=coast_max,
                   late=late_args, seed=index)
        out.append((index, t, d, mode, rule, cto, r))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("configs", nargs="+")
    ap.add_argument("--region", required=True)
    ap.add_argument("--count", type=int, default=30, help="draws of the region (its first N)")
    ap.add_argument("--at", type=float, nargs="+", default=[10.0], help="fault start(s) [s]")
    ap.add_argument("--lengths", type=float, nargs="+", default=[0.5, 2.0], help="fault lengths [s]")
    ap.add_argument("--modes", nargs="+", choices=MODES, default=list(MODES))
    ap.add_argument("--rules", nargs="+", choices=RULES, default=["keep", "last_j"])
    ap.add_argument("--command-timeouts", type=float, nargs="+", default=[0.0377],
                    help="the plant's command_timeout_s [s] (escvs-run's default: a quarter of the "
                         "fastest dither period)")
    ap.add_argument("--after", type=float, default=60.0, help="recovery window [s]")
    ap.add_argument("--coast-max", type=float, default=COAST_MAX_S,
                    help="most of a stall the plant integrates at SIGCONT [s] (0: it does not move)")
    ap.add_argument("--late-rate", type=float, default=0.0,
                    help="late commands: outages per second outside the fault (0: none; each run's "
                         "schedule is seeded with its draw's index)")
    ap.add_argument("--late-min", type=float, default=0.005, help="shortest outage [s]")
    ap.add_argument("--late-mean", type=float, default=0.003, help="mean outage beyond the shortest [s]")
    ap.add_argument("--jobs", type=int, default=2)
    a = ap.parse_args(argv)
    late_args = (a.late_rate, a.late_min, a.late_mean)
    # with late commands every run, the fault-free one too, depends on the command timeout
    ctos = a.command_timeouts if a.late_rate > 0 else [0.0]
    cases = [(t, 0.0, "dropout", "keep", c) for t in a.at for c in ctos]
    cases += [(t, d, m, r, c) for t in a.at for d in a.lengths for m in a.modes for r in a.rules
              for c in (a.command_timeouts if m == "plant" or a.late_rate > 0 else [0.0])]
    tasks = [(a.configs, a.region, i, cases, a.after, a.coast_max, late_args) for i in range(a.count)]
    rows = []
    with ProcessPoolExecutor(max_workers=max(1, a.jobs)) as ex:
        for part in ex.map(_task, tasks):
            rows.extend(part)
    free = {(i, t, c): r for (i, t, d, m, rule, c, r) in rows if d == 0.0}
    groups = defaultdict(list)
    for (i, t, d, m, rule, c, r) in rows:
        if d > 0.0:
            groups[(t, d, m, rule, c)].append((r, free[(i, t, c if a.late_rate > 0 else 0.0)]))
    inf = float("inf")
    for c in ctos:
        runs = [r for (i, t, cc), r in free.items() if cc == c]
        n_free = sum(1 for r in runs if r is not None)
        lat = f" (late commands, command timeout {c * 1e3:g} ms)" if a.late_rate > 0 else ""
        print(f"fault-free{lat}: {n_free}/{len(runs)} below 1 % of J0 within {a.after:g} s of the fault time")
    print("| at [s] | length [s] | fault | rule | command timeout [ms] | recovered | "
          "recovery - fault-free [s]: p10 / p50 / p90 |")
    print("|---|---|---|---|---|---|---|")
    for k in sorted(groups):
        t, d, m, rule, c = k
        v = groups[k]
        ok = sum(1 for r, _ in v if r is not None)
        delta = [(r if r is not None else inf) - f for r, f in v if f is not None]
        q = np.quantile(np.array(delta), [0.1, 0.5, 0.9], method="nearest") if delta else [math.nan] * 3
        qs = " / ".join("miss" if x == inf else "-" if not np.isfinite(x) else f"{x:+.1f}" for x in q)
        cto = f"{c * 1e3:g}" if m == "plant" or a.late_rate > 0 else "-"
        print(f"| {t:g} | {d:g} | {m} | {rule} | {cto} | {ok}/{len(v)} | {qs} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
