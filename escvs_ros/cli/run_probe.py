# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""escvs-run, the probe: this tool's own subscriptions to the plant's and the controller's
states (raw CDR or state batches), keyed by stamp, and the /clock start-gate token."""

from __future__ import annotations

import struct
import time
from collections.abc import Sequence

from escvs_ros.cli.run_plan import CONTROLLER

#: Depth of the probe's subscriptions (lossless while it lags by less than this many samples).
PROBE_DEPTH = 5000


def _ns_topic(namespace: str, name: str) -> str:
    return f"{namespace}/{name}" if namespace else f"/{name}"


class Probe:
    """Subscriptions of escvs-run: the plant's and the controller's ``~/state``, keyed by stamp.

    The subscriptions are raw (serialized CDR bytes): the callback only reads the stamp and
    stores the bytes, so the probe costs the loop as little CPU as possible; the messages are
    deserialized once at the end (:meth:`samples`). Duplicates (lockstep re-sends) are counted
    and compared byte for byte.
    """

    def __init__(self, node, plant_name: str, namespace: str, *, plant_topic: str | None = "batch",
                 ctrl_topic: str | None = "state", realtime: bool = False) -> None:
        """``plant_topic``: ``"batch"`` (``~/state_batch``), ``"state"`` (``~/state``) or
        None (the plant's states are fed in-process with :meth:`add_plant`); ``ctrl_topic`` the
        same for the controller (:meth:`add_ctrl`). ``realtime``: the stamps are wall-clock times,
        so a batch's first row arrived when its last row did less their stamps' difference
        (:attr:`first_wall` is when the plant's first state was published, not its batch)."""
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import JointState

        self.node = node
        self.namespace = namespace
        self.realtime = bool(realtime)
        qos = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST,
                         depth=PROBE_DEPTH, durability=DurabilityPolicy.VOLATILE)
        self._raw: dict[str, dict[int, bytes]] = {"plant": {}, "controller": {}}
        self.duplicates = {"plant": 0, "controller": 0}
        self.mismatches = {"plant": 0, "controller": 0}
        self.first_wall: float | None = None      # arrival of the first plant sample
        self.step_wall: float | None = None       # ... of the first sample with stamp > 0
        self.step_stamp: int | None = None
        self.last_wall: float | None = None
        self.last_stamp: int | None = None
        if plant_topic == "state":
            self._plant_sub = node.create_subscription(
                JointState, _ns_topic(namespace, f"{plant_name}/state"), self._on_plant, qos, raw=True)
        elif plant_topic == "batch":
            from std_msgs.msg import Float64MultiArray

            self._plant_sub = node.create_subscription(
                Float64MultiArray, _ns_topic(namespace, f"{plant_name}/state_batch"), self._on_batch,
                QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST,
                           depth=PROBE_DEPTH, durability=DurabilityPolicy.VOLATILE))
        else:
            self._plant_sub = None
        self._plant_values: dict[int, tuple[float, ...]] = {}
        self._ctrl_values: dict[int, tuple[float, ...]] = {}
        self._ctrl_names: list[str] | None = None
        if ctrl_topic == "state":
            self._ctrl_sub = node.create_subscription(
                JointState, _ns_topic(namespace, f"{CONTROLLER}/state"), self._on_ctrl, qos, raw=True)
        elif ctrl_topic == "batch":
            from std_msgs.msg import Float64MultiArray

            self._ctrl_sub = node.create_subscription(
                Float64MultiArray, _ns_topic(namespace, f"{CONTROLLER}/state_batch"), self._on_ctrl_batch,
                qos)
        else:
            self._ctrl_sub = None
        self._clock_sub = None
        self._clock_done = False
        self._cache: dict[str, tuple[list[str] | None, dict[int, tuple[float, ...]]]] = {}

    @staticmethod
    def _stamp(raw: bytes) -> int:
        # CDR: 4-byte encapsulation header, then header.stamp (int32 sec, uint32 nanosec)
        order = "<" if raw[1] & 1 else ">"
        sec, nsec = struct.unpack_from(order + "iI", raw, 4)
        return sec * 1_000_000_000 + nsec

    def _store(self, key: str, raw: bytes) -> int:
        ns = self._stamp(raw)
        store = self._raw[key]
        old = store.get(ns)
        if old is None:
            store[ns] = raw
        else:
            self.duplicates[key] += 1
            # rclpy leaves padding bytes uninitialised: compare the values, not the bytes
            if old != raw and self._position(old) != self._position(raw):
                self.mismatches[key] += 1
        return ns

    @staticmethod
    def _position(raw: bytes) -> tuple[float, ...]:
        from rclpy.serialization import deserialize_message
        from sensor_msgs.msg import JointState

        return tuple(deserialize_message(raw, JointState).position)

    def add_plant(self, ns: int, x: Sequence[float], *, arrival: bool = True) -> None:
        """A plant state (PlantNode.on_state hook, or one row of a ~/state_batch)."""
        vals = tuple(x)
        old = self._plant_values.get(ns)
        if old is None:
            self._plant_values[ns] = vals
            self._raw["plant"][ns] = b""
        else:
            self.duplicates["plant"] += 1
            if old != vals:
                self.mismatches["plant"] += 1
        if arrival:
            self._plant_arrival(ns)

    def _on_batch(self, msg) -> None:
        width = msg.layout.dim[1].size
        data = msg.data
        n = msg.layout.dim[0].size
        stamps = [int(data[i * width]) * 1_000_000_000 + int(data[i * width + 1]) for i in range(n)]
        if self.realtime and self.first_wall is None and n:
            # real time: the first row was published (its stamp) before the batch's last one
            self.first_wall = time.monotonic() - max(0, stamps[-1] - stamps[0]) / 1e9
        for i, ns in enumerate(stamps):
            self.add_plant(ns, data[i * width + 3:(i + 1) * width], arrival=i == n - 1)

    def _on_plant(self, raw: bytes) -> None:
        ns = self._store("plant", raw)
        self._plant_arrival(ns)

    def _plant_arrival(self, ns: int) -> None:
        now = time.monotonic()
        if self.first_wall is None:
            self.first_wall = now
        if self.step_wall is None and ns > 0:
            self.step_wall, self.step_stamp = now, ns
        self.last_wall, self.last_stamp = now, ns

    def _on_ctrl(self, raw: bytes) -> None:
        self._store("controller", raw)

    def add_ctrl(self, ns: int, values: Sequence[float]) -> None:
        """A controller state (ControllerNode.on_state hook, or one row of its ~/state_batch)."""
        vals = tuple(values)
        old = self._ctrl_values.get(ns)
        if old is None:
            self._ctrl_values[ns] = vals
            self._raw["controller"][ns] = b""
        else:
            self.duplicates["controller"] += 1
            if old != vals:
                self.mismatches["controller"] += 1

    def _on_ctrl_batch(self, msg) -> None:
        width = msg.layout.dim[1].size
        if self._ctrl_names is None:
            self._ctrl_names = msg.layout.dim[1].label.split(",")[2:]
        data = msg.data
        for i in range(msg.layout.dim[0].size):
            row = data[i * width:(i + 1) * width]
            self.add_ctrl(int(row[0]) * 1_000_000_000 + int(row[1]), row[2:])

    @property
    def plant(self) -> dict[int, bytes]:
        """Plant samples received so far, by stamp [ns] (raw bytes; ``b""`` if fed in-process)."""
        return self._raw["plant"]

    @property
    def ctrl(self) -> dict[int, bytes]:
        """Controller samples received so far, by stamp [ns] (as :attr:`plant`)."""
        return self._raw["controller"]

    def samples(self, key: str) -> tuple[list[str] | None, dict[int, tuple[float, ...]]]:
        """(names, {stamp: position}) of one stream, deserialized."""
        from rclpy.serialization import deserialize_message
        from sensor_msgs.msg import JointState

        if key not in self._cache:
            names = None
            vals: dict[int, tuple[float, ...]] = {}
            if key == "plant" and self._plant_values:
                self._cache[key] = (None, dict(self._plant_values))
                return self._cache[key]
            if key == "controller" and self._ctrl_values:
                self._cache[key] = (self._ctrl_names, dict(self._ctrl_values))
                return self._cache[key]
            for ns, raw in self._raw[key].items():
                m = deserialize_message(raw, JointState)
                names = names or list(m.name)
                vals[ns] = tuple(m.position)
            self._cache[key] = (names, vals)
        return self._cache[key]

    def poll_ready(self) -> bool:
        """Start-gate token: subscribe /clock once both subscriptions are matched; drop it again
        once the plant is stepping (it would only cost a wake-up per step)."""
        plant_ok = self._plant_sub is None or self._plant_sub.get_publisher_count() > 0
        ctrl_ok = self._ctrl_sub is None or self._ctrl_sub.get_publisher_count() > 0
        if self._clock_sub is None and not self._clock_done and plant_ok and ctrl_ok:
            from rclpy.qos import QoSProfile, ReliabilityPolicy
            from rosgraph_msgs.msg import Clock

            self._clock_sub = self.node.create_subscription(
                Clock, _ns_topic(self.namespace, "clock"), lambda m: None,
                QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT), raw=True)
        elif self._clock_sub is not None and self.step_wall is not None:
            self.node.destroy_subscription(self._clock_sub)
            self._clock_sub = None
            self._clock_done = True
        return self._clock_sub is not None or self._clock_done

    def complete(self, n_steps: int, dt_ns: int) -> bool:
        """Whether both streams hold ``n_steps`` samples, including the last step's stamp."""
        last = (n_steps - 1) * dt_ns
        return (len(self.plant) >= n_steps and len(self.ctrl) >= n_steps
                and last in self.plant and last in self.ctrl)

