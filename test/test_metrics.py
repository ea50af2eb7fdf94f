# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""The metric definitions against values computed by hand (not by the code under test).

Every other metric test compares two outputs of the same ``compute_metrics`` (bag vs offline,
CLI vs API ...); here hand-built J(t) series have J0, t_10pct, t_1pct, the settle time, the
tail mean/max and the divergence flag known in closed form, with the sample-time edge cases:
the first sample, a crossing between samples, a level hit exactly, a re-rise, a non-finite
tail, an empty series, a declared duration longer than the record, a run stopped by its plant.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from escvs_ros.analysis.results import flag_divergence
from escvs_ros.core.metrics import TAIL_FRACTION, compute_metrics, j_metrics, span_text
from escvs_ros.offline.sim import BatchResult, Experiment, simulate
from escvs_ros.tuning.objective import settle_time

QUAD = Path(__file__).resolve().parents[1] / "config" / "quad.yaml"

#: J halving every second from 8: J(k) = 8 / 2**k at t = k s, k = 0..10
T_HALF = np.arange(11, dtype=np.float64)
J_HALF = 8.0 / 2.0 ** T_HALF


def test_tail_fraction_is_the_documented_fifth():
    assert TAIL_FRACTION == 0.2


def test_halving_series_closed_form():
    m = j_metrics(T_HALF, J_HALF)
    assert m["J0"] == 8.0
    # 0.1 J0 = 0.8: J = 1 at t = 3 is not below, J = 0.5 at t = 4 is
    assert m["t_10pct_s"] == 4.0
    # 0.01 J0 = 0.08: J(6) = 0.125, J(7) = 0.0625
    assert m["t_1pct_s"] == 7.0
    # duration 10 s (record span), tail = [8, 10]: k = 8, 9, 10
    assert m["duration_s"] == 10.0 and m["metrics_span_s"] == [0.0, 10.0] and m["failed_at_s"] is None
    assert m["J_tail_mean"] == pytest.approx((8 / 256 + 8 / 512 + 8 / 1024) / 3, rel=1e-15)
    assert m["J_tail_max"] == 8 / 256
    assert m["J_final"] == 8 / 1024
    assert flag_divergence(m) is False


def test_times_are_relative_to_the_first_sample():
    """A record starting at t = 100 s: the same times as from 0 (and the same tail)."""
    a = j_metrics(T_HALF, J_HALF)
    b = j_metrics(T_HALF + 100.0, J_HALF)
    assert (b["t_10pct_s"], b["t_1pct_s"]) == (4.0, 7.0)
    assert b["J_tail_mean"] == a["J_tail_mean"] and b["metrics_span_s"] == [0.0, 10.0]
    assert settle_time(T_HALF + 100.0, J_HALF, 0.01 * 8.0) == 7.0


def test_crossing_between_samples_counts_at_the_later_sample_and_equal_is_not_below():
    t = np.array([0.0, 1.0, 2.0, 3.0])
    # 0.1 J0 = 0.1 is crossed between t = 1 (0.2) and t = 2 (0.05): no interpolation (1.67 s)
    assert j_metrics(t, np.array([1.0, 0.2, 0.05, 0.04]))["t_10pct_s"] == 2.0
    # a sample exactly at the level is not below it
    assert j_metrics(t, np.array([1.0, 0.1, 0.05, 0.04]))["t_10pct_s"] == 2.0
    assert j_metrics(t, np.array([1.0, 0.1, 0.05, 0.04]))["t_1pct_s"] is None


def test_first_sample_is_j0_even_if_j_rises_after():
    t = np.array([0.0, 0.5, 1.0])
    m = j_metrics(t, np.array([1.0, 5.0, 0.05]))
    assert m["J0"] == 1.0 and m["t_10pct_s"] == 1.0
    # J0 = 0: no sample is below 0 J0
    z = j_metrics(t, np.array([0.0, 0.0, 0.0]))
    assert z["t_10pct_s"] is None and z["t_1pct_s"] is None
    # below from the first sample on: settled at 0
    assert settle_time(t, np.array([1e-3, 1e-4, 1e-5]), 0.01) == 0.0


