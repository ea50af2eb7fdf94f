# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Fault descriptions, ROS-free: process stalls and faults of the J stream.

J faults (:class:`FaultModel`, applied by :class:`FaultLine` in the ``fault_injector`` node and
by the offline simulator's loop through the same kernel :func:`fault_apply`)
    A seeded schedule, one code per sample period: dropouts (no sample: NaN in lockstep and
    offline, nothing published in real time), frozen J (the last value repeated), spikes
    (``+-spike_size`` added), late samples (the sample of ``late_s`` earlier). Bursts start at
    random with a probability per period and last a given length; fixed episodes
    ``KIND@T+D`` (e.g. ``dropout@5+0.5``) are added on top.

Stall
    ``NODE@T+D``: the process of node ``NODE`` (a node name of the run, e.g. ``escvs_controller``,
    or a role: ``plant``, ``controller``, ``delay``, ``noise``, ``objective``) is stopped with
    SIGSTOP at ``T`` seconds after the run's first sample (wall time) and continued with SIGCONT
    ``D`` seconds later. It stands for a scheduling stall, a garbage-collection pause or a driver
    that hangs: the process keeps its state and its DDS endpoints, but runs no callback and no
    timer for ``D`` seconds; what its readers received meanwhile is delivered (up to their
    history depth) when it continues.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np
from numba import njit

from escvs_ros.core import measurement as measmod
from escvs_ros.core.measurement import TIME_TOL_S, delay_push, delay_query, noise_index
from escvs_ros.errors import ConfigError
from escvs_ros.util.jitcache import depend_on

_STALL_RE = re.compile(r"^\s*([A-Za-z_][A-Za-z0-9_/]*)\s*@\s*([0-9.eE+-]+?)\s*\+\s*([0-9.eE+-]+)\s*$")


@dataclass(frozen=True)
class Stall:
    """One process stall: ``node`` stopped at ``at_s`` for ``duration_s`` (seconds, wall time)."""

    node: str
    at_s: float
    duration_s: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.at_s) and self.at_s >= 0.0):
            raise ConfigError(f"stall {self.text()}: the start T must be finite and >= 0", parameter="stall")
        if not (math.isfinite(self.duration_s) and self.duration_s > 0.0):
            raise ConfigError(f"stall {self.text()}: the length D must be finite and > 0", parameter="stall")

    @property
    def end_s(self) -> float:
        """Time of the SIGCONT [s]."""
        return self.at_s + self.duration_s

    def text(self) -> str:
        """The ``NODE@T+D`` form."""
        return f"{self.node}@{self.at_s:g}+{self.duration_s:g}"


def parse_stall(text: str) -> Stall:
    """Parse ``NODE@T+D`` (e.g. ``controller@5+1``); ConfigError with the expected form otherwise."""
    m = _STALL_RE.match(text)
    if m is None:
        raise ConfigError(f"--stall {text!r}: expected NODE@T+D (e.g. controller@5+1: stop the "
                          "controller 5 s after the first sample, for 1 s)", parameter="stall")
    try:
        at, dur = float(m.group(2)), float(m.group(3))
    except ValueError:
        raise ConfigError(f"--stall {text!r}: T and D must be numbers (seconds)", parameter="stall") from None
    return Stall(m.group(1), at, dur)


def check_stalls(stalls: tuple[Stall, ...] | list[Stall]) -> None:
    """ConfigError if two stalls of the same node overlap (a stopped process cannot be stopped again)."""
    by_node: dict[str, list[Stall]] = {}
    for s in stalls:
        by_node.setdefault(s.node, []).append(s)
    for node, items in by_node.items():
        items = sorted(items, key=lambda s: s.at_s)
        for a, b in zip(items, items[1:]):
            if b.at_s < a.end_s:
                raise ConfigError(f"--stall {a.text()} and {b.text()}: overlapping stalls of {node}",
                                  parameter="stall")


