# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Parameters of the ``recorder`` node and bag-naming helpers (ROS-free).

The recorder (:mod:`escvs_ros.nodes.recorder`) writes every run to a rosbag2 bag (format
version 9, Jazzy layout) with :mod:`rosbags`. Its parameters are declared from
:data:`RECORDER_SCHEMA` with :func:`escvs_ros.ros.node_params.declare_schema`.

Default topics (:data:`DEFAULT_TOPICS`) are *relative* names, resolved in the recorder's
namespace (and through its remappings), so ``-r __ns:=/run1`` records ``/run1/J_true`` etc.
Only topics that exist in the graph are recorded; missing ones are reported once.
"""

from __future__ import annotations

import re
import time
from pathlib import Path

from escvs_ros.schemas.params import ParamSpec, Schema, topic_check
from escvs_ros.schemas.process import PROCESS_SPECS

NODE_NAME = "recorder"

#: Name of the run description written into every bag directory (and custom_data key).
SIDECAR_NAME = "escvs_run.json"
#: ``custom_data`` key of the bag metadata holding the sidecar JSON text.
CUSTOM_DATA_RUN = "escvs_run"
#: ``custom_data`` key: messages lost per topic (publication sequence gaps), JSON, set at close.
CUSTOM_DATA_LOST = "escvs_recorder_lost"
#: ``custom_data`` key: the first recorded publication sequence number per topic (one publisher
#: only), JSON, set at close: ``first - 1`` messages were published before the recorder's first.
CUSTOM_DATA_FIRST_SEQ = "escvs_recorder_first_seq"
#: Name of the run's end record written by escvs-run next to the sidecar (completed, plant
#: summary, exit codes): what the analysis reads to tell a completed run from a stopped one.
RUN_END_NAME = "escvs_run_end.json"
#: ``custom_data`` key with the recorder's own description (JSON text).
CUSTOM_DATA_RECORDER = "escvs_recorder"

#: Topics recorded by default (relative names; record only those that exist).
DEFAULT_TOPICS: tuple[str, ...] = (
    "J_true",
    "J_delayed",
    "J",
    "command",
    "escvs_controller/state",
    "/clock",
    "satellite_sim/state",
    "quadcopter_sim/state",
    "unicycle_sim/state",
    "mujoco_sim/state",
    "odom",
    "euler",
    "wheel_speeds",
)

STORAGES = ("mcap", "sqlite3")


def _topics_check(v: list[str]) -> str | None:
    for t in v:
        reason = topic_check(t)
        if reason:
            return f"topic {t!r}: {reason}"
    if len(set(v)) != len(v):
        return "duplicate topic names"
    return None


_BAG_NAME_RE = re.compile(r"^[A-Za-z0-9_.\-]*$")


def _bag_name_check(v: str) -> str | None:
    if v in (".", ".."):
        return "not a valid directory name"
    if not _BAG_NAME_RE.match(v):
        return "only letters, digits, '_', '-' and '.' are allowed (a directory name, not a path)"
    return None


RECORDER_SCHEMA = Schema(
    node=NODE_NAME,
    specs=(
        ParamSpec("topics", "string_array", list(DEFAULT_TOPICS),
                  "topics to record (relative names are resolved in the recorder's namespace); "
                  "only topics that exist in the graph are recorded", check=_topics_check),
        ParamSpec("output_dir", "string", "bags", "directory under which each run's bag directory is "
                  "created"),
        ParamSpec("bag_name", "string", "", "bag directory name under output_dir; empty = "
                  "escvs_<YYYYmmdd-HHMMSS> (a suffix _2, _3 ... is added if that exists); a given "
                  "name must not exist yet", check=_bag_name_check),
        ParamSpec("storage", "string", "mcap", "rosbag2 storage plugin", choices=STORAGES),
        ParamSpec("discovery_timeout_s", "double", 0.0,
                  "keep looking for topics of the list that do not exist yet for this long after "
                  "start [s]; 0 = for the whole run", min=0.0),
        ParamSpec("discovery_period_s", "double", 0.1,
                  "graph polling period while looking for topics [s] (steady clock)", min=0.01, max=10.0),
        ParamSpec("poll_period_s", "double", 0.005,
                  "take the received messages from the subscriptions this often [s] (steady clock)",
                  min=0.0005, max=1.0),
        ParamSpec("flush_period_s", "double", 0.5,
                  "write buffered data to disk this often [s] (steady clock): MCAP closes the "
                  "pending chunk, sqlite3 commits; bounds the loss on SIGKILL", min=0.01, max=60.0),
        ParamSpec("queue_depth", "integer", 2000,
                  "subscription history depth (keep_last): messages per topic buffered between two "
                  "polls or while the recorder is busy", min=1, max=1_000_000),
        ParamSpec("ack_topic", "string", "",
                  "sim time (lockstep) only: publish rosgraph_msgs/Clock = the sim time of the last "
                  "step of which every sample of the ack_topics was received and written, on this "
                  "topic (relative names are resolved in the recorder's namespace); a lockstep "
                  "plant with record_window > 0 never runs more than record_window steps ahead of "
                  "it. Empty = off", check=lambda v: topic_check(v) if v else None),
        ParamSpec("ack_topics", "string_array", [],
                  "topics whose samples the acknowledgement (ack_topic) covers; empty = every "
                  "recorded topic. Only topics published at most every few steps belong here",
                  check=_topics_check, allow_empty=True),
        ParamSpec("run_info", "string", "",
                  "JSON text describing the run ({\"config_files\": [...], \"overrides\": {...}}); "
                  f"written into the bag as {SIDECAR_NAME} and into the metadata custom_data; "
                  "empty = none"),
        ParamSpec("run_info_file", "string", "",
                  "JSON file describing the run (like run_info; run_info wins if both are given); "
                  "empty = none"),
        *PROCESS_SPECS,
    ),
)


def default_bag_name(now: float | None = None) -> str:
    """``escvs_<YYYYmmdd-HHMMSS>`` (local time)."""
    return "escvs_" + time.strftime("%Y%m%d-%H%M%S", time.localtime(time.time() if now is None else now))


def new_bag_path(output_dir: str | Path, bag_name: str = "") -> Path:
    """The bag directory to create: ``output_dir/bag_name`` (or a fresh time-based name).

    A time-based name gets a suffix ``_2``, ``_3`` ... when it exists already; a given name is
    returned as is (the writer refuses to overwrite an existing directory).
    """
    out = Path(output_dir)
    if bag_name:
        return out / bag_name
    base = default_bag_name()
    p = out / base
    i = 2
    while p.exists():
        p = out / f"{base}_{i}"
        i += 1
    return p
