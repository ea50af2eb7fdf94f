# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Search space of the tuner, derived from the controller's parameter schema.

A dimension names a controller parameter of :data:`escvs_ros.schemas.controller.CONTROLLER_SCHEMA`.

* a ``double`` parameter is searched in ``[low, high]`` (absolute values), or, with
  ``relative: true``, as a factor of the config's value;
* a ``double_array`` parameter (``C``, ``A``, ...) is searched as one common factor of the
  config's array (``relative`` is implied): the Optuna parameter is ``<name>_scale``;
* a ``bool`` or ``string`` parameter (or any parameter with ``choices``) is categorical.

The default space (:func:`default_space`) lists the law parameters the schema offers, with
ranges chosen from the config's own values (:data:`DEFAULT_RULES`); a law option that the
schema gains later is tuned as soon as a rule with its name is added there, or by naming it in
a ``--space`` file::

    params:
      k:     {low: 0.1, high: 100.0, log: true}
      omega: {low: 10.0, high: 300.0, log: true}
      A:     {low: 0.1, high: 10.0, log: true}      # factor of the config's A
      e:     {low: -5.0, high: 20.0, zero_below: 0.001}   # below 0.001: e = 0 (filter off)
      hold_compensation: {choices: [true, false]}

``C`` is not in the default space: only the product k*C shapes the trajectory
((k, C) -> (lk, C/l) gives the same run), so tuning both is one knob twice.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from escvs_ros.errors import ConfigError
from escvs_ros.schemas.controller import CONTROLLER_SCHEMA, MIN_SAMPLES_PER_DITHER_PERIOD, NODE_NAME
from escvs_ros.schemas.files import read_yaml

#: Controller parameters that are never tuned (wiring, topics, safety, diagnostics, initial states).
NOT_TUNABLE = frozenset({
    "axes", "input_scale", "rate_hz", "trigger", "command_type", "frame_id", "j_topic", "command_topic",
    "j_timeout_s", "timeout_action", "start_enabled", "start_command_subscribers",
    "start_state_subscribers", "diagnostics_period_s", "h0", "uhat0",
    # the law's structure: which entries share an estimate, and the channels' frequency ratios
    # (omega scales them all; a common factor of the ratios would be omega again)
    "channels", "channel_ratios",
}) | frozenset(n for n in CONTROLLER_SCHEMA.names if n.startswith("diag_"))

_KEYS = {"low", "high", "log", "relative", "choices", "zero_below", "off"}


@dataclass(frozen=True)
class Dimension:
    """One searched parameter.

    Attributes:
        name: controller parameter name (schema name).
        kind: ``float`` (absolute value), ``int`` (integer value), ``scale`` (factor of the
            config's value or array) or ``categorical``.
        low, high: bounds (value or factor).
        log: sample on a log scale.
        choices: categorical values.
        zero_below: a sampled value below this is written as 0 ("off").
        off: when set, a categorical ``<name>_on`` decides first: false writes this value
            (the option switched off), true samples the range.
    """

    name: str
    kind: str
    low: float = 0.0
    high: float = 0.0
    log: bool = False
    choices: tuple[Any, ...] = ()
    zero_below: float | None = None
    off: Any = None

    @property
    def optuna_name(self) -> str:
        """Name of the Optuna parameter (``<name>_scale`` for factors)."""
        return f"{self.name}_scale" if self.kind == "scale" else self.name

    def describe(self) -> dict[str, Any]:
        """Plain-dict form (stored in the study, written in the report)."""
        d: dict[str, Any] = {"kind": self.kind}
        if self.kind == "categorical":
            d["choices"] = list(self.choices)
        else:
            d.update(low=self.low, high=self.high, log=self.log)
            if self.zero_below is not None:
                d["zero_below"] = self.zero_below
            if self.off is not None:
                d["off"] = self.off
        return d


