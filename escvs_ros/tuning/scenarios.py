# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The batch of runs one trial is scored on: noise seeds, delays and perturbed plants.

A scenario file (``--scenarios FILE``, YAML; every key optional)::

    count: 8                      # runs per trial (including the nominal one)
    method: lhs                   # lhs (Latin hypercube), random (seeded uniform) or grid
                                  # (every range on the same evenly spaced points, both ends
                                  # included: a one-factor sweep, e.g. inertia x0.7 .. x1.3)
    common_factor: false          # true: one factor for all elements of an array parameter
                                  # (the whole inertia scaled), not one per element
    seed: 0                       # sampling seed; run i uses noise seed 1000*seed + i
    include_nominal: true         # run 0 is the nominal plant without delay or noise
    delay_s: [0.0, 0.02]          # measurement delay range [s]
    noise_std_rel: [0.0, 0.001]   # noise std range, as a fraction of J0 (J at the initial state)
    noise_distribution: uniform   # uniform or gaussian
    perturb:                      # relative half-width per plant parameter; every element of
      inertia: 0.3                # an array parameter gets its own factor in [1 - w, 1 + w]
      damping: 0.3

    region:                       # plant parameters (initial states included) drawn over a
      euler0:                     # region instead of scaled (:mod:`escvs_ros.tuning.region`):
        range: [[-2.6, 2.6], [-1.3, 1.3], [-2.6, 2.6]]   # uniform per element
      omega0: {ball: 0.5}         # uniform in the ball of radius 0.5
      q0: {rotation: uniform}     # unit quaternion uniform over all rotations
      position0: {annulus: [0.5, 10.0], about: target}   # uniform in area, around the target

By default every plant parameter named in :data:`DEFAULT_PERTURBED` that the plant has (and
``region`` does not draw) is perturbed by +-30 %. With ``region``, a scenario's noise std is
relative to its own J0 (J at its drawn initial state). Each scenario is written as a params
file (:func:`scenario_params`), so ``escvs-sim best.yaml scenario.yaml`` reruns it exactly.
The keys of :data:`VERIFY_KEYS` (pass criteria of ``escvs-verify``) may be in the same file;
the batch ignores them (:mod:`escvs_ros.verify.region` checks them).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from escvs_ros.errors import ConfigError
from escvs_ros.schemas.files import read_yaml
from escvs_ros.schemas.injector import DELAY_NODE, NOISE_NODE
from escvs_ros.tuning.region import RegionEntry, check_region_entries, parse_region, region_columns, sample_region

#: Plant parameters perturbed by default (inertia, mass, damping of the three plants).
DEFAULT_PERTURBED = ("inertia", "wheel_inertia", "mass", "damping", "k_r", "d_omega", "d_v")

_KEYS = {"count", "method", "seed", "include_nominal", "delay_s", "noise_std_rel", "noise_distribution", "perturb",
         "common_factor", "region"}
#: Keys of a region file read by ``escvs-verify`` only (the batch ignores them).
VERIFY_KEYS = {"criteria", "target_pass_rate", "duration_s"}


@dataclass(frozen=True)
class ScenarioSpec:
    """How the batch is drawn (see the module docstring)."""

    count: int = 8
    method: str = "lhs"
    seed: int = 0
    include_nominal: bool = True
    delay_s: tuple[float, float] = (0.0, 0.02)
    noise_std_rel: tuple[float, float] = (0.0, 0.001)
    noise_distribution: str = "uniform"
    perturb: Mapping[str, float] | None = None      # None: DEFAULT_PERTURBED at 0.3
    common_factor: bool = False                     # one factor per parameter, not per element
    region: tuple[RegionEntry, ...] = ()            # parameters drawn over a region

    def describe(self) -> dict[str, Any]:
        out = {"count": self.count, "method": self.method, "seed": self.seed,
               "include_nominal": self.include_nominal, "delay_s": list(self.delay_s),
               "noise_std_rel": list(self.noise_std_rel), "noise_distribution": self.noise_distribution,
               "perturb": None if self.perturb is None else dict(self.perturb),
               "common_factor": self.common_factor}
        if self.region:     # only when set: a batch without one keeps its old description
            out["region"] = {e.name: e.describe() for e in self.region}
        return out


@dataclass(frozen=True)
class Scenario:
    """One run of the batch."""

    index: int
    delay_s: float
    noise_std: float          # absolute (unit of J)
    noise_std_rel: float      # fraction of J0
    seed: int
    plant: Mapping[str, Any] = field(default_factory=dict)    # perturbed plant values
    factors: Mapping[str, Any] = field(default_factory=dict)  # the factors applied
    region: Mapping[str, Any] = field(default_factory=dict)   # the values drawn over the region
    J0: float | None = None   # J at the scenario's initial state (the noise reference)

    def label(self) -> str:
        f = ", ".join(f"{k} x[{', '.join(f'{x:.3f}' for x in np.atleast_1d(v))}]" for k, v in self.factors.items())
        r = ", ".join(f"{k} = [{', '.join(f'{x:.4f}' for x in np.atleast_1d(v))}]" for k, v in self.region.items())
        return (f"delay {self.delay_s * 1e3:.2f} ms, noise {self.noise_std_rel * 100:.3f} % J0"
                + (f", {r}" if r else "") + (f", {f}" if f else ""))


