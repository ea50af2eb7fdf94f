#!/usr/bin/env python3
# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The law's J-scaling options (issue 17, item 3) against the current law, on seeded starts.

Usage::

    .venv/bin/python scripts/law_scaling_study.py [--body quad|unicycle|both] [--starts 16]
        [--seed 17] [--averaged] [--only LABEL ...] [--out FILE.md]

Offline (compiled simulator), the same starts for every variant:

* quadcopter: ``docs/tuning/quad_channels_paper/best.yaml``, each Euler angle uniform in
  +-1.0 rad, 60 s; a run passes when J is below 1 % of J0 from 5 s at the latest to 60 s;
* unicycle: ``docs/tuning/unicycle_robust_spin_paper_gains.yaml``, distance uniform in 0.5-10 m
  from the target in a uniform direction, heading uniform in [-pi, pi), 300 s; a run passes when it ends within 0.1 m.

Variants: the current law (``base``), the gain schedule on J (``gain_ref``, ``gain_power``),
the normalised update on a slow mean (``gain_ref`` with ``gain_tau_s``) and the bounded update
(``bounded_ref``), each over a small grid around the body's J scale. With ``--averaged`` the
averaged system (:func:`escvs_ros.offline.averaging.simulate_averaged`) is run from the same
starts for the grid's best variant of each option and the base. Prints a markdown table:
passes, runs lost (failed, non-finite or ending above J0), the median of J_end / J0.
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from escvs_ros.offline.averaging import simulate_averaged
from escvs_ros.offline.sim import Experiment, simulate

ROOT = Path(__file__).resolve().parent.parent
QUAD = ROOT / "docs" / "tuning" / "quad_channels_paper" / "best.yaml"
# the set measured in docs/law_scaling.md (config/unicycle_robust.yaml until its certification)
UNICYCLE = ROOT / "docs" / "tuning" / "unicycle_robust_spin_paper_gains.yaml"


def quad_starts(n: int, seed: int) -> list[dict[str, Any]]:
    """``n`` quadcopter starts, each Euler angle uniform in +-1 rad."""
    rng = np.random.default_rng(seed)
    return [{"euler0": [float(v) for v in rng.uniform(-1.0, 1.0, 3)]} for _ in range(n)]


def unicycle_starts(n: int, seed: int, target: list[float]) -> list[dict[str, Any]]:
    """``n`` unicycle starts 0.5-10 m from the target, any direction and heading."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        r = rng.uniform(0.5, 10.0)
        a = rng.uniform(-math.pi, math.pi)
        out.append({"position0": [target[0] + r * math.cos(a), target[1] + r * math.sin(a)],
                    "heading0": float(rng.uniform(-math.pi, math.pi))})
    return out


def passed(body: str, t: np.ndarray, J: np.ndarray, complete: bool) -> bool:
    """The pass criterion of the body (see the module docstring)."""
    if not complete or not np.all(np.isfinite(J)):
        return False
    if body == "quad":
        above = np.nonzero(J > 0.01 * J[0])[0]
        return above.size == 0 or t[above[-1]] < 5.0
    return math.sqrt(float(J[-1])) <= 0.1


def variants(body: str, k: float) -> list[tuple[str, dict[str, Any]]]:
    """(label, controller overrides) of the grid around the body's J scale (quad J0 <= 3,
    unicycle J0 <= 100); the schedules lower the gain far away, so each is also tried with k
    raised by ``kf`` (the gain then matches the base's at J ~ (kf - 1) J_ref)."""
    if body == "quad":
        refs, taus, brefs, kfs = (0.05, 0.15, 0.5), (1.0,), (0.01, 0.02, 0.05, 0.15, 0.5), (1.0, 2.0)
    else:
        refs, taus, brefs, kfs = (2.0, 4.0, 8.0, 30.0), (10.0,), (0.005, 0.02, 0.1, 0.5), (1.0, 1.25, 1.5)
    out: list[tuple[str, dict[str, Any]]] = [("base", {})]
    for kf in kfs:
        for r in refs:
            for p in (1.0, 0.5):
                out.append((f"schedule J_ref={r:g} p={p:g} kx{kf:g}", {"gain_ref": r, "gain_power": p, "k": k * kf}))
            for tau in taus:
                out.append((f"normalised J_ref={r:g} tau={tau:g} kx{kf:g}",
                            {"gain_ref": r, "gain_tau_s": tau, "k": k * kf}))
    for kf in kfs[:2]:
        for b in brefs:
            out.append((f"bounded J_s={b:g} kx{kf:g}", {"bounded_ref": b, "k": k * kf}))
    return out


def run_body(body: str, n: int, seed: int, averaged: bool, only: list[str] | None = None) -> list[str]:
    """Table rows of one body (``only``: just the variants with these labels)."""
    if body == "quad":
        base = Experiment.from_files(QUAD, duration_s=60.0)
        starts = quad_starts(n, seed)
    else:
        base = Experiment.from_files(UNICYCLE, duration_s=300.0)
        starts = unicycle_starts(n, seed, list(base.plant_values["target"]))
    rows = []
    best: dict[str, tuple[int, str, dict[str, Any]]] = {}
    for label, ov in variants(body, float(base.controller.law.k)):
        if only and label not in only:
            continue
        t0 = time.perf_counter()
        ok = 0
        lost = 0
        finals = []
        for st in starts:
            exp = base.with_overrides(plant=st, controller=ov)
            res = simulate(exp, record_every=10)
            good = passed(body, res.t, res.J, res.completed)
            ok += good
            end = float(res.J[-1] / res.J[0]) if res.completed and len(res.J) else math.inf
            lost += not (math.isfinite(end) and end < 1.0)
            finals.append(end)
        kind = label.split()[0]
        if kind not in best or ok > best[kind][0]:
            best[kind] = (ok, label, ov)
        med = float(np.median(finals))
        rows.append(f"| {body} | {label} | {ok}/{n} | {lost} | {med:.3g} | {time.perf_counter() - t0:.1f} s |")
        print(rows[-1], flush=True)
    if averaged:
        for _ok, label, ov in best.values():
            ok = 0
            for st in starts:
                exp = base.with_overrides(plant=st, controller=ov)
                cols = simulate_averaged(exp, dt_s=2e-3)
                J = cols["J"]
                complete = len(cols["t"]) and cols["t"][-1] >= exp.duration_s - 1e-6
                ok += passed(body, cols["t"], J, bool(complete))
            rows.append(f"| {body} (averaged) | {label} | {ok}/{n} | | | |")
            print(rows[-1], flush=True)
    return rows


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--body", choices=("quad", "unicycle", "both"), default="both")
    ap.add_argument("--starts", type=int, default=16)
    ap.add_argument("--seed", type=int, default=17)
    ap.add_argument("--averaged", action="store_true")
    ap.add_argument("--only", nargs="+", metavar="LABEL", help="run only these variants (labels as printed)")
    ap.add_argument("--out", type=Path)
    a = ap.parse_args()
    head = ["| body | variant | passed | lost | median J_end/J0 | wall |", "|---|---|---|---|---|---|"]
    print("\n".join(head), flush=True)
    rows = []
    for body in (("quad", "unicycle") if a.body == "both" else (a.body,)):
        rows += run_body(body, a.starts, a.seed, a.averaged, a.only)
    if a.out:
        a.out.write_text("\n".join(head + rows) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
