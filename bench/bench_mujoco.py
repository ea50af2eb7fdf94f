# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Cost of one plant step from Python: MuJoCo plant (mj_step RK4 + mj_kinematics + J) against
the plant_sims kernel plant, for the quadcopter and the satellite (prints figures, asserts nothing).

    python bench/bench_mujoco.py [--steps N]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from escvs_ros.schemas.files import load_params_files, node_params  # noqa: E402
from plant_sims import MujocoPlant, Quadcopter, Satellite  # noqa: E402


def per_step_us(plant, n: int) -> float:
    tau = [0.001, -0.002, 0.0015]
    plant.step(tau)
    plant.objective(plant.x)
    t0 = time.perf_counter()
    for _ in range(n):
        plant.step(tau)
        plant.objective(plant.x)
    return (time.perf_counter() - t0) / n * 1e6


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=20000)
    n = ap.parse_args().steps
    for name, cls, cfg, mcfg in (("quadcopter", Quadcopter, "quad.yaml", "mujoco_quad.yaml"),
                                 ("satellite", Satellite, "satellite.yaml", "mujoco_satellite.yaml")):
        ps = cls(node_params(load_params_files([ROOT / "config" / cfg]), cls.NODE_NAME))
        mj = MujocoPlant(node_params(load_params_files([ROOT / "config" / mcfg]), "mujoco_sim"))
        a, b = per_step_us(ps, n), per_step_us(mj, n)
        print(f"{name}: step + J from Python: plant_sims {a:.1f} us, mujoco {b:.1f} us ({b / a:.1f}x), {n} steps")


if __name__ == "__main__":
    main()
