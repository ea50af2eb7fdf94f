# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""SimTimeOrderGate's sequences without a ROS graph (a stand-in clock with a jump callback).

* J before its Clock: held and handled at its own step;
* a late re-send of step k-1 handled as J_k (the chain then runs one step behind): reported once
  it shows at the next step, and only then;
* a genuine repeat (a delay injector's first value) followed by an early J: not reported.
"""

from __future__ import annotations

from escvs_ros.ros.clock import SimTimeOrderGate

MS = 1_000_000


class _Time:
    def __init__(self, ns: int) -> None:
        self.nanoseconds = ns


class FakeClock:
    """The parts of rclpy's Clock the gate uses; ``set(t)`` moves it and fires the jump callback."""

    def __init__(self) -> None:
        self.t = 0
        self.cb = None

    def now(self) -> _Time:
        return _Time(self.t)

    def create_jump_callback(self, _threshold, *, post_callback):
        self.cb = post_callback
        return self

    def unregister(self) -> None:
        self.cb = None

    def set(self, t: int) -> None:
        moved = t > self.t
        self.t = t
        if moved and self.cb is not None:
            self.cb(None)


def _gate():
    clock = FakeClock()
    got: list[tuple[float, int]] = []
    late: list[int] = []
    gate = SimTimeOrderGate(clock, lambda v, t: got.append((v, t)), enabled=True, on_late_duplicate=late.append)

    def offer(v: float) -> None:
        if gate.offer(v, clock.t):
            got.append((v, clock.t))
    return clock, gate, got, late, offer


def test_early_j_is_held_to_its_step():
    clock, gate, got, late, offer = _gate()
    offer(1.0)                      # J_0 at 0
    offer(2.0)                      # J_1 before Clock(1)
    assert got == [(1.0, 0)]
    clock.set(1 * MS)
    assert got == [(1.0, 0), (2.0, MS)] and gate.n_held == 1 and late == []


def test_late_resend_is_reported_when_the_chain_runs_behind():
    clock, gate, got, late, offer = _gate()
    offer(1.0)                      # J_0
    offer(1.0)                      # a re-send of J_0 at 0: handled (drain rule)
    clock.set(1 * MS)
    offer(1.0)                      # another re-send of J_0, arriving after Clock(1): taken as J_1
    offer(2.0)                      # the real J_1 at the same time: held to 2 ms
    assert late == []               # a genuine repeat + an early J would look the same so far
    clock.set(2 * MS)
    offer(3.0)                      # J_2 meets the released J_1 at 2 ms: one step behind
    assert late == [2 * MS] and gate.n_late_duplicates == 1
    assert got[:4] == [(1.0, 0), (1.0, 0), (1.0, MS), (2.0, 2 * MS)]


def test_genuine_repeat_then_early_j_is_not_reported():
    clock, gate, got, late, offer = _gate()
    offer(1.0)                      # J_0
    clock.set(1 * MS)
    offer(1.0)                      # a delay injector still holds its first value: genuine
    offer(2.0)                      # J_2, early (before Clock(2))
    clock.set(2 * MS)
    clock.set(3 * MS)
    offer(3.0)                      # J_3 on time
    assert late == [] and gate.n_late_duplicates == 0
    assert got == [(1.0, 0), (1.0, MS), (2.0, 2 * MS), (3.0, 3 * MS)]