def _pair(v: Any, key: str, where: str) -> tuple[float, float]:
    if (not isinstance(v, (list, tuple)) or len(v) != 2
            or any(isinstance(x, bool) or not isinstance(x, (int, float)) for x in v)):
        raise ConfigError(f"{where}: '{key}' must be [low, high], got {v!r}", parameter=key)
    lo, hi = float(v[0]), float(v[1])
    if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 <= lo <= hi):
        raise ConfigError(f"{where}: '{key}' = {v!r}: need 0 <= low <= high, finite", parameter=key)
    return lo, hi


def spec_from_mapping(doc: Mapping[str, Any], *, where: str = "scenarios") -> ScenarioSpec:
    """Check a scenario description and build the spec."""
    if not isinstance(doc, Mapping):
        raise ConfigError(f"{where}: expected a mapping of {', '.join(sorted(_KEYS))}")
    bad = sorted(set(doc) - _KEYS - VERIFY_KEYS)
    if bad:
        raise ConfigError(f"{where}: unknown key(s) {', '.join(map(str, bad))} (allowed: {', '.join(sorted(_KEYS))})",
                          parameter=str(bad[0]))
    kw: dict[str, Any] = {}
    if "count" in doc:
        c = doc["count"]
        if isinstance(c, bool) or not isinstance(c, int) or c < 1:
            raise ConfigError(f"{where}: 'count' = {c!r}: must be an integer >= 1", parameter="count")
        kw["count"] = c
    if "method" in doc:
        if doc["method"] not in ("lhs", "random", "grid"):
            raise ConfigError(f"{where}: 'method' = {doc['method']!r}: must be lhs, random or grid", parameter="method")
        kw["method"] = doc["method"]
    if "seed" in doc:
        if isinstance(doc["seed"], bool) or not isinstance(doc["seed"], int) or doc["seed"] < 0:
            raise ConfigError(f"{where}: 'seed' = {doc['seed']!r}: must be an integer >= 0", parameter="seed")
        kw["seed"] = doc["seed"]
    if "common_factor" in doc:
        if not isinstance(doc["common_factor"], bool):
            raise ConfigError(f"{where}: 'common_factor' must be true or false", parameter="common_factor")
        kw["common_factor"] = doc["common_factor"]
    if "include_nominal" in doc:
        if not isinstance(doc["include_nominal"], bool):
            raise ConfigError(f"{where}: 'include_nominal' must be true or false", parameter="include_nominal")
        kw["include_nominal"] = doc["include_nominal"]
    for key in ("delay_s", "noise_std_rel"):
        if key in doc:
            kw[key] = _pair(doc[key], key, where)
    if "noise_distribution" in doc:
        if doc["noise_distribution"] not in ("uniform", "gaussian"):
            raise ConfigError(f"{where}: 'noise_distribution' must be uniform or gaussian",
                              parameter="noise_distribution")
        kw["noise_distribution"] = doc["noise_distribution"]
    if "perturb" in doc:
        pert = doc["perturb"] or {}
        if not isinstance(pert, Mapping):
            raise ConfigError(f"{where}: 'perturb' must map plant parameters to relative half-widths",
                              parameter="perturb")
        for k, w in pert.items():
            if isinstance(w, bool) or not isinstance(w, (int, float)) or not 0.0 <= float(w) < 1.0:
                raise ConfigError(f"{where}: perturb '{k}' = {w!r}: must be a number in [0, 1)", parameter=str(k))
        kw["perturb"] = {str(k): float(w) for k, w in pert.items()}
    if "region" in doc:
        kw["region"] = parse_region(doc["region"], where)
        both = sorted(set(kw.get("perturb") or {}) & {e.name for e in kw["region"]})
        if both:
            raise ConfigError(f"{where}: '{both[0]}' is both in perturb and in region (one of them)",
                              parameter=both[0])
        if kw.get("method") == "grid" and any(e.kind != "range" for e in kw["region"]):
            raise ConfigError(f"{where}: method 'grid' draws only 'range' region entries "
                              "(rotation, annulus and ball need lhs or random)", parameter="method")
    return ScenarioSpec(**kw)


def load_spec(path: str | Path) -> ScenarioSpec:
    """Read a ``--scenarios`` file."""
    where = f"scenario file '{Path(path)}'"
    return spec_from_mapping(read_yaml(path, where) or {}, where=where)


