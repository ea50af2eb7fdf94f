#!/usr/bin/env python3
# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Paper law against the robust configs, on the same runs (offline simulator, escvs-sim kernels).

Usage::

    .venv/bin/python scripts/robust_study.py --out docs/robust_study [--figures docs/figures]

Writes ``results.json`` and ``table.md`` into --out and one figure per case (J on a log axis,
paper against robust) into --figures. Every row of the table carries the ``escvs-sim``
command that reproduces it. Runs one simulation at a time (modest CPU).
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

from escvs_ros.offline.averaging import linearise_at_optimum, predictor_hessian
from escvs_ros.offline.sim import Experiment, simulate

REPO = Path(__file__).resolve().parent.parent
CFG = REPO / "config"
# The unicycle rows of this study are of the spin-mode set with the paper's gains, which
# config/unicycle_robust.yaml held before its certification over config/regions/unicycle.yaml.
# The satellite's previous robust set (satellite_robust_kp7) and the quadcopter's (kp = 10 s, the
# file config/quad_robust.yaml held before its verification over config/regions/quad.yaml) moved
# to docs/tuning/ the same way.
KEPT = {"unicycle_robust": REPO / "docs" / "tuning" / "unicycle_robust_spin_paper_gains.yaml",
        "quad_robust": REPO / "docs" / "tuning" / "quad_robust_kp10.yaml",
        "satellite_robust_kp7": REPO / "docs" / "tuning" / "satellite_robust_kp7.yaml"}


def cfg_path(cfg: str) -> Path:
    """The params file of config name ``cfg`` (the kept earlier set where this study used one)."""
    return KEPT.get(cfg, CFG / f"{cfg}.yaml")
QUAD_I = [0.0075, 0.0075, 0.013]


def _cmd(cfg: str, duration: float, extra: str = "") -> str:
    return f"escvs-sim {cfg_path(cfg).relative_to(REPO)} --duration {duration:g}{extra} --out /tmp/run"


def run(cfg: str, duration: float, *, controller=None, plant=None, delay=None, noise=None, seed=1,
        record_every: int = 10):
    kw = {}
    if delay is not None:
        kw["delay_s"] = delay
    if noise is not None:
        kw["noise_std"] = noise
        kw["seed"] = seed
    exp = Experiment.from_files([cfg_path(cfg)], duration_s=duration, controller=controller or {},
                                plant=plant or {}, **kw)
    res = simulate(exp, record_every=record_every)
    m = res.metrics()
    j0 = m["J0"]
    out = {"t_1pct_s": m["t_1pct_s"], "t_10pct_s": m["t_10pct_s"],
           "J_tail_mean_rel": m["J_tail_mean"] / j0 if m["J_tail_mean"] is not None else None,
           "J_tail_max_rel": m["J_tail_max"] / j0 if m["J_tail_max"] is not None else None,
           "completed": res.completed, "error": res.error}
    above = np.nonzero(~(res.J < 0.01 * j0))[0]
    # settling: the last time J was at or above 1 % of J0 (None: never below after it)
    out["t_settle_1pct_s"] = (None if len(above) and above[-1] == len(res.J) - 1
                              else float(res.t[above[-1] + 1]) if len(above) else 0.0)
    if not all(math.isfinite(v) for v in res.J):
        out["J_tail_mean_rel"] = out["J_tail_max_rel"] = math.inf
    tail = res.t >= 0.8 * duration
    if noise:
        ratio = np.abs(res.J_measured[tail] - res.J[tail]) / res.J[tail]
        out["noise_over_J_tail_median"] = float(np.median(ratio))
        out["noise_over_J_tail_p90"] = float(np.percentile(ratio, 90))
    if exp.system == "satellite":
        out["wheel_max_rad_s"] = float(np.max(np.abs(res.x[:, 7:10])))
    if exp.system == "unicycle":
        d = np.sqrt(res.J)
        out["dist_60s_m"] = float(np.interp(60.0, res.t, d))
        out["dist_end_m"] = float(d[-1])
    return out, res


