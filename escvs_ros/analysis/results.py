# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Result writers/readers of the offline tools: ``metrics.json`` and ``timeseries.csv``.

* :func:`write_metrics_json`: JSON (indent 2, sorted keys), non-finite floats written as
  ``null`` (strict JSON), numpy scalars/arrays converted; adds ``diverged`` (see
  :func:`flag_divergence`) to the caller's dict if it is not there yet.
* :func:`write_timeseries_csv` / :func:`read_timeseries_csv`: one header line with the column
  names, comma separated, values formatted ``%.10g`` (``nan``/``inf`` for non-finite values),
  one row per recorded sample.
"""

from __future__ import annotations

import json
import math
import os
import warnings
from collections.abc import Mapping, MutableMapping
from pathlib import Path
from typing import Any

import numpy as np

# the divergence flag is defined with the metrics (escvs_ros.core.metrics); re-exported here
from escvs_ros.core.metrics import DIVERGENCE_FACTOR, J_KEYS, flag_divergence  # noqa: F401

CSV_FLOAT_FORMAT = "%.10g"
_CSV_CHUNK_ROWS = 50_000


# ----------------------------------------------------------------------------- metrics
def to_jsonable(obj: Any) -> Any:
    """Plain-JSON copy of ``obj``: non-finite floats -> None, numpy -> Python, tuples -> lists."""
    if isinstance(obj, Mapping):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return [to_jsonable(v) for v in obj.tolist()]
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        f = float(obj)
        return f if math.isfinite(f) else None
    if isinstance(obj, Path):
        return str(obj)
    return obj


def write_metrics_json(path: str | Path, metrics: MutableMapping[str, Any]) -> Path:
    """Write ``metrics`` as JSON (indent 2, sorted keys, non-finite floats as ``null``).

    Adds ``diverged`` to ``metrics`` (in place) when the caller has not set it. The file is
    written to a temporary name and renamed, so a reader never sees half a file.
    """
    if "diverged" not in metrics:
        flag_divergence(metrics)
    path = Path(path)
    text = json.dumps(to_jsonable(metrics), indent=2, sort_keys=True, allow_nan=False) + "\n"
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)
    return path


# ----------------------------------------------------------------------------- time series
def write_timeseries_csv(path: str | Path, columns: Mapping[str, np.ndarray]) -> Path:
    """Write equal-length 1-D columns as CSV: header line of names, then one row per sample.

    Raises:
        ValueError: columns of different lengths, not 1-D, or a name with a comma/newline.
    """
    names = list(columns)
    if not names:
        raise ValueError("write_timeseries_csv: no columns")
    for n in names:
        if "," in n or "\n" in n or '"' in n:
            raise ValueError(f"write_timeseries_csv: column name {n!r} contains a comma, quote or newline")
    arrays = [np.asarray(columns[n], dtype=np.float64) for n in names]
    lengths = {a.shape for a in arrays}
    if len(lengths) != 1 or arrays[0].ndim != 1:
        raise ValueError("write_timeseries_csv: columns must be 1-D and of equal length; got "
                         + ", ".join(f"{n}: {a.shape}" for n, a in zip(names, arrays)))
    data = np.column_stack(arrays)
    row_fmt = ",".join([CSV_FLOAT_FORMAT] * len(names)) + "\n"
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", newline="\n") as f:
        f.write(",".join(names) + "\n")
        for start in range(0, data.shape[0], _CSV_CHUNK_ROWS):
            rows = data[start:start + _CSV_CHUNK_ROWS].tolist()
            f.write("".join(map(row_fmt.__mod__, map(tuple, rows))))
    os.replace(tmp, path)
    return path


def read_timeseries_csv(path: str | Path) -> dict[str, np.ndarray]:
    """Read a file written by :func:`write_timeseries_csv` into ``{name: float64 array}``."""
    path = Path(path)
    with open(path) as f:
        header = f.readline().rstrip("\r\n")
        if not header:
            raise ValueError(f"{path}: empty file (no header line)")
        names = header.split(",")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # "input contained no data": header only
            data = np.loadtxt(f, delimiter=",", dtype=np.float64, ndmin=2)
    if data.size == 0:
        data = np.zeros((0, len(names)))
    if data.shape[1] != len(names):
        raise ValueError(f"{path}: {data.shape[1]} values per row but {len(names)} column names")
    return {n: np.ascontiguousarray(data[:, i]) for i, n in enumerate(names)}
