#!/usr/bin/env python3
# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The delay predictor's Hessian estimate scaled away from the model value (offline simulator).

Usage::

    .venv/bin/python scripts/delay_predictor_sweep.py [--out docs/robust_study/predictor_hessian_sweep.md]

Quadcopter robust config, measurement delay tau in {0.05, 0.1} s, delay estimate
D_hat = est * tau (est in {1, 0.8, 1.2}), predictor delay_comp_s = D_hat with
delay_comp_hessian = f * H_hat (H_hat from :func:`escvs_ros.offline.averaging.predictor_hessian`),
at the config's omega and with the dither-period rule omega = 2 pi / D_hat; then, without the
predictor, a dither-phase rule from the first-order ripple picture (docs/concepts/options.md "Delay predictor").
Prints (and writes) markdown tables: t_1pct and the tail mean / J0 over the last 20 % of 60 s.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from escvs_ros.offline.averaging import predictor_hessian
from escvs_ros.offline.sim import Experiment, simulate

#: the kp = 10 s robust set studied here (was config/quad_robust.yaml until issue 17)
CFG = Path(__file__).resolve().parent.parent / "docs" / "tuning" / "quad_robust_kp10.yaml"
FACTORS = (0.0, 1.0, 3.0, 10.0, 30.0, 100.0, -10.0)


def _cell(m: dict) -> str:
    j0 = m["J0"]
    tail = m["J_tail_mean"]
    if tail is None or not math.isfinite(tail) or tail > 10 * j0:
        return "diverges"
    t1 = "never" if m["t_1pct_s"] is None else f"{m['t_1pct_s']:.2f} s"
    return f"{t1}, {tail / j0:.2g}"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=None, help="also write the table to this file")
    args = ap.parse_args()
    h_hat = predictor_hessian(Experiment.from_files([CFG]))
    head = ["| delay, estimate | omega | " + " | ".join(f"H = {f:g} H_hat" for f in FACTORS) + " |",
            "|---|---|" + "---|" * len(FACTORS)]
    lines = list(head)
    print("\n".join(head), flush=True)
    for tau in (0.05, 0.1):
        for est in (1.0, 0.8, 1.2):
            d_hat = est * tau
            for rule in (False, True):
                cells = []
                for f in FACTORS:
                    ctrl = {"delay_comp_s": d_hat, "delay_comp_hessian": f * h_hat}
                    if rule:
                        ctrl["omega"] = 2 * math.pi / d_hat
                    exp = Experiment.from_files([CFG], duration_s=60.0, delay_s=tau, controller=ctrl)
                    cells.append(_cell(simulate(exp, record_every=10).metrics()))
                omega = "2 pi / D_hat" if rule else "25 (config)"
                line = f"| {tau} s, D_hat = {est:g} tau | {omega} | " + " | ".join(cells) + " |"
                lines.append(line)
                print(line, flush=True)
    lines2 = _ripple_phase_rule()
    if args.out:
        Path(args.out).write_text(f"H_hat = {h_hat:.6g} 1/s^2 (model value); cells: t_1pct, J_tail mean / J0 "
                                  "(60 s, tail = last 20 %)\n\n" + "\n".join(lines) + "\n\n"
                                  "A rule from the first-order ripple picture (docs/concepts/options.md): "
                                  "omega D_hat - atan(d/omega) = theta (d = 13.33 1/s), optionally with the "
                                  "carrier aligned (demod_phase = -theta), no predictor. Cells for D_hat = "
                                  "tau / 0.8 tau / 1.2 tau.\n\n" + "\n".join(lines2) + "\n")
    return 0


def _ripple_phase_rule() -> list[str]:
    lines = ["| theta | carrier | delay | D_hat = tau | D_hat = 0.8 tau | D_hat = 1.2 tau |",
             "|---|---|---|---|---|---|"]
    print("\n".join(lines), flush=True)
    for th in (1.5, 1.6, 1.75):
        for align in (False, True):
            for tau in (0.05, 0.1):
                cells = []
                for est in (1.0, 0.8, 1.2):
                    d_hat = est * tau
                    w = th * math.pi / d_hat
                    for _ in range(50):          # omega d_hat - atan(d / omega) = theta pi
                        w = (th * math.pi + math.atan(13.33 / w)) / d_hat
                    ctrl = {"omega": w}
                    if align:
                        ctrl["demod_phase"] = math.remainder(-th * math.pi, 2 * math.pi)
                    exp = Experiment.from_files([CFG], duration_s=60.0, delay_s=tau, controller=ctrl)
                    cells.append(_cell(simulate(exp, record_every=10).metrics()))
                line = (f"| {th:g} pi | {'aligned' if align else 'not shifted'} | {tau} s | "
                        + " | ".join(cells) + " |")
                lines.append(line)
                print(line, flush=True)
    return lines


if __name__ == "__main__":
    raise SystemExit(main())
