# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Property-based tests (hypothesis) of the law, the guarded law and parameter validation.

* For any finite J sequence and any step times (forward, repeated, backward) and any valid
  parameters, the law's output is finite, every command entry is within its command_limit
  and |uhat| <= uhat_limit.
* The same for the guarded law (escvs_ros.core.safety.GuardedLaw) under any sequence of J
  messages (also NaN/inf), ticks, clock jumps, enable/disable, resets and parameter swaps;
  its output is exactly zero while disabled, and while stale with timeout_action 'zero'.
* Any single invalid parameter makes EscVsParams / ControllerConfig.from_values raise a
  ConfigError that names the parameter.

Parameter magnitudes are bounded (|C|, |B| <= 1e3, k <= 1e2, J <= 1e6, t <= 1e4 s): the claim
is "no NaN/inf and no limit violation for any configuration a user can meaningfully write",
not immunity to products that overflow float64.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from escvs_ros.core.law import E_MIN, EscVsLaw, EscVsParams
from escvs_ros.core.safety import FLAG_DISABLED, FLAG_J_GAP, FLAG_STALE, GapPolicy, GuardedLaw
from escvs_ros.errors import ConfigError
from escvs_ros.schemas.controller import CONTROLLER_SCHEMA, MIN_SAMPLES_PER_DITHER_PERIOD, ControllerConfig

SETTINGS = settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])

finite_j = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False, allow_infinity=False)
any_j = st.one_of(finite_j, st.sampled_from([math.nan, math.inf, -math.inf]))


def mag(lo: float, hi: float):
    """Positive floats spread over magnitudes lo..hi."""
    return st.floats(min_value=math.log10(lo), max_value=math.log10(hi)).map(lambda x: 10.0 ** x)


signed = st.tuples(mag(1e-3, 1e3), st.booleans()).map(lambda p: -p[0] if p[1] else p[0])


@st.composite
def law_params(draw) -> EscVsParams:
    n = draw(st.integers(1, 6))
    C = draw(st.lists(signed, min_size=n, max_size=n))
    A = draw(st.lists(st.one_of(signed, st.just(0.0)), min_size=n, max_size=n))
    scale = draw(st.lists(signed, min_size=n, max_size=n))
    lim = draw(st.lists(st.one_of(mag(1e-3, 1e3), st.just(math.inf)), min_size=n, max_size=n))
    ul = draw(st.one_of(mag(1e-3, 1e3), st.just(math.inf)))
    e = draw(st.one_of(st.just(0.0), mag(E_MIN, 1e2)))
    uhat0 = draw(st.floats(-1.0, 1.0)) * (ul if math.isfinite(ul) else 10.0)
    return EscVsParams(C=C, A=A, k=draw(mag(1e-2, 1e2)), omega=draw(mag(1e-1, 1e3)), e=e,
                       h0=draw(st.floats(-1e3, 1e3)), uhat0=uhat0, scale=scale, uhat_limit=ul,
                       command_limit=lim, hold_s=draw(st.one_of(st.just(0.0), mag(1e-5, 1e-1))))


#: step time increments [s]: forward (small or a gap), repeated, backward
dt_s = st.one_of(mag(1e-5, 1e-1), st.just(0.0), mag(1e-5, 1e-1).map(lambda x: -x), mag(0.1, 100.0))


def check_output(p: EscVsParams, u: np.ndarray, cmd: np.ndarray, uhat: float) -> None:
    assert np.all(np.isfinite(u)), u
    assert np.all(np.isfinite(cmd)), cmd
    assert np.all(np.abs(cmd) <= p.command_limit), (cmd, p.command_limit)
    assert math.isfinite(uhat) and abs(uhat) <= p.uhat_limit


@SETTINGS
@given(p=law_params(), t0=st.floats(0.0, 1e4), steps=st.lists(st.tuples(dt_s, finite_j), min_size=1, max_size=60))
def test_law_output_finite_and_within_limits(p, t0, steps):
    law = EscVsLaw(p)
    t = t0
    for dt, j in steps:
        t += dt
        u = law.step(t, j)
        check_output(p, u, law.command, law.uhat)
        assert 0.0 <= law.phase_rad < 2 * math.pi + 1e-9


events = st.one_of(
    st.tuples(st.just("j"), any_j),
    st.tuples(st.just("tick"), st.none()),
    st.tuples(st.just("dt"), dt_s),
    st.tuples(st.just("enable"), st.booleans()),
    st.tuples(st.just("reset"), st.none()),
    st.tuples(st.just("params"), st.none()),
)


@SETTINGS
@given(p=law_params(), p2=law_params(), action=st.sampled_from(["zero", "hold_estimate"]),
       timeout=mag(1e-3, 1.0), phase=st.sampled_from(["last_step", "last_j"]), max_step=mag(1e-3, 1.0),
       evs=st.lists(events, min_size=1, max_size=80))
