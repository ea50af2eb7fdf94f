# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""MuJoCo vs plant_sims: open-loop cross-check table and figure, optional closed loop over DDS.

    python scripts/mujoco_crosscheck.py [--out docs/figures] [--closed-loop] [--rotors [TUNED.yaml]]

Open loop (escvs_ros.offline.crosscheck): the 10 s torque sequence of the escvs-sim closed loop on
config/quad.yaml and config/satellite.yaml (dither included) into the shipped MJCF models and
the plant_sims models; prints a markdown table and writes ``mujoco_crosscheck.png``.
``--closed-loop``: escvs-run (lockstep over DDS, 20 s) on config/mujoco_quad.yaml and
config/quad.yaml, metrics side by side (needs the ROS environment of the Makefile).
``--rotors``: the rotor quadcopter (docs/tuning/mujoco_quad_rotors.yaml, no plant_sims model):
MuJoCo against its ODE written out (escvs_ros.offline.crosscheck.RotorQuadReference) under the
closed loop's torque sequence, then the tuned set (default config/mujoco_quad_rotors_tuned.yaml)
verified offline from several initial attitudes (initial_joints / initial_qpos overrides).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from escvs_ros.offline import crosscheck as cc  # noqa: E402

SAT_I_MJCF = {"inertia": [1.005, 2.005, 3.005]}


def open_loop(out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cases = [("quadcopter", "config/quad.yaml", "config/mujoco_quad.yaml", None, "quadcopter"),
             ("satellite", "config/satellite.yaml", "config/mujoco_satellite.yaml", SAT_I_MJCF,
              "satellite, plant_sims I = MJCF's (1.005, 2.005, 3.005)"),
             ("satellite", "config/satellite.yaml", "config/mujoco_satellite.yaml", None,
              "satellite, plant_sims I = paper's (1, 2, 3)")]
    rows = []
    fig, ax = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True)
    for system, ps, mj, over, label in cases:
        c = cc.compare(system, str(ROOT / ps), str(ROOT / mj), 10.0, over)
        s = cc.summary(c)
        rows.append((label, s))
        if over is not None or system == "quadcopter":
            ax[0].semilogy(c.t, c.j_ps, label=f"{system}: plant_sims")
            ax[0].semilogy(c.t, c.j_mj, "--", label=f"{system}: MuJoCo")
        d = np.max(np.abs(c.x_mj - c.x_ps), axis=1)
        ax[1].semilogy(c.t[1:], np.maximum(d[1:], 1e-18), label=label)
    ax[0].set_ylabel("J (open loop)")
    ax[0].legend(fontsize=7)
    ax[1].set_ylabel("max |x_MuJoCo - x_plant_sims|")
    ax[1].set_xlabel("t [s]")
    ax[1].legend(fontsize=7)
    fig.suptitle("Same 10 s torque sequence (escvs-sim closed loop, dither included), RK4 at dt = 1 ms")
    fig.tight_layout()
    out.mkdir(parents=True, exist_ok=True)
    fig.savefig(out / "mujoco_crosscheck.png", dpi=110)
    print("| case | max abs state diff at dt | at dt/4 | RK4 error estimate plant_sims (order) | MuJoCo (order) "
          "| tolerance | max abs J diff | within |")
    print("|---|---|---|---|---|---|---|---|")
    for label, s in rows:
        print(f"| {label} | {s['max_abs_diff']:.2e} | {s['max_abs_diff_dt4']:.2e} | {s['err_plant_sims']:.2e} "
              f"({s['order_plant_sims']:.2f}) | {s['err_mujoco']:.2e} ({s['order_mujoco']:.2f}) | "
              f"{s['tolerance']:.2e} | {s['max_J_diff']:.2e} | "
              f"{'yes' if s['max_abs_diff'] <= s['tolerance'] else '**no**'} |")


