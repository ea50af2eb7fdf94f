# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Sim-time stamps of recorded messages in a lockstep run (ROS-free; used by the recorder node).

In a lockstep run the plant publishes ``Clock(t_k)`` before anything of step k, and
``Clock(t_k+1)`` only after the command of step k came back. Every message therefore belongs to
the step of the latest /clock *sent* before it. The recorder orders messages by their DDS source
timestamps (one wall clock on the host) and stamps each one:

A. with the value of the latest /clock sent before it -- if no /clock sample was lost between
   that clock and the next one (their publication sequence numbers are consecutive);
B. across a /clock gap (the plant's /clock writer keeps a single sample, so a reader stalled for
   a step loses clocks first): with the header stamp of the first header-stamped message (plant
   state, command, controller state ...) sent at or after it and before the next received clock
   (waiting for it up to ``PENDING_MAX_POLLS`` polls: it may still be queued on another topic);
   else A.

A message is timed only once a later /clock is known, so that a gap after it can be detected.
While /clock is live (``clocks_live``: the recorder took a /clock sample within the last
seconds) it waits for that later clock however long it takes: a /clock reader that lags behind
the other topics must not make the recorder guess (guessing timed every J of 500 steps at the
step before the lag, which held the recorder's acknowledgement back). A lockstep plant that
waits for the recorder publishes its latest clock again (see ``plant_sims.nodes.lockstep``),
which is the later clock of the waiting step. Only when /clock has gone silent (the plant
ended or died) is a message timed after ``PENDING_MAX_POLLS`` polls without one, and at the end.
"""

from __future__ import annotations

from bisect import bisect_right
from collections.abc import Sequence
from typing import Any

#: A message waits at most this many polls for a later /clock before it is timed.
PENDING_MAX_POLLS = 200
#: A header stamp further than this from the clock is not used as a time anchor [ns].
ANCHOR_RANGE_NS = 60 * 1_000_000_000


def _k0(item):
    return item[0]


def _k01(item):
    return item[0], item[1]


def assign_sim_times(pending: list, ck: Sequence[int], cv: Sequence[int], cs: Sequence[int], poll_no: int,
                     *, final: bool = False, clocks_live: bool = False) -> tuple[list, list]:
    """Time the pending messages.

    Args:
        pending: ``(source ts, topic, raw, header stamp or None, poll number when taken)`` items.
        ck, cv, cs: source timestamps (sorted), values [ns] and sequence numbers of the /clock
            messages received so far.
        poll_no: the current poll number.
        final: time everything (end of the recording).
        clocks_live: /clock is still arriving: a message without a later clock waits for one
            (no time-out on ``PENDING_MAX_POLLS``).

    Returns:
        (``[(t, source ts, topic, raw)]`` sorted by (t, source ts), the items still pending).
    """
    pend = sorted(pending, key=_k0)
    nck = len(ck)
    out: list[tuple[int, int, Any, Any]] = []
    keep = []
    for idx, (src, tp, raw, _stamp, born) in enumerate(pend):
        i = bisect_right(ck, src) - 1
        if i + 1 >= nck and not final and (clocks_live or poll_no - born < PENDING_MAX_POLLS):
            keep.append(pend[idx])                 # no later clock known yet
            continue
        t = cv[i] if i >= 0 else 0
        gap = i < 0 or (i + 1 < nck and cs[i + 1] != cs[i] + 1)
        if gap:
            end = ck[i + 1] if i + 1 < nck else None
            anchor = None
            for src2, _tp2, _r2, stamp2, _b2 in pend[idx:]:
                if end is not None and src2 >= end:
                    break
                if stamp2 is not None and (i < 0 or abs(stamp2 - t) < ANCHOR_RANGE_NS):
                    anchor = stamp2
                    break
            if anchor is None and not final and poll_no - born < PENDING_MAX_POLLS:
                keep.append(pend[idx])             # its anchor may still be in another queue
                continue
            if anchor is not None:
                t = anchor
        out.append((t, src, tp, raw))
    out.sort(key=_k01)
    return out, keep