# ------------------------------------------------------------------------------ J faults
#: Fault codes of one sample period (see :class:`FaultModel`).
F_PASS = 0
F_DROP = 1
F_FREEZE = 2
F_SPIKE = 3
F_LATE = 4
FAULT_KINDS = {"dropout": F_DROP, "freeze": F_FREEZE, "spike": F_SPIKE, "late": F_LATE}
#: Uniform draws per sample period (one per kind, one for the spike's sign).
_DRAWS = 5


@njit(cache=True, nogil=True)
def fault_fill(u: np.ndarray, probs: np.ndarray, lens: np.ndarray, spike: float, code: np.ndarray,
               val: np.ndarray, carry: np.ndarray) -> None:
    """Fill ``code`` / ``val`` for consecutive sample periods from the uniforms ``u`` (one row of
    ``_DRAWS`` per period). ``carry = [periods left in the current burst, its code]`` carries a
    burst across blocks, so filling block by block equals filling at once. A period outside a
    burst starts one of kind d (dropout, freeze, spike, late, in this order of precedence) when
    ``u[i, d] < probs[d]``; it lasts ``lens[d]`` periods. A spike adds ``+-spike``."""
    for i in range(code.shape[0]):
        if carry[0] <= 0:
            for d in range(4):
                if u[i, d] < probs[d]:
                    carry[0] = lens[d]
                    carry[1] = d + 1
                    break
        if carry[0] > 0:
            c = int(carry[1])
            code[i] = c
            val[i] = (spike if u[i, 4] < 0.5 else -spike) if c == F_SPIKE else 0.0
            carry[0] -= 1
        else:
            code[i] = F_PASS
            val[i] = 0.0


@njit(cache=True, nogil=True)
def fault_apply(code: np.ndarray, val: np.ndarray, period: float, late_s: float, st: np.ndarray,
                bt: np.ndarray, bv: np.ndarray, bm: np.ndarray, t: float, j: float) -> float:
    """The faulty J at time ``t`` [s since the first sample] for the clean sample ``j``.

    ``st = [last output, 1 if there is one]``; ``bt, bv, bm``: a ring buffer of the inputs
    (:func:`escvs_ros.core.measurement.delay_push`) for late samples. Drop: NaN. Freeze: the
    last output repeated (the input itself if there is none yet). Spike: ``j + val``. Late:
    the input of ``late_s`` earlier. Periods beyond the schedule pass."""
    if code.shape[0] == 0:
        return j
    delay_push(bt, bv, bm, t, j)
    i = noise_index(t, period, TIME_TOL_S)
    c = code[i] if 0 <= i < code.shape[0] else F_PASS
    if c == F_DROP:
        return math.nan
    if c == F_FREEZE:
        out = st[0] if st[1] != 0.0 else j
    elif c == F_SPIKE:
        out = j + val[i]
    elif c == F_LATE:
        out = delay_query(bt, bv, bm, t, late_s, TIME_TOL_S)
    else:
        out = j
    if math.isfinite(out):
        st[0] = out
        st[1] = 1.0
    return out


# it calls the delay line's and the noise's kernels: its cache entry keys on their source
depend_on(fault_apply, measmod)


@dataclass(frozen=True)
class Episode:
    """A fault episode at a fixed time: ``kind`` over [at_s, at_s + duration_s) (s since the first sample)."""

    kind: str
    at_s: float
    duration_s: float

    def text(self) -> str:
        """The ``KIND@T+D`` form."""
        return f"{self.kind}@{self.at_s:g}+{self.duration_s:g}"