@dataclass(frozen=True)
class SearchSpace:
    """The dimensions of a study plus the config values they apply to."""

    dims: tuple[Dimension, ...]

    def names(self) -> tuple[str, ...]:
        return tuple(d.name for d in self.dims)

    def describe(self) -> dict[str, Any]:
        return {d.name: d.describe() for d in self.dims}

    def suggest(self, trial: Any) -> dict[str, Any]:
        """Optuna parameters of ``trial`` (``{optuna_name: value}``)."""
        out: dict[str, Any] = {}
        for d in self.dims:
            if d.off is not None:
                on = trial.suggest_categorical(f"{d.name}_on", [False, True])
                out[f"{d.name}_on"] = on
                if not on:
                    continue
            if d.kind == "categorical":
                out[d.optuna_name] = trial.suggest_categorical(d.optuna_name, list(d.choices))
            elif d.kind == "int":
                out[d.optuna_name] = trial.suggest_int(d.optuna_name, int(d.low), int(d.high), log=d.log)
            else:
                out[d.optuna_name] = trial.suggest_float(d.optuna_name, d.low, d.high, log=d.log)
        return out

    def config_params(self, base: Mapping[str, Any]) -> dict[str, Any] | None:
        """Optuna parameters that reproduce the config's own values (the study's first trial),
        or None if the config lies outside the space."""
        resolved = CONTROLLER_SCHEMA.resolve(base)
        out: dict[str, Any] = {}
        for d in self.dims:
            v = resolved[d.name]
            if d.off is not None:
                out[f"{d.name}_on"] = v != d.off
                if v == d.off:
                    continue
            if d.kind == "scale":
                v = 1.0
            elif d.kind == "categorical":
                if v not in d.choices:
                    return None
                out[d.optuna_name] = v
                continue
            elif d.zero_below is not None and v == 0.0:
                v = d.low
            if not d.low <= v <= d.high:
                return None
            out[d.optuna_name] = v
        return out

    def controller_values(self, base: Mapping[str, Any], params: Mapping[str, Any]) -> dict[str, Any]:
        """Controller overrides for Optuna ``params`` applied to the config values ``base``.

        A value below the dimension's ``zero_below`` is written as 0 (the parameter's "off"
        value, e.g. ``e = 0``: no high-pass filter).
        """
        resolved = CONTROLLER_SCHEMA.resolve(base)
        out: dict[str, Any] = {}
        for d in self.dims:
            if d.off is not None and not params.get(f"{d.name}_on", True):
                out[d.name] = d.off
                continue
            v = params[d.optuna_name]
            if d.kind == "int":
                out[d.name] = int(v)
            elif d.kind == "categorical":
                out[d.name] = v
            elif d.kind == "scale":
                b = resolved[d.name]
                out[d.name] = [float(x) * float(v) for x in b] if isinstance(b, list) else float(b) * float(v)
            else:
                out[d.name] = float(v)
            if d.zero_below is not None and d.kind == "float" and out[d.name] < d.zero_below:
                out[d.name] = 0.0
        return out


def _spec_or_error(name: str, where: str):
    if name not in CONTROLLER_SCHEMA.names:
        tunable = ", ".join(n for n in CONTROLLER_SCHEMA.names if n not in NOT_TUNABLE)
        raise ConfigError(f"{where}: unknown controller parameter '{name}' (tunable: {tunable})", parameter=name)
    if name in NOT_TUNABLE:
        raise ConfigError(f"{where}: parameter '{name}' is not tunable (wiring, safety, initial state or "
                          "the law's channel structure)",
                          parameter=name)
    return CONTROLLER_SCHEMA.spec(name)


def _omega_max(base: Mapping[str, Any]) -> float:
    """Highest omega the controller accepts: its highest channel frequency at the sampling limit."""
    v = CONTROLLER_SCHEMA.resolve(base)
    top_ratio = max([float(r) for r in v["channel_ratios"]] or [1.0])
    return 2.0 * math.pi * float(v["rate_hz"]) / MIN_SAMPLES_PER_DITHER_PERIOD / top_ratio


