# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Plant parameters drawn over a region (the ``region`` key of a scenario file).

Each entry names a numeric plant parameter (an initial state or any other) and one way to
draw it from points of the unit cube (the batch's Latin hypercube or uniform sample, so the
draws are seeded and reproducible)::

    region:
      euler0: {range: [[-2.618, 2.618], [-1.309, 1.309], [-2.618, 2.618]]}   # per element
      heading0: {range: [-3.14159, 3.14159]}      # a scalar (or every element of an array)
      q0: {rotation: uniform}                     # unit quaternion uniform over SO(3)
      omega0: {ball: 0.05}                        # uniform in the ball |w| <= 0.05 (1-3 elements)
      position0: {annulus: [0.5, 10.0], about: target}   # uniform in area, 0.5 <= r <= 10 around
                                                  # the plant's 'target' (or [x, y]; default:
                                                  # the parameter's own value)

Uniform rotations follow Shoemake (1992, "Uniform random rotations", Graphics Gems III):
three uniforms u1, u2, u3 give ``(sqrt(1-u1) sin 2pi u2, sqrt(1-u1) cos 2pi u2,
sqrt(u1) sin 2pi u3, sqrt(u1) cos 2pi u3)``, uniform on the unit 3-sphere (Haar measure on
SO(3)); written in the parameter's order (the plants store quaternions scalar last, and the
uniform distribution does not depend on which component is the scalar).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from escvs_ros.errors import ConfigError

KINDS = ("range", "rotation", "ball", "annulus")
_OPTIONS = {"range": set(), "rotation": set(), "ball": set(), "annulus": {"about"}}


@dataclass(frozen=True)
class RegionEntry:
    """How one plant parameter is drawn."""

    name: str
    kind: str                                      # one of KINDS
    ranges: tuple[tuple[float, float], ...] = ()   # range: one pair, or one per element
    radius: tuple[float, float] = (0.0, 0.0)       # ball: (0, r); annulus: (r_min, r_max)
    about: str | tuple[float, ...] | None = None   # annulus centre: a parameter name or a point

    def describe(self) -> dict[str, Any]:
        """The entry as written in a region file."""
        if self.kind == "range":
            return {"range": [list(p) for p in self.ranges]}
        if self.kind == "rotation":
            return {"rotation": "uniform"}
        if self.kind == "ball":
            return {"ball": self.radius[1]}
        about = list(self.about) if isinstance(self.about, tuple) else self.about
        return {"annulus": list(self.radius), "about": about}


def _num(v: Any) -> bool:
    return not isinstance(v, bool) and isinstance(v, (int, float)) and math.isfinite(float(v))


def _range_pair(v: Any, where: str) -> tuple[float, float]:
    if not (isinstance(v, (list, tuple)) and len(v) == 2 and all(_num(x) for x in v) and float(v[0]) <= float(v[1])):
        raise ConfigError(f"{where}: expected [low, high] with finite low <= high, got {v!r}")
    return float(v[0]), float(v[1])


def parse_entry(name: str, doc: Any, where: str) -> RegionEntry:
    """Check one ``region`` entry."""
    w = f"{where}: region '{name}'"
    if not isinstance(doc, Mapping):
        raise ConfigError(f"{w}: expected a mapping with one of {', '.join(KINDS)}", parameter=name)
    kinds = [k for k in doc if k in KINDS]
    if len(kinds) != 1:
        raise ConfigError(f"{w}: needs exactly one of {', '.join(KINDS)}, got {sorted(map(str, doc))}",
                          parameter=name)
    kind = str(kinds[0])
    extra = sorted(set(map(str, doc)) - {kind} - _OPTIONS[kind])
    if extra:
        raise ConfigError(f"{w}: unknown key(s) {', '.join(extra)} for '{kind}'", parameter=name)
    v = doc[kind]
    try:
        if kind == "range":
            if isinstance(v, (list, tuple)) and v and all(isinstance(x, (list, tuple)) for x in v):
                return RegionEntry(name, kind, ranges=tuple(_range_pair(x, f"{w}: range") for x in v))
            return RegionEntry(name, kind, ranges=(_range_pair(v, f"{w}: range"),))
        if kind == "rotation":
            if v != "uniform":
                raise ConfigError(f"{w}: rotation must be 'uniform', got {v!r}")
            return RegionEntry(name, kind)
        if kind == "ball":
            if not _num(v) or float(v) < 0.0:
                raise ConfigError(f"{w}: ball must be a radius >= 0, got {v!r}")
            return RegionEntry(name, kind, radius=(0.0, float(v)))
        lo, hi = _range_pair(v, f"{w}: annulus")
        if lo < 0.0:
            raise ConfigError(f"{w}: annulus radii must be >= 0, got {v!r}")
        about = doc.get("about")
        if about is not None and not isinstance(about, str):
            if not (isinstance(about, (list, tuple)) and len(about) == 2 and all(_num(x) for x in about)):
                raise ConfigError(f"{w}: about must be a parameter name or [x, y], got {about!r}")
            about = tuple(float(x) for x in about)
        return RegionEntry(name, kind, radius=(lo, hi), about=about)
    except ConfigError as exc:
        raise ConfigError(str(exc), parameter=name) from None


def parse_region(doc: Any, where: str) -> tuple[RegionEntry, ...]:
    """Check a ``region`` mapping (parameter name -> entry)."""
    if not isinstance(doc, Mapping) or not doc:
        raise ConfigError(f"{where}: 'region' must map plant parameters to how they are drawn "
                          f"({', '.join(KINDS)})", parameter="region")
    return tuple(parse_entry(str(k), v, where) for k, v in doc.items())