def parse_episode(text: str) -> Episode:
    """Parse ``KIND@T+D`` (kind: dropout, freeze, spike, late); ConfigError otherwise."""
    m = _STALL_RE.match(text)
    if m is None or m.group(1) not in FAULT_KINDS:
        raise ConfigError(f"fault episode {text!r}: expected KIND@T+D with KIND one of "
                          f"{', '.join(FAULT_KINDS)} (e.g. dropout@5+0.5)", parameter="episodes")
    try:
        at, dur = float(m.group(2)), float(m.group(3))
    except ValueError:
        raise ConfigError(f"fault episode {text!r}: T and D must be numbers (seconds)",
                          parameter="episodes") from None
    if not (math.isfinite(at) and at >= 0.0 and math.isfinite(dur) and dur > 0.0):
        raise ConfigError(f"fault episode {text!r}: T must be >= 0 and D > 0", parameter="episodes")
    return Episode(m.group(1), at, dur)


class FaultModel:
    """A seeded schedule of faults on the J stream, one code per sample period.

    The schedule is a deterministic function of the parameters (seed included) and of the
    period index ``i = floor((t - t0) / sample_period_s)`` counted from the first sample
    (``t0``), like :class:`escvs_ros.core.measurement.NoiseModel`: the offline simulator
    (t0 = 0) and the ``fault_injector`` node in lockstep sim time see the same faults at the
    same steps. Random bursts: each period outside a burst starts a dropout / freeze / spike /
    late burst with probability ``*_prob`` (in that precedence), lasting ``*_len_s``; fixed
    ``episodes`` (``KIND@T+D``) override the random schedule over their periods. Generated in
    blocks from ``numpy.random.Generator(PCG64(seed))``, so the value of a period never
    depends on how far the schedule was generated.
    """

    BLOCK = 4096

    def __init__(self, *, seed: int = 0, sample_period_s: float = 1e-3, dropout_prob: float = 0.0,
                 dropout_len_s: float = 0.0, freeze_prob: float = 0.0, freeze_len_s: float = 0.0,
                 spike_prob: float = 0.0, spike_size: float = 0.0, spike_len_s: float = 0.0,
                 late_prob: float = 0.0, late_len_s: float = 0.0, late_s: float = 0.0,
                 episodes: tuple[Episode, ...] | list[Episode] = ()) -> None:
        if not (isinstance(seed, (int, np.integer)) and seed >= 0):
            raise ConfigError(f"seed = {seed!r}: must be an integer >= 0", parameter="seed")
        if not (math.isfinite(sample_period_s) and sample_period_s > 0.0):
            raise ConfigError(f"sample_period_s = {sample_period_s!r}: must be finite and > 0",
                              parameter="sample_period_s")
        probs = {"dropout_prob": dropout_prob, "freeze_prob": freeze_prob, "spike_prob": spike_prob,
                 "late_prob": late_prob}
        for name, p in probs.items():
            if not (math.isfinite(p) and 0.0 <= p <= 1.0):
                raise ConfigError(f"{name} = {p!r}: must be in [0, 1]", parameter=name)
        lens = {"dropout_len_s": dropout_len_s, "freeze_len_s": freeze_len_s, "spike_len_s": spike_len_s,
                "late_len_s": late_len_s, "late_s": late_s}
        for name, v in lens.items():
            if not (math.isfinite(v) and v >= 0.0):
                raise ConfigError(f"{name} = {v!r}: must be finite and >= 0", parameter=name)
        if not math.isfinite(spike_size):
            raise ConfigError(f"spike_size = {spike_size!r}: must be finite", parameter="spike_size")
        self.seed = int(seed)
        self.sample_period_s = float(sample_period_s)
        self.late_s = float(late_s)
        self.spike_size = float(spike_size)
        self.episodes = tuple(episodes)
        # a burst lasts at least one period
        self._probs = np.array([dropout_prob, freeze_prob, spike_prob, late_prob], dtype=np.float64)
        self._lens = np.array([max(1, round(v / self.sample_period_s))
                               for v in (dropout_len_s, freeze_len_s, spike_len_s, late_len_s)], dtype=np.float64)
        self._rng = np.random.Generator(np.random.PCG64(self.seed))
        self._carry = np.zeros(2)
        self._code = np.zeros(0, dtype=np.int8)
        self._val = np.zeros(0)
        self.t0_s: float | None = None
        if any(e.kind == "spike" for e in self.episodes) and self.spike_size == 0.0:
            raise ConfigError("a spike episode needs spike_size != 0", parameter="spike_size")

    @property
    def active(self) -> bool:
        """True if the schedule can hold any fault."""
        return bool(self.episodes) or bool(np.any(self._probs > 0.0))

    def _extend(self, count: int) -> None:
        while self._code.shape[0] < count:
            n0 = self._code.shape[0]
            u = self._rng.random((self.BLOCK, _DRAWS))
            code = np.zeros(self.BLOCK, dtype=np.int8)
            val = np.zeros(self.BLOCK)
            if self.active:
                fault_fill(u, self._probs, self._lens, self.spike_size, code, val, self._carry)
            for e in self.episodes:
                a = int(math.floor(e.at_s / self.sample_period_s + 1e-9)) - n0
                b = int(math.floor((e.at_s + e.duration_s) / self.sample_period_s + 1e-9)) - n0
                a, b = max(a, 0), min(b, self.BLOCK)
                if a < b:
                    code[a:b] = FAULT_KINDS[e.kind]
                    val[a:b] = self.spike_size if e.kind == "spike" else 0.0
            self._code = np.concatenate([self._code, code])
            self._val = np.concatenate([self._val, val])

    def schedule(self, count: int) -> tuple[np.ndarray, np.ndarray]:
        """Codes and values of the first ``count`` periods (copies), for the offline simulator."""
        if not self.active:
            return np.zeros(0, dtype=np.int8), np.zeros(0)
        self._extend(count)
        return self._code[:count].copy(), self._val[:count].copy()


