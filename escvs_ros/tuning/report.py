# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Outputs of ``escvs-tune`` in DIR: best.yaml, scenario files, trials.csv, report.md, PNGs."""

from __future__ import annotations

import csv
import json
import math
import shlex
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from escvs_ros.offline.averaging import linearise_at_optimum
from escvs_ros.offline.sim import Experiment, simulate
from escvs_ros.schemas.controller import NODE_NAME as CONTROLLER_NODE
from escvs_ros.schemas.files import load_params_files
from escvs_ros.tuning.objective import CONVERGED_TAIL, converged
from escvs_ros.tuning.scenarios import write_scenario_file
from escvs_ros.tuning.study import Problem, TuneSettings, feasible_complete, pareto_front, pick_best

#: Label of the input config's own values in the report (the paper's values when the config is the paper's).
CONFIG_LABEL = "config"
#: Keys of escvs-sim's metrics.json that the report quotes (and the tests compare exactly).
SIM_KEYS = ("J0", "t_10pct_s", "t_1pct_s", "J_tail_mean", "J_tail_max", "J_final", "uhat_peak")


def fmt_value(v: Any, nd: int = 3) -> str:
    """A report cell: "never" for a missing time (None), yes/no, 3 significant digits, inf."""
    if v is None:
        return "never"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.{nd}g}" if math.isfinite(v) else "inf"
    return str(v)


def best_params_doc(configs: Sequence[str], controller: Mapping[str, Any],
                    plant: Mapping[str, Mapping[str, Any]] | None = None) -> dict[str, Any]:
    """The merged params document of ``configs`` with the controller values replaced and the
    ``plant`` values (``{plant node: {param: value}}``, e.g. the study's ``duration_s``) set."""
    sections = load_params_files(configs)
    doc: dict[str, Any] = {}
    for node, params in sections.items():
        key = "/**" if node == "*" else node
        doc[key] = {"ros__parameters": dict(params)}
    doc.setdefault(CONTROLLER_NODE, {"ros__parameters": {}})
    doc[CONTROLLER_NODE]["ros__parameters"].update({k: v for k, v in controller.items()})
    for node, values in (plant or {}).items():
        doc.setdefault(node, {"ros__parameters": {}})["ros__parameters"].update(dict(values))
    return doc


def write_best_yaml(path: Path, configs: Sequence[str], controller: Mapping[str, Any], header: Sequence[str],
                    plant: Mapping[str, Mapping[str, Any]] | None = None) -> Path:
    """Write the params file of ``configs`` with the tuned ``controller`` (and ``plant``, see
    :func:`best_params_doc`) values to ``path``, ``header`` as comments."""
    doc = best_params_doc(configs, controller, plant)
    text = "".join(f"# {h}\n" for h in header) + yaml.safe_dump(doc, sort_keys=False, default_flow_style=None)
    path.write_text(text)
    return path


def write_trials_csv(path: Path, study, settings: TuneSettings) -> Path:
    """One row per trial: number, state, values, params, headline attributes."""
    trials = study.get_trials(deepcopy=False)
    pnames = sorted({k for t in trials for k in t.params})
    nobj = settings.objective.n_objectives
    vnames = ["value"] if nobj == 1 else ["t1pct_q_s", "tail_q"]
    attrs = ["feasible", "tail_worst", "tail_max_worst", "t1pct_worst", "t_settle_worst", "t10pct_q",
             "wheel_speed_peak_worst",
             "command_peak_worst", "wall_s", "pruned_reason"]
    cons = [f"constraint_{c}" for c in settings.objective.constraint_names()]
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["number", "state", *vnames, *pnames, *attrs, *cons, "datetime_start", "duration_s"])
        for t in trials:
            vals = list(t.values) if t.values is not None else [""] * nobj
            dur = ((t.datetime_complete - t.datetime_start).total_seconds()
                   if t.datetime_complete and t.datetime_start else "")
            c = t.user_attrs.get("constraints") or [""] * len(cons)
            w.writerow([t.number, t.state.name, *vals, *[t.params.get(p, "") for p in pnames],
                        *[t.user_attrs.get(a, "") for a in attrs], *c,
                        t.datetime_start.isoformat() if t.datetime_start else "", dur])
    return path