def make_dimension(name: str, entry: Mapping[str, Any], base: Mapping[str, Any], *, where: str) -> Dimension:
    """Build and check one dimension from a space-file entry."""
    spec = _spec_or_error(name, where)
    if not isinstance(entry, Mapping):
        raise ConfigError(f"{where}: entry of '{name}' must be a mapping (low/high/log/relative or choices), "
                          f"got {entry!r}", parameter=name)
    bad = sorted(repr(k) for k in entry if k not in _KEYS)
    if bad:
        hint = " (YAML reads an unquoted off/on/yes/no key as a boolean: write \"off\")" if any(
            isinstance(k, bool) for k in entry) else ""
        raise ConfigError(f"{where}: parameter '{name}': unknown key(s) {', '.join(bad)} "
                          f"(allowed: {', '.join(sorted(_KEYS))}){hint}", parameter=name)
    if "choices" in entry:
        ch = entry["choices"]
        if not isinstance(ch, (list, tuple)) or not ch:
            raise ConfigError(f"{where}: parameter '{name}': choices must be a non-empty list", parameter=name)
        for c in ch:   # each choice must be a valid value of the parameter
            try:
                spec.coerce(c, node=NODE_NAME)
            except ConfigError as exc:
                raise ConfigError(f"{where}: parameter '{name}': choice {c!r} is invalid: {exc}",
                                  parameter=name) from None
        return Dimension(name, "categorical", choices=tuple(ch))
    if spec.kind not in ("double", "double_array", "integer"):
        raise ConfigError(f"{where}: parameter '{name}' is a {spec.kind}: give 'choices'", parameter=name)
    for key in ("low", "high"):
        if key not in entry:
            raise ConfigError(f"{where}: parameter '{name}': '{key}' is required", parameter=name)
        v = entry[key]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)):
            raise ConfigError(f"{where}: parameter '{name}': {key} = {v!r} is not a finite number", parameter=name)
    low, high = float(entry["low"]), float(entry["high"])
    log = bool(entry.get("log", False))
    if not low < high:
        raise ConfigError(f"{where}: parameter '{name}': low = {low!r} must be < high = {high!r}", parameter=name)
    if log and low <= 0.0:
        raise ConfigError(f"{where}: parameter '{name}': log scale needs low > 0 (low = {low!r})", parameter=name)
    zb = entry.get("zero_below")
    if zb is not None and (isinstance(zb, bool) or not isinstance(zb, (int, float)) or not low <= float(zb) <= high):
        raise ConfigError(f"{where}: parameter '{name}': zero_below = {zb!r} must be a number in [low, high]",
                          parameter=name)
    relative = spec.kind == "double_array" or bool(entry.get("relative", False))
    if spec.kind == "integer":
        if relative or zb is not None or low != int(low) or high != int(high):
            raise ConfigError(f"{where}: parameter '{name}' is an integer: give integer low/high "
                              "(no relative, no zero_below)", parameter=name)
        for v in (int(low), int(high)):
            try:
                spec.coerce(v, node=NODE_NAME)
            except ConfigError as exc:
                raise ConfigError(f"{where}: parameter '{name}': bound {v!r}: {exc}", parameter=name) from None
        return Dimension(name, "int", low, high, log, off=_off_value(spec, entry, where))
    if relative and zb is not None:
        raise ConfigError(f"{where}: parameter '{name}': zero_below applies to absolute values only", parameter=name)
    kind = "scale" if relative else "float"
    if relative:
        resolved = CONTROLLER_SCHEMA.resolve(base)
        b = resolved.get(name)
        if b is None or (isinstance(b, list) and not b) or (not isinstance(b, list) and not math.isfinite(b)):
            raise ConfigError(f"{where}: parameter '{name}' is searched as a factor but the config has no "
                              f"finite value for it ({b!r})", parameter=name)
    else:  # absolute bounds must be allowed by the schema
        for v in ((max(low, float(zb)), high) if zb is not None else (low, high)):
            try:
                spec.coerce(float(v), node=NODE_NAME)
                if zb is not None:
                    spec.coerce(0.0, node=NODE_NAME)
            except ConfigError as exc:
                raise ConfigError(f"{where}: parameter '{name}': bound {v!r}: {exc}", parameter=name) from None
    if name == "omega":
        top = high * (float(CONTROLLER_SCHEMA.resolve(base)["omega"]) if relative else 1.0)
        wmax = _omega_max(base)
        if top > wmax * (1 + 1e-12):
            raise ConfigError(f"{where}: parameter 'omega': high = {top:g} rad/s exceeds "
                              f"2*pi*rate_hz/{MIN_SAMPLES_PER_DITHER_PERIOD}/max(channel_ratios) = {wmax:g} rad/s",
                              parameter=name)
    return Dimension(name, kind, low, high, log, zero_below=None if zb is None else float(zb),
                     off=_off_value(spec, entry, where))


def _off_value(spec, entry: Mapping[str, Any], where: str) -> Any:
    if "off" not in entry:
        return None
    try:
        return spec.coerce(entry["off"], node=NODE_NAME)
    except ConfigError as exc:
        raise ConfigError(f"{where}: parameter '{spec.name}': off = {entry['off']!r}: {exc}",
                          parameter=spec.name) from None


