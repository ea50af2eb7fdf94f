# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Figures of a run, laid out like the paper's (matplotlib, Agg backend, PNG files).

* :func:`plot_run`: one figure with every panel of the paper's figure for that system, plus a
  log-axis J panel, and a second figure of J alone (clean and measured, linear and log).
  Satellite: Q, W, W_RW, uhat, J; quadcopter: Euler angles, body rates, uhat, J; unicycle: x,
  y, path in the plane, v, W, uhat, J.
* :func:`plot_overlay`: J of several runs in one axes (delay/noise studies, bag comparison).

Long runs are decimated before drawing: each series is cut into pixel-sized buckets and the
minimum and maximum of every bucket are kept (in time order), so peaks, dither envelopes and
the J extremes survive while a 200 000-sample run draws a few thousand points.

Importing this module has no side effects; the Agg backend is selected inside the functions.
"""

from __future__ import annotations

import math
import textwrap
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:                   # matplotlib itself is imported lazily (Agg backend)
    from matplotlib.axes import Axes

#: Points kept per series after decimation (two per bucket).
MAX_POINTS = 4000

AVERAGED_LABEL = "averaged (VOC) prediction"
#: Shading colour of each fault-episode kind (escvs_ros.analysis.fault_episodes).
_EPISODE_COLORS = {"J gap": "tab:orange", "command gap": "tab:red", "J dropout": "tab:purple"}

_SYSTEM_ALIASES = {"quad": "quadcopter", "satellite_sim": "satellite", "quadcopter_sim": "quadcopter",
                   "unicycle_sim": "unicycle", "sat": "satellite"}

#: (unit of J, display name of the state groups) per system.
_J_UNITS = {"satellite": "-", "quadcopter": "rad$^2$", "unicycle": "m$^2$"}

_PRETTY = {
    "Q1": "$Q_1$", "Q2": "$Q_2$", "Q3": "$Q_3$", "Q4": "$Q_4$",
    "Wx": r"$\Omega_x$", "Wy": r"$\Omega_y$", "Wz": r"$\Omega_z$",
    "Wrw_x": r"$\Omega_{RW,x}$", "Wrw_y": r"$\Omega_{RW,y}$", "Wrw_z": r"$\Omega_{RW,z}$",
    "psi": r"$\psi$ (yaw)", "theta": r"$\theta$ (pitch)", "phi": r"$\phi$ (roll)",
    "p": "$p$", "q": "$q$", "r": "$r$",
    "x": "$x$", "y": "$y$", "heading": "heading", "W": r"$\Omega$", "v": "$v$",
    "uhat": r"$\hat{u}$", "J": "$J$", "J_measured": "$J$ measured",
    "cmd.torque.x": r"$\tau_x$", "cmd.torque.y": r"$\tau_y$", "cmd.torque.z": r"$\tau_z$",
    "cmd.force.x": "$F_x$", "cmd.force.y": "$F_y$", "cmd.force.z": "$F_z$",
}


# ----------------------------------------------------------------------------- helpers
def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def decimate(t: np.ndarray, y: np.ndarray, max_points: int = MAX_POINTS) -> tuple[np.ndarray, np.ndarray]:
    """Min/max envelope of ``y(t)`` with at most about ``max_points`` points.

    Each bucket of consecutive samples contributes its minimum and its maximum, in time order;
    NaN samples are ignored (an all-NaN bucket gives a NaN point, i.e. a gap). Non-finite
    values come back as NaN (matplotlib draws gaps for them).
    """
    t = np.asarray(t, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    n = min(t.size, y.size)
    t, y = t[:n], y[:n]
    y = np.where(np.isfinite(y), y, np.nan)
    if n <= max_points:
        return t, y
    nb = max(1, max_points // 2)
    bs = int(math.ceil(n / nb))
    nb = int(math.ceil(n / bs))
    pad = nb * bs - n
    nan = np.isnan(y)
    lo_src = np.where(nan, np.inf, y)
    hi_src = np.where(nan, -np.inf, y)
    if pad:
        lo_src = np.concatenate([lo_src, np.full(pad, np.inf)])
        hi_src = np.concatenate([hi_src, np.full(pad, -np.inf)])
    imin = np.argmin(lo_src.reshape(nb, bs), axis=1)
    imax = np.argmax(hi_src.reshape(nb, bs), axis=1)
    base = np.arange(nb) * bs
    idx = np.stack([np.minimum(imin, imax), np.maximum(imin, imax)], axis=1) + base[:, None]
    idx = np.minimum(idx.ravel(), n - 1)
    idx = np.concatenate([idx, [n - 1]])  # always show the final sample
    return t[idx], y[idx]


def _stride(n: int, max_points: int = MAX_POINTS) -> slice:
    return slice(None, None, max(1, int(math.ceil(n / max_points))))


def _positive(y: np.ndarray) -> np.ndarray:
    y = np.asarray(y, dtype=np.float64)
    return np.where(np.isfinite(y) & (y > 0), y, np.nan)


def _as_columns(columns_or_result: Any) -> tuple[dict[str, np.ndarray], Any]:
    """(columns, SimResult or None)."""
    if hasattr(columns_or_result, "columns") and callable(columns_or_result.columns):
        return columns_or_result.columns(), columns_or_result
    return {k: np.asarray(v) for k, v in dict(columns_or_result).items()}, None


def _system_name(system: str) -> str:
    s = str(system).strip().lower()
    return _SYSTEM_ALIASES.get(s, s)


#: Linear axes: if the full data range exceeds this many times the 1-99 percentile range, the
#: axis is limited to the percentile range (a divergent tail would flatten everything else)
#: and a note gives the clipped extremes.
CLIP_FACTOR = 1e3


#: Log axes: clipped at 10x the 99th percentile when the maximum is this many times above it.
LOG_CLIP_DECADES_FACTOR = 1e6


def _finite_limits(ax: Axes, series: Sequence[np.ndarray], *, log: bool = False) -> None:
    """Set y limits from finite data only; clip astronomically large (divergent) excursions."""
    lims = _limits(series, log=log)
    if lims is None:
        return
    lo, hi, clipped = lims
    ax.set_ylim(lo, hi)
    if clipped is not None:
        ax.text(0.01, 0.98, f"axis clipped; data range [{clipped[0]:.3g}, {clipped[1]:.3g}]",
                transform=ax.transAxes, fontsize=7, color="red", va="top", ha="left")


def _limits(series: Sequence[np.ndarray], *, log: bool = False
            ) -> tuple[float, float, tuple[float, float] | None] | None:
    vals = [np.asarray(s, dtype=np.float64).ravel() for s in series if s is not None and np.size(s)]
    if not vals:
        return None
    v = np.concatenate(vals)
    v = v[np.isfinite(v)]
    if log:
        v = v[v > 0]
    if v.size == 0:
        return None
    lo, hi = float(np.min(v)), float(np.max(v))
    if log:
        p_hi = float(np.percentile(v, 99.0))
        if hi > LOG_CLIP_DECADES_FACTOR * p_hi:
            return lo / 2.0, p_hi * 10.0, (lo, hi)
        return lo / 2.0, hi * 2.0, None
    clipped = None
    p_lo, p_hi = (float(x) for x in np.percentile(v, [1.0, 99.0]))
    if p_hi > p_lo and (hi - lo) > CLIP_FACTOR * (p_hi - p_lo):
        clipped = (lo, hi)
        lo, hi = p_lo, p_hi
    pad = 0.05 * (hi - lo) if hi > lo else max(abs(hi), 1.0) * 0.05
    return lo - pad, hi + pad, clipped


class _Panel:
    """One axes: time series of some columns (with optional averaged overlay)."""

    def __init__(self, title: str, names: Sequence[str], ylabel: str, *, log: bool = False,
                 refs: Sequence[tuple[float, str]] = (), kind: str = "series",
                 custom: Callable[..., None] | None = None) -> None:
        self.title, self.names, self.ylabel, self.log = title, tuple(names), ylabel, log
        self.refs, self.kind, self.custom = tuple(refs), kind, custom


def _shade_episodes(ax: Axes, episodes: Sequence[Mapping[str, Any]]) -> int:
    """Shade each fault episode's span (start_s, length_s) on ``ax``, one legend entry per kind;
    returns the number of spans drawn."""
    seen: set[str] = set()
    for e in episodes:
        kind = str(e.get("kind", "episode"))
        a, d = float(e["start_s"]), float(e["length_s"])
        ax.axvspan(a, a + max(d, 0.0), color=_EPISODE_COLORS.get(kind, "0.5"), alpha=0.2, lw=0,
                   label=None if kind in seen else kind)
        seen.add(kind)
    return len(episodes)


def _draw_series(ax: Axes, cols: Mapping[str, np.ndarray], panel: _Panel, averaged: Mapping[str, np.ndarray] | None,
                 t_fail: float | None, episodes: Sequence[Mapping[str, Any]] = ()) -> None:
    t = cols["t"]
    drawn = []
    any_avg = False
    for name in panel.names:
        if name not in cols:
            continue
        y = cols[name]
        if panel.log:
            y = _positive(y)
        td, yd = decimate(t, y)
        (line,) = ax.plot(td, yd, lw=1.0, label=_PRETTY.get(name, name))
        drawn.append(yd)
        if averaged is not None and name in averaged and "t" in averaged:
            ya = _positive(averaged[name]) if panel.log else averaged[name]
            ta, ya = decimate(averaged["t"], ya)
            ax.plot(ta, ya, ls="--", lw=1.4, color=line.get_color(), alpha=0.9,
                    label=AVERAGED_LABEL if len(panel.names) == 1 else None)
            drawn.append(ya)
            any_avg = True
    if any_avg and len(panel.names) > 1:
        # one legend entry for the dashed style (the colours match the measured lines)
        ax.plot([], [], ls="--", lw=1.4, color="0.2", label=f"{AVERAGED_LABEL} (dashed)")
    for i, (level, label) in enumerate(panel.refs):
        if panel.log and not level > 0:
            continue
        ax.axhline(level, color="0.45", lw=0.8, ls=(":", "-.", "--")[i % 3], label=label)
    if panel.log:
        ax.set_yscale("log")
    _finite_limits(ax, drawn, log=panel.log)
    if t_fail is not None:
        ax.axvline(t_fail, color="red", lw=1.0, ls="-.", label="plant error")
    _shade_episodes(ax, episodes)
    ax.set_title(panel.title, fontsize=10)
    ax.set_xlabel("t [s]")
    ax.set_ylabel(panel.ylabel)
    ax.grid(True, which="major", alpha=0.3)
    if panel.log:
        ax.grid(True, which="minor", alpha=0.1)
    if drawn and (len(panel.names) > 1 or panel.refs or averaged is not None or t_fail is not None
                  or len(episodes) > 0):
        ax.legend(fontsize=7, loc="best", framealpha=0.8)


def _draw_path(ax: Axes, cols: Mapping[str, np.ndarray], target: Sequence[float] | None,
               averaged: Mapping[str, np.ndarray] | None) -> None:
    x, y = np.asarray(cols["x"], dtype=np.float64), np.asarray(cols["y"], dtype=np.float64)
    ok = np.isfinite(x) & np.isfinite(y)
    sl = _stride(x.size)
    ax.plot(np.where(ok, x, np.nan)[sl], np.where(ok, y, np.nan)[sl], lw=0.9, label="path")
    if np.any(ok):
        i0, i1 = int(np.flatnonzero(ok)[0]), int(np.flatnonzero(ok)[-1])
        ax.plot(x[i0], y[i0], "o", color="green", ms=6, label="start")
        ax.plot(x[i1], y[i1], "s", color="black", ms=5, label="end")
    if averaged is not None and "x" in averaged and "y" in averaged:
        sa = _stride(np.size(averaged["x"]))
        ax.plot(np.asarray(averaged["x"])[sa], np.asarray(averaged["y"])[sa], "--", lw=1.4,
                label=AVERAGED_LABEL)
    if target is not None:
        ax.plot(target[0], target[1], "*", color="red", ms=12, label="source (target)")
    xl = _limits([x[ok]])
    yl = _limits([y[ok]])
    if xl is not None and yl is not None and (xl[2] or yl[2]):
        # divergent path: show the part near the start and the target, say what was cut
        ax.set_xlim(xl[0], xl[1])
        ax.set_ylim(yl[0], yl[1])
        ax.text(0.01, 0.98, "axes clipped; x in [{:.3g}, {:.3g}], y in [{:.3g}, {:.3g}]".format(
            *(xl[2] or (xl[0], xl[1])), *(yl[2] or (yl[0], yl[1]))),
            transform=ax.transAxes, fontsize=7, color="red", va="top", ha="left")
    else:
        ax.set_aspect("equal", adjustable="datalim")
    ax.set_title("path in the plane", fontsize=10)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, loc="best", framealpha=0.8)


def _desired_refs(desired: Mapping[str, float], names: Sequence[str]) -> list[tuple[float, str]]:
    """Reference lines for desired values: one line if they all agree, else one per name."""
    vals = [desired[n] for n in names if n in desired]
    if not vals:
        return []
    if len(set(vals)) == 1:
        return [(vals[0], "desired")]
    return [(desired[n], f"{_PRETTY.get(n, n).split(' ')[0]} desired") for n in names if n in desired]


def _layout(system: str, cols: Mapping[str, np.ndarray], j0: float | None,
            desired: Mapping[str, float]) -> tuple[list[_Panel], int]:
    """Panels (paper order, then log J) and the number of grid columns."""
    ju = _J_UNITS.get(system, "-")
    refs = ([(0.1 * j0, "0.1 $J_0$"), (0.01 * j0, "0.01 $J_0$")]
            if j0 is not None and math.isfinite(j0) and j0 > 0 else [])
    j_lin = _Panel("objective $J$", ["J"], f"J [{ju}]")
    j_log = _Panel("objective $J$ (log axis)", ["J"], f"J [{ju}]", log=True, refs=refs)
    uhat = _Panel(r"control estimate $\hat{u}$", ["uhat"], r"$\hat{u}$ [-]")
    if system == "satellite":
        panels = [_Panel("quaternion $Q$ (scalar last)", ["Q1", "Q2", "Q3", "Q4"], "Q [-]"),
                  _Panel(r"satellite angular velocity $\Omega$", ["Wx", "Wy", "Wz"], r"$\Omega$ [rad/s]"),
                  _Panel(r"reaction wheel angular velocity $\Omega_{RW}$", ["Wrw_x", "Wrw_y", "Wrw_z"],
                         r"$\Omega_{RW}$ [rad/s]"),
                  uhat, j_lin, j_log]
        return panels, 3
    if system == "quadcopter":
        panels = [_Panel(r"Euler angles $\psi, \theta, \phi$ (3-2-1)", ["psi", "theta", "phi"], "angle [rad]",
                         refs=_desired_refs(desired, ("psi", "theta", "phi"))),
                  _Panel(r"quadcopter angular velocity $\Omega = [p, q, r]$", ["p", "q", "r"],
                         r"$\Omega$ [rad/s]"),
                  uhat, j_lin, j_log,
                  _Panel(r"body torque command $\tau = B u$ (not in the paper's figure)",
                         [n for n in cols if n.startswith("cmd.") and not n.startswith("cmd.none")],
                         r"$\tau$ [N m]")]
        return panels, 3
    if system == "unicycle":
        panels = [_Panel("x position", ["x"], "x [m]",
                         refs=[(desired["x"], "$x_d$")] if "x" in desired else []),
                  _Panel("y position", ["y"], "y [m]",
                         refs=[(desired["y"], "$y_d$")] if "y" in desired else []),
                  _Panel("path in the plane", ["x", "y"], "y [m]", kind="path"),
                  _Panel("unicycle velocity $v$", ["v"], "v [m/s]"),
                  _Panel(r"unicycle angular velocity $\Omega$", ["W"], r"$\Omega$ [rad/s]"),
                  uhat, j_lin, j_log]
        return panels, 4
    # unknown system: every non-command column that is not one of the generic ones
    skip = {"t", "J", "J_measured", "uhat", "h"}
    states = [n for n in cols if n not in skip and not n.startswith("cmd.")]
    panels = [_Panel("state", states, "state"), uhat, j_lin, j_log]
    return panels, 2


def _experiment_info(result: Any) -> tuple[str, dict[str, float], Sequence[float] | None, float | None]:
    """(subtitle, desired state values, unicycle target, time of the plant error)."""
    if result is None:
        return "", {}, None, None
    desired: dict[str, float] = {}
    target = None
    exp = getattr(result, "experiment", None)
    sub = ""
    if exp is not None:
        d = exp.describe()
        sub = (f"k = {d['k']:g}, $\\omega$ = {d['omega']:g} rad/s, e = {d['e']:g} 1/s, "
               f"dt = {d['dt_s']:g} s, delay = {d['delay_s']:g} s, noise std = {d['noise_std']:g}"
               + (f" ({d['noise_distribution']}, seed {d['seed']})" if d["noise_std"] else ""))
        pv = exp.plant().values
        if d["system"] == "unicycle":
            target = list(pv["target"])
            desired = {"x": float(target[0]), "y": float(target[1])}
        elif d["system"] == "quadcopter":
            desired = dict(zip(("psi", "theta", "phi"), map(float, pv["euler_desired"])))
    t_fail = None
    if getattr(result, "error", None):
        t = np.asarray(result.t)
        t_fail = float(t[-1]) if t.size else 0.0
        sub = (sub + "\n" if sub else "") + "\n".join(textwrap.wrap(f"RUN STOPPED: {result.error}", 130))
    return sub, desired, target, t_fail


# ----------------------------------------------------------------------------- public API
def plot_run(columns_or_result: Any, system: str, out_dir: str | Path, *,
             averaged: Mapping[str, np.ndarray] | None = None, title_extra: str = "",
             episodes: Sequence[Mapping[str, Any]] = (), dpi: int = 100) -> list[Path]:
    """Write the paper's panels of one run as PNGs; returns the written paths.

    Args:
        columns_or_result: a :class:`escvs_ros.offline.sim.SimResult` or its ``columns()`` dict (t, J,
            J_measured, uhat, h, plant states, cmd.<axis>), e.g. read back from timeseries.csv.
        system: ``satellite``, ``quadcopter`` or ``unicycle`` (others: a generic layout).
        out_dir: directory for ``<system>_panels.png`` and ``<system>_J.png``.
        averaged: optional averaged-system prediction ``{"t": ..., <column>: ...}``; drawn
            dashed over the same-named columns.
        title_extra: appended to the figure title.
        episodes: fault episodes (:func:`escvs_ros.analysis.fault_episodes.find_episodes`: kind,
            start_s and length_s on the columns' time axis), shaded on every time axis.
    """
    plt = _pyplot()
    cols, result = _as_columns(columns_or_result)
    if "t" not in cols:
        raise ValueError("plot_run: the columns have no 't'")
    sysname = _system_name(system)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    if averaged is not None:
        averaged = {k: np.asarray(v, dtype=np.float64) for k, v in averaged.items()}
    J = np.asarray(cols.get("J", []), dtype=np.float64)
    j0 = float(J[0]) if J.size else None
    sub, desired, target, t_fail = _experiment_info(result)
    title = f"ESC-VS {sysname}" + (f" -- {title_extra}" if title_extra else "")
    paths: list[Path] = []

    # ---- all panels of the paper's figure (+ log J)
    panels, ncols = _layout(sysname, cols, j0, desired)
    nrows = int(math.ceil(len(panels) / ncols))
    fig, axes = plt.subplots(nrows, ncols, figsize=(5.0 * ncols, 3.7 * nrows + 0.6), squeeze=False)
    try:
        flat = axes.ravel()
        for ax, panel in zip(flat, panels):
            if panel.kind == "path":
                _draw_path(ax, cols, target, averaged)
            else:
                _draw_series(ax, cols, panel, averaged, t_fail, episodes)
        for ax in flat[len(panels):]:
            ax.set_visible(False)
        fig.suptitle(title + (f"\n{sub}" if sub else ""), fontsize=11)
        fig.tight_layout()
        p = out_dir / f"{sysname}_panels.png"
        fig.savefig(p, dpi=dpi)
        paths.append(p)
    finally:
        plt.close(fig)

    # ---- J alone: clean and measured, linear and log
    fig, (a_lin, a_log) = plt.subplots(1, 2, figsize=(12.0, 4.2))
    try:
        t = cols["t"]
        ju = _J_UNITS.get(sysname, "-")
        jm = cols.get("J_measured")
        show_meas = jm is not None and np.size(jm) == J.size and not np.array_equal(
            np.asarray(jm), J, equal_nan=True)
        jm = np.asarray(jm if jm is not None else J, dtype=np.float64)
        for ax, log in ((a_lin, False), (a_log, True)):
            drawn = []
            if show_meas:
                ym = _positive(jm) if log else jm
                tm, ymd = decimate(t, ym)
                ax.plot(tm, ymd, lw=0.6, color="0.6", alpha=0.8, label="J measured (delay/noise)")
            yj = _positive(J) if log else J
            tj, yjd = decimate(t, yj)
            ax.plot(tj, yjd, lw=1.1, color="C0", label="J (clean)")
            drawn.append(yjd)
            if averaged is not None and "J" in averaged and "t" in averaged:
                ya = _positive(averaged["J"]) if log else averaged["J"]
                ta, yad = decimate(averaged["t"], ya)
                ax.plot(ta, yad, "--", lw=1.4, color="C1", label=AVERAGED_LABEL)
                drawn.append(yad)
            if log:
                for level, label, ls in ((0.1, "0.1 $J_0$", ":"), (0.01, "0.01 $J_0$", "-.")):
                    if j0 is not None and math.isfinite(j0) and j0 > 0:
                        ax.axhline(level * j0, color="0.45", lw=0.8, ls=ls, label=label)
                ax.set_yscale("log")
            _finite_limits(ax, drawn, log=log)
            if t_fail is not None:
                ax.axvline(t_fail, color="red", lw=1.0, ls="-.", label="plant error")
            _shade_episodes(ax, episodes)
            ax.set_xlabel("t [s]")
            ax.set_ylabel(f"J [{ju}]")
            ax.set_title("objective J" + (" (log axis)" if log else ""), fontsize=10)
            ax.grid(True, which="major", alpha=0.3)
            ax.legend(fontsize=8, loc="best", framealpha=0.8)
        fig.suptitle(title + (f"\n{sub}" if sub else ""), fontsize=11)
        fig.tight_layout()
        p = out_dir / f"{sysname}_J.png"
        fig.savefig(p, dpi=dpi)
        paths.append(p)
    finally:
        plt.close(fig)
    return paths


def plot_overlay(runs: Sequence[tuple[str, np.ndarray, np.ndarray]], out_path: str | Path, *,
                 title: str, log: bool = True, ylabel: str = "J", dpi: int = 100) -> Path:
    """Overlay J(t) of several runs (``(label, t, J)`` each) in one axes with a legend."""
    plt = _pyplot()
    out_path = Path(out_path)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(8.0, 4.8))
    try:
        drawn = []
        for label, t, J in runs:
            y = _positive(J) if log else np.asarray(J, dtype=np.float64)
            td, yd = decimate(t, y)
            ax.plot(td, yd, lw=1.0, label=str(label))
            drawn.append(yd)
        if log:
            ax.set_yscale("log")
            ax.grid(True, which="minor", alpha=0.1)
        _finite_limits(ax, drawn, log=log)
        ax.set_xlabel("t [s]")
        ax.set_ylabel(ylabel + (" (log axis)" if log else ""))
        ax.set_title(title, fontsize=11)
        ax.grid(True, which="major", alpha=0.3)
        if runs:
            ax.legend(fontsize=8, loc="best", framealpha=0.8)
        fig.tight_layout()
        fig.savefig(out_path, dpi=dpi)
    finally:
        plt.close(fig)
    return out_path