class FaultLine:
    """The faults of a :class:`FaultModel` applied to a stream of J samples (the injector node's
    state: last output, input history for late samples)."""

    def __init__(self, model: FaultModel, *, capacity: int = 1 << 16) -> None:
        self.model = model
        self._st = np.zeros(2)
        self._bt = np.zeros(capacity)
        self._bv = np.zeros(capacity)
        self._bm = np.zeros(2)

    def __call__(self, t_s: float, j: float) -> float:
        """The faulty J for the sample ``j`` at time ``t_s`` (the first call sets t0 = t_s)."""
        m = self.model
        if not m.active:
            return float(j)
        if m.t0_s is None:
            m.t0_s = float(t_s)
        t = float(t_s) - m.t0_s
        i = int(noise_index(t, m.sample_period_s, TIME_TOL_S)) if t >= 0.0 else 0
        m._extend(i + 1)
        return float(fault_apply(m._code, m._val, m.sample_period_s, m.late_s, self._st, self._bt, self._bv,
                                 self._bm, max(t, 0.0), float(j)))

    def warm_up(self) -> None:
        """Load the compiled kernels of :meth:`__call__` on scratch state (see
        :meth:`escvs_ros.core.measurement.DelayLine.warm_up`); the line and its model are not touched."""
        m = self.model
        noise_index(0.5, m.sample_period_s, TIME_TOL_S)
        code, val = np.zeros(1, dtype=np.int8), np.zeros(1)
        fault_fill(np.ones((1, _DRAWS)), m._probs, m._lens, m.spike_size, code, val, np.zeros(2))
        fault_apply(code, val, m.sample_period_s, m.late_s, np.zeros(2), np.zeros(4), np.zeros(4), np.zeros(2),
                    0.0, 0.0)

    def code_at(self, t_s: float) -> int:
        """The fault code of the period containing ``t_s`` (after the first call)."""
        m = self.model
        t = float(t_s) - (m.t0_s or 0.0)
        i = int(noise_index(max(t, 0.0), m.sample_period_s, TIME_TOL_S))
        m._extend(i + 1)
        return int(m._code[i])
