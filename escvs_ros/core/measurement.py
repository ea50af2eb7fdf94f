# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Measurement models for J: a fixed delay and seeded additive noise. ROS-free.

Both models take time as an argument (seconds, float) and never read a clock, so the same
objects serve the offline simulator (simulation time) and the injector nodes (node clock,
wall or sim time).

Delay
    ``J_out(t) = J_in(t - delay_s)``: the output is the latest input sample whose stamp is at
    or before ``t - delay_s`` (zero-order hold between samples; exact when the delay is a
    multiple of the sample period). Until the first sample is that old, the oldest sample is
    output (the initial output is the first measured value, not zero).

Noise
    Additive, zero mean, with standard deviation ``std`` (the parameter is the standard
    deviation; the variance is ``std**2``). ``uniform`` (the paper's choice) draws from
    U(-sqrt(3) std, +sqrt(3) std); ``gaussian`` from N(0, std^2). A new value is drawn for
    each sample period ``sample_period_s`` and held over it, like a sampled random-number
    block. Time is counted from the first query (``t0``): the value for period index
    ``i = floor((t - t0) / sample_period_s)`` is a deterministic function of (seed, i), so
    repeated or out-of-order queries return the same value, and a run starting at t = 0 in
    simulation time and one starting at any wall-clock epoch draw the same sequence.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from escvs_ros.errors import ConfigError

#: Tolerance on time comparisons [s] (absorbs float rounding of integer-ns stamps).
TIME_TOL_S = 1e-9


@njit(cache=True, nogil=True)
def delay_push(times: np.ndarray, values: np.ndarray, meta: np.ndarray, t: float, j: float) -> None:
    """Append sample (t, j) to a ring buffer; ``meta = [head, count]`` (float-encoded ints).

    A sample with the same stamp as the newest one replaces it; an older stamp is dropped.
    When the buffer is full the oldest sample is overwritten.
    """
    cap = times.shape[0]
    head = int(meta[0])
    count = int(meta[1])
    if count > 0:
        newest = (head + count - 1) % cap
        if t <= times[newest]:
            if t == times[newest]:
                values[newest] = j
            return
    if count < cap:
        idx = (head + count) % cap
        count += 1
    else:
        idx = head
        head = (head + 1) % cap
    times[idx] = t
    values[idx] = j
    meta[0] = head
    meta[1] = count


@njit(cache=True, nogil=True)
def delay_query(times: np.ndarray, values: np.ndarray, meta: np.ndarray, t: float,
                delay: float, tol: float) -> float:
    """Return the latest sample at or before ``t - delay`` (oldest sample if none); NaN if empty.

    Samples older than the returned one are released from the buffer.
    """
    cap = times.shape[0]
    head = int(meta[0])
    count = int(meta[1])
    if count == 0:
        return math.nan
    target = t - delay + tol
    # advance head while the next sample is also old enough
    while count > 1:
        nxt = (head + 1) % cap
        if times[nxt] <= target:
            head = nxt
            count -= 1
        else:
            break
    meta[0] = head
    meta[1] = count
    return values[head]


class DelayLine:
    """Fixed measurement delay ``J(t - delay_s)`` over a ring buffer of samples."""

    def __init__(self, delay_s: float, *, capacity: int = 1 << 16) -> None:
        """Create a delay line.

        Args:
            delay_s: delay [s], >= 0.
            capacity: maximum number of buffered samples (must cover delay_s at the sample rate).
        """
        if not (math.isfinite(delay_s) and delay_s >= 0.0):
            raise ConfigError(f"delay_s = {delay_s!r}: must be finite and >= 0", parameter="delay_s")
        if capacity < 2:
            raise ConfigError(f"capacity = {capacity!r}: must be >= 2", parameter="capacity")
        self.delay_s = float(delay_s)
        self._t = np.zeros(capacity)
        self._v = np.zeros(capacity)
        self._meta = np.zeros(2)

    def push(self, t_s: float, J: float) -> None:
        """Record the input sample J taken at time t_s [s]."""
        delay_push(self._t, self._v, self._meta, float(t_s), float(J))

    def output(self, t_s: float) -> float:
        """Delayed value at time t_s [s] (NaN before any sample)."""
        return float(delay_query(self._t, self._v, self._meta, float(t_s), self.delay_s, TIME_TOL_S))

    def __call__(self, t_s: float, J: float) -> float:
        """Push (t_s, J) and return the delayed output at t_s."""
        self.push(t_s, J)
        return self.output(t_s)

    def __len__(self) -> int:
        return int(self._meta[1])

    def reset(self) -> None:
        """Drop all samples."""
        self._meta[:] = 0.0

    def warm_up(self) -> None:
        """Load the compiled push and query (from the numba cache, or compile them) on scratch
        buffers, so that a node's first sample is not held for it (about 0.4 s idle, more under
        load, per process: measured as J reaching the controller 1.2 s after the plant's first J
        through a delay and a noise injector). The line's samples are not touched."""
        t, v, meta = np.zeros(2), np.zeros(2), np.zeros(2)
        delay_push(t, v, meta, 0.0, 0.0)
        delay_query(t, v, meta, 0.0, self.delay_s, TIME_TOL_S)


@njit(cache=True, nogil=True)
def noise_index(t: float, period: float, tol: float) -> int:
    """Index of the noise sample period that contains time ``t`` (t >= 0)."""
    return int(math.floor(t / period + tol / period))


NOISE_DISTRIBUTIONS = ("uniform", "gaussian")


class NoiseModel:
    """Seeded, zero-mean additive noise with a sample-and-hold rate.

    The noise values are generated in fixed blocks from ``numpy.random.Generator(PCG64(seed))``
    so that the value for a given period index never depends on how it was queried.
    """

    BLOCK = 4096

    def __init__(self, std: float, *, distribution: str = "uniform", seed: int = 0,
                 sample_period_s: float = 1e-3) -> None:
        """Create a noise model.

        Args:
            std: standard deviation of the noise (same unit as J), >= 0.
            distribution: ``uniform`` (paper) or ``gaussian``.
            seed: seed of the generator (>= 0).
            sample_period_s: a new value is drawn every this many seconds (> 0).
        """
        if not (math.isfinite(std) and std >= 0.0):
            raise ConfigError(f"noise std = {std!r}: must be finite and >= 0", parameter="std")
        if distribution not in NOISE_DISTRIBUTIONS:
            raise ConfigError(f"distribution = {distribution!r}: allowed {NOISE_DISTRIBUTIONS}",
                              parameter="distribution")
        if not (isinstance(seed, (int, np.integer)) and seed >= 0):
            raise ConfigError(f"seed = {seed!r}: must be an integer >= 0", parameter="seed")
        if not (math.isfinite(sample_period_s) and sample_period_s > 0.0):
            raise ConfigError(f"sample_period_s = {sample_period_s!r}: must be finite and > 0",
                              parameter="sample_period_s")
        self.std = float(std)
        self.distribution = distribution
        self.seed = int(seed)
        self.sample_period_s = float(sample_period_s)
        self._rng = np.random.Generator(np.random.PCG64(self.seed))
        self._blocks: list[np.ndarray] = []
        self.t0_s: float | None = None

    def _block(self, b: int) -> np.ndarray:
        while len(self._blocks) <= b:
            if self.distribution == "uniform":
                half = math.sqrt(3.0) * self.std
                blk = self._rng.uniform(-half, half, self.BLOCK)
            else:
                blk = self._rng.normal(0.0, self.std, self.BLOCK)
            self._blocks.append(blk)
        return self._blocks[b]

    def value_at_index(self, i: int) -> float:
        """Noise value of sample period ``i`` (>= 0)."""
        if i < 0:
            raise ValueError(f"noise index {i} < 0 (time before 0)")
        b, r = divmod(int(i), self.BLOCK)
        return float(self._block(b)[r])

    def index(self, t_s: float) -> int:
        """Sample period index containing time t_s [s] (the first call sets t0 = t_s)."""
        if self.t0_s is None:
            self.t0_s = float(t_s)
        return int(noise_index(float(t_s) - self.t0_s, self.sample_period_s, TIME_TOL_S))

    def warm_up(self) -> None:
        """Load the compiled sample-index kernel (see :meth:`DelayLine.warm_up`); the model's
        state is not touched."""
        noise_index(0.5, self.sample_period_s, TIME_TOL_S)

    def __call__(self, t_s: float) -> float:
        """Noise value held at time t_s [s]; times before t0 are an error."""
        return self.value_at_index(self.index(t_s))

    def values(self, count: int) -> np.ndarray:
        """The first ``count`` noise values (index 0 .. count-1), for the offline simulator."""
        nb = (count + self.BLOCK - 1) // self.BLOCK
        for b in range(nb):
            self._block(b)
        if nb == 0:
            return np.zeros(0)
        return np.concatenate(self._blocks[:nb])[:count].copy()
