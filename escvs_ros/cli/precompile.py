# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""``python -m escvs_ros.cli.precompile [CONFIG ...]``: fill numba's on-disk cache at set-up.

Every compiled kernel (the law, the plants' RK4 step and objective, the delay and noise models,
the offline closed loops of the ODE and MuJoCo plants, the controller half of a step they share
and their batches, the averaged system) is compiled at its first call and cached on disk.
Without this step the first start of each node after a fresh install compiles the kernels it
uses itself: measured here, about 3.6 s for the law and 1.6 s for a plant on an idle 2-core
machine, twice that with a busy core. That delays the first run's start and the first tests.
``make setup`` runs it once per install; a later source change recompiles only what changed, at
its next call.

Where the cache is: numba's default, the ``__pycache__`` folders beside the package's sources
(or, where those are read-only, numba's per-user cache), unless ``NUMBA_CACHE_DIR`` is set.
Nothing in this project sets ``NUMBA_CACHE_DIR``, so the cache that set-up fills is the one
every later process finds however it is started: a console script, ``ros2 run``, ``python -m``,
a launch file, from ``make`` or not. Run it in the environment the tools will run in (a colcon
install: after ``source install/setup.bash``).

By default every shipped config in ``config/`` is compiled (the kernels dispatch on the plant
and the law options at run time, so this covers every signature the nodes, ``escvs-sim``,
``escvs-run``, ``escvs-tune`` and ``escvs-verify`` use with them; configs of plants without a
compiled kernel, the MuJoCo ones, compile the law only).
Exit codes: 0 done, 2 a config error (one line on stderr).
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from escvs_ros.errors import ConfigError

#: One config per plant with a compiled kernel; :func:`default_configs` adds every other
#: shipped config found beside them (installed share or source tree).
DEFAULT_CONFIGS = ("quad", "satellite", "unicycle")


def default_configs() -> list[Path]:
    """Every shipped experiment config: :data:`DEFAULT_CONFIGS` first, then the other params
    files of the same ``config/`` folder that hold a controller and one plant section."""
    from escvs_ros.schemas.controller import NODE_NAME as CONTROLLER_NODE
    from escvs_ros.schemas.files import find_config, load_params_files
    from plant_sims import plant_class_for_sections

    first = [find_config(name) for name in DEFAULT_CONFIGS]
    others = []
    for p in sorted(first[0].parent.glob("*.yaml")):
        if p.name in {f.name for f in first}:
            continue
        try:
            sections = load_params_files([p])
            plant_class_for_sections(sections)
        except ConfigError:
            continue                    # not an experiment (e.g. the ros2_control example)
        if CONTROLLER_NODE in sections:
            others.append(p)
    return first + others


def precompile(configs: Sequence[str | Path]) -> list[tuple[str, float]]:
    """Call every compiled kernel once per config; returns (what, seconds) per stage.

    Raises:
        ConfigError: a config does not load.
    """
    from escvs_ros.core.faults import FaultLine, FaultModel
    from escvs_ros.core.law import warm_up
    from escvs_ros.core.measurement import DelayLine, NoiseModel
    from escvs_ros.offline.averaging import simulate_averaged
    from escvs_ros.offline.sim import Experiment, simulate, simulate_batch

    timings: list[tuple[str, float]] = []

    def stage(what: str, t0: float) -> float:
        t1 = time.perf_counter()
        timings.append((what, t1 - t0))
        return t1

    from plant_sims import kernels as pk

    t = time.perf_counter()
    for cfg in configs:
        exp = Experiment.from_files(cfg, duration_s=0.01)
        name = Path(cfg).name
        # the node paths: the controller's law, the plant node's step and objective (the plant's own
        # warm-up, which the plant node calls at start-up)
        warm_up(exp.controller.law)
        plant = exp.plant()
        plant.warm_up()
        t = stage(f"{name}: law and plant", t)
        # the offline paths (escvs-sim, escvs-run's comparison, escvs-tune's batches)
        if plant.PLANT_ID not in pk.DIMS:  # MuJoCo: the offline loop, unless the config is node-only
            try:
                simulate(exp.with_overrides(delay_s=0.002, noise_std=1e-4, seed=1))
                simulate_batch(exp, [0, 1])
            except ConfigError as exc:
                t = stage(f"{name}: no offline loop ({exc})", t)
                continue
            t = stage(f"{name}: offline loop and batch", t)
            continue
        simulate(exp.with_overrides(delay_s=0.002, noise_std=1e-4, seed=1))
        simulate_batch(exp, [0, 1])
        simulate_averaged(exp)            # escvs-tune's report, escvs-sim's averaged prediction
        t = stage(f"{name}: offline loop, batch and averaged system", t)
    # the injectors' models: their own warm-ups, which the injector nodes call at start-up
    DelayLine(0.01).warm_up()
    NoiseModel(0.1, seed=0).warm_up()
    FaultLine(FaultModel()).warm_up()
    stage("delay, noise and fault models", t)
    return timings


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: precompile the given configs (default: every shipped config)."""
    ap = argparse.ArgumentParser(prog="python -m escvs_ros.cli.precompile",
                                 description=__doc__.splitlines()[0] if __doc__ else None)
    ap.add_argument("configs", nargs="*", type=Path, help="params files (default: every shipped config)")
    a = ap.parse_args(argv)
    t0 = time.perf_counter()
    try:
        timings = precompile(a.configs or default_configs())
    except ConfigError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    for what, s in timings:
        print(f"precompile: {what}: {s:.2f} s")
    print(f"precompile: done in {time.perf_counter() - t0:.2f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