def _unit_samples(method: str, n: int, dims: int, rng: np.random.Generator) -> np.ndarray:
    """(n, dims) points in [0, 1): Latin hypercube (one point per stratum and axis) or uniform;
    ``grid``: every axis on the same points 0, 1/(n-1), .., 1 (both ends; 0.5 for n = 1)."""
    if n == 0 or dims == 0:
        return np.zeros((n, dims))
    if method == "grid":
        pts = np.linspace(0.0, 1.0, n) if n > 1 else np.array([0.5])
        return np.repeat(pts[:, None], dims, axis=1)
    if method == "random":
        return rng.random((n, dims))
    u = np.empty((n, dims))
    for j in range(dims):
        u[:, j] = (rng.permutation(n) + rng.random(n)) / n
    return u


def build_scenarios(spec: ScenarioSpec, plant_cls: type, plant_values: Mapping[str, Any], J0: float) -> list[Scenario]:
    """Draw the batch for a plant whose nominal values are ``plant_values``.

    Raises:
        ConfigError: if ``perturb`` names a parameter the plant does not have or is not numeric.
    """
    resolved = plant_cls.SCHEMA.resolve(plant_values)
    drawn = {e.name for e in spec.region}
    check_region_entries(spec.region, plant_cls, resolved)
    if spec.perturb is None:
        pert = {n: 0.3 for n in DEFAULT_PERTURBED if n in resolved and n not in drawn}
    else:
        pert = dict(spec.perturb)
        for name in pert:
            if name not in resolved:
                raise ConfigError(f"scenarios: perturb names '{name}', which is not a parameter of "
                                  f"{plant_cls.NODE_NAME} (parameters: {', '.join(sorted(resolved))})", parameter=name)
            if plant_cls.SCHEMA.spec(name).kind not in ("double", "double_array"):
                raise ConfigError(f"scenarios: perturb '{name}' is not a numeric parameter of {plant_cls.NODE_NAME}",
                                  parameter=name)
    sizes = {n: (len(resolved[n]) if isinstance(resolved[n], list) else 0) for n in pert}
    # columns of the sample drawn per parameter: one per element, or one for all (common_factor)
    ncols = {n: 1 if spec.common_factor else max(1, s) for n, s in sizes.items()}
    ndim = 2 + sum(ncols.values())
    rcols = region_columns(spec.region, resolved)
    ndim += rcols
    n_rand = spec.count - (1 if spec.include_nominal else 0)
    rng = np.random.default_rng(spec.seed)
    u = _unit_samples(spec.method, n_rand, ndim, rng)
    out: list[Scenario] = []
    if spec.include_nominal:
        out.append(Scenario(0, 0.0, 0.0, 0.0, 1000 * spec.seed))
    for r in range(n_rand):
        i = len(out)
        row = u[r]
        d = spec.delay_s[0] + row[0] * (spec.delay_s[1] - spec.delay_s[0])
        nr = spec.noise_std_rel[0] + row[1] * (spec.noise_std_rel[1] - spec.noise_std_rel[0])
        col = 2
        plant: dict[str, Any] = {}
        factors: dict[str, Any] = {}
        for name, w in pert.items():
            m = ncols[name]
            f = 1.0 - w + 2.0 * w * row[col:col + m]
            col += m
            if sizes[name] and m == 1:
                f = np.repeat(f, sizes[name])
            if sizes[name]:
                plant[name] = [float(v) * float(x) for v, x in zip(resolved[name], f)]
                factors[name] = [float(x) for x in f]
            else:
                plant[name] = float(resolved[name]) * float(f[0])
                factors[name] = float(f[0])
        if not spec.region:
            out.append(Scenario(i, float(d), float(nr) * abs(J0), float(nr), 1000 * spec.seed + i, plant, factors))
            continue
        drawn_values = sample_region(spec.region, row[col:col + rcols], {**resolved, **plant})
        plant.update(drawn_values)
        j0 = float(plant_cls({**dict(plant_values), **plant}).objective())
        out.append(Scenario(i, float(d), float(nr) * abs(j0), float(nr), 1000 * spec.seed + i, plant, factors,
                            drawn_values, j0))
    return out


def scenario_params(sc: Scenario, plant_node: str, duration_s: float, noise_distribution: str) -> dict[str, Any]:
    """The scenario as a ROS 2 params document (plant, delay_injector and noise_injector sections)."""
    return {
        plant_node: {"ros__parameters": {**{k: v for k, v in sc.plant.items()}, "duration_s": float(duration_s)}},
        DELAY_NODE: {"ros__parameters": {"delay_s": float(sc.delay_s)}},
        NOISE_NODE: {"ros__parameters": {"std": float(sc.noise_std), "seed": int(sc.seed),
                                         "distribution": noise_distribution}},
    }


def write_scenario_file(path: Path, sc: Scenario, plant_node: str, duration_s: float, noise_distribution: str,
                        *, tool: str = "escvs-tune") -> Path:
    """Write :func:`scenario_params` with a comment line (``tool`` names the writer)."""
    doc = scenario_params(sc, plant_node, duration_s, noise_distribution)
    path.write_text(f"# {tool} scenario {sc.index}: {sc.label()}\n" + yaml.safe_dump(doc, sort_keys=False))
    return path
