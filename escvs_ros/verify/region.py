# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""A region file of ``escvs-verify``: a scenario file (:mod:`escvs_ros.tuning.scenarios`,
initial states drawn over ``region``) plus what a run must achieve::

    duration_s: 60.0              # run length [s] (default: the config's duration_s)
    target_pass_rate: 0.95        # the verification passes if the observed pass rate >= this
    criteria:
      below: 0.01                 # J < below * J0 (relative) ...
      below_abs: 0.01             # ... or J < below_abs (absolute, unit of J); exactly one
      within_s: 5.0               # reached by this time [s] (default: the run's duration)
      stay_to_end: true           # and staying below from then to the end (default true)
      max_wheel_speed: 600        # optional: peak |wheel speed| [rad/s] (satellite)
      max_command: 1.0            # optional: peak |command| on every published axis

A run also fails when the plant stops (``plant_error``), a value goes non-finite
(``nonfinite``) or J diverges (``diverged``: J_final > 10 J0, as escvs-sim flags it).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from escvs_ros.errors import ConfigError
from escvs_ros.schemas.files import read_yaml
from escvs_ros.tuning.scenarios import ScenarioSpec, spec_from_mapping

_CRITERIA = ("below", "below_abs", "within_s", "stay_to_end", "max_wheel_speed", "max_command")


@dataclass(frozen=True)
class Criteria:
    """What one run must achieve (see the module docstring)."""

    below: float | None = None
    below_abs: float | None = None
    within_s: float | None = None
    stay_to_end: bool = True
    max_wheel_speed: float | None = None
    max_command: float | None = None

    def level(self, J0: float) -> float:
        """The J level of a run that starts at ``J0``."""
        return float(self.below_abs) if self.below_abs is not None else float(self.below or 0.0) * float(J0)

    def describe(self) -> dict[str, Any]:
        """The criteria as written in a region file (unset keys left out)."""
        return {k: v for k, v in self.__dict__.items() if v is not None}

    def text(self, duration_s: float) -> str:
        """One-line reading, for the report."""
        lvl = f"J < {self.below_abs:g}" if self.below_abs is not None else f"J < {self.below:g} J0"
        w = self.within_s if self.within_s is not None else duration_s
        s = f"{lvl} by {w:g} s" + (f" and staying below to {duration_s:g} s" if self.stay_to_end else "")
        if self.max_wheel_speed is not None:
            s += f", wheels <= {self.max_wheel_speed:g} rad/s throughout"
        if self.max_command is not None:
            s += f", |command| <= {self.max_command:g} throughout"
        return s


@dataclass(frozen=True)
class Region:
    """A parsed region file."""

    spec: ScenarioSpec
    criteria: Criteria
    target_pass_rate: float
    duration_s: float | None
    path: str = ""

    def describe(self) -> dict[str, Any]:
        """Everything that decides the runs and their verdicts (the resume signature)."""
        return {"scenarios": self.spec.describe(), "criteria": self.criteria.describe(),
                "target_pass_rate": self.target_pass_rate, "duration_s": self.duration_s}

    def with_overrides(self, *, count: int | None = None, seed: int | None = None,
                       duration_s: float | None = None) -> Region:
        """A copy with the command line's --count, --seed, --duration."""
        spec = self.spec
        if count is not None:
            if count < 1:
                raise ConfigError(f"--count = {count}: must be >= 1", parameter="count")
            spec = replace(spec, count=int(count))
        if seed is not None:
            if seed < 0:
                raise ConfigError(f"--seed = {seed}: must be >= 0", parameter="seed")
            spec = replace(spec, seed=int(seed))
        if duration_s is not None and not (math.isfinite(duration_s) and duration_s > 0):
            raise ConfigError(f"--duration = {duration_s!r}: must be finite and > 0", parameter="duration_s")
        return replace(self, spec=spec, duration_s=self.duration_s if duration_s is None else float(duration_s))


def _pos(v: Any, key: str, where: str, *, zero_ok: bool = False) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)) \
            or float(v) < 0.0 or (float(v) == 0.0 and not zero_ok):
        raise ConfigError(f"{where}: '{key}' = {v!r}: must be a finite number {'>=' if zero_ok else '>'} 0",
                          parameter=key)
    return float(v)


def criteria_from_mapping(doc: Any, where: str) -> Criteria:
    """Check the ``criteria`` mapping."""
    if not isinstance(doc, Mapping):
        raise ConfigError(f"{where}: 'criteria' must be a mapping of {', '.join(_CRITERIA)}", parameter="criteria")
    bad = sorted(set(map(str, doc)) - set(_CRITERIA))
    if bad:
        raise ConfigError(f"{where}: criteria: unknown key(s) {', '.join(bad)} (allowed: {', '.join(_CRITERIA)})",
                          parameter=bad[0])
    if ("below" in doc) == ("below_abs" in doc):
        raise ConfigError(f"{where}: criteria need exactly one of 'below' (fraction of J0) and 'below_abs' "
                          "(absolute J)", parameter="below")
    kw: dict[str, Any] = {}
    for k in ("below", "below_abs", "within_s", "max_wheel_speed", "max_command"):
        if k in doc:
            kw[k] = _pos(doc[k], k, f"{where}: criteria")
    if "stay_to_end" in doc:
        if not isinstance(doc["stay_to_end"], bool):
            raise ConfigError(f"{where}: criteria: 'stay_to_end' must be true or false", parameter="stay_to_end")
        kw["stay_to_end"] = doc["stay_to_end"]
    return Criteria(**kw)


def region_from_mapping(doc: Any, where: str = "region") -> Region:
    """Check a region document and build the :class:`Region`."""
    if not isinstance(doc, Mapping):
        raise ConfigError(f"{where}: expected a mapping (a scenario file with criteria)")
    spec = spec_from_mapping(doc, where=where)
    if "criteria" not in doc:
        raise ConfigError(f"{where}: 'criteria' missing (e.g. criteria: {{below: 0.01, within_s: 5.0}})",
                          parameter="criteria")
    crit = criteria_from_mapping(doc["criteria"], where)
    target = doc.get("target_pass_rate", 0.95)
    if isinstance(target, bool) or not isinstance(target, (int, float)) or not 0.0 < float(target) <= 1.0:
        raise ConfigError(f"{where}: 'target_pass_rate' = {target!r}: must be in (0, 1]", parameter="target_pass_rate")
    dur = doc.get("duration_s")
    if dur is not None:
        dur = _pos(dur, "duration_s", where)
    if crit.within_s is not None and dur is not None and crit.within_s > dur:
        raise ConfigError(f"{where}: criteria 'within_s' = {crit.within_s:g} is longer than duration_s = {dur:g}",
                          parameter="within_s")
    return Region(spec, crit, float(target), dur, where)


def load_region(path: str | Path) -> Region:
    """Read a ``--region`` file."""
    where = f"region file '{Path(path)}'"
    return replace(region_from_mapping(read_yaml(path, where) or {}, where), path=str(path))