def closed_loop() -> None:
    res = {}
    for cfg in ("config/mujoco_quad.yaml", "config/quad.yaml"):
        p = subprocess.run([sys.executable, "-m", "escvs_ros.cli.run", cfg, "--duration", "20", "--quiet"],
                           cwd=str(ROOT), capture_output=True, text=True, env=dict(os.environ))
        if p.returncode != 0:
            raise SystemExit(p.stderr)
        res[cfg] = json.loads(p.stdout)
    m, q = res["config/mujoco_quad.yaml"], res["config/quad.yaml"]
    print("| metric | mujoco_sim | quadcopter_sim | relative difference |")
    print("|---|---|---|---|")
    for k in ("J0", "t_10pct_s", "t_1pct_s", "J_tail_mean", "J_tail_max", "J_final", "uhat_peak"):
        rel = abs(m[k] - q[k]) / abs(q[k]) if q[k] else 0.0
        print(f"| {k} | {m[k]:.10g} | {q[k]:.10g} | {rel:.1e} |")
    print(f"(realtime factors: mujoco {m['run']['realtime_factor']:.2f}x, quadcopter_sim "
          f"{q['run']['realtime_factor']:.2f}x)")


def rotors(tuned: Path, duration_s: float, check_s: float) -> None:
    """Cross-check table row of the rotor quadcopter, then the tuned set from several starts."""
    import itertools

    from escvs_ros.offline.sim import Experiment, simulate
    from plant_sims.mujoco_objectives import euler321_to_quat_wxyz

    c = cc.compare_rotor_quad(str(ROOT / "docs" / "tuning" / "mujoco_quad_rotors.yaml"), check_s)
    s = cc.summary(c)
    print(f"| rotor quadcopter vs its ODE ({check_s:g} s) | {s['max_abs_diff']:.2e} | {s['max_abs_diff_dt4']:.2e} | "
          f"{s['err_plant_sims']:.2e} ({s['order_plant_sims']:.2f}) | {s['err_mujoco']:.2e} "
          f"({s['order_mujoco']:.2f}) | {s['tolerance']:.2e} | {s['max_J_diff']:.2e} | "
          f"{'yes' if s['max_abs_diff'] <= s['tolerance'] else '**no**'} |")
    e0 = np.array([0.1745, 0.2618, 0.2094])          # the paper's (psi, theta, phi)(0)
    starts = [(f"euler0 x {f:g}", f * e0) for f in (0.5, 1.0, 1.5, 2.0)]
    rng = np.random.default_rng(0)
    starts += [("euler0, each angle x U(0.7, 1.3)", e0 * rng.uniform(0.7, 1.3, 3)) for _ in range(4)]
    starts += [(f"euler0, signs {sg}", np.array(sg) * e0) for sg in itertools.product((1, -1), repeat=3)
               if sg != (1, 1, 1)]
    print(f"\n{tuned.name}, {duration_s:g} s from each start (offline, no delay or noise)\n")
    print("| start (psi, theta, phi) [rad] | J0 | t_10pct [s] | t_1pct [s] | J_tail_mean/J0 |")
    print("|---|---|---|---|---|")
    for label, e in starts:
        q = euler321_to_quat_wxyz(*e).tolist()
        exp = Experiment.from_files([tuned], duration_s=duration_s,
                                    plant={"initial_joints": ["root"], "initial_qpos": [0.0, 0.0, 1.0, *q]})
        r = simulate(exp, record_every=10)
        m = r.metrics()
        fmt = lambda v: "-" if v is None else f"{v:.3f}"  # noqa: E731
        print(f"| {label} ({', '.join(f'{x:+.4f}' for x in e)}) | {m['J0']:.4f} | {fmt(m['t_10pct_s'])} | "
              f"{fmt(m['t_1pct_s'])} | {m['J_tail_mean'] / m['J0']:.3e}" + ("" if r.completed else " (failed)") + " |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "docs" / "figures"))
    ap.add_argument("--closed-loop", action="store_true")
    ap.add_argument("--rotors", nargs="?", const=str(ROOT / "config" / "mujoco_quad_rotors_tuned.yaml"),
                    metavar="TUNED.yaml", help="the rotor quadcopter only (cross-check and the tuned set's starts)")
    ap.add_argument("--rotors-duration", type=float, default=60.0, help="run length from each start [s]")
    ap.add_argument("--rotors-check", type=float, default=2.0, help="length of the open-loop cross-check [s]")
    a = ap.parse_args()
    if a.rotors:
        rotors(Path(a.rotors), a.rotors_duration, a.rotors_check)
        return
    open_loop(Path(a.out))
    if a.closed_loop:
        closed_loop()


if __name__ == "__main__":
    main()