def eig(cfg: str, controller=None):
    exp = Experiment.from_files([cfg_path(cfg)], controller=controller or {})
    lin = linearise_at_optimum(exp)
    s = lin.summary()
    return {"eigenvalues": s["eigenvalues"], "n_zero": s["n_zero"], "n_unstable": s["n_unstable"],
            "max_real": max(e[0] for e in s["eigenvalues"])}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True)
    ap.add_argument("--figures", default=None)
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows: list[dict] = []
    series: dict[str, list] = {}

    def add(case, law, cfg, duration, cmd_extra="", fig=None, **kw):
        r, res = run(cfg, duration, **kw)
        r.update(case=case, law=law, command=_cmd(cfg, duration, cmd_extra))
        rows.append(r)
        print(json.dumps(r), flush=True)
        for name in ((fig,) if isinstance(fig, str) else fig or ()):
            series.setdefault(name, []).append((f"{law}: {case}", res.t, res.J / res.J[0]))
        return r

    # quadcopter: nominal and +-30 % inertia (controller unchanged)
    for law, cfg in (("paper", "quad"), ("robust", "quad_robust")):
        add("quad nominal", law, cfg, 60.0, fig="quad")
        for s in (0.7, 1.3):
            add(f"quad inertia x{s}", law, cfg, 60.0, cmd_extra=f"  # + quadcopter_sim.inertia x{s}",
                plant={"inertia": [x * s for x in QUAD_I]}, fig="quad_inertia")
    # the leak variant (not in the config: see its header)
    add("quad nominal, + leak 0.2", "robust", "quad_robust", 60.0, "  # + escvs_controller.leak 0.2",
        controller={"leak": 0.2})
    for s in (0.7, 1.3):
        add(f"quad inertia x{s}, + leak 0.2", "robust", "quad_robust", 60.0,
            f"  # + quadcopter_sim.inertia x{s}, escvs_controller.leak 0.2",
            controller={"leak": 0.2}, plant={"inertia": [x * s for x in QUAD_I]})
    # the averaged condition against simulation: variants of the proportional path
    # (the label's "averaged: stable/unstable" is computed from the linearisation, not assumed)
    for label, extra, ctrl in (("kp=30, wl=0.5", "kp 30.0, lpf_cutoff 0.5", {"kp": 30.0, "lpf_cutoff": 0.5}),
                               ("kp=3", "kp 3.0", {"kp": 3.0}),
                               ("leak only, kp=0", "kp 0.0, leak 0.2", {"kp": 0.0, "leak": 0.2}),
                               ("1 stage", "lpf_stages 1", {"lpf_stages": 1})):
        ev = eig("quad_robust", ctrl)
        word = "stable" if ev["n_unstable"] == 0 else "unstable"
        r = add(f"quad {label} (averaged: {word})", "robust", "quad_robust", 60.0,
                f"  # + escvs_controller.{extra}", controller=ctrl)
        r["averaged"] = ev
    # quadcopter: known delay, dither-period rule omega = 2 pi / tau_est
    for tau in (0.05, 0.1):
        add(f"quad delay {tau} s", "paper", "quad", 60.0, f" --delay {tau}", delay=tau, fig="quad_delay")
        for law, cfg in (("paper", "quad"), ("robust", "quad_robust")):
            for est, label in ((1.0, "omega=2pi/tau"), (0.8, "omega=2pi/(0.8 tau)"),
                               (1.2, "omega=2pi/(1.2 tau)"), (2.0, "omega*tau=pi"), (0.5, "omega*tau=4pi")):
                w = 2 * math.pi / (est * tau)
                figs = ("quad_delay",) if est == 1.0 else ()
                if est == 1.0 and law == "robust":
                    figs += (f"quad_delay_predictor_{tau}",)
                add(f"quad delay {tau} s, {label}", law, cfg, 60.0,
                    f" --delay {tau}  # + escvs_controller.omega {w:.4f}", delay=tau,
                    controller={"omega": w}, fig=figs)
        # the carrier shifted by the delay instead (either sign), default omega
        for law, cfg in (("paper", "quad"), ("robust", "quad_robust")):
            for sgn in (1, -1):
                ph = (sgn * 25.0 * tau + math.pi) % (2 * math.pi) - math.pi
                add(f"quad delay {tau} s, demod_phase {ph:+.2f} (carrier shift)", law, cfg, 60.0,
                    f" --delay {tau}  # + escvs_controller.demod_phase {ph:.4f}", delay=tau,
                    controller={"demod_phase": ph})
    # quadcopter: known delay, the delay predictor (delay_comp_s = D_hat, delay_comp_hessian =
    # H_hat of the averaged model) at the config's omega and combined with the dither-period
    # rule omega = 2 pi / D_hat, for an exact and a +-20 % wrong estimate D_hat = est * tau
    h_hat = predictor_hessian(Experiment.from_files([cfg_path("quad_robust")]))
    for tau in (0.05, 0.1):
        fig = f"quad_delay_predictor_{tau}"
        add(f"quad delay {tau} s", "robust", "quad_robust", 60.0, f" --delay {tau}", delay=tau, fig=fig)
        for est in (1.0, 0.8, 1.2):
            d_hat = est * tau
            w = 2 * math.pi / d_hat
            pred = {"delay_comp_s": d_hat, "delay_comp_hessian": h_hat}
            what = f"delay_comp_s {d_hat:.4g}, delay_comp_hessian {h_hat:.4g}"
            lab = "D_hat=tau" if est == 1.0 else f"D_hat={est:g} tau"
            add(f"quad delay {tau} s, predictor {lab}", "robust", "quad_robust", 60.0,
                f" --delay {tau}  # + escvs_controller.{what}", delay=tau, controller=pred,
                fig=fig if est == 1.0 else None)
            add(f"quad delay {tau} s, predictor + omega=2pi/D_hat, {lab}", "robust", "quad_robust", 60.0,
                f" --delay {tau}  # + escvs_controller.omega {w:.4f}, {what}", delay=tau,
                controller={**pred, "omega": w}, fig=fig)
            if est != 1.0:
                add(f"quad delay {tau} s, omega=2pi/D_hat, {lab} (rule alone)", "robust", "quad_robust", 60.0,
                    f" --delay {tau}  # + escvs_controller.omega {w:.4f}", delay=tau, controller={"omega": w},
                    fig=fig)
        # why the rule works: the dither phase over the delay, omega tau, scanned across 2 pi
        for th in (1.5, 1.75, 1.9, 2.1, 2.25):
            w = th * math.pi / tau
            add(f"quad delay {tau} s, omega*tau={th:g} pi (sin {math.sin(th * math.pi):+.2f})", "robust",
                "quad_robust", 60.0, f" --delay {tau}  # + escvs_controller.omega {w:.4f}", delay=tau,
                controller={"omega": w})
    # quadcopter: noise (uniform, std as a fraction of J0 = 0.14283785)
    j0 = 0.14283785
    for frac in (0.0005, 0.001, 0.005, 0.01, 0.05, 0.25):
        for law, cfg in (("paper", "quad"), ("robust", "quad_robust")):
            add(f"quad noise {100 * frac:g} % J0", law, cfg, 60.0, f" --noise-std {frac * j0:.6g} --seed 1",
                noise=frac * j0, fig="quad_noise" if frac in (0.005, 0.25) else None)
    # satellite, unicycle
    for law, cfg in (("paper", "satellite"), ("robust", "satellite_robust_kp7")):
        add("satellite", law, cfg, 100.0, fig="satellite")
    # satellite beyond 100 s: the slow pair damped (config) against the previous options
    # (kp = 1 s, weakly unstable) and each damping option alone
    sat_kp1 = {"e": 0.0, "k": 5.0, "kp": 1.0, "lpf_stages": 3, "lpf_cutoff": 0.5}
    for label, cfg, extra, ctrl in (
            ("satellite 300 s", "satellite_robust_kp7", "", {}),
            ("satellite 300 s, previous options e=0 k=5 kp=1", "satellite",
             "e 0.0, k 5.0, kp 1.0, lpf_stages 3, lpf_cutoff 0.5", sat_kp1),
            ("satellite 300 s, previous options + leak 0.05", "satellite",
             "e 0.0, k 5.0, kp 1.0, lpf_stages 3, lpf_cutoff 0.5, leak 0.05", dict(sat_kp1, leak=0.05)),
            ("satellite 300 s, kp=7 without leak", "satellite_robust_kp7", "leak 0.0", {"leak": 0.0}),
            ("satellite 300 s, kp=1 with leak", "satellite_robust_kp7", "kp 1.0", {"kp": 1.0})):
        ev = eig(cfg, ctrl)
        word = "stable" if ev["n_unstable"] == 0 else "unstable"
        r = add(f"{label} (averaged: {word})", "robust", cfg, 300.0,
                f"  # + escvs_controller.{extra}" if extra else "", controller=ctrl,
                fig="satellite_300" if label in ("satellite 300 s", "satellite 300 s, previous options e=0 k=5 kp=1")
                else None)
        r["averaged"] = ev
    # satellite: plant error, delay and noise (J0 = 0.97472)
    for s in (0.7, 1.3):
        add(f"satellite 300 s, inertia x{s}", "robust", "satellite_robust_kp7", 300.0,
            f"  # + satellite_sim.inertia x{s}", plant={"inertia": [s, 2 * s, 3 * s]})
    sat_j0 = 0.97472
    lowripple = {"k": 0.2, "e": 1.0, "A": [20 * a for a in (3.3336e-5, 5.0e-5, 4.44e-5, -6.64e-3, -2.0e-3, -2.64e-3)]}
    for tau, frac in ((0.002, 0.0), (0.02, 0.0), (0.0, 0.001), (0.02, 0.001)):
        extra = (f" --delay {tau}" if tau else "") + (f" --noise-std {frac * sat_j0:.6g} --seed 1" if frac else "")
        label = f"satellite 200 s, delay {tau * 1e3:g} ms, noise {100 * frac:g} % J0"
        for law, ctrl, note in (("robust", {}, ""),
                                ("robust", lowripple, "  # + escvs_controller.k 0.2, e 1.0, A x20")):
            add(label + (", k 0.2, e 1, A x20" if ctrl else ""), law, "satellite_robust_kp7", 200.0, extra + note,
                controller=ctrl, delay=tau or None, noise=frac * sat_j0 if frac else None)
    # which part of that helps: the small ripple (k 0.2, A x20) without the filter, the filter alone
    for label, ctrl, note in (("k 0.2, A x20, e 0", dict(lowripple, e=0.0), "k 0.2, e 0.0, A x20"),
                              ("e 1 (k 4)", {"e": 1.0}, "e 1.0")):
        add(f"satellite 200 s, delay 10 ms, {label}", "robust", "satellite_robust_kp7", 200.0,
            f" --delay 0.01  # + escvs_controller.{note}", controller=ctrl, delay=0.01)
    for law, cfg in (("paper", "unicycle"), ("robust", "unicycle_robust")):
        add("unicycle", law, cfg, 200.0, fig="unicycle")
    # unicycle spin mode: turn rate Omega (bias = d_omega * Omega) and demodulation phase
    for W in (3.0, 1.5, 1.0):
        r = add(f"unicycle spin Omega={W:g}", "robust", "unicycle_robust", 200.0,
                f"  # + escvs_controller.bias [{0.1 * W:g}, 0.0]", controller={"bias": [0.1 * W, 0.0]})
        r["averaged_rate_1_s"] = 12.5 * 5.2e-3 * 2.4 / (2 * W * W)
    rows[-4]["averaged_rate_1_s"] = 12.5 * 5.2e-3 * 2.4 / (2 * 2.0 * 2.0)   # the config itself
    for ph in (0.0, math.pi / 2, math.pi - 0.24):
        add(f"unicycle spin demod_phase={ph:.2f}", "robust", "unicycle_robust", 200.0,
            f"  # + escvs_controller.demod_phase {ph:.4f}", controller={"demod_phase": ph})
    eigs = {}
    for cfg in ("quad", "quad_robust", "satellite", "satellite_robust_kp7", "unicycle", "unicycle_robust"):
        try:
            eigs[cfg] = eig(cfg)
        except Exception as exc:  # noqa: BLE001 - reported, not hidden
            eigs[cfg] = {"error": str(exc)}
        print(cfg, json.dumps(eigs[cfg]), flush=True)
    (out / "results.json").write_text(json.dumps({"rows": rows, "eigenvalues": eigs}, indent=1))
    lines = ["| case | law | t_1pct [s] | stays < 1 % from [s] | J_tail mean / J0 | J_tail max / J0 | extra "
             "| command |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        extra = []
        if "wheel_max_rad_s" in r:
            extra.append(f"wheels max {r['wheel_max_rad_s']:.0f} rad/s")
        if "dist_60s_m" in r:
            extra.append(f"{r['dist_60s_m']:.3g} m at 60 s, {r['dist_end_m']:.3g} m at 200 s")
        if "averaged_rate_1_s" in r:
            rate = r["averaged_rate_1_s"]
            extra.append(f"averaged: rate {rate:.3g} 1/s, {math.sqrt(2) * math.exp(-60 * rate):.2g} m at 60 s, "
                         f"{math.sqrt(2) * math.exp(-200 * rate):.2g} m at 200 s")
        if "noise_over_J_tail_median" in r:
            extra.append(f"|noise|/J tail median {r['noise_over_J_tail_median']:.2g}, "
                         f"p90 {r['noise_over_J_tail_p90']:.2g}")
        if r["error"]:
            extra.append("error: " + r["error"][:60])
        t1 = "-" if r["t_1pct_s"] is None else f"{r['t_1pct_s']:.2f}"
        fmt = lambda v: "-" if v is None else f"{v:.2g}"  # noqa: E731
        ts = "-" if r["t_settle_1pct_s"] is None else f"{r['t_settle_1pct_s']:.2f}"
        lines.append(f"| {r['case']} | {r['law']} | {t1} | {ts} | {fmt(r['J_tail_mean_rel'])} | "
                     f"{fmt(r['J_tail_max_rel'])} | {'; '.join(extra)} | `{r['command']}` |")
    (out / "table.md").write_text("\n".join(lines) + "\n")
    if args.figures:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fdir = Path(args.figures)
        fdir.mkdir(parents=True, exist_ok=True)
        for name, curves in series.items():
            fig, ax = plt.subplots(figsize=(7, 4))
            for label, t, jr in curves:
                ax.semilogy(t, np.maximum(jr, 1e-12), label=label, lw=1.0,
                            ls="--" if label.startswith("paper") else "-")
            ax.set_xlabel("t [s]")
            ax.set_ylabel("J / J0")
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(fontsize=7)
            if all(label.startswith("robust") for label, _t, _j in curves):
                ax.set_title(f"{name}: robust law, delay predictor vs dither-period rule")
            else:
                ax.set_title(f"{name}: paper law (dashed) vs robust (solid)")
            fig.tight_layout()
            fig.savefig(fdir / f"robust_{name}.png", dpi=110)
            plt.close(fig)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
