# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The outputs of a verification: ``results.json``, ``report.md``, ``worst/*.yaml`` and the
figures ``basin.png`` (pass/fail over the initial-state coordinates) and ``worst_J.png``
(the J/J0 envelope of the worst runs).

Everything here is computed from the stored runs sorted by index, so a resumed verification
writes the same files as an uninterrupted one (no wall-clock time in them).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from escvs_ros.analysis.results import to_jsonable
from escvs_ros.tuning.scenarios import write_scenario_file
from escvs_ros.verify.runs import KINDS, Plan
from escvs_ros.verify.stats import clopper_pearson_interval, quantiles, wilson_interval

QS = (0.5, 0.9, 0.95, 0.99, 1.0)
N_WORST = 5
_SEVERITY = {"pass": 0, "not_reached": 3, "not_settled": 3, "wheel_limit": 4, "command_limit": 4, "diverged": 5,
             "nonfinite": 6, "plant_error": 7, "run_error": 8}
#: (coordinate, bin edges) of the pass-rate table per system.
_BINS = {"satellite": ("angle_deg", (0.0, 45.0, 90.0, 135.0, 180.0)),
         "unicycle": ("distance", (0.0, 2.5, 5.0, 7.5, 10.0)),
         "quadcopter": ("max_angle_deg", (0.0, 37.5, 75.0, 112.5, 150.0))}
_COLORS = {"pass": "tab:green", "not_reached": "tab:orange", "not_settled": "tab:orange", "wheel_limit": "tab:purple",
           "command_limit": "tab:purple", "diverged": "tab:red", "nonfinite": "black", "plant_error": "tab:brown",
           "run_error": "tab:gray"}


def _badness(r: Mapping[str, Any]) -> float:
    tm, lvl = r.get("J_tail_max"), r.get("level")
    if tm is None or not lvl:
        return math.inf
    return float(tm) / float(lvl)


def worst_runs(runs: Sequence[Mapping[str, Any]], n: int = N_WORST) -> list[Mapping[str, Any]]:
    """The ``n`` worst runs: failures first (the most severe kind first), then the largest tail
    max over the level, then the latest settling."""
    def key(r: Mapping[str, Any]) -> tuple:
        ts = r.get("t_settle_s")
        return (r["passed"], -_SEVERITY[r["kind"]], -_badness(r), -(math.inf if ts is None else ts), r["index"])

    return sorted(runs, key=key)[:n]


def _bin_coord(system: str, c: Mapping[str, float]) -> float | None:
    if system == "quadcopter" and c:
        return max(abs(c["yaw_deg"]), abs(c["pitch_deg"]), abs(c["roll_deg"]))
    name = _BINS.get(system, ("", ()))[0]
    return c.get(name)


