# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Fault descriptions that do not depend on ROS: process stalls (ROS-free).

Stall
    ``NODE@T+D``: the process of node ``NODE`` (a node name of the run, e.g. ``escvs_controller``,
    or a role: ``plant``, ``controller``, ``delay``, ``noise``, ``objective``) is stopped with
    SIGSTOP at ``T`` seconds after the run's first sample (wall time) and continued with SIGCONT
    ``D`` seconds later. It stands for a scheduling stall, a garbage-collection pause or a driver
    that hangs: the process keeps its state and its DDS endpoints, but runs no callback and no
    timer for ``D`` seconds; what its readers received meanwhile is delivered (up to their
    history depth) when it continues.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

from escvs_ros.errors import ConfigError

_STALL_RE = re.compile(r"^\s*([A-Za-z_][A-Za-z0-9_/]*)\s*@\s*([0-9.eE+-]+?)\s*\+\s*([0-9.eE+-]+)\s*$")


@dataclass(frozen=True)
class Stall:
    """One process stall: ``node`` stopped at ``at_s`` for ``duration_s`` (seconds, wall time)."""

    node: str
    at_s: float
    duration_s: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.at_s) and self.at_s >= 0.0):
            raise ConfigError(f"stall {self.text()}: the start T must be finite and >= 0", parameter="stall")
        if not (math.isfinite(self.duration_s) and self.duration_s > 0.0):
            raise ConfigError(f"stall {self.text()}: the length D must be finite and > 0", parameter="stall")

    @property
    def end_s(self) -> float:
        """Time of the SIGCONT [s]."""
        return self.at_s + self.duration_s

    def text(self) -> str:
        """The ``NODE@T+D`` form."""
        return f"{self.node}@{self.at_s:g}+{self.duration_s:g}"


def parse_stall(text: str) -> Stall:
    """Parse ``NODE@T+D`` (e.g. ``controller@5+1``); ConfigError with the expected form otherwise."""
    m = _STALL_RE.match(text)
    if m is None:
        raise ConfigError(f"--stall {text!r}: expected NODE@T+D (e.g. controller@5+1: stop the "
                          "controller 5 s after the first sample, for 1 s)", parameter="stall")
    try:
        at, dur = float(m.group(2)), float(m.group(3))
    except ValueError:
        raise ConfigError(f"--stall {text!r}: T and D must be numbers (seconds)", parameter="stall") from None
    return Stall(m.group(1), at, dur)


def check_stalls(stalls: tuple[Stall, ...] | list[Stall]) -> None:
    """ConfigError if two stalls of the same node overlap (a stopped process cannot be stopped again)."""
    by_node: dict[str, list[Stall]] = {}
    for s in stalls:
        by_node.setdefault(s.node, []).append(s)
    for node, items in by_node.items():
        items = sorted(items, key=lambda s: s.at_s)
        for a, b in zip(items, items[1:]):
            if b.at_s < a.end_s:
                raise ConfigError(f"--stall {a.text()} and {b.text()}: overlapping stalls of {node}",
                                  parameter="stall")
