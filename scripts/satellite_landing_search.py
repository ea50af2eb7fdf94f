#!/usr/bin/env python3
# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Random sets of the satellite's robust law on the nominal plant: where J settles (offline).

Usage::

    .venv/bin/python scripts/satellite_landing_search.py --out DIR [--space wide|focused]
        [--n 400] [--seed 1] [--duration 300]

Each set is one ``escvs-sim``-equivalent run of ``config/satellite.yaml`` (the paper's plant and C)
with the law's values replaced: k, omega, e, kp, lpf_cutoff, lpf_stages, leak, and A as a factor
of Table 1's A. Appends one JSON line per set to
``DIR/sets.jsonl`` (the values, the slowest nonzero averaged eigenvalue, t_1pct, the time from
which J stays below 1 % of J0, J/J0 at 100/200 s and at the end, the mean over the last 20 %,
the wheel peak) and prints a summary. The counts of docs/studies/tuning.md ("1000 random sets", "a 300-set random
search") come from ``--space wide --n 400 --seed 1`` plus ``--n 600 --seed 2``, and from
``--space focused --n 300 --seed 3``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from escvs_ros.offline.averaging import linearise_at_optimum
from escvs_ros.offline.sim import Experiment, simulate

REPO = Path(__file__).resolve().parent.parent


def draw(rng: np.random.Generator, space: str) -> dict:
    """One set of controller values (A as a factor under the key ``A_scale``)."""
    def lu(a: float, b: float) -> float:
        return float(np.exp(rng.uniform(np.log(a), np.log(b))))

    if space == "focused":
        return dict(k=lu(3, 8), omega=lu(50, 100), A_scale=lu(0.7, 1.5), e=0.0, kp=lu(3, 12),
                    lpf_cutoff=lu(0.5, 2), lpf_stages=3, leak=lu(0.01, 0.05))
    e = rng.uniform(-5, 25)
    return dict(k=lu(0.1, 10), omega=lu(20, 150), A_scale=lu(0.5, 10), e=0.0 if e < 1e-3 else e,
                kp=(lu(0.3, 30) if rng.random() < 0.7 else 0.0), lpf_cutoff=lu(0.2, 5),
                lpf_stages=int(rng.choice([2, 3, 4])), leak=lu(0.005, 0.5))


def evaluate(base: Experiment, values: dict, duration: float) -> dict:
    """Run one set; the record of the module docstring."""
    a0 = np.asarray(base.controller_values["A"], dtype=float)
    ctrl = {k: v for k, v in values.items() if k != "A_scale"}
    ctrl["A"] = list(a0 * values["A_scale"])
    exp = base.with_overrides(controller=ctrl, duration_s=duration)
    lin = linearise_at_optimum(exp)
    top = max((c for c in lin.eigenvalues if abs(c) > lin.tol), key=lambda c: c.real)
    r = simulate(exp, record_every=100)
    j = r.J / r.J[0]
    below = j < 0.01
    above = np.nonzero(~below)[0]
    done = r.completed
    stay = None
    if done:
        stay = 0.0 if not len(above) else (float(r.t[above[-1] + 1]) if above[-1] + 1 < len(j) else None)
    return dict(values=values, eig=[float(top.real), float(top.imag)],
                t_1pct=float(r.t[np.argmax(below)]) if below.any() else None, stays_below_from=stay,
                j100=float(np.interp(100.0, r.t, j)), j200=float(np.interp(200.0, r.t, j)),
                j_end=float(j[-1]), tail=float(np.mean(j[r.t >= 0.8 * duration])) if done else None,
                wheel_peak=float(np.max(np.abs(r.x[:, 7:10]))), error=r.error)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True)
    ap.add_argument("--space", choices=("wide", "focused"), default="wide")
    ap.add_argument("--n", type=int, default=400)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--duration", type=float, default=300.0)
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    base = Experiment.from_files([REPO / "config" / "satellite.yaml"])
    rng = np.random.default_rng(args.seed)
    recs = []
    with open(out / "sets.jsonl", "a", encoding="utf-8") as f:
        for _ in range(args.n):
            rec = evaluate(base, draw(rng, args.space), args.duration)
            recs.append(rec)
            f.write(json.dumps(rec) + "\n")
            f.flush()
    ok = [r for r in recs if r["error"] is None and r["wheel_peak"] <= 500.0]
    damped = [r for r in ok if r["eig"][0] < 0.0]
    print(f"{len(recs)} sets; {len(ok)} ran with wheels <= 500 rad/s, {len(damped)} of them damped; "
          f"{sum(r['tail'] < 0.01 for r in ok)} with the tail below 1 % of J0; "
          f"{sum(r['stays_below_from'] is not None and r['stays_below_from'] <= 100.0 for r in ok)} "
          "below 1 % from <= 100 s to the end")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