def pass_by_bin(system: str, runs: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Pass rate per bin of the main coordinate (angle, distance, largest Euler angle)."""
    if system not in _BINS:
        return []
    name, edges = _BINS[system]
    out = []
    for i, (lo, hi) in enumerate(zip(edges[:-1], edges[1:])):
        last = i == len(edges) - 2
        sel = [r for r in runs if (v := _bin_coord(system, r.get("coords") or {})) is not None
               and lo <= v and (v < hi or last)]
        k = sum(1 for r in sel if r["passed"])
        out.append({"coordinate": name, "from": lo, "to": hi if not last else None, "runs": len(sel), "passed": k,
                    "pass_rate": k / len(sel) if sel else None,
                    "wilson95": list(wilson_interval(k, len(sel))) if sel else None})
    return out


def summarize(plan: Plan, done: Mapping[int, Mapping[str, Any]]) -> dict[str, Any]:
    """The content of results.json."""
    runs = [done[i] for i in sorted(done)]
    n = len(runs)
    k = sum(1 for r in runs if r["passed"])
    region = plan.region
    rate = k / n if n else 0.0
    cp = clopper_pearson_interval(k, n) if n else None
    worst = worst_runs(runs)
    dur = plan.duration_s
    return to_jsonable({
        "system": plan.base.system, "configs": list(plan.configs), "region_file": region.path,
        "criteria": region.criteria.describe(), "criteria_text": region.criteria.text(dur), "duration_s": dur,
        "scenarios": region.spec.describe(), "count": len(plan.scenarios), "runs": n,
        "complete": n == len(plan.scenarios), "passed": k, "pass_rate": rate,
        "wilson95": list(wilson_interval(k, n)) if n else None,
        "clopper_pearson95": list(cp) if cp is not None else None,
        "target_pass_rate": region.target_pass_rate, "target_met": bool(n and n == len(plan.scenarios)
                                                                       and rate >= region.target_pass_rate),
        "kinds": {kd: sum(1 for r in runs if r["kind"] == kd) for kd in KINDS},
        "quantiles": {name: quantiles([r.get(name) for r in runs], QS)
                      for name in ("t_settle_s", "t_below_s", "tail_over_J0", "J_tail_mean", "J_tail_max",
                                   "uhat_peak", "command_peak_max", "wheel_speed_peak")
                      if any(name in r for r in runs)},
        "quantiles_passed": {name: quantiles([r.get(name) for r in runs if r["passed"]], QS)
                             for name in ("t_settle_s", "t_below_s", "tail_over_J0")},
        "mode": plan.mode,
        "pass_by_bin": pass_by_bin(plan.base.system, runs),
        "worst": [{"index": r["index"], "kind": r["kind"], "label": r["label"], "file": f"worst/{_worst_name(r)}",
                   "J0": r["J0"], "t_settle_s": r["t_settle_s"], "tail_over_J0": r["tail_over_J0"],
                   "J_tail_max": r["J_tail_max"], "error": r["error"], "coords": r["coords"]} for r in worst],
        "per_run": [{kk: r.get(kk) for kk in ("index", "kind", "J0", "t_below_s", "t_settle_s", "tail_over_J0",
                                               "J_tail_mean", "J_tail_max", "J_final", "uhat_peak", "command_peak_max",
                                               "wheel_speed_peak", "error", "coords", "delay_s", "noise_std_rel")}
                    for r in runs],
    })


def _worst_name(r: Mapping[str, Any]) -> str:
    return f"s{int(r['index']):04d}.yaml"


def write_worst(plan: Plan, summary: Mapping[str, Any], out: Path) -> list[Path]:
    """Each worst run as a params file: ``escvs-sim CONFIG DIR/worst/sNNNN.yaml`` reruns it."""
    d = out / "worst"
    d.mkdir(exist_ok=True)
    for old in d.glob("s*.yaml"):
        old.unlink()
    paths = []
    for w in summary["worst"]:
        sc = plan.scenarios[int(w["index"])]
        paths.append(write_scenario_file(out / w["file"], sc, plan.base.plant_cls.NODE_NAME, plan.duration_s,
                                         plan.noise_distribution, tool="escvs-verify"))
    return paths


def _fmt(v: Any, spec: str = ".3g", none: str = "n/a") -> str:
    if v is None:
        return none
    return f"{v:{spec}}"


def _pct(v: float | None) -> str:
    return "n/a" if v is None else f"{100 * v:.1f} %"


def _short(err: str, n: int = 90) -> str:
    return err if len(err) <= n else err[:n - 3] + "..."


def _interval(iv: Sequence[float] | None) -> str:
    return "n/a" if iv is None else f"[{100 * iv[0]:.1f} %, {100 * iv[1]:.1f} %]"


def headline(s: Mapping[str, Any]) -> str:
    """One line: pass rate, interval, target."""
    return (f"{s['passed']}/{s['runs']} passed ({100 * s['pass_rate']:.1f} %), 95 % Wilson {_interval(s['wilson95'])}"
            + (f", Clopper-Pearson {_interval(s['clopper_pearson95'])}" if s.get("clopper_pearson95") else "")
            + f"; target {100 * s['target_pass_rate']:.1f} %: " + ("met" if s["target_met"] else "NOT met"))


def report_md(s: Mapping[str, Any], command: str) -> str:
    """report.md."""
    lines = [f"# escvs-verify: {s['system']}, {', '.join(Path(c).name for c in s['configs'])}", "",
             f"Command: `{command}`", "",
             f"Region: `{s['region_file']}`; {s['count']} runs of {s['duration_s']:g} s "
             f"({'real time over DDS' if s['mode'] == 'ros' else 'offline simulator'}); "
             f"pass: {s['criteria_text']}.", "",
             f"**{headline(s)}**", ""]
    if not s["complete"]:
        lines += [f"(incomplete: {s['runs']} of {s['count']} runs; rerun the same command to continue)", ""]
    lines += ["| verdict | runs |", "|---|---|"] + [f"| {k} | {v} |" for k, v in s["kinds"].items() if v] + [""]
    lines += ["## Quantiles over the runs", "", "None: not reached by the quantile (e.g. never settled).", "",
              "| metric | " + " | ".join(f"p{round(q * 100)}" if q < 1 else "max" for q in QS) + " |",
              "|---|" + "---|" * len(QS)]
    for name, qv in s["quantiles"].items():
        lines.append(f"| {name} | " + " | ".join(_fmt(v, none="none") for v in qv.values()) + " |")
    for name, qv in s["quantiles_passed"].items():
        lines.append(f"| {name} (passed runs) | " + " | ".join(_fmt(v, none="none") for v in qv.values()) + " |")
    if s["pass_by_bin"]:
        lines += ["", "## Pass rate by initial state", "", "| " + s["pass_by_bin"][0]["coordinate"]
                  + " | runs | passed | rate | 95 % Wilson |", "|---|---|---|---|---|"]
        for b in s["pass_by_bin"]:
            rng = f"{b['from']:g} - {b['to']:g}" if b["to"] is not None else f">= {b['from']:g}"
            lines.append(f"| {rng} | {b['runs']} | {b['passed']} | "
                         f"{_pct(b['pass_rate'])} | "
                         f"{_interval(b['wilson95'])} |")
    lines += ["", "## Worst runs", "", "Each reruns with `escvs-sim " + " ".join(s["configs"]) + " DIR/<file>`.", "",
              "| file | verdict | J0 | t_settle [s] | tail/J0 | initial state | scenario |",
              "|---|---|---|---|---|---|---|"]
    for w in s["worst"]:
        coords = ", ".join(f"{k} {v:.3g}" for k, v in (w["coords"] or {}).items())
        lines.append(f"| {w['file']} | {w['kind']}{' (' + _short(w['error']) + ')' if w['error'] else ''} | "
                     f"{_fmt(w['J0'])} | {_fmt(w['t_settle_s'], none='never')} | {_fmt(w['tail_over_J0'])} | "
                     f"{coords} | {w['label']} |")
    lines += ["", "![basin](basin.png)", "", "![worst runs](worst_J.png)", ""]
    return "\n".join(lines)


# ----------------------------------------------------------------------------- figures
def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _panels(system: str) -> list[tuple[str, str]]:
    if system == "satellite":
        return [("axis_azimuth_deg", "angle_deg"), ("axis_elevation_deg", "angle_deg")]
    if system == "quadcopter":
        return [("yaw_deg", "pitch_deg"), ("roll_deg", "pitch_deg"), ("yaw_deg", "roll_deg")]
    if system == "unicycle":
        return [("dx", "dy"), ("heading_deg", "distance")]
    return []


def plot_basin(s: Mapping[str, Any], path: Path) -> Path | None:
    """Pass/fail scatter over the initial-state coordinates (one panel per pair)."""
    panels = _panels(s["system"])
    runs = s["per_run"]
    if not panels or not runs:
        return None
    plt = _pyplot()
    fig, axes = plt.subplots(1, len(panels), figsize=(5.0 * len(panels), 4.4), squeeze=False)
    for ax, (xk, yk) in zip(axes[0], panels):
        for kind in KINDS:
            sel = [r for r in runs if r["kind"] == kind and r.get("coords")]
            if not sel:
                continue
            ax.scatter([r["coords"][xk] for r in sel], [r["coords"][yk] for r in sel], s=14 if kind == "pass" else 26,
                       marker="o" if kind == "pass" else "x", color=_COLORS[kind], label=f"{kind} ({len(sel)})")
        if s["system"] == "unicycle" and (xk, yk) == ("dx", "dy"):
            import numpy as np

            h = np.radians([r["coords"]["heading_deg"] for r in runs])
            ax.quiver([r["coords"]["dx"] for r in runs], [r["coords"]["dy"] for r in runs], np.cos(h), np.sin(h),
                      color=[_COLORS[r["kind"]] for r in runs], width=0.004, scale=25, alpha=0.5)
            ax.plot([0.0], [0.0], "k*", ms=10)
            ax.set_aspect("equal")
        ax.set_xlabel(xk)
        ax.set_ylabel(yk)
        ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=7, loc="best")
    fig.suptitle(f"{s['system']}: {headline(s)}", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_worst(s: Mapping[str, Any], done: Mapping[int, Mapping[str, Any]], path: Path) -> Path | None:
    """J/J0 envelope (max per piece of the run) of the worst runs, log axis, with the level."""
    if not s["worst"]:
        return None
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8.0, 4.4))
    for w in s["worst"]:
        r = done[int(w["index"])]
        env = r.get("envelope") or {}
        t, y = env.get("t") or [], env.get("J_over_J0") or []
        y = [min(v, 1e30) if v is not None and v > 0 else math.nan for v in y]   # log axis: no overflow
        if t:
            ax.semilogy(t, y, lw=1.0, label=f"{w['file']} ({w['kind']})")
        if r.get("level") and r.get("J0"):
            ax.axhline(r["level"] / r["J0"], color="grey", lw=0.6, ls=":")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("J / J0 (envelope)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7)
    ax.set_title(f"{s['system']}: worst runs (dotted: pass level)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_outputs(plan: Plan, done: Mapping[int, Mapping[str, Any]], out: Path, command: str,
                  plots: bool = True) -> tuple[dict[str, Any], list[Path]]:
    """Write results.json, report.md, worst/ and the figures; returns (summary, files)."""
    s = summarize(plan, done)
    files = [out / "results.json", out / "report.md"]
    files[0].write_text(json.dumps(s, indent=2, sort_keys=True, allow_nan=False) + "\n")
    files[1].write_text(report_md(s, command))
    files += write_worst(plan, s, out)
    if plots:
        for p in (plot_basin(s, out / "basin.png"), plot_worst(s, done, out / "worst_J.png")):
            if p is not None:
                files.append(p)
    return s, files