def test_re_rise_first_crossing_vs_settle_time():
    t = np.arange(6, dtype=np.float64)
    J = np.array([1.0, 0.005, 0.005, 0.5, 0.001, 0.001])
    m = j_metrics(t, J)
    assert m["t_1pct_s"] == 1.0 and m["t_10pct_s"] == 1.0        # the first crossing
    assert settle_time(t, J, 0.01) == 4.0                          # below for good from t = 4
    assert settle_time(t, np.append(J, 0.02), 0.01) is None        # the last sample is above
    # tail of 5 s: [4, 5]
    assert m["J_tail_mean"] == 0.001 and m["J_tail_max"] == 0.001


def test_non_finite_tail_is_divergence():
    t = np.arange(5, dtype=np.float64)
    m = j_metrics(t, np.array([1.0, 0.5, 0.2, np.nan, np.inf]))
    # tail [3.2, 4]: only the inf sample
    assert m["J_tail_mean"] == math.inf and m["J_tail_max"] == math.inf and m["J_final"] == math.inf
    assert m["t_10pct_s"] is None                               # nan is not below anything
    assert flag_divergence(m) is True
    m2 = j_metrics(t, np.array([1.0, 0.5, 0.05, 0.04, np.nan]))
    assert math.isnan(m2["J_tail_mean"]) and m2["t_10pct_s"] == 2.0
    assert flag_divergence(m2) is True
    # a finite tail but a nan earlier: the samples decide
    m3 = j_metrics(t, np.array([1.0, np.nan, 0.05, 0.04, 0.03]))
    assert flag_divergence(m3) is False and flag_divergence(m3, J=np.array([1.0, np.nan, 0.05])) is True
    assert settle_time(t, np.array([1.0, 0.001, 0.001, np.nan, 0.001]), 0.01) == 4.0


def test_growth_beyond_ten_j0_is_divergence():
    t = np.arange(3, dtype=np.float64)
    assert flag_divergence(j_metrics(t, np.array([1.0, 5.0, 10.0]))) is False     # = 10 J0: not above
    assert flag_divergence(j_metrics(t, np.array([1.0, 5.0, 10.5]))) is True


def test_empty_series():
    m = j_metrics(np.zeros(0), np.zeros(0))
    assert m["J0"] is None and m["t_10pct_s"] is None and m["J_tail_mean"] is None and m["J_final"] is None
    assert m["duration_s"] == 0.0 and flag_divergence(m) is False
    assert settle_time(np.zeros(0), np.zeros(0), 0.01) is None
    with pytest.raises(ValueError, match="samples"):
        j_metrics(np.zeros(3), np.zeros(2))


def test_tail_is_the_last_fifth_of_the_declared_duration():
    """1 kHz for 10 s on the simulator's integer-ns clock: the tail is samples 8000..9999."""
    n = 10_000
    t = (np.arange(n, dtype=np.int64) * 1_000_000) / 1e9
    J = np.arange(n, dtype=np.float64)
    m = j_metrics(t, J, duration_s=10.0)
    assert m["J_tail_mean"] == pytest.approx((8000 + 9999) / 2, rel=1e-15)    # mean of 8000..9999
    assert m["J_tail_max"] == 9999.0


def test_duration_longer_than_the_record():
    """The tail is the last fifth of the *declared* duration: a record that ends before it has
    no tail (None), not the tail of its own, shorter span (nor its last sample)."""
    m = j_metrics(T_HALF, J_HALF, duration_s=20.0)          # tail window [16, 20], record ends at 10
    assert m["duration_s"] == 20.0 and m["metrics_span_s"] == [0.0, 20.0]
    assert m["J_tail_mean"] is None and m["J_tail_max"] is None
    assert m["J_final"] == 8 / 1024
    m2 = j_metrics(T_HALF, J_HALF, duration_s=12.5)         # tail window [10, 12.5]: the sample at 10
    assert m2["J_tail_mean"] == 8 / 1024 and m2["J_tail_max"] == 8 / 1024