def _plots(out: Path, study, settings: TuneSettings) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import optuna

    written = []
    trials = study.get_trials(deepcopy=False)
    done = [t for t in trials if t.state == optuna.trial.TrialState.COMPLETE]
    # history
    fig, ax = plt.subplots(figsize=(7, 4))
    nobj = settings.objective.n_objectives
    for feas, col, lab in ((True, "tab:blue", "feasible"), (False, "tab:red", "infeasible")):
        pts = [(t.number, t.values[0]) for t in done if bool(t.user_attrs.get("feasible")) == feas]
        if pts:
            ax.scatter(*zip(*pts), s=12, c=col, label=lab)
    pr = [t.number for t in trials if t.state == optuna.trial.TrialState.PRUNED]
    if pr:
        for n in pr:
            ax.axvline(n, color="0.85", lw=0.6, zorder=0)
    fe = sorted((t for t in done if t.user_attrs.get("feasible")), key=lambda t: t.number)
    if fe:
        best, xs, ys = math.inf, [], []
        for t in fe:
            best = min(best, t.values[0])
            xs.append(t.number)
            ys.append(best)
        ax.step(xs, ys, where="post", color="k", label="best feasible")
    if any(t.values[0] > 0 for t in done):
        ax.set_yscale("log")
    ax.set_xlabel("trial (grey lines: pruned)")
    ax.set_ylabel("objective" if nobj == 1 else "t_1pct quantile [s]")
    ax.set_title(f"optimisation history: {settings.study_name}")
    if done:
        ax.legend(fontsize=8)
    fig.tight_layout()
    p = out / "history.png"
    fig.savefig(p, dpi=110)
    plt.close(fig)
    written.append(p)
    # importances
    try:
        from optuna.importance import get_param_importances

        if len(done) < 8 or len(done[0].params) < 2:
            raise ValueError("too few trials or parameters for importances")
        imp = get_param_importances(study, target=(lambda t: t.values[0]) if nobj > 1 else None)
    except Exception:  # noqa: BLE001 - too few trials or a single parameter
        imp = {}
    if imp:
        fig, ax = plt.subplots(figsize=(6, 0.5 + 0.4 * len(imp)))
        names = list(imp)[::-1]
        ax.barh(names, [imp[n] for n in names])
        ax.set_xlabel("importance (PED-ANOVA, first objective)")
        fig.tight_layout()
        p = out / "importances.png"
        fig.savefig(p, dpi=110)
        plt.close(fig)
        written.append(p)
    if nobj > 1 and done:
        fig, ax = plt.subplots(figsize=(6, 4.5))
        feas = feasible_complete(study)
        front = pareto_front(feas)
        ax.scatter([t.values[0] for t in done], [t.values[1] for t in done], s=10, c="0.7", label="trials")
        if front:
            fs = sorted(front, key=lambda t: t.values[0])
            ax.plot([t.values[0] for t in fs], [t.values[1] for t in fs], "o-", c="tab:red",
                    label="Pareto front (feasible)")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("t_1pct quantile over the batch [s]")
        ax.set_ylabel("J_tail_mean / J0 quantile")
        ax.legend(fontsize=8)
        fig.tight_layout()
        p = out / "pareto.png"
        fig.savefig(p, dpi=110)
        plt.close(fig)
        written.append(p)
    return written


