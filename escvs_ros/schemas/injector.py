# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Parameter schemas of the delay, noise and fault injector nodes (ROS-free).

The offline simulator reads the same sections of a params file, so a config that adds a delay
or noise applies identically offline and over ROS.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from escvs_ros.core.faults import FaultModel, parse_episode
from escvs_ros.core.measurement import NOISE_DISTRIBUTIONS, DelayLine, NoiseModel
from escvs_ros.schemas.params import ParamSpec, Schema, topic_check
from escvs_ros.schemas.process import PROCESS_SPECS

DELAY_NODE = "delay_injector"
NOISE_NODE = "noise_injector"
FAULT_NODE = "fault_injector"

DELAY_SCHEMA = Schema(
    node=DELAY_NODE,
    specs=(
        ParamSpec("delay_s", "double", 0.0, "fixed measurement delay on J [s], on the node clock",
                  min=0.0, max=3600.0),
        ParamSpec("capacity", "integer", 65536, "maximum buffered samples (must cover delay_s "
                  "at the input rate)", min=2, max=10_000_000),
        ParamSpec("input_topic", "string", "J_true", "input J topic (std_msgs/Float64)", check=topic_check),
        ParamSpec("output_topic", "string", "J_delayed", "output J topic (std_msgs/Float64)",
                  check=topic_check),
        *PROCESS_SPECS,
    ),
)

NOISE_SCHEMA = Schema(
    node=NOISE_NODE,
    specs=(
        ParamSpec("std", "double", 0.0, "standard deviation of the additive noise (unit of J); "
                  "variance = std^2", min=0.0),
        ParamSpec("distribution", "string", "uniform", "noise distribution: uniform (paper) or gaussian",
                  choices=NOISE_DISTRIBUTIONS),
        ParamSpec("seed", "integer", 0, "seed of the noise generator", min=0, max=2**63 - 1),
        ParamSpec("sample_period_s", "double", 0.001, "a new noise value is drawn every "
                  "sample_period_s seconds and held in between [s]", min=1e-9),
        ParamSpec("input_topic", "string", "J_delayed", "input J topic (std_msgs/Float64)",
                  check=topic_check),
        ParamSpec("output_topic", "string", "J", "output J topic (std_msgs/Float64)", check=topic_check),
        *PROCESS_SPECS,
    ),
)


FAULT_SCHEMA = Schema(
    node=FAULT_NODE,
    specs=(
        ParamSpec("seed", "integer", 0, "seed of the fault schedule", min=0, max=2**63 - 1),
        ParamSpec("sample_period_s", "double", 0.001, "one fault code per period of this length [s] "
                  "(the plant's dt in lockstep)", min=1e-9),
        ParamSpec("dropout_prob", "double", 0.0, "probability per period that a dropout burst starts "
                  "(no sample: NaN in lockstep, nothing published in real time)", min=0.0, max=1.0),
        ParamSpec("dropout_len_s", "double", 0.0, "length of a dropout burst [s] (at least one period)",
                  min=0.0),
        ParamSpec("freeze_prob", "double", 0.0, "probability per period that a frozen-J burst starts "
                  "(the last value repeated)", min=0.0, max=1.0),
        ParamSpec("freeze_len_s", "double", 0.0, "length of a frozen-J burst [s]", min=0.0),
        ParamSpec("spike_prob", "double", 0.0, "probability per period that an outlier burst starts",
                  min=0.0, max=1.0),
        ParamSpec("spike_size", "double", 0.0, "an outlier adds +-spike_size (random sign) to J"),
        ParamSpec("spike_len_s", "double", 0.0, "length of an outlier burst [s]", min=0.0),
        ParamSpec("late_prob", "double", 0.0, "probability per period that a burst of late samples "
                  "starts", min=0.0, max=1.0),
        ParamSpec("late_len_s", "double", 0.0, "length of a burst of late samples [s]", min=0.0),
        ParamSpec("late_s", "double", 0.0, "a late sample is the input of late_s earlier [s]", min=0.0,
                  max=60.0),
        ParamSpec("episodes", "string_array", [], "fixed episodes KIND@T+D (dropout, freeze, spike, late; "
                  "T and D in s since the first sample), e.g. [dropout@5+0.5]", allow_empty=True,
                  check=lambda v: _episodes_check(v)),  # noqa: PLW0108 - defined below
        ParamSpec("capacity", "integer", 65536, "input history for late samples (must cover late_s)",
                  min=2, max=10_000_000),
        ParamSpec("realtime_queue_depth", "integer", 10, "real time (no use_sim_time): keep_last depth "
                  "(best effort) of the input subscription; after a stall or a starved spell only the newest "
                  "queued J are forwarded, not a backlog of old samples published as if fresh (sim time keeps 1000: "
                  "every step is answered)", min=1, max=1000),
        ParamSpec("start_output_subscribers", "integer", 0, "subscribe the input only once the output "
                  "has this many matched subscriptions (0: at once); a plant waiting for its J readers "
                  "then waits for the readers of this output too", min=0, max=1000),
        ParamSpec("input_topic", "string", "J", "input J topic (std_msgs/Float64)", check=topic_check),
        ParamSpec("output_topic", "string", "J_faulty", "output J topic (std_msgs/Float64)",
                  check=topic_check),
        *PROCESS_SPECS,
    ),
)


def _episodes_check(v: Any) -> str | None:
    try:
        for e in v:
            parse_episode(e)
    except Exception as exc:  # noqa: BLE001 - the reason goes into the refusal
        return str(exc)
    return None


def fault_model_from_values(values: Mapping[str, Any]) -> FaultModel:
    """Build the fault schedule of a ``fault_injector`` section."""
    v = FAULT_SCHEMA.resolve(values)
    return FaultModel(seed=v["seed"], sample_period_s=v["sample_period_s"], dropout_prob=v["dropout_prob"],
                      dropout_len_s=v["dropout_len_s"], freeze_prob=v["freeze_prob"],
                      freeze_len_s=v["freeze_len_s"], spike_prob=v["spike_prob"], spike_size=v["spike_size"],
                      spike_len_s=v["spike_len_s"], late_prob=v["late_prob"], late_len_s=v["late_len_s"],
                      late_s=v["late_s"], episodes=[parse_episode(e) for e in v["episodes"]])


def delay_line_from_values(values: Mapping[str, Any]) -> DelayLine:
    """Build the delay model of a ``delay_injector`` section."""
    v = DELAY_SCHEMA.resolve(values)
    return DelayLine(v["delay_s"], capacity=v["capacity"])


def noise_model_from_values(values: Mapping[str, Any]) -> NoiseModel:
    """Build the noise model of a ``noise_injector`` section."""
    v = NOISE_SCHEMA.resolve(values)
    return NoiseModel(v["std"], distribution=v["distribution"], seed=v["seed"],
                      sample_period_s=v["sample_period_s"])
