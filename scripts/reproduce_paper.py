#!/usr/bin/env python3
# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Reproduce the paper's three case studies offline and search the tuning guidelines.

Writes OUT/reproduction.json and OUT/reproduction.md (the tables of docs/studies/reproduction.md):
1. each case with the tables' values for --duration seconds (default 200);
2. eigenvalues of the averaged (VOC) system linearised at the optimum;
3. a grid over the paper's tuning guidelines (k low to high, omega higher, C well above A,
   filter on/off) for every case; the best converging set, if any, per case.

Usage: python scripts/reproduce_paper.py --out out/reproduction [--duration 200] [--quick]
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from escvs_ros.offline.averaging import linearise_at_optimum
from escvs_ros.offline.sim import Experiment, simulate

CASES = {"satellite": "config/satellite.yaml", "quadcopter": "config/quad.yaml", "unicycle": "config/unicycle.yaml"}
TUNED = {"satellite": "config/satellite_tuned.yaml"}

#: Alternative readings of what the paper leaves open (docs/studies/reproduction.md): (case, label, overrides).
READINGS = [
    ("satellite", "wheels driven by entries 4-6 (tau = -I_RW u_4..6)",
     {"controller": {"axes": ["none", "none", "none", "torque.x", "torque.y", "torque.z"]}}),
    ("unicycle", "entries swapped (a1, c1 -> force.x; a2, c2 -> torque.z)",
     {"controller": {"axes": ["force.x", "torque.z"]}}),
    ("unicycle", "initial heading pi/2", {"plant": {"heading0": math.pi / 2}}),
    ("unicycle", "initial heading pi", {"plant": {"heading0": math.pi}}),
    ("unicycle", "initial heading -3 pi/4 (facing the source)", {"plant": {"heading0": -3 * math.pi / 4}}),
    ("satellite", "hold compensation off (point samples held)", {"controller": {"hold_compensation": False}}),
    ("quadcopter", "hold compensation off (point samples held)", {"controller": {"hold_compensation": False}}),
]


def fmt(v, nd=3):
    """Compact number for the markdown tables."""
    if v is None:
        return "never"
    if isinstance(v, bool):
        return "yes" if v else "**no**"
    if isinstance(v, float):
        if not math.isfinite(v):
            return "inf"
        return f"{v:.{nd}g}"
    return str(v)


def cases(report: dict):
    """The per-case entries of the report (skips the readings list)."""
    return [(k, v) for k, v in report.items() if not k.startswith("_")]


def markdown(report: dict, duration: float) -> str:
    """The tables of docs/studies/reproduction.md."""
    lines = [f"Offline, dt = 1 ms, {duration:g} s, no delay or noise (`python scripts/reproduce_paper.py`).", "",
             "| case | config | J converges | t_10pct [s] | t_1pct [s] | J_tail_mean / J0 | J_tail_max / J0 "
             "| J_final / J0 | peak wheel speed [rad/s] |",
             "|---|---|---|---|---|---|---|---|---|"]
    for name, v in cases(report):
        for label, row in (("paper", v["paper"]),) + ((("tuned", v["tuned"]),) if v.get("tuned") else ()):
            j0 = row["J0"]
            tm = row["J_tail_mean"] / j0 if row["finite"] else math.inf
            tx = row["J_tail_max"] / j0 if row["finite"] else math.inf
            jf = row["J_final"] / j0 if row["finite"] else math.inf
            lines.append(f"| {name} | {label} | {fmt(row['converged'])} | {fmt(row['t_10pct_s'])} | "
                         f"{fmt(row['t_1pct_s'])} | {fmt(tm)} | {fmt(tx)} | {fmt(jf)} | "
                         f"{fmt(row.get('wheel_speed_peak_rad_s')) if name == 'satellite' else '-'} |")
    lines += ["", "'J converges': J stays below 10 % of J0 over the last 20 % of the run.", "",
              "Eigenvalues of the averaged (VOC) system linearised at the optimum (chart coordinates; the satellite's "
              "quaternion by its vector part):", "",
              "| case | eigenvalues | zero | unstable | asymptotically stable |", "|---|---|---|---|---|"]
    for name, v in cases(report):
        lin = v["linearisation"]
        ev = ", ".join(f"{a:.4g}{'+' if b >= 0 else '-'}{abs(b):.4g}j" if abs(b) > 1e-12 else f"{a:.4g}"
                       for a, b in lin["eigenvalues"])
        lines.append(f"| {name} | {ev} | {lin['n_zero']} | {lin['n_unstable']} | {fmt(lin['asymptotically_stable'])} |")
    lines += ["", "Tuning-guideline grid (k x 0.03..10, omega x 1, 2, 4, A x 0.3, 1, 3, e in {table, 0, 0.5, 1, 2}); "
              "'converged' as above; 'best' = lowest J_tail_mean among the converged:", "",
              "| case | runs | converged | best (k, omega, A scale, e) | its J_tail_mean / J0 | its J_tail_max / J0 |",
              "|---|---|---|---|---|---|"]
    for name, v in cases(report):
        b = v["best"]
        best = f"{b['k']:.4g}, {b['omega']:.4g}, {b['A_scale']:g}, {b['e']:g}" if b else "none"
        lines.append(f"| {name} | {v['n_grid']} | {v['n_converged']} | {best} | "
                     f"{fmt(b['tail_mean_over_J0']) if b else '-'} | "
                     f"{fmt(b['J_tail_max'] / b['J0']) if b else '-'} |")
    lines += ["", "Other readings (same table values otherwise):", "",
              "| case | reading | J converges | t_10pct [s] | J_tail_mean / J0 | J_final / J0 |",
              "|---|---|---|---|---|---|"]
    for row in report.get("_readings", []):
        r = row["result"]
        j0 = r["J0"]
        tm = r["J_tail_mean"] / j0 if r["finite"] else math.inf
        jf = r["J_final"] / j0 if r["finite"] else math.inf
        lines.append(f"| {row['case']} | {row['label']} | {fmt(r['converged'])} | {fmt(r['t_10pct_s'])} | "
                     f"{fmt(tm)} | {fmt(jf)} |")
    return "\n".join(lines) + "\n"