def _j_plot(out: Path, problem: Problem, sets: Mapping[str, Mapping[str, Any]]) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(sets), figsize=(6 * len(sets), 4), sharey=True, squeeze=False)
    for ax, (label, ctl) in zip(axes[0], sets.items()):
        for sc in problem.scenarios:
            r = simulate(problem.experiment(ctl, sc), record_every=10)
            ax.semilogy(r.t, np.maximum(r.J / r.J[0], 1e-12), lw=0.7)
        ax.set_title(label)
        ax.set_xlabel("t [s]")
        ax.grid(True, which="both", alpha=0.3)
    axes[0][0].set_ylabel("J / J0 (every scenario)")
    fig.tight_layout()
    p = out / "best_J.png"
    fig.savefig(p, dpi=110)
    plt.close(fig)
    return p


def _eig_row(exp: Experiment) -> dict[str, Any]:
    try:
        return linearise_at_optimum(exp).summary()
    except Exception as exc:  # noqa: BLE001 - reported, not fatal
        return {"error": f"{type(exc).__name__}: {exc}"}


def _eig_text(s: Mapping[str, Any]) -> str:
    if "error" in s:
        return s["error"]
    return ", ".join(f"{a:.4g}{'+' if b >= 0 else '-'}{abs(b):.4g}j" if abs(b) > 1e-12 else f"{a:.4g}"
                     for a, b in s["eigenvalues"])


