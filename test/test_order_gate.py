# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""SimTimeOrderGate's sequences without a ROS graph (a stand-in clock with a jump callback).

* J before its Clock: held and handled at its own step;
* a late re-send of step k-1 handled as J_k (the chain then runs one step behind): reported once
  it shows at the next step, and only then;
* a genuine repeat (a delay injector's first value) followed by an early J: not reported;
* with a repeat timer, a sample equal to the previous one at its time is held: handled at the
  next step if the clock moves within the wait (an early equal J, e.g. an infinite J every
  step), else at its own time (a re-send).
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


class FakeTimer:
    """A one-callback timer: ``fire()`` runs the callback if armed (``reset`` arms, ``cancel`` disarms)."""

    def __init__(self, period_s: float, callback) -> None:
        self.period_s = period_s
        self.callback = callback
        self.armed = True

    def cancel(self) -> None:
        self.armed = False

    def reset(self) -> None:
        self.armed = True

    def fire(self) -> None:
        if self.armed:
            self.callback()


def _gate(timer: bool = False):
    clock = FakeClock()
    got: list[tuple[float, int]] = []
    late: list[int] = []
    timers: list[FakeTimer] = []

    def create(period_s, cb):
        timers.append(FakeTimer(period_s, cb))
        return timers[-1]
    gate = SimTimeOrderGate(clock, lambda v, t: got.append((v, t)), enabled=True, on_late_duplicate=late.append,
                            create_timer=create if timer else None)
    gate.timers = timers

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


def test_equal_sample_before_its_clock_is_handled_at_its_own_step():
    clock, gate, got, late, offer = _gate(timer=True)
    (timer,) = gate.timers
    assert timer.period_s == 0.01 and not timer.armed           # created, then cancelled
    inf = float("inf")
    offer(inf)                      # J_0 (a diverged run: inf at every step)
    offer(inf)                      # J_1, before Clock(1): equal bit for bit, held
    assert got == [(inf, 0)] and timer.armed
    clock.set(1 * MS)               # the clock moves within the wait: it was J_1
    assert got == [(inf, 0), (inf, MS)] and not timer.armed
    timer.fire()                    # nothing left to release
    assert got == [(inf, 0), (inf, MS)]
    assert gate.n_early_repeats == 1 and gate.n_resends == 0 and late == []
    clock.set(2 * MS)
    offer(inf)                      # J_2 on time
    assert got[-1] == (inf, 2 * MS)


def test_equal_sample_without_a_clock_move_is_a_resend():
    clock, gate, got, late, offer = _gate(timer=True)
    (timer,) = gate.timers
    offer(1.0)                      # J_0
    offer(1.0)                      # a re-send of J_0 (no command came back): held
    assert got == [(1.0, 0)]
    timer.fire()                    # the clock did not move: a re-send, handled at 0
    assert got == [(1.0, 0), (1.0, 0)] and gate.n_resends == 1 and gate.n_early_repeats == 0
    clock.set(1 * MS)
    offer(2.0)
    assert got[-1] == (2.0, MS) and late == []


def test_resend_then_a_different_early_sample():
    clock, gate, got, late, offer = _gate(timer=True)
    (timer,) = gate.timers
    offer(1.0)                      # J_0
    offer(1.0)                      # a re-send of J_0: held
    offer(2.0)                      # J_1 before Clock(1): the held one was a re-send
    assert got == [(1.0, 0), (1.0, 0)] and not timer.armed
    clock.set(1 * MS)
    assert got[-1] == (2.0, MS) and gate.n_resends == 1 and gate.n_held == 1


def test_equal_sample_seen_after_the_clock_moved_without_its_jump():
    clock, gate, got, late, offer = _gate(timer=True)
    offer(1.0)                      # J_0
    offer(1.0)                      # equal, held
    clock.t = 1 * MS                # the clock moved, its jump callback not run yet
    offer(3.0)                      # J_2 ... the held one is released as J_1 first
    assert got[:2] == [(1.0, 0), (1.0, MS)] and gate.n_early_repeats == 1


def test_repeat_wait_is_validated():
    import pytest

    with pytest.raises(ValueError, match="repeat_wait_s"):
        SimTimeOrderGate(FakeClock(), lambda v, t: None, enabled=True, repeat_wait_s=0.0)