#: Default range per law parameter, from its config value v (``None``: not in the default space).
#: Each rule returns a space-file entry.
DEFAULT_RULES: dict[str, Any] = {
    "k": lambda v, base: {"low": v / 10.0, "high": v * 10.0, "log": True},
    "omega": lambda v, base: {"low": v / 2.0, "high": min(v * 4.0, _omega_max(base)), "log": True},
    "A": lambda v, base: {"low": 0.2, "high": 5.0, "log": True},
    # e: a quarter of the range means "filter off" (e = 0), the rest is e itself
    "e": lambda v, base: {"low": -0.25 * max(4.0 * v, 5.0), "high": max(4.0 * v, 5.0), "zero_below": 1e-3},
    # law variants (robust options; each has an "off" value = the paper's law)
    "kp": lambda v, base: {"low": 0.03, "high": 100.0, "log": True, "off": 0.0},
    "lpf_cutoff": lambda v, base: {"low": 0.05, "high": 5.0, "log": True},
    "leak": lambda v, base: {"low": 1e-3, "high": 1.0, "log": True, "off": 0.0},
    "demod_phase": lambda v, base: {"low": -math.pi / 2, "high": math.pi / 2, "off": 0.0},
    # J-scaling options (issue 17): the references are in units of J, which only the plant knows:
    # around the config's value when it switches the option on, else six decades
    "gain_ref": lambda v, base: _j_scale_rule(v),
    "gain_power": lambda v, base: {"low": 0.25, "high": 1.5},
    "gain_tau_s": lambda v, base: {"low": max(v / 10.0, 0.1) if v > 0 else 0.1, "high": max(v * 10.0, 100.0),
                                   "log": True, "off": 0.0},
    "bounded_ref": lambda v, base: _j_scale_rule(v),
    "bounded_rate": lambda v, base: {"low": 0.1, "high": 0.9, "off": 0.0},
}


def _j_scale_rule(v: float) -> dict[str, Any]:
    """Range of a reference value of J: v/30..30 v when the config sets one (v > 0), else 1e-3..1e3."""
    if v > 0:
        return {"low": v / 30.0, "high": v * 30.0, "log": True, "off": 0.0}
    return {"low": 1e-3, "high": 1e3, "log": True, "off": 0.0}

#: The paper's law: the default space without the variants (``--paper-law``).
PAPER_LAW = ("k", "omega", "A", "e")


def default_space(base: Mapping[str, Any], *, paper_law: bool = False) -> SearchSpace:
    """The default space for controller values ``base``: every :data:`DEFAULT_RULES` entry
    whose parameter the schema declares (only :data:`PAPER_LAW` with ``paper_law``)."""
    resolved = CONTROLLER_SCHEMA.resolve(base)
    if paper_law and len(set(resolved["channels"])) > 1:
        raise ConfigError(f"--paper-law: the config has channels = {resolved['channels']} (one estimate per "
                          "channel); the paper's law has one estimate: use a config without 'channels'",
                          parameter="channels")
    dims = []
    for name, rule in DEFAULT_RULES.items():
        if name not in CONTROLLER_SCHEMA.names:
            continue
        if paper_law and name not in PAPER_LAW:
            off = rule(resolved[name], base).get("off")
            if off is not None:     # the variant pinned off (also when the config switches it on)
                dims.append(Dimension(name, "categorical", choices=(off,)))
            continue
        v = resolved[name]
        entry = rule(v, base)
        if entry is None:
            continue
        dims.append(make_dimension(name, entry, base, where="default space"))
    return SearchSpace(tuple(dims))


def load_space(path: str | Path, base: Mapping[str, Any]) -> SearchSpace:
    """Read a ``--space`` YAML file (see the module docstring).

    Raises:
        ConfigError: naming the file and the bad parameter or key.
    """
    where = f"space file '{Path(path)}'"
    doc = read_yaml(path, where)
    if not isinstance(doc, Mapping) or set(doc) - {"params"} or not isinstance(doc.get("params"), Mapping):
        raise ConfigError(f"{where}: expected a mapping with one key 'params: {{name: {{low, high, log}}, ...}}'")
    if not doc["params"]:
        raise ConfigError(f"{where}: 'params' is empty")
    dims = [make_dimension(str(n), e, base, where=where) for n, e in doc["params"].items()]
    return SearchSpace(tuple(dims))


def space_from_description(desc: Mapping[str, Mapping[str, Any]]) -> SearchSpace:
    """Inverse of :meth:`SearchSpace.describe` (for workers that read it from the study)."""
    dims = []
    for name, d in desc.items():
        if d["kind"] == "categorical":
            dims.append(Dimension(name, "categorical", choices=tuple(d["choices"])))
        else:
            dims.append(Dimension(name, d["kind"], float(d["low"]), float(d["high"]), bool(d["log"]),
                                  zero_below=d.get("zero_below"), off=d.get("off")))
    return SearchSpace(tuple(dims))