def write_outputs(out: Path, study, settings: TuneSettings, *, command: Sequence[str], wall_s: float,
                  n_new: int, variants: Mapping[str, Mapping[str, Any]] | None = None,
                  plots: bool = True) -> dict[str, Any]:
    """Write every output (the figures only with ``plots``); returns a summary (best trial,
    paths, feasibility)."""
    import optuna

    problem = Problem.build(settings)
    out.mkdir(parents=True, exist_ok=True)
    sdir = out / "scenarios"
    sdir.mkdir(exist_ok=True)
    plant_node = problem.base.plant_cls.NODE_NAME
    sfiles = [write_scenario_file(sdir / f"s{sc.index:02d}.yaml", sc, plant_node, settings.duration_s,
                                  problem.noise_distribution) for sc in problem.scenarios]
    written: list[Path] = [write_trials_csv(out / "trials.csv", study, settings)]
    if plots:
        written += _plots(out, study, settings)
    trials = study.get_trials(deepcopy=False)
    states = {s.name: sum(1 for t in trials if t.state == s) for s in optuna.trial.TrialState}
    best = pick_best(study, settings)
    summary: dict[str, Any] = {"n_trials": len(trials), "states": {k: v for k, v in states.items() if v},
                               "best_trial": None, "feasible": best is not None}
    feasible = best is not None
    if best is None:   # no feasible trial: report the least violating one as closest_infeasible.yaml
        done = [t for t in trials if t.state == optuna.trial.TrialState.COMPLETE]
        if not done:
            lines = [f"# escvs-tune report: {settings.study_name}", "", f"{len(trials)} trials, none completed "
                     "(all pruned or failed). No best.yaml written.", ""]
            (out / "report.md").write_text("\n".join(lines))
            return summary
        best = min(done, key=lambda t: (sum(max(c, 0.0) for c in t.user_attrs.get("constraints", [])),
                                        t.values[0], t.number))
    controller = dict(best.user_attrs["controller"])
    header = [f"escvs-tune: trial {best.number} of study '{settings.study_name}' ({settings.storage}),",
              f"  objective '{settings.objective.objective}' = {', '.join(f'{v:.6g}' for v in best.values)} "
              f"(quantile {settings.objective.quantile:g} over {len(problem.scenarios)} scenarios, "
              f"{settings.duration_s:g} s runs),",
              f"  constraints: {', '.join(settings.objective.constraint_names()) or 'none'}; from "
              f"{', '.join(settings.configs)}; {len(trials)} trials.",
              f"  written by: {' '.join(shlex.quote(c) for c in command)}",
              "  tuned: " + ", ".join(f"{k} = {v!r}" for k, v in controller.items()),
              f"  the plant's duration_s is the study's run length ({settings.duration_s:g} s): "
              "'escvs-sim best.yaml' runs the study's runs' length",
              "  rerun one scenario: escvs-sim best.yaml scenarios/sNN.yaml --out DIR"]
    if not feasible:
        header.insert(0, "NOT FEASIBLE: no trial met every constraint; this is the least violating one.")
    bpath = write_best_yaml(out / ("best.yaml" if feasible else "closest_infeasible.yaml"), settings.configs,
                            controller, header, plant={plant_node: {"duration_s": float(settings.duration_s)}})
    written.append(bpath)
    # rerun the best set from best.yaml + scenario files (what escvs-sim runs) and the config's own values
    sets: dict[str, Mapping[str, Any]] = {CONFIG_LABEL: {}, "tuned": controller}
    for name, ctl in (variants or {}).items():
        sets[name] = ctl
    per_set: dict[str, list[dict[str, Any]]] = {}
    for label, ctl in sets.items():
        rows = []
        for _sc, sf in zip(problem.scenarios, sfiles):
            files = [str(bpath), str(sf)] if label == "tuned" else [*settings.configs, str(sf)]
            exp = Experiment.from_files(files)
            if label not in ("tuned", CONFIG_LABEL):
                exp = exp.with_overrides(controller=ctl)
            r = simulate(exp, record_every=settings.record_every)
            m = r.metrics()
            row = {k: m[k] for k in SIM_KEYS}
            row.update(completed=r.completed, diverged=m["diverged"], failed_at_s=m["failed_at_s"],
                       metrics_span_s=m["metrics_span_s"], error=m["error"], converged=converged(m))
            # over the metrics' span: the part before the failure for a failed run (labelled so)
            row["tail_over_J0"] = ((m["J_tail_mean"] / m["J0"])
                                   if m["J_tail_mean"] is not None and m["J0"] and math.isfinite(m["J_tail_mean"])
                                   else math.inf)
            if exp.system == "satellite" and len(r.x):
                idx = [r.state_names.index(n) for n in ("Wrw_x", "Wrw_y", "Wrw_z")]
                row["wheel_speed_peak"] = float(np.max(np.abs(r.x[:, idx])))
            row["scenario_file"] = str(sf.relative_to(out))
            rows.append(row)
        per_set[label] = rows
    lin = {label: _eig_row(Experiment.from_files([str(bpath)]) if label == "tuned" else
                           Experiment.from_files(list(settings.configs)).with_overrides(controller=ctl or None))
           for label, ctl in sets.items()}
    if plots:
        written.append(_j_plot(out, problem, sets))
    metrics_doc = {"study": settings.study_name, "storage": settings.storage, "best_trial": best.number,
                   "values": list(best.values), "controller": controller,
                   "scenarios": [{"index": sc.index, "label": sc.label(), "file": str(sf.relative_to(out))}
                                 for sc, sf in zip(problem.scenarios, sfiles)],
                   "metrics": per_set, "eigenvalues": lin, "trial_runs": best.user_attrs.get("runs")}
    (out / "best_metrics.json").write_text(json.dumps(metrics_doc, indent=1, default=lambda o: None))
    written.append(out / "best_metrics.json")
    summary.update(feasible=feasible, best_trial=best.number, values=list(best.values), controller=controller,
                   best_yaml=str(bpath), converged=all(r["converged"] for r in per_set["tuned"]),
                   per_set={k: _agg(v) for k, v in per_set.items()})
    # report.md
    walls = [t.user_attrs.get("wall_s") for t in trials if t.user_attrs.get("wall_s")]
    L = [f"# escvs-tune report: {settings.study_name}", "",
         f"Command: `{' '.join(shlex.quote(c) for c in command)}`", "",
         f"- config: {', '.join(settings.configs)} ({problem.base.system}); storage `{settings.storage}`",
         f"- trials: {len(trials)} in the study "
         f"({', '.join(f'{k.lower()} {v}' for k, v in summary['states'].items())}); "
         f"{n_new} in this run, wall time {wall_s:.1f} s"
         + (f" ({wall_s / n_new:.2f} s per trial)" if n_new else ""),
         f"- simulation time per trial (batch of {len(problem.scenarios)} runs of {settings.duration_s:g} s): "
         + (f"median {np.median(walls):.2f} s" if walls else "n/a"),
         f"- objective: `{settings.objective.objective}`, quantile {settings.objective.quantile:g}, "
         f"time weight {settings.objective.time_weight:g}; constraints: "
         + (", ".join(f"{n} <= {v}" for n, v in (("wheel speed", settings.objective.max_wheel_speed),
                                                  ("|command|", settings.objective.max_command),
                                                  ("J_tail_mean/J0 quantile", settings.objective.max_tail))
                      if v is not None) or "none"),
         (f"- best trial: {best.number}, value(s) {', '.join(f'{v:.4g}' for v in best.values)}" if feasible else
          f"- **no feasible trial**; the least violating is trial {best.number} (value(s) "
          f"{', '.join(f'{v:.4g}' for v in best.values)}, constraints {best.user_attrs.get('constraints')}), "
          f"written as `{bpath.name}` and shown as 'tuned' below"), "",
         "## Search space", "", "| parameter | kind | range / choices | config value | best |", "|---|---|---|---|---|"]
    for d in problem.space.dims:
        rng = (", ".join(map(str, d.choices)) if d.kind == "categorical" else
               f"{d.low:.4g} .. {d.high:.4g}{' (log)' if d.log else ''}")
        from escvs_ros.schemas.controller import CONTROLLER_SCHEMA

        base_v = CONTROLLER_SCHEMA.resolve(problem.base.controller_values).get(d.name)
        if d.off is not None and not best.params.get(f"{d.name}_on", True):
            got = f"off ({d.off!r})"
        else:
            got = repr(best.params.get(d.optuna_name))
        L.append(f"| {d.name} | {d.kind} | {rng}{'; or off' if d.off is not None else ''} | {base_v} | {got} |")
    L += ["", "## Scenario batch", "", f"{json.dumps(settings.scenarios.describe())}", "",
          "| # | scenario | file |", "|---|---|---|"]
    for sc, sf in zip(problem.scenarios, sfiles):
        L.append(f"| {sc.index} | {sc.label()} | `{sf.relative_to(out)}` |")
    L += ["", "## Metrics per scenario", "",
          "Each row is `escvs-sim <params> scenarios/sNN.yaml` (tuned: `best.yaml`; config: the input config).", ""]
    sat = problem.base.system == "satellite"
    L += [f"A run that the plant stopped is FAILED and diverged; its figures are those of the part before "
          f"the failure (the span column). 'converged': completed, not diverged, J_tail_mean/J0 < "
          f"{CONVERGED_TAIL:g}.", ""]
    head = ("| set | # | outcome | span [s] | t_10pct [s] | t_1pct [s] | J_tail_mean/J0 | J_tail_max/J0 | "
            "J_final/J0 | J_final | uhat_peak |" + (" wheel peak [rad/s] |" if sat else ""))
    L += [head, "|" + "---|" * (head.count("|") - 1)]
    for label, rows in per_set.items():
        for r in rows:
            j0 = r["J0"]
            span = r.get("metrics_span_s") or [0.0, settings.duration_s]
            L.append(f"| {label} | {r['scenario_file'][-7:-5]} | {_outcome(r)} | {span[0]:g}-{span[1]:.4g} | "
                     f"{fmt_value(r['t_10pct_s'])} | {fmt_value(r['t_1pct_s'])} | {fmt_value(r['tail_over_J0'])} | "
                     f"{fmt_value(r['J_tail_max'] / j0 if r['J_tail_max'] is not None and j0 else None)} | "
                     f"{fmt_value(r['J_final'] / j0 if r['J_final'] is not None and j0 else None)} | "
                     f"{fmt_value(r['J_final'])} | {fmt_value(r['uhat_peak'])} |"
                     + (f" {fmt_value(r.get('wheel_speed_peak'))} |" if sat else ""))
    L += ["", "Over the batch (worst case; a failed or diverged run makes the worst tail 'diverged'):", "",
          "| set | worst J_tail_mean/J0 | worst t_1pct [s] | worst t_10pct [s] | runs with J < 1 % J0 reached |"
          " runs converged | runs failed or diverged |" + (" worst wheel peak [rad/s] |" if sat else ""),
          "|---|---|---|---|---|---|---|" + ("---|" if sat else "")]
    for label, rows in per_set.items():
        a = _agg(rows)
        L.append(f"| {label} | {_tail_worst_text(a)} | {fmt_value(a['t1pct_worst'])} | "
                 f"{fmt_value(a['t10pct_worst'])} | "
                 f"{a['n_reached_1pct']}/{len(rows)} | {a['n_converged']}/{len(rows)} | "
                 f"{a['n_diverged']}/{len(rows)} |" + (f" {fmt_value(a.get('wheel_worst'))} |" if sat else ""))
    L += ["", "## Averaged (VOC) system at the optimum", "", "| set | eigenvalues | zero | unstable |",
          "|---|---|---|---|"]
    for label, s in lin.items():
        L.append(f"| {label} | {_eig_text(s)} | {s.get('n_zero', '-')} | {s.get('n_unstable', '-')} |")
    figures = [f"![{p.stem}]({p.name})" for p in written if p.suffix == ".png"]
    if figures:
        L += ["", "## Figures", ""] + figures
    L += ["", f"Files: {', '.join(p.name for p in written)}, scenarios/*.yaml", ""]
    (out / "report.md").write_text("\n".join(L))
    summary["written"] = [str(p) for p in written] + [str(out / "report.md")]
    return summary