def test_failed_run_metrics_cover_the_part_before_the_failure():
    m = j_metrics(T_HALF[:6], J_HALF[:6], duration_s=10.0, failed_at_s=5.0)
    assert m["duration_s"] == 10.0 and m["failed_at_s"] == 5.0 and m["metrics_span_s"] == [0.0, 5.0]
    # tail [4, 5]: J(4) = 0.5, J(5) = 0.25 (the declared duration's tail [8, 10] has no sample)
    assert m["J_tail_mean"] == 0.375 and m["J_tail_max"] == 0.5
    assert flag_divergence(m) is True                      # stopped by its plant
    assert span_text(m) == "over 0-5 s (failed at 5 s)"
    assert span_text(j_metrics(T_HALF, J_HALF)) == "over 0-10 s"


def test_compute_metrics_peaks_and_final_state():
    t = np.arange(4, dtype=np.float64)
    J = np.array([1.0, 0.5, 0.05, 0.01])
    uhat = np.array([0.1, -0.7, 0.3, 0.2])
    cmd = np.array([[1.0, 9.0, -2.0], [-3.0, 9.0, 0.5], [0.0, 9.0, 0.0], [2.5, 9.0, 1.0]])
    m = compute_metrics(t, J, uhat, cmd, axes=("torque.x", "none", "force.z"), final_state={"a": np.float32(2.0)})
    assert m["uhat_peak"] == 0.7
    assert m["command_peak"] == {"torque.x": 3.0, "force.z": 2.0}        # the 'none' column is skipped
    assert m["final_state"] == {"a": 2.0}
    assert m["t_10pct_s"] == 2.0 and m["t_1pct_s"] is None               # 0.01 is not below 0.01 J0
    assert compute_metrics(t, J, np.zeros(0), np.zeros((0, 3)), axes=("a", "b", "c"))["uhat_peak"] is None


def _batch(J: np.ndarray, status: list[int], duration_s: float) -> BatchResult:
    exp = Experiment.from_files(QUAD, duration_s=duration_s)
    return BatchResult(experiment=exp, seeds=tuple(range(len(status))), t=T_HALF[:J.shape[1]].copy(), J=J,
                       status=np.array(status, dtype=np.int64))


def test_batch_metrics_completed_failed_and_a_nan_in_the_middle():
    J = np.vstack([J_HALF,
                   np.concatenate([J_HALF[:6], np.full(5, np.nan)]),     # stopped after t = 5
                   np.where(T_HALF == 2, np.nan, J_HALF)])               # completed, one nan at t = 2
    ms = _batch(J, [0, 2, 0], 11.0).metrics()
    ok, failed, holed = ms
    # duration 11 s declared, tail [8.8, 11]: k = 9, 10
    assert ok["J_tail_mean"] == pytest.approx((8 / 512 + 8 / 1024) / 2, rel=1e-15)
    assert ok["completed"] is True and ok["diverged"] is False and ok["t_1pct_s"] == 7.0
    # the failed run: its recorded part, up to t = 5, tail [4, 5]
    assert failed["completed"] is False and failed["status"] == 2
    assert failed["failed_at_s"] == 5.0 and failed["metrics_span_s"] == [0.0, 5.0]
    assert failed["J_tail_mean"] == 0.375 and failed["diverged"] is True
    # the nan is not dropped (dropping it would shift every later sample one step earlier)
    assert holed["t_10pct_s"] == 4.0 and holed["t_1pct_s"] == 7.0 and holed["diverged"] is True


def test_sim_result_of_a_plant_stop_is_measured_before_the_failure(tmp_path):
    """A real run stopped by a singularity: failed_at_s is the failing step, the tail the last
    fifth of the part before it (computed here from the record), diverged."""
    cfg = tmp_path / "spin.yaml"
    cfg.write_text(QUAD.read_text().replace("omega0: [0.0, 0.0, 0.0]", "omega0: [0.0, 20.0, 0.0]"))
    r = simulate(Experiment.from_files(cfg, duration_s=5.0))
    assert not r.completed
    m = r.metrics()
    assert m["failed_at_s"] == r.failed_at_s == float(r.t[-1])         # record_every 1: the failing step
    assert 0.0 < m["failed_at_s"] < 5.0
    assert m["metrics_span_s"] == [0.0, m["failed_at_s"]]
    tail = r.J[r.t >= 0.8 * m["failed_at_s"] - 1e-12]
    assert m["J_tail_mean"] == pytest.approx(float(np.mean(tail)), rel=1e-12)
    assert m["diverged"] is True and m["completed"] is False
