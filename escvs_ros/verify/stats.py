# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Statistics of a verification: binomial confidence intervals and quantiles.

* :func:`wilson_interval`: the Wilson score interval (Wilson 1927), the default;
* :func:`clopper_pearson_interval`: the exact interval from beta quantiles, when scipy is
  importable (it is a test dependency, not a runtime one); None otherwise.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

#: Two-sided 95 % normal quantile.
Z95 = 1.959963984540054


def wilson_interval(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion k / n (n >= 1)."""
    if n <= 0:
        return 0.0, 1.0
    p = k / n
    z2 = z * z
    den = 1.0 + z2 / n
    centre = (p + z2 / (2.0 * n)) / den
    half = z / den * math.sqrt(p * (1.0 - p) / n + z2 / (4.0 * n * n))
    return max(0.0, centre - half), min(1.0, centre + half)


def clopper_pearson_interval(k: int, n: int, level: float = 0.95) -> tuple[float, float] | None:
    """Exact (Clopper-Pearson) interval, or None without scipy."""
    try:
        from scipy.stats import beta
    except ImportError:
        return None
    a = 1.0 - level
    lo = 0.0 if k == 0 else float(beta.ppf(a / 2.0, k, n - k + 1))
    hi = 1.0 if k == n else float(beta.ppf(1.0 - a / 2.0, k + 1, n - k))
    return lo, hi


def quantiles(values: Sequence[float | None], qs: Sequence[float]) -> dict[str, float | None]:
    """Quantiles (linear interpolation) with None counted as +infinity (e.g. never settled);
    a quantile that falls on such a value is None."""
    a = np.sort(np.array([math.inf if v is None else float(v) for v in values], dtype=np.float64))
    out: dict[str, float | None] = {}
    for q in qs:
        key = "max" if q >= 1.0 else f"p{round(q * 100):d}"
        if not a.size:
            out[key] = None
            continue
        pos = q * (a.size - 1)
        lo, hi = int(math.floor(pos)), int(math.ceil(pos))
        if not (math.isfinite(a[lo]) and math.isfinite(a[hi])):
            out[key] = None
        else:
            out[key] = float(a[lo] + (pos - lo) * (a[hi] - a[lo]))
    return out