def test_guarded_law_output_finite_within_limits_and_safe(p, p2, action, timeout, phase, max_step, evs):
    c = GuardedLaw(p, j_timeout_s=timeout, timeout_action=action, now_ns=0,
                   gap=GapPolicy(max_step_s=max_step, resume_phase=phase))
    t_ns = 0
    cur = p
    alt = p2 if p2.n == p.n else p
    for kind, arg in evs:
        if kind == "j":
            c.on_j(arg, t_ns)
        elif kind == "dt":
            t_ns = max(0, t_ns + int(round(arg * 1e9)))
        elif kind == "enable":
            c.set_enabled(arg)
        elif kind == "reset":
            c.reset()
        elif kind == "params":
            cur = alt if cur is p else p
            c.set_params(cur)
        else:
            f = c.step(t_ns)
            check_output(cur, c.u, c.cmd, c.law.uhat)
            if f & FLAG_DISABLED:
                assert not c.cmd.any() and not c.u.any()
            elif f & FLAG_STALE and action == "zero" and phase == "last_step":
                assert not c.cmd.any() and not c.u.any()
            if f & FLAG_J_GAP:             # last_j's J gap: J still held, winding down or zero
                assert phase == "last_j" and action == "zero" and c.guard.usable and not f & FLAG_STALE
            if c.guard.stale:
                assert f & FLAG_STALE
        c.pop_events()


# ------------------------------------------------------------------------------ invalid parameters
BASE_LAW = dict(C=[1.0, 2.0], A=[0.1, 0.2], k=1.0, omega=10.0, e=1.0, h0=0.0, uhat0=0.0,
                scale=[1.0, 1.0], uhat_limit=10.0, command_limit=[1.0, 1.0], hold_s=1e-3)
nonfinite = st.sampled_from([math.nan, math.inf, -math.inf])
nonpos = st.one_of(st.floats(max_value=0.0, allow_nan=False), st.just(-math.inf))

invalid_law = st.one_of(
    st.tuples(st.just("C"), st.one_of(st.just([]), st.lists(nonfinite, min_size=2, max_size=2))),
    st.tuples(st.just("A"), st.one_of(st.lists(st.floats(-1, 1), min_size=3, max_size=5),
                                      st.tuples(st.floats(-1, 1), nonfinite).map(list))),
    st.tuples(st.just("k"), st.one_of(nonpos, nonfinite)),
    st.tuples(st.just("omega"), st.one_of(nonpos, nonfinite)),
    st.tuples(st.just("e"), st.one_of(st.floats(max_value=-1e-300, allow_nan=False),
                                      st.floats(min_value=1e-300, max_value=E_MIN * 0.999), nonfinite)),
    st.tuples(st.just("h0"), nonfinite),
    st.tuples(st.just("uhat0"), st.one_of(nonfinite, st.floats(10.001, 1e6))),
    st.tuples(st.just("scale"), st.one_of(st.lists(st.floats(-1, 1), min_size=1, max_size=1),
                                          st.tuples(st.just(1.0), nonfinite).map(list))),
    st.tuples(st.just("uhat_limit"), st.one_of(nonpos, st.just(math.nan))),
    st.tuples(st.just("command_limit"), st.one_of(st.tuples(st.just(1.0), nonpos).map(list),
                                                  st.just([math.nan, 1.0]), st.just([1.0]))),
    st.tuples(st.just("hold_s"), st.one_of(st.floats(max_value=-1e-300, allow_nan=False), nonfinite)),
)

#: name used in messages for each EscVsParams field
LAW_PARAM_NAME = {"scale": "input_scale"}


@SETTINGS
@given(bad=invalid_law)
def test_invalid_law_params_raise_naming_the_parameter(bad):
    name, value = bad
    with pytest.raises(ConfigError) as ei:
        EscVsParams(**{**BASE_LAW, name: value})
    pname = LAW_PARAM_NAME.get(name, name)
    assert ei.value.parameter == pname or (name == "uhat0" and ei.value.parameter == "uhat0")
    assert pname in str(ei.value)


BASE_CFG = {"C": [20.5, 31.6, 14.2], "A": [6.7e-4, 1e-3, 6.5e-4], "k": 3.95, "omega": 25.0, "e": 4.0,
            "axes": ["torque.x", "torque.y", "torque.z"], "input_scale": [0.0075, 0.0075, 0.013],
            "rate_hz": 1000.0}

wrong_type = st.one_of(st.integers(-5, 5), st.text(max_size=3), st.booleans(), st.lists(st.integers(), max_size=2))