def _size(value: Any) -> int:
    """Elements of a parameter value (0: a scalar)."""
    return len(value) if isinstance(value, (list, tuple)) else 0


def check_region_entries(entries: Sequence[RegionEntry], plant_cls: Any, resolved: Mapping[str, Any]) -> None:
    """Check the entries against the plant: the parameter exists, is numeric, sizes fit.

    Raises:
        ConfigError: naming the parameter.
    """
    node = getattr(plant_cls, "NODE_NAME", "the plant")
    for e in entries:
        if e.name not in resolved:
            raise ConfigError(f"scenarios: region names '{e.name}', which is not a parameter of {node} "
                              f"(parameters: {', '.join(sorted(resolved))})", parameter=e.name)
        if plant_cls.SCHEMA.spec(e.name).kind not in ("double", "double_array"):
            raise ConfigError(f"scenarios: region '{e.name}' is not a numeric parameter of {node}", parameter=e.name)
        n = _size(resolved[e.name])
        need = {"rotation": 4, "annulus": 2}.get(e.kind)
        if need is not None and n != need:
            raise ConfigError(f"scenarios: region '{e.name}': {e.kind} needs a {need}-element parameter, "
                              f"{node}.{e.name} has {n or 'a scalar'}", parameter=e.name)
        if e.kind == "ball" and not 1 <= max(n, 1) <= 3:
            raise ConfigError(f"scenarios: region '{e.name}': ball is for 1 to 3 elements, it has {n}",
                              parameter=e.name)
        if e.kind == "range" and len(e.ranges) > 1 and len(e.ranges) != n:
            raise ConfigError(f"scenarios: region '{e.name}': {len(e.ranges)} ranges for {n or 'a scalar'} "
                              "element(s) (give one [low, high] for all or one per element)", parameter=e.name)
        if e.kind == "annulus" and isinstance(e.about, str):
            if e.about not in resolved or _size(resolved[e.about]) != 2:
                raise ConfigError(f"scenarios: region '{e.name}': about '{e.about}' is not a 2-element "
                                  f"parameter of {node}", parameter=e.name)


def _columns(e: RegionEntry, value: Any) -> int:
    n = max(_size(value), 1)
    return {"range": n, "rotation": 3, "ball": n, "annulus": 2}[e.kind]


def region_columns(entries: Sequence[RegionEntry], resolved: Mapping[str, Any]) -> int:
    """Unit-cube columns the entries consume per scenario."""
    return sum(_columns(e, resolved[e.name]) for e in entries)


def uniform_quaternion(u1: float, u2: float, u3: float) -> list[float]:
    """Shoemake's uniform unit quaternion (x, y, z, w) from three numbers in [0, 1)
    (:func:`plant_sims.mujoco_perturb.uniform_quat_wxyz`, reordered)."""
    from plant_sims.mujoco_perturb import uniform_quat_wxyz

    w, x, y, z = uniform_quat_wxyz(u1, u2, u3)
    return [float(x), float(y), float(z), float(w)]


def ball_point(u: Sequence[float], radius: float) -> list[float]:
    """A point uniform in the ball of ``radius`` (1 to 3 dimensions) from len(u) numbers in [0, 1)."""
    d = len(u)
    if d == 1:
        return [radius * (2.0 * u[0] - 1.0)]
    if d == 2:
        r, a = radius * math.sqrt(u[0]), 2.0 * math.pi * u[1]
        return [r * math.cos(a), r * math.sin(a)]
    z, a, r = 2.0 * u[0] - 1.0, 2.0 * math.pi * u[1], radius * u[2] ** (1.0 / 3.0)
    s = math.sqrt(max(0.0, 1.0 - z * z))
    return [r * s * math.cos(a), r * s * math.sin(a), r * z]


def annulus_point(u: Sequence[float], r_min: float, r_max: float) -> tuple[float, float]:
    """An offset uniform in area over r_min <= r <= r_max (radius from r^2 uniform)."""
    r = math.sqrt(r_min * r_min + u[0] * (r_max * r_max - r_min * r_min))
    a = 2.0 * math.pi * u[1]
    return r * math.cos(a), r * math.sin(a)


def sample_region(entries: Sequence[RegionEntry], u: np.ndarray, values: Mapping[str, Any]) -> dict[str, Any]:
    """Draw every entry from the unit-cube numbers ``u`` (len = :func:`region_columns`).

    ``values``: the plant's values (nominal, with this scenario's perturbations), for the
    parameter sizes and the annulus centres. Returns the drawn values by parameter.
    """
    out: dict[str, Any] = {}
    col = 0
    for e in entries:
        value = values[e.name]
        n = _columns(e, value)
        uu = [float(x) for x in u[col:col + n]]
        col += n
        if e.kind == "range":
            pairs = e.ranges if len(e.ranges) > 1 else e.ranges * max(_size(value), 1)
            drawn: Any = [lo + x * (hi - lo) for x, (lo, hi) in zip(uu, pairs)]
        elif e.kind == "rotation":
            drawn = uniform_quaternion(*uu)
        elif e.kind == "ball":
            drawn = ball_point(uu, e.radius[1])
        else:
            centre = (values[e.about] if isinstance(e.about, str) else e.about) if e.about is not None else value
            dx, dy = annulus_point(uu, *e.radius)
            drawn = [float(centre[0]) + dx, float(centre[1]) + dy]
        out[e.name] = [float(x) for x in drawn] if _size(value) else float(drawn[0])
    return out
