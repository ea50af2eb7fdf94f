# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Offline analysis of rosbag2 bags: the public names of the analysis modules in one place.

Kept so that ``from escvs_ros.analysis.bag_analysis import ...`` keeps working; the code lives in

* :mod:`escvs_ros.analysis.bags`: opening/reading bags (MCAP, sqlite3), topic columns and tables,
  :class:`BagError`;
* :mod:`escvs_ros.analysis.cdr`: CDR decoding of raw messages into numpy columns;
* :mod:`escvs_ros.analysis.runs`: topic roles, run description and end record, missing samples
  per topic, period/jitter and delay estimation;
* :mod:`escvs_ros.analysis.bag_metrics`: metrics and experiment identification of a recorded run
  (:func:`analyze_bag`), averaged prediction;
* :mod:`escvs_ros.analysis.repair`: repair of bags whose recorder was killed (:func:`repair_bag`).
"""
from __future__ import annotations

from escvs_ros.analysis.bag_metrics import (
    AVERAGED_SAMPLES,
    CONTROLLER_STATE_HEAD,
    FLAG_BITS,
    BagRun,
    analyze_bag,
    averaged_prediction,
    experiment_from_run_info,
)
from escvs_ros.analysis.bags import (
    BagError,
    BagReader,
    TopicData,
    TopicInfo,
    read_metadata,
    read_state_batches,
    read_topics,
    release_buffers,
    topic_table,
)
from escvs_ros.analysis.cdr import (
    WRENCH_AXES,
    Segment,
    _flatten,  # noqa: F401  (used by the tests)
    decode_segment,
    typestore,
)
from escvs_ros.analysis.repair import RepairReport, repair_bag
from escvs_ros.analysis.runs import (
    RunTopics,
    clean_j,
    clean_j_topic,
    estimate_delay,
    identify_topics,
    missing_samples,
    period_stats,
    read_run_end,
    read_run_info,
    topic_completeness,
)

__all__ = [
    "analyze_bag", "averaged_prediction", "AVERAGED_SAMPLES", "BagError", "BagReader", "BagRun",
    "clean_j", "clean_j_topic", "CONTROLLER_STATE_HEAD", "decode_segment", "estimate_delay",
    "experiment_from_run_info", "FLAG_BITS", "identify_topics", "missing_samples", "period_stats",
    "read_metadata", "read_run_end", "read_run_info", "read_state_batches", "read_topics", "release_buffers",
    "repair_bag", "RepairReport", "RunTopics", "Segment", "topic_completeness", "topic_table",
    "TopicData", "TopicInfo", "typestore", "WRENCH_AXES",
]