def _invalid_for(name: str):
    """Strategy of invalid values for one controller parameter."""
    spec = CONTROLLER_SCHEMA.spec(name)
    k = spec.kind
    if name in ("C", "A", "input_scale", "command_limit", "bias"):
        wrong_len = st.lists(st.floats(0.1, 1.0), min_size=1, max_size=2)
        bad_num = st.sampled_from([math.nan, -math.inf]) if name == "command_limit" else nonfinite
        bad_el = st.tuples(st.just(1.0), st.just(1.0), st.one_of(bad_num, st.integers(1, 3))).map(list)
        extra = [st.just([1.0, -1.0, 1.0]), st.just([1.0, 0.0, 1.0])] if name == "command_limit" else \
            [st.just([1.0, 0.0, 1.0])] if name == "input_scale" else []
        return st.one_of(wrong_len, bad_el, st.just("x"), *extra)
    if name == "axes":
        return st.one_of(st.just(["torque.x", "torque.y"]), st.just(["torque.x", "torque.y", "torque.w"]),
                         st.just(["torque.x", "torque.x", "torque.z"]), st.just(["none", "none", "none"]),
                         st.just("torque.x"))
    if name == "channels":     # 3 entries here: wrong length, a gap in the numbering, negative, not a list
        return st.one_of(st.lists(st.just(0), min_size=1, max_size=2), st.just([0, 2, 2]),
                         st.just([0, -1, 0]), st.just("x"))
    if name == "channel_ratios":   # one channel here: more ratios than channels, not > 0, not a list
        return st.one_of(st.just([1.0, 1.3]), st.sampled_from([[0.0], [-1.0], [math.nan], [math.inf]]),
                         st.just("x"))
    if name == "joints":       # command_type wrench here: any joint list is refused, as is a non-list
        return st.one_of(st.just(["j1", "j2", "j3"]), st.just(["j1"]), st.just("j1"), st.just([1, 2, 3]))
    if k == "double":
        cands = [wrong_type.filter(lambda v: not isinstance(v, float)), st.just(math.nan)]
        if spec.min is not None:
            cands.append(st.floats(max_value=spec.min, exclude_max=True, allow_nan=False).filter(
                lambda v: v < spec.min))
        if spec.max is not None:
            cands.append(st.floats(min_value=spec.max, exclude_min=True, allow_nan=False))
        if name in ("k", "omega", "uhat_limit"):
            cands.append(st.just(0.0))
        if name == "e":
            cands.append(st.floats(min_value=1e-300, max_value=E_MIN * 0.999))
        if name == "rate_hz":      # too slow for the dither: < MIN_SAMPLES_PER_DITHER_PERIOD samples
            lo = 25.0 * MIN_SAMPLES_PER_DITHER_PERIOD / (2 * math.pi)
            cands.append(st.floats(min_value=1.0, max_value=lo * 0.999))
        if name == "j_timeout_s":
            cands.append(st.floats(min_value=1e-3, max_value=1.999e-3))   # < 2 / rate_hz
        return st.one_of(*cands)
    if k == "integer":
        return st.one_of(st.floats(allow_nan=True), st.text(max_size=3), st.booleans(),
                         st.integers(max_value=spec.min - 1), st.integers(min_value=spec.max + 1))
    if k == "bool":
        return st.one_of(st.integers(0, 1), st.text(max_size=4))
    if k == "string":
        if spec.choices:
            return st.one_of(st.text(max_size=6).filter(lambda v: v not in spec.choices), st.integers())
        if name.endswith("_topic"):
            return st.sampled_from(["", "1J", "a b", "J/", "a//b", "x~y", "~J", "a/2b", "a__b", "{x}"])
        return st.integers()
    raise AssertionError(f"no strategy for {name} ({k})")


CFG_NAMES = [s.name for s in CONTROLLER_SCHEMA.specs if s.name != "frame_id"]


@SETTINGS
@given(data=st.data(), name=st.sampled_from(CFG_NAMES))
def test_invalid_controller_values_raise_naming_the_parameter(data, name):
    value = data.draw(_invalid_for(name), label=name)
    values = {**BASE_CFG, name: value}
    if name == "omega" and isinstance(value, float) and value > 0:
        assume(False)                       # a positive omega is valid (bounded only through rate_hz)
    with pytest.raises(ConfigError) as ei:
        ControllerConfig.from_values(values)
    msg = str(ei.value)
    assert name in msg, msg
    # the reported parameter is the one given, or, for a length mismatch, the first of C/A/axes
    assert ei.value.parameter == name or (ei.value.parameter == "C" and name in ("A", "axes")), \
        (ei.value.parameter, msg)


@SETTINGS
@given(name=st.sampled_from(["C", "A", "k", "omega", "axes"]))
def test_missing_required_parameter_is_named(name):
    values = {k: v for k, v in BASE_CFG.items() if k != name}
    with pytest.raises(ConfigError) as ei:
        ControllerConfig.from_values(values)
    assert ei.value.parameter == name and "required" in str(ei.value)
