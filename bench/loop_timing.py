#!/usr/bin/env python3
# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
r"""Timing of a recorded real-time loop: late ticks and late commands, from the bag (issue 23).

A recorded real-time ``escvs-run`` holds both nodes' states as ``~/state_batch`` rows, one per
tick, stamped with each node's clock, and every command with its ``header.stamp`` (the
controller's tick). From them, over the run without its first and last 0.5 s:

* ``ctrl_dt_ms`` / ``plant_dt_ms``: the intervals between the controller's and the plant's ticks
  (p50, p99, p99.9, max) and how many exceeded 5 and 10 ms;
* ``j_age_ms``: the age of the J the controller used at its tick (its ``j_age_s``);
* ``cmd_age_ms``: at each plant tick, the plant's stamp minus the stamp of the newest command
  stamped before it: the age of the newest command that could have been applied (a lower bound
  of the applied command's age, which adds the transport), and ``late_cmd_episodes``: runs of
  consecutive plant ticks at which it exceeded 5, 10, 20 ms (what a ``command_timeout_s`` of
  that length would have zeroed), per run and per second.

Usage::

    python bench/loop_timing.py BAG [BAG ...]

``BAG``: a bag directory (or a directory holding bag directories, as ``escvs-run --record``).
Prints one table row per bag (over the whole run: an injected stall is a late tick there;
:func:`loop_timing`'s ``skip`` leaves a fault's window out of the late commands, as
``fault_matrix.py`` does); ``--json FILE`` writes the figures.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from escvs_ros.analysis.bags import TopicData

#: The ends of a run left out [ns]: the start (first commands) and the nodes' shutdown.
EDGE_NS = 500_000_000
#: Command ages counted as late [ms].
LATE_MS = (5.0, 10.0, 20.0)


def _q(x: np.ndarray) -> dict[str, float]:
    if x.size == 0:
        return {}
    return {"p50": float(np.percentile(x, 50)), "p99": float(np.percentile(x, 99)),
            "p99.9": float(np.percentile(x, 99.9)), "max": float(x.max())}


def _episodes(mask: np.ndarray) -> int:
    if mask.size == 0:
        return 0
    return int(np.count_nonzero(mask[1:] & ~mask[:-1]) + int(mask[0]))


def loop_timing(bag: str | Path, *, skip: tuple[float, float] | None = None,
                topics: Mapping[str, TopicData] | None = None) -> dict[str, Any]:
    """The figures of the module docstring for one recorded real-time bag.

    Args:
        bag: the bag directory.
        skip: a window ``(start, end)`` [s since the plant's first row] left out of the late-command
            episodes (an injected fault's), or None.
        topics: topics already read from this bag (``BagRun.topics`` of escvs-analyze's
            :func:`~escvs_ros.analysis.bag_metrics.analyze_bag`); only the others are read.
    """
    from escvs_ros.analysis.bags import BagReader, is_state_batch, read_state_batches, read_topics

    reader = BagReader(bag)
    names = {t.name: t.msgtype for t in reader.topics.values()}
    batches = [n for n, ty in names.items() if is_state_batch(n, ty)]
    ctl_topic = next((n for n in batches if n.rsplit("/", 2)[-2] == "escvs_controller"), None)
    plant_topic = next((n for n in batches if n.rsplit("/", 2)[-2].endswith("_sim")), None)
    cmd_topic = next((n for n, ty in names.items() if n.rsplit("/", 1)[-1] == "command"), None)
    if ctl_topic is None or plant_topic is None or cmd_topic is None:
        raise SystemExit(f"{bag}: needs the controller's and the plant's ~/state_batch and the command "
                         f"(a recorded real-time escvs-run); has {sorted(names)}")
    have = dict(topics or {})
    missing = [n for n in (ctl_topic, plant_topic) if n not in have]
    sb = {**have, **(read_state_batches(reader, missing) if missing else {})}
    cmd = have[cmd_topic] if cmd_topic in have else read_topics(reader, [cmd_topic])[cmd_topic]
    cs, ps = sb[ctl_topic].cols["header.stamp"], sb[plant_topic].cols["header.stamp"]
    t0 = int(ps[0])
    lo, hi = t0 + EDGE_NS, int(ps[-1]) - EDGE_NS
    cm, pm = (cs > lo) & (cs < hi), (ps > lo) & (ps < hi)
    cs_in, ps_in = cs[cm], ps[pm]
    cst = np.sort(cmd.cols["header.stamp"])
    i = np.searchsorted(cst, ps_in, side="right") - 1
    ok = i >= 0
    age_ms = (ps_in[ok] - cst[i[ok]]) / 1e6
    keep = np.ones(age_ms.size, bool)
    if skip is not None:
        ts = (ps_in[ok] - t0) / 1e9
        keep = ~((ts >= skip[0]) & (ts <= skip[1]))
    span_s = (hi - lo) / 1e9
    out: dict[str, Any] = {
        "span_s": span_s,
        "ctrl_dt_ms": _q(np.diff(cs_in) / 1e6), "plant_dt_ms": _q(np.diff(ps_in) / 1e6),
        "j_age_ms": _q(sb[ctl_topic].cols["position.j_age_s"][cm] * 1e3),
        "cmd_age_ms": _q(age_ms[keep]),
        "ctrl_late_ticks": {f">{m:g}ms": int(np.count_nonzero(np.diff(cs_in) / 1e6 > m)) for m in (5.0, 10.0)},
        "plant_late_ticks": {f">{m:g}ms": int(np.count_nonzero(np.diff(ps_in) / 1e6 > m)) for m in (5.0, 10.0)},
        "late_cmd_episodes": {f">{m:g}ms": _episodes((age_ms > m) & keep) for m in LATE_MS},
    }
    out["late_cmd_per_s"] = {k: v / span_s for k, v in out["late_cmd_episodes"].items()}
    return out


def _bags(paths: list[str]) -> list[Path]:
    from escvs_ros.cli.analyze import expand_bags

    return [Path(p) for p in expand_bags(paths)]


def main(argv: list[str] | None = None) -> int:
    """Entry point (see the module docstring)."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("bags", nargs="+")
    ap.add_argument("--json", default=None, help="also write the figures to this file")
    a = ap.parse_args(argv)
    rows = {}
    print("| bag | controller tick p99.9 / max [ms] | plant tick p99.9 / max [ms] | command age p99.9 / max [ms] "
          "| late commands > 5 / 10 / 20 ms (episodes) | per s > 5 ms |")
    print("|---|---|---|---|---|---|")
    from escvs_ros.analysis.bags import BagError

    for b in _bags(a.bags):
        try:
            r = loop_timing(b)
        except BagError as exc:
            print(f"| {b.name} | not readable: {exc} | | | | |")
            continue
        rows[str(b)] = r
        e = r["late_cmd_episodes"]
        print(f"| {b.name} | {r['ctrl_dt_ms']['p99.9']:.2f} / {r['ctrl_dt_ms']['max']:.2f} | "
              f"{r['plant_dt_ms']['p99.9']:.2f} / {r['plant_dt_ms']['max']:.2f} | "
              f"{r['cmd_age_ms']['p99.9']:.2f} / {r['cmd_age_ms']['max']:.2f} | "
              f"{e['>5ms']} / {e['>10ms']} / {e['>20ms']} | {r['late_cmd_per_s']['>5ms']:.2f} |")
    if a.json:
        Path(a.json).write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
