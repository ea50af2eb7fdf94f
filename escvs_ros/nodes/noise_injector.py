# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Noise injector node ``noise_injector``: ``J_out(t) = J_in + noise(t)``.

Parameters: :data:`escvs_ros.schemas.injector.NOISE_SCHEMA` (none may change at run time; a
change is refused with the reason).

Each message on ``input_topic`` (std_msgs/Float64) is published on ``output_topic``
immediately with the value of a seeded :class:`escvs_ros.core.measurement.NoiseModel` at ``t`` =
node-clock time of its arrival added. The noise is a deterministic function of (seed, sample
period index counted from the first message), so in lockstep sim time (``use_sim_time:=true``,
``/clock`` = t published before the J of time t) two runs with the same seed produce the
same sequence, identical to the offline simulator's. Non-finite inputs stay non-finite.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

from escvs_ros.ros.injector import JInjectorNode
from escvs_ros.ros.spin import run_node
from escvs_ros.schemas.injector import NOISE_NODE, NOISE_SCHEMA, noise_model_from_values
from escvs_ros.util.timeconv import ns_to_s


class NoiseInjectorNode(JInjectorNode):
    """Additive seeded noise on a Float64 topic."""

    def __init__(self, node_name: str = NOISE_NODE, **kwargs) -> None:
        super().__init__(node_name, NOISE_SCHEMA, **kwargs)

    def _setup(self, values) -> str:
        self.noise = noise_model_from_values(values)
        self.noise.warm_up()            # the first J is not held for the kernel's load
        self._back_warned = False
        return f"{values['distribution']} noise std {values['std']:g} seed {values['seed']}"

    def _process(self, value: float, t_ns: int) -> None:
        t = ns_to_s(t_ns)
        try:
            n = self.noise(t)
        except ValueError:                  # time before the first message (clock jumped back)
            n = self.noise.value_at_index(0)
            if not self._back_warned:
                self._back_warned = True
                self.get_logger().warning(
                    f"time {t} s is before the first message ({self.noise.t0_s} s): using the "
                    "first noise value (warned once)")
        self._emit(value + n)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point: ``noise_injector --ros-args -p std:=0.01 -p seed:=1``."""
    return run_node(NoiseInjectorNode, argv=argv, schema=NOISE_SCHEMA)


if __name__ == "__main__":
    sys.exit(main())