def summarise(exp: Experiment) -> dict:
    r = simulate(exp)
    m = r.metrics()
    J = r.J
    finite = bool(np.all(np.isfinite(J)))
    out = {k: m[k] for k in ("J0", "t_10pct_s", "t_1pct_s", "J_tail_mean", "J_tail_max", "J_final", "uhat_peak")}
    out["completed"] = r.completed
    out["error"] = r.error
    out["finite"] = finite
    out["tail_mean_over_J0"] = (m["J_tail_mean"] / m["J0"]) if finite and m["J_tail_mean"] is not None else None
    out["converged"] = bool(finite and r.completed and m["J_tail_max"] is not None and m["J_tail_max"] < 0.1 * m["J0"])
    if exp.system == "satellite":
        out["wheel_speed_peak_rad_s"] = float(np.max(np.abs(r.x[:, 7:10]))) if len(r.x) else None
    return out


def grid(exp: Experiment, quick: bool) -> list[dict]:
    """The tuning guidelines as a grid. Only the product k*C matters ((k, C) -> (lk, C/l) gives the
    same trajectory), so C is not varied separately: 'C well above A' is covered by scaling A."""
    cfg = exp.controller
    k0, w0, e0 = cfg.law.k, cfg.law.omega, cfg.law.e
    kf = (0.1, 0.3, 1.0, 3.0) if quick else (0.03, 0.1, 0.3, 1.0, 3.0, 10.0)
    wf = (1.0, 2.0) if quick else (1.0, 2.0, 4.0)
    af = (0.3, 1.0, 3.0)
    ef = sorted({e0, 0.0, 0.5, 1.0, 2.0})
    rows = []
    for kk, ww, aa, ee in itertools.product(kf, wf, af, ef):
        ctl = {"k": k0 * kk, "omega": w0 * ww, "A": [x * aa for x in cfg.law.A.tolist()], "e": float(ee)}
        s = summarise(exp.with_overrides(controller=ctl))
        s.update(k=ctl["k"], omega=ctl["omega"], A_scale=aa, e=ctl["e"])
        rows.append(s)
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True)
    ap.add_argument("--duration", type=float, default=200.0)
    ap.add_argument("--quick", action="store_true", help="smaller tuning grid")
    a = ap.parse_args(argv)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    report = {}
    for name, path in CASES.items():
        t0 = time.time()
        exp = Experiment.from_files(path, duration_s=a.duration)
        paper = summarise(exp)
        lin = linearise_at_optimum(exp).summary()
        rows = grid(exp, a.quick)
        conv = [r for r in rows if r["converged"]]
        best = min(conv, key=lambda r: r["tail_mean_over_J0"]) if conv else None
        tuned = summarise(Experiment.from_files(TUNED[name], duration_s=a.duration)) if name in TUNED else None
        report[name] = {"paper": paper, "tuned": tuned, "linearisation": lin, "grid": rows, "best": best,
                        "n_grid": len(rows), "n_converged": len(conv)}
        print(f"{name}: paper converged={paper['converged']} tail/J0={paper['tail_mean_over_J0']} "
              f"grid {len(conv)}/{len(rows)} converged, "
              f"best={best and {k: best[k] for k in ('k', 'omega', 'A_scale', 'e', 'tail_mean_over_J0')}} "
              f"({time.time() - t0:.1f} s)", flush=True)
    report["_readings"] = []
    for case, label, ov in READINGS:
        exp = Experiment.from_files(CASES[case], duration_s=a.duration).with_overrides(**ov)
        report["_readings"].append({"case": case, "label": label, "result": summarise(exp)})
    (out / "reproduction.json").write_text(json.dumps(report, indent=2, default=lambda o: None))
    md = markdown(report, a.duration)
    (out / "reproduction.md").write_text(md)
    print(md)
    return 0


if __name__ == "__main__":
    sys.exit(main())
