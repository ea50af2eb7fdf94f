# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Parameter schemas of the delay and noise injector nodes (ROS-free).

The offline simulator reads the same sections of a params file, so a config that adds a delay
or noise applies identically offline and over ROS.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from escvs_ros.core.measurement import NOISE_DISTRIBUTIONS, DelayLine, NoiseModel
from escvs_ros.schemas.controller import _topic_check
from escvs_ros.schemas.params import ParamSpec, Schema

DELAY_NODE = "delay_injector"
NOISE_NODE = "noise_injector"

DELAY_SCHEMA = Schema(
    node=DELAY_NODE,
    specs=(
        ParamSpec("delay_s", "double", 0.0, "fixed measurement delay on J [s], on the node clock",
                  min=0.0, max=3600.0),
        ParamSpec("capacity", "integer", 65536, "maximum buffered samples (must cover delay_s "
                  "at the input rate)", min=2, max=10_000_000),
        ParamSpec("input_topic", "string", "J_true", "input J topic (std_msgs/Float64)", check=_topic_check),
        ParamSpec("output_topic", "string", "J_delayed", "output J topic (std_msgs/Float64)",
                  check=_topic_check),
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
                  check=_topic_check),
        ParamSpec("output_topic", "string", "J", "output J topic (std_msgs/Float64)", check=_topic_check),
    ),
)


def delay_line_from_values(values: Mapping[str, Any]) -> DelayLine:
    """Build the delay model of a ``delay_injector`` section."""
    v = DELAY_SCHEMA.resolve(values)
    return DelayLine(v["delay_s"], capacity=v["capacity"])


def noise_model_from_values(values: Mapping[str, Any]) -> NoiseModel:
    """Build the noise model of a ``noise_injector`` section."""
    v = NOISE_SCHEMA.resolve(values)
    return NoiseModel(v["std"], distribution=v["distribution"], seed=v["seed"],
                      sample_period_s=v["sample_period_s"])