def _outcome(r: Mapping[str, Any]) -> str:
    """The outcome of a run: converged, not converged, DIVERGED or FAILED at T s (plant stop)."""
    if r.get("failed_at_s") is not None or not r.get("completed", True):
        return f"FAILED at {r['failed_at_s']:.4g} s" if r.get("failed_at_s") is not None else "FAILED"
    if r.get("diverged"):
        return "DIVERGED"
    return "converged" if r.get("converged") else "not converged"


def _tail_worst_text(a: Mapping[str, Any]) -> str:
    if a["n_diverged"]:
        return f"diverged ({a['n_diverged']} run{'s' if a['n_diverged'] > 1 else ''})"
    return fmt_value(a["tail_worst"])


def _agg(rows: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """Worst figures of a set's runs; a run that failed or diverged makes ``tail_worst`` inf
    (its own tail, over the part before the failure, is in its row)."""
    dur_never = math.inf
    t1 = [r["t_1pct_s"] if r["t_1pct_s"] is not None else dur_never for r in rows]
    t10 = [r["t_10pct_s"] if r["t_10pct_s"] is not None else dur_never for r in rows]
    bad = [r for r in rows if r.get("diverged") or not r.get("completed", True)]
    a = {"tail_worst": math.inf if bad else max(r["tail_over_J0"] for r in rows),
         "t1pct_worst": max(t1), "t10pct_worst": max(t10),
         "n_reached_1pct": sum(1 for r in rows if r["t_1pct_s"] is not None),
         "n_diverged": len(bad), "n_converged": sum(1 for r in rows if r.get("converged"))}
    if all("wheel_speed_peak" in r for r in rows):
        a["wheel_worst"] = max(r["wheel_speed_peak"] for r in rows)
    a["t1pct_worst"] = None if not math.isfinite(a["t1pct_worst"]) else a["t1pct_worst"]
    a["t10pct_worst"] = None if not math.isfinite(a["t10pct_worst"]) else a["t10pct_worst"]
    return a


if __name__ == "__main__":  # pragma: no cover
    sys.exit("use escvs-tune")
