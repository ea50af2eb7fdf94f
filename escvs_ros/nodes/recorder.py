# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Bag recorder node ``recorder``: every run to a rosbag2 bag (format 9, Jazzy layout).

Parameters: :data:`escvs_ros.schemas.recorder.RECORDER_SCHEMA` (``topics``, ``output_dir``,
``bag_name``, ``storage``, ``discovery_timeout_s``, ``discovery_period_s``, ``poll_period_s``,
``flush_period_s``, ``queue_depth``, ``ack_topic``, ``ack_topics``, ``run_info``, ``run_info_file``).

Run::

    recorder --ros-args -p use_sim_time:=true -p output_dir:=runs -p bag_name:=run1
    python -m escvs_ros.nodes.recorder --ros-args ...

What it does
    * Opens ``output_dir/<bag_name>`` at start with :class:`rosbags.rosbag2.Writer`
      (``version=9``, MCAP or sqlite3 storage, Jazzy typestore for message definitions and type
      hashes). A run description (``run_info`` JSON text, or the file ``run_info_file``; escvs-run
      passes ``{"config_files": [...], "overrides": {...}}``) is written into the bag directory as
      ``escvs_run.json`` and into the metadata ``custom_data`` (key ``escvs_run``), so the
      analysis can rebuild the experiment (averaged prediction, completeness).
    * Polls the graph (steady clock, every ``discovery_period_s``) for the listed topics. A topic
      is subscribed once it has a publisher (``/clock`` last, see :meth:`RecorderNode._clock_ready`:
      a lockstep plant holds step 0 until its /clock subscribers exist, so the recorder's
      other subscriptions are in place before the run starts): its type comes from ``get_topic_names_and_types``,
      the offered QoS of every publisher from ``get_publishers_info_by_topic`` (stored as the
      connection's ``offered_qos_profiles``, as ``ros2 bag record`` does). The subscription is
      reliable if every publisher is reliable (else best effort), transient-local if every
      publisher is, keep_last(``queue_depth``).
    * Subscriptions are ``raw``: the serialized CDR bytes are written exactly as received.
    * Bag timestamp = receive time on the node clock. The subscriptions live on a hidden helper
      node that no executor spins; every ``poll_period_s`` the recorder takes everything received
      (``take_message``, with the DDS timestamps) and writes it in time order. Measured at 8 topics
      x 1 kHz: an executor with an empty raw callback per message alone uses 34-38 % of a core;
      the polling recorder, writing everything, 20-25 % (bench/bench_recorder.py).
      - ``use_sim_time:=false``: the timestamp is the DDS reception time (system clock, which is
        the node's ROS time).
      - ``use_sim_time:=true`` (lockstep): the timestamp is the sim time of the step the message
        belongs to: the value of the latest ``/clock`` published before it (ordered by the DDS
        source timestamps; across lost /clock samples the stamp of the next header-stamped
        message of the step; :mod:`escvs_ros.analysis.recorder_timing`) -- what a sim-time node's clock
        reads when it receives the message in order. ``/clock`` is taken by the recorder itself
        for this (and recorded if listed);
        rclpy's own /clock subscription of the node is switched off (it would cost one
        executor callback per step and is not used).
    * Every ``flush_period_s`` (steady clock) buffered data goes to disk: MCAP closes the pending
      chunk and flushes the file, sqlite3 commits. A SIGKILL loses at most that much data plus
      what was still queued; ``escvs-analyze --repair BAG`` rebuilds such a bag.
    * SIGINT/SIGTERM: the node takes what is still queued (until the subscriptions are quiet for
      :data:`DRAIN_QUIET_S`, at most :data:`DRAIN_MAX_S`), then closes the writer (index,
      statistics, ``metadata.yaml``). The writer is also closed in a ``finally`` of :func:`main`.

Lockstep flow control (``ack_topic``, ``ack_topics``; escvs-run sets both when it records a lockstep
run): after each poll the recorder publishes a rosgraph_msgs/Clock with the sim time of the last
step of which it has written every sample of every ack topic (the minimum over the topics of the
latest bag time written), when it advanced. A plant with ``record_window`` never runs more than
that many steps ahead of it, so no sample can leave a (1000-deep) writer history before the
recorder holds it (docs/LOCKSTEP.md, "Recording without loss").

Loss: over Fast DDS shared memory a sample survives for a stalled reader only while it is in the
*publisher's* history: measured here (8 topics at 1 kHz, reader SIGSTOPped 4 x): publishers
with keep_last(10) (this project's QoS) -> 50 ms stalls lose nothing, 100 ms stalls lose ~40
samples per topic, 200 ms ~140; publishers with keep_last(1000) -> 150 ms stalls lose nothing. The
recorder's own queue depth does not help. Losses are counted from the publication sequence
numbers (single-publisher topics), logged at close and stored in the metadata custom_data
(``escvs_recorder_lost``); the analysis also reports gaps (``missing_samples``).
"""

from __future__ import annotations

import json
import math
import signal
import sys
import threading
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import rclpy
from rclpy.clock import Clock as RclpyClock
from rclpy.clock_type import ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from escvs_ros.analysis.bags import STATE_BATCH_TYPE, is_state_batch, state_batch_rows
from escvs_ros.analysis.recorder_timing import assign_sim_times
from escvs_ros.errors import ConfigError
from escvs_ros.nodes.recorder_bag import (
    BagSink,
    RecordedTopic,
    clock_ns,
    has_header,
    message_class,
    rosbags_qos,
    stamp_ns,
    subscription_qos,
)
from escvs_ros.ros.node_params import declare_schema
from escvs_ros.ros.spin import run_node
from escvs_ros.schemas.recorder import (
    CUSTOM_DATA_FIRST_SEQ,
    CUSTOM_DATA_LOST,
    CUSTOM_DATA_RECORDER,
    CUSTOM_DATA_RUN,
    NODE_NAME,
    RECORDER_SCHEMA,
    SIDECAR_NAME,
    new_bag_path,
)

#: Subscribe /clock at the latest this long after it appeared, matched or not [s].
CLOCK_GRACE_S = 3.0
#: With flow control (ack_topics): wait this long for every acknowledged topic before /clock [s].
ACK_TOPICS_GRACE_S = 30.0
#: /clock counts as live while a sample arrived within this time [s] (sim time: see
#: escvs_ros.analysis.recorder_timing; a live clock is waited for, never guessed).
CLOCK_LIVE_S = 5.0
#: Sim time: /clock messages kept to time messages that arrive late [count].
CLOCK_HISTORY = 20_000
#: QoS of the acknowledgements (ack_topic): reliable, keep_last 10, volatile.
ACK_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.VOLATILE)
#: At shutdown, take queued messages for at most this long [s] ...
DRAIN_MAX_S = 3.0
#: ... stopping once nothing arrived for this long [s].
DRAIN_QUIET_S = 0.2


class RecorderNode(Node):
    """Records the listed topics into a rosbag2 bag (see the module docstring)."""

    def __init__(self, node_name: str = NODE_NAME, **kwargs) -> None:
        super().__init__(node_name, **kwargs)
        self.sink: BagSink | None = None
        self._readers = None
        try:
            self._setup()
        except BaseException:
            self.close_bag()
            self.destroy_node()
            raise

    # ------------------------------------------------------------------ set-up
    def _setup(self) -> None:
        values = declare_schema(self, RECORDER_SCHEMA)
        self.values = values
        self._steady = RclpyClock(clock_type=ClockType.STEADY_TIME)
        self._depth = values["queue_depth"]
        self.sim_time = bool(self.get_parameter("use_sim_time").value)
        run_info = self._read_run_info(values["run_info"], values["run_info_file"])

        # resolved name -> name as given (resolution applies namespace and remappings)
        self.wanted: dict[str, str] = {}
        for t in values["topics"]:
            self.wanted.setdefault(self.resolve_topic_name(t), t)
        self.clock_topic = self.resolve_topic_name("/clock")
        self.missing: set[str] = set(self.wanted)
        if self.sim_time:
            self.missing.add(self.clock_topic)        # needed for the timestamps, recorded if listed
        self.topics: dict[str, RecordedTopic] = {}
        self._clock_topic: RecordedTopic | None = None
        # sim time: (DDS source timestamp, clock value) of the recent /clock messages
        self._clock_keys: list[int] = []
        self._clock_vals: list[int] = []
        self._clock_seqs: list[int] = []
        self._pending: list = []
        self._poll_no = 0
        self._time_key = "source_timestamp" if self.sim_time else "received_timestamp"
        self._clock_seen: float | None = None
        self._clock_rx = -math.inf              # monotonic time of the last /clock taken [s]
        # lockstep flow control: acknowledge the last step held completely (ack_topic)
        self._ack_pub = None
        self._acked = -1
        self._ack_set = {self.resolve_topic_name(t) for t in values["ack_topics"]}
        self._ack_msg = None

        path = new_bag_path(values["output_dir"], values["bag_name"])
        if path.exists():
            raise ConfigError(f"parameter 'recorder.bag_name': bag directory '{path}' exists already "
                              "(a bag is never overwritten)", parameter="bag_name")
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            self.sink = BagSink(path, values["storage"])
        except OSError as exc:
            raise ConfigError(f"parameter 'recorder.output_dir': cannot create the bag '{path}': "
                              f"{exc.strerror or exc}", parameter="output_dir") from None
        self.bag_path = path
        self.sink.set_custom_data(CUSTOM_DATA_RECORDER, json.dumps({
            "node": self.get_fully_qualified_name(),
            "use_sim_time": self.sim_time,
            "timestamps": "sim time of the step the message belongs to (escvs_ros.analysis.recorder_timing)"
                          if self.sim_time else "DDS reception time (system clock)",
            "topics_requested": sorted(self.wanted),
            "storage": values["storage"],
        }, sort_keys=True))
        if run_info is not None:
            text = json.dumps(run_info, indent=2, sort_keys=True) + "\n"
            (path / SIDECAR_NAME).write_text(text)
            self.sink.set_custom_data(CUSTOM_DATA_RUN, json.dumps(run_info, sort_keys=True))

        if self.sim_time:
            # rclpy's TimeSource would dispatch every /clock message through the executor
            # (~45 us each); the recorder maps times itself from its own /clock subscription.
            ts = getattr(self, "_time_source", None)
            if ts is not None:
                ts.ros_time_is_active = False
        if values["ack_topic"]:
            if not self.sim_time:
                self.get_logger().warning("ack_topic is only used with use_sim_time (lockstep); ignored")
            else:
                from rosgraph_msgs.msg import Clock

                self._ack_msg = Clock()
                self._ack_pub = self.create_publisher(Clock, values["ack_topic"], ACK_QOS)
        # subscriptions live on a helper node that no executor spins (taken by _poll)
        self._readers = rclpy.create_node(f"_{self.get_name()}_readers", namespace=self.get_namespace(),
                                          context=self.context, use_global_arguments=False,
                                          start_parameter_services=False, enable_rosout=False)

        self._t_start = time.monotonic()
        self._disc_timer = self.create_timer(values["discovery_period_s"], self._discover,
                                             clock=self._steady)
        self._poll_timer = self.create_timer(values["poll_period_s"], self._poll, clock=self._steady)
        self._flush_timer = self.create_timer(values["flush_period_s"], self._flush, clock=self._steady)
        self.get_logger().info(
            f"recording to {path} ({values['storage']}, timestamps: "
            f"{'sim time from ' + self.clock_topic if self.sim_time else 'reception time'}); "
            f"looking for {len(self.wanted)} topics: " + ", ".join(sorted(self.wanted)))
        self._discover()

    @staticmethod
    def _read_run_info(text: str, name: str) -> Any:
        if text:
            try:
                return json.loads(text)
            except ValueError as exc:
                raise ConfigError(f"parameter 'recorder.run_info' = {text[:60]!r}: not valid JSON: {exc}",
                                  parameter="run_info") from None
        if not name:
            return None
        p = Path(name)
        try:
            return json.loads(p.read_text())
        except OSError as exc:
            raise ConfigError(f"parameter 'recorder.run_info_file' = {name!r}: cannot read it: "
                              f"{exc.strerror or exc}", parameter="run_info_file") from None
        except ValueError as exc:
            raise ConfigError(f"parameter 'recorder.run_info_file' = {name!r}: not valid JSON: {exc}",
                              parameter="run_info_file") from None

    # ------------------------------------------------------------------ discovery
    def _discover(self) -> None:
        if self.sink is None or self.sink.closed:
            return
        if self.missing:
            types = dict(self.get_topic_names_and_types())
            for topic in sorted(self.missing - {self.clock_topic}):
                tl = types.get(topic)
                if tl:
                    self._try_subscribe(topic, list(tl))
            if self.clock_topic in self.missing and types.get(self.clock_topic) and self._clock_ready():
                self._try_subscribe(self.clock_topic, list(types[self.clock_topic]))
        timeout = self.values["discovery_timeout_s"]
        recorded = sorted(t for t, tp in self.topics.items() if tp.record)
        if not self.missing:
            self._disc_timer.cancel()
            self.get_logger().info(f"recording all {len(recorded)} topics")
        elif timeout > 0 and time.monotonic() - self._t_start >= timeout:
            self._disc_timer.cancel()
            self.get_logger().warning(
                f"discovery_timeout_s = {timeout:g} s elapsed: not recording {', '.join(sorted(self.missing))} "
                f"(not in the graph); recording {', '.join(recorded) or 'nothing'}")

    def _clock_ready(self) -> bool:
        """Subscribe /clock last (a lockstep plant holds step 0 until its /clock subscribers are
        there): only once it was already seen in an earlier poll -- so the plant's other
        publishers, created right after its clock publisher, are subscribed first -- and every
        recorded subscription is matched (or CLOCK_GRACE_S passed)."""
        now = time.monotonic()
        if self._clock_seen is None:
            self._clock_seen = now
            return False
        matched = all(tp.sub.get_publisher_count() > 0 for tp in self.topics.values())
        if self._ack_set:
            # flow control: the plant holds step 0 until /clock is subscribed, so every topic the
            # acknowledgement covers is subscribed first (a topic discovered late lost its first
            # steps before this rule: a noise injector's J seen 3 s after /clock lost 300)
            waiting = sorted((self._ack_set - {self.clock_topic}) & self.missing)
            if not waiting and matched:
                return True
            if now - self._clock_seen >= ACK_TOPICS_GRACE_S:
                self.get_logger().error(
                    f"{ACK_TOPICS_GRACE_S:g} s after /clock appeared, still not subscribed/matched: "
                    f"{', '.join(waiting) or 'a publisher'}; subscribing /clock anyway (the bag may "
                    "lack the first steps of those topics)")
                return True
            return False
        if now - self._clock_seen >= CLOCK_GRACE_S:
            return True
        return matched

    def _try_subscribe(self, topic: str, types: list[str]) -> None:
        pubs = self.get_publishers_info_by_topic(topic)
        if not pubs:
            return                      # only subscribers so far: no type/QoS offer yet
        msgtype = types[0]
        if len(types) > 1:
            self.get_logger().warning(f"{topic} has several types {types}; recording {msgtype}")
        record = topic in self.wanted
        if record and msgtype not in self.sink.typestore.fielddefs:
            self.missing.discard(topic)
            self.get_logger().error(f"{topic}: type {msgtype} is not in the Jazzy typestore; not recorded")
            return
        try:
            cls = message_class(msgtype)
        except (ImportError, AttributeError, ValueError) as exc:
            self.missing.discard(topic)
            self.get_logger().error(f"{topic}: cannot import {msgtype} ({exc}); not recorded")
            return
        offered = [p.qos_profile for p in pubs]
        conn = self.sink.add_connection(topic, msgtype, [rosbags_qos(q) for q in offered]) if record else None
        qos = subscription_qos(offered, self._depth)
        sub = self._readers.create_subscription(cls, topic, _never_called, qos, raw=True)
        tp = RecordedTopic(topic, msgtype, conn, sub, record, track_seq=len(pubs) == 1)
        tp.stamped = has_header(self.sink.typestore, msgtype)
        tp.batch = is_state_batch(topic, msgtype)
        self.topics[topic] = tp
        if topic == self.clock_topic and self.sim_time:
            self._clock_topic = tp
        self.missing.discard(topic)
        self.get_logger().info(
            f"{'recording' if record else 'using (for timestamps)'} {topic} [{msgtype}] "
            f"({len(pubs)} publisher(s), "
            f"{'reliable' if qos.reliability == ReliabilityPolicy.RELIABLE else 'best effort'})")

    # ------------------------------------------------------------------ taking and writing
    def _take_all(self, tp: RecordedTopic, out: list, limit: int = 100_000) -> int:
        """Append ``(time key, topic, raw, publication sequence number)`` of every queued message."""
        sub = tp.sub
        h = sub.handle
        mt = sub.msg_type
        key = self._time_key
        n = 0
        last = tp.last_seq
        lost = 0
        with h:
            take = h.take_message
            while n < limit:
                got = take(mt, True)
                if got is None:
                    break
                info = got[1]
                seq = info.get("publication_sequence_number") or 0
                out.append((info[key], tp, got[0], seq))
                if last and seq > last + 1:
                    lost += seq - last - 1
                elif not last and seq and not tp.first_seq:
                    tp.first_seq = seq
                if seq > last:
                    last = seq
                n += 1
        tp.count += n
        tp.last_seq = last
        if tp.track_seq:
            tp.lost += lost
        return n

    def _poll(self, final: bool = False) -> int:
        """Take everything received so far and write it in time order; returns the count taken.

        Reception time: each message gets the DDS reception time (system clock).

        Sim time (lockstep): each message gets the simulation step it belongs to. Messages are
        ordered by their DDS source timestamps (one wall clock on the host; the asynchronous DDS
        writers may deliver two topics out of order -- measured: 8 in 8000 with reception
        times). In a lockstep run the plant publishes Clock(t_k) before anything of step k and
        Clock(t_k+1) only after the command of step k came back, so a message's step is the value
        of the latest /clock sent before it ("A") -- provided no /clock sample was lost in
        between (the plant's /clock writer keeps only 1 sample, so a briefly stalled reader loses
        clocks first; detected from the /clock sequence numbers). Across such a gap the message
        gets the stamp of the first header-stamped message (plant state, command, controller
        state ...) sent at or after it and before the next received clock ("B"), else A. A
        message waits (at most ``PENDING_MAX_POLLS`` polls) until a later /clock is known. See
        :func:`escvs_ros.analysis.recorder_timing.assign_sim_times`.
        """
        sink = self.sink
        if sink is None or sink.closed:
            return 0
        batch: list = []
        clock_tp = self._clock_topic
        for tp in self.topics.values():
            if tp is not clock_tp:
                self._take_all(tp, batch)
        clocks: list = []
        if clock_tp is not None:
            self._take_all(clock_tp, clocks)      # last: every clock sent before any message above
        taken = len(batch) + len(clocks)
        write = sink.writer.write
        if not self.sim_time:
            batch.sort(key=_key0)
            for t, tp, raw, _seq in batch:
                write(tp.conn, t or time.time_ns(), raw)
            return taken
        ck, cv, cs = self._clock_keys, self._clock_vals, self._clock_seqs
        if clocks:
            clocks.sort(key=_key0)
            self._clock_rx = time.monotonic()
            for c in clocks:
                v = clock_ns(c[2])
                if v is None:
                    continue
                ck.append(c[0])
                cv.append(v)
                cs.append(c[3])
                if clock_tp.record:
                    write(clock_tp.conn, v, c[2])
                    if v > clock_tp.last_t:
                        clock_tp.last_t = v
        self._poll_no += 1
        for item in batch:
            self._pending.append((item[0], item[1], item[2],
                                  stamp_ns(item[2]) if item[1].stamped else None, self._poll_no))
        if self._pending:
            live = time.monotonic() - self._clock_rx < CLOCK_LIVE_S
            out, self._pending = assign_sim_times(self._pending, ck, cv, cs, self._poll_no, final=final,
                                                  clocks_live=live)
            for t, _src, tp, raw in out:
                write(tp.conn, t, raw)
                held = t
                if tp.stamped:
                    held = stamp_ns(raw)
                elif tp.batch:
                    held = self._batch_last_ns(raw)
                if held is not None and held > tp.last_t:
                    tp.last_t = held
        if self._ack_pub is not None:
            self._acknowledge()
        if len(ck) > 2 * CLOCK_HISTORY:
            del ck[:-CLOCK_HISTORY]
            del cv[:-CLOCK_HISTORY]
            del cs[:-CLOCK_HISTORY]
        return taken

    def _batch_last_ns(self, raw: bytes) -> int | None:
        """Time of the last row of a ``~/state_batch`` message [ns] (None if it has no rows)."""
        try:
            _names, rows = state_batch_rows(self.sink.typestore.deserialize_cdr(raw, STATE_BATCH_TYPE))
        except (IndexError, ValueError, TypeError, AssertionError):
            return None
        if not len(rows):
            return None
        return int(rows[-1, 0]) * 1_000_000_000 + int(rows[-1, 1])

    def _acknowledge(self) -> None:
        """Publish the sim time of the last step every ack topic has been written up to.

        Per topic (one writer, reliable, delivered in order) the latest bag time written is the
        step up to which the recorder holds everything of that topic; the minimum over the ack
        topics is the step held completely. Nothing is acknowledged while an ack topic in the
        list is not subscribed yet."""
        if self._ack_set and (self._ack_set & self.missing):
            return
        tps = [tp for name, tp in self.topics.items()
               if tp.record and (not self._ack_set or name in self._ack_set)]
        if not tps:
            return
        ack = min(tp.last_t for tp in tps)
        if ack > self._acked:
            self._acked = ack
            c = self._ack_msg.clock
            c.sec, c.nanosec = divmod(ack, 1_000_000_000)
            self._ack_pub.publish(self._ack_msg)

    # ------------------------------------------------------------------ flushing / closing
    def _flush(self) -> None:
        if self.sink is not None and not self.sink.closed:
            self.sink.flush()

    def _drain(self) -> None:
        """Take what is still queued (until quiet for DRAIN_QUIET_S, at most DRAIN_MAX_S)."""
        end = time.monotonic() + DRAIN_MAX_S
        quiet_since = time.monotonic()
        while time.monotonic() < end:
            if self._poll():
                quiet_since = time.monotonic()
            elif time.monotonic() - quiet_since >= DRAIN_QUIET_S:
                break
            time.sleep(0.01)
        self._poll(final=True)                  # time what still waits for a later /clock

    @property
    def counts(self) -> dict[str, int]:
        """Messages taken per recorded topic."""
        return {t: tp.count for t, tp in self.topics.items() if tp.record}

    def on_shutdown(self) -> None:
        """Called by run_node on SIGINT/SIGTERM while the context is still valid."""
        if self.sink is None or self.sink.closed:
            return
        try:
            for t in (self._disc_timer, self._poll_timer, self._flush_timer):
                t.cancel()
            self._drain()
        finally:
            self.close_bag()

    def close_bag(self) -> None:
        """Close the writer (index, statistics, metadata.yaml); idempotent."""
        sink = self.sink
        if sink is None or sink.closed:
            return
        lost = {t: tp.lost for t, tp in getattr(self, "topics", {}).items() if tp.record and tp.lost}
        first = {t: tp.first_seq for t, tp in getattr(self, "topics", {}).items()
                 if tp.record and tp.track_seq and tp.first_seq}
        try:
            sink.set_custom_data(CUSTOM_DATA_LOST, json.dumps(lost, sort_keys=True))
            sink.set_custom_data(CUSTOM_DATA_FIRST_SEQ, json.dumps(first, sort_keys=True))
        except Exception:  # noqa: BLE001
            pass
        blocked = False
        if threading.current_thread() is threading.main_thread():
            # a second SIGINT must not interrupt writing the index and metadata
            signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
            blocked = True
        try:
            sink.close()
        finally:
            if blocked:
                signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT, signal.SIGTERM})
        counts = self.counts if hasattr(self, "topics") else {}
        total = sum(counts.values())
        msg = (f"bag closed: {sink.path} ({total} messages: "
               + ", ".join(f"{t} {n}" for t, n in sorted(counts.items())) + ")")
        if lost:
            msg += (" -- LOST (publication sequence gaps): " + ", ".join(f"{t} {n}" for t, n in sorted(lost.items()))
                    + "; the publishers' keep_last history overflowed while the recorder was stalled")
        try:
            (self.get_logger().warning if lost else self.get_logger().info)(msg)
        except Exception:  # noqa: BLE001 - logging after shutdown
            print(f"recorder: {msg}", file=sys.stderr)

    def destroy_node(self) -> None:
        if self._readers is not None:
            try:
                self._readers.destroy_node()
            except Exception:  # noqa: BLE001
                pass
            self._readers = None
        super().destroy_node()


def _key0(item: tuple) -> int:
    return item[0]


def _key01(item: tuple) -> tuple:
    return item[0], item[1]


def _never_called(_msg) -> None:  # pragma: no cover - the helper node is never spun
    pass


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point ``recorder --ros-args -p output_dir:=DIR [-p bag_name:=NAME] ...``."""
    holder: list[RecorderNode] = []

    def factory() -> RecorderNode:
        node = RecorderNode()
        holder.append(node)
        return node

    try:
        return run_node(factory, argv=argv, schema=RECORDER_SCHEMA)
    finally:
        for n in holder:
            try:
                n.close_bag()
            except Exception as exc:  # noqa: BLE001
                print(f"recorder: error closing the bag: {exc}", file=sys.stderr)


if __name__ == "__main__":
    sys.exit(main())
