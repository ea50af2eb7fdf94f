# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Controller safety and fault tests (test_controller_safety.py, test_faults.py): diagnostics,
commands, a rate-paced J feeder, log lines (real processes, real DDS)."""

from __future__ import annotations

import math
import re
import time
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

from escvs_ros.ros.clock import stamp_to_ns
from escvs_ros.ros.qos import COMMAND_MONITOR_QOS, STATE_QOS, TELEMETRY_QOS
from escvs_ros.ros.wrench import AxisReader

from .controller import MODULE, NODE, state_dict
from .params import QUAD_AXES, QUAD_CONTROLLER

CONTROLLER = MODULE
PLANT = "plant_sims.nodes"
AXES = QUAD_AXES
QUAD = QUAD_CONTROLLER
#: thresholds loose enough for a loaded 2-core machine (the levels themselves are unit-tested)
LENIENT_DIAG = {"diag_rate_warn_fraction": 0.3, "diag_rate_error_fraction": 0.1,
                "diag_jitter_warn_s": 0.05, "diag_jitter_error_s": 0.5, "diag_j_age_warn_s": 0.25}
READER = AxisReader(AXES)
LEVELS = {DiagnosticStatus.OK: "OK", DiagnosticStatus.WARN: "WARN", DiagnosticStatus.ERROR: "ERROR",
          DiagnosticStatus.STALE: "STALE"}


def diag_remap(spawn) -> list[str]:
    """ROS args putting the absolute /diagnostics topic into the test's namespace."""
    return ["-r", f"/diagnostics:={spawn.namespace}/diagnostics"]


sd = state_dict


def cmd_of(msg) -> list[float]:
    return READER.read(msg.wrench)


def finite_within(cmds, limit: float) -> bool:
    return all(math.isfinite(c) and abs(c) <= limit for m in cmds for c in cmd_of(m))


class Diag:
    """Collects the controller's DiagnosticStatus as dicts (level, message, values...)."""

    def __init__(self, probe) -> None:
        self.col = probe.subscribe(DiagnosticArray, "diagnostics", TELEMETRY_QOS)

    def __len__(self) -> int:
        return len(self.col)

    def all(self) -> list[dict[str, Any]]:
        out = []
        for arr in self.col.msgs:
            for st in arr.status:
                d = {kv.key: kv.value for kv in st.values}
                d["level"] = LEVELS.get(st.level, str(st.level))
                d["message"] = st.message
                d["name"] = st.name
                out.append(d)
        return out

    @property
    def last(self) -> dict[str, Any] | None:
        a = self.all()
        return a[-1] if a else None

    def clear(self) -> None:
        self.col.clear()


class Feeder:
    """Publishes J at about ``rate_hz`` whenever ``poll()`` is called (use as spin_until's poll)."""

    def __init__(self, probe, topic: str = "J", rate_hz: float = 200.0, value=1.0) -> None:
        self.pub = probe.publisher(Float64, topic)
        self.period = 1.0 / rate_hz
        self.value = value                       # float or callable(i) -> float
        self.next = time.monotonic()
        self.sent = 0
        self.on = True

    def poll(self) -> None:
        now = time.monotonic()
        while self.on and now >= self.next:
            v = self.value(self.sent) if callable(self.value) else self.value
            self.pub.publish(Float64(data=float(v)))
            self.sent += 1
            self.next += self.period
            if now - self.next > 0.1:            # do not burst after a stall
                self.next = now + self.period


def spin_feeding(probe, feeder: Feeder, seconds: float) -> None:
    end = time.monotonic() + seconds
    probe.spin_until(lambda: time.monotonic() >= end, seconds + 1.0, poll=feeder.poll)


def stamps(msgs) -> list[int]:
    return [stamp_to_ns(m.header.stamp) for m in msgs]


_LOG_T = re.compile(r"\[(\d+\.\d+)\]")


def log_lines(text: str, needle: str) -> list[str]:
    return [ln for ln in text.splitlines() if needle in ln]


def log_time_s(line: str) -> float:
    """Timestamp [s, system clock] of an rcutils log line ``[LEVEL] [1712345678.123] [node]: ...``."""
    m = _LOG_T.search(line)
    assert m, line
    return float(m.group(1))


def subscribe_controller(probe):
    """(command, state) collectors of the controller in the probe's namespace."""
    from geometry_msgs.msg import WrenchStamped

    return (probe.subscribe(WrenchStamped, "command", COMMAND_MONITOR_QOS),
            probe.subscribe(JointState, f"{NODE}/state", STATE_QOS))
