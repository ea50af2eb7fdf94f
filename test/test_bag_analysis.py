# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""escvs_ros.analysis.bag_analysis and escvs-analyze on synthetic bags (rosbags only, no ROS processes).

The bags are written with rosbags in the layout ``ros2 bag record`` (Jazzy) produces: storage
file ``<bag>_0.mcap`` / ``<bag>_0.db3``, metadata version 9 with ``ros_distro: jazzy``, offered QoS
as DDS reports it; optionally two files and zstd-compressed MCAP chunks. Their content is an
offline run (escvs_ros.offline.sim.simulate) stamped with the simulation time, so the metrics from the
bag must equal escvs-sim's exactly.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from support.bags import SIM_KEYS, run_info_of, run_streams, sim_metrics, typestore, write_bag

from escvs_ros.analysis import bag_analysis as ba
from escvs_ros.offline.sim import Experiment, simulate

REPO = Path(__file__).resolve().parent.parent
QUAD = REPO / "config" / "quad.yaml"
SAT = REPO / "config" / "satellite.yaml"


@pytest.fixture(scope="module")
def quad_run():
    exp = Experiment.from_files([QUAD], duration_s=3.0, delay_s=0.02, noise_std=1e-4, seed=3)
    return exp, simulate(exp)


@pytest.fixture(scope="module")
def sat_run():
    exp = Experiment.from_files([SAT], duration_s=2.0)
    return exp, simulate(exp)


def _assert_same_metrics(bag_m: dict, sim_m: dict) -> None:
    for k in SIM_KEYS:
        assert bag_m[k] == sim_m[k], f"{k}: bag {bag_m[k]!r} != sim {sim_m[k]!r}"


@pytest.mark.parametrize("storage,compress,split", [
    ("mcap", False, False), ("mcap", True, False), ("mcap", True, True),
    ("sqlite3", False, False), ("sqlite3", False, True)])
def test_ros2_bag_record_layout_gives_escvs_sim_metrics(tmp_path, quad_run, storage, compress, split):
    exp, res = quad_run
    bag = write_bag(tmp_path / "rosbag2_2026_01_01-00_00_00", run_streams(res, duplicates_at_start=3),
                    storage=storage, compress=compress, split=split, run_info=run_info_of(exp, [QUAD]))
    meta = ba.read_metadata(bag)
    assert meta["version"] == 9 and meta["ros_distro"] == "jazzy"
    assert len(meta["relative_file_paths"]) == (2 if split else 1)
    assert meta["relative_file_paths"][0].endswith("_0." + ("mcap" if storage == "mcap" else "db3"))

    run = ba.analyze_bag(bag)
    m = run.metrics
    _assert_same_metrics(m, sim_metrics(res))
    assert m["experiment"] == exp.describe()
    # bag-only figures: delay from J_true vs J_delayed, noise from J vs J_delayed, lockstep rates
    assert m["measured_delay_s"] == pytest.approx(0.02, abs=1e-12)
    assert m["measured_noise_std"] == pytest.approx(1e-4, rel=0.05)
    assert m["controller_rate_hz"] == pytest.approx(1000.0)
    assert m["controller_period_jitter_p99_s"] == pytest.approx(0.0, abs=1e-12)
    assert m["J_rate_hz"] == pytest.approx(1000.0)
    assert all(v == 0 for v in m["missing_samples"].values())
    assert m["bag"]["duplicates"]["/J_true"] == 3          # lockstep re-sends at t = 0 are dropped
    assert m["bag"]["roles"]["clean_J"] == "/J_true"
    # columns on the J_true grid, plot_run-compatible
    cols = run.columns()
    assert np.array_equal(cols["t"], res.t) and np.array_equal(cols["J"], res.J)
    assert np.array_equal(cols["uhat"], res.uhat)
    assert np.array_equal(cols["J_measured"], res.J_measured)
    for i, n in enumerate(res.state_names):
        assert np.array_equal(cols[n], res.x[:, i])


def test_namespaced_topics_and_axis_none(tmp_path, sat_run):
    exp, res = sat_run
    bag = write_bag(tmp_path / "sat", run_streams(res, namespace="/robot1", with_odom=False),
                    run_info=run_info_of(exp, [SAT]))
    run = ba.analyze_bag(bag)
    assert run.system == "satellite"
    assert run.roles.J_true == "/robot1/J_true"
    assert run.roles.plant_state == "/robot1/satellite_sim/state"
    _assert_same_metrics(run.metrics, sim_metrics(res))
    assert set(run.metrics["command_peak"]) == {"torque.x", "torque.y", "torque.z"}


def test_without_run_description_metrics_still_equal(tmp_path, quad_run):
    exp, res = quad_run
    bag = write_bag(tmp_path / "plain", run_streams(res))
    run = ba.analyze_bag(bag)
    m = run.metrics
    assert run.experiment is None and m["completed"] is None
    for k in ("J0", "t_10pct_s", "t_1pct_s", "J_tail_mean", "J_tail_max", "J_final", "duration_s",
              "uhat_peak", "command_peak", "final_state", "samples", "system"):
        assert m[k] == sim_metrics(res)[k], k
    assert any("no run description" in n for n in m["bag"]["notes"])


def test_fast_decoders_match_typestore(tmp_path, quad_run):
    """Every column of the numpy CDR decoders equals rosbags' deserialize_cdr field by field."""
    from rosbags.highlevel import AnyReader

    exp, res = quad_run
    bag = write_bag(tmp_path / "dec", run_streams(res), storage="mcap", compress=True)
    topics = ba.read_topics(bag)
    ts = typestore()
    with AnyReader([bag], default_typestore=ts) as r:
        for c in r.connections:
            td = topics[c.topic]
            rows = []
            for _, t, raw in r.messages([c]):
                flat: dict = {}
                ba._flatten(r.deserialize(raw, c.msgtype), "", flat)
                rows.append((t, flat))
            assert len(rows) == td.n
            assert np.array_equal([t for t, _ in rows], td.log_ns)
            for k in rows[0][1]:
                ref = np.array([f[k] for _, f in rows], dtype=float)
                assert np.array_equal(ref, td.cols[k].astype(float), equal_nan=True), (c.topic, k)


def test_joint_state_layout_changes_and_irregular_messages(tmp_path):
    """Names changing mid-stream, a frame_id change, and a big-endian message all decode."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    ts = typestore()
    JS = ts.types["sensor_msgs/msg/JointState"]
    H = ts.types["std_msgs/msg/Header"]
    T = ts.types["builtin_interfaces/msg/Time"]
    msgs = []
    for k in range(30):
        names = ["a", "b"] if k < 10 else (["a", "b", "c"] if k < 20 else ["x", "y"])
        frame = "f" if k != 25 else "longer_frame"
        m = JS(header=H(stamp=T(sec=k, nanosec=7), frame_id=frame), name=names,
               position=np.arange(len(names), dtype=float) + k, velocity=np.full(len(names), -1.0 * k),
               effort=np.zeros(0))
        raw = ts.serialize_cdr(m, "sensor_msgs/msg/JointState", little_endian=(k != 27))
        msgs.append((k * 1_000_000_000, raw, m))
    p = tmp_path / "js"
    with Writer(p, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        c = w.add_connection("/s", "sensor_msgs/msg/JointState", typestore=ts)
        for t, raw, _ in msgs:
            w.write(c, t, raw)
    td = ba.read_topics(p)["/s"]
    assert td.n == 30
    for i, (_t, _, m) in enumerate(msgs):
        assert td.stamp_ns[i] == m.header.stamp.sec * 1_000_000_000 + 7
        for j, nm in enumerate(m.name):
            assert td.cols[f"position.{nm}"][i] == m.position[j]
            assert td.cols[f"velocity.{nm}"][i] == m.velocity[j]
        for nm in {"a", "b", "c", "x", "y"} - set(m.name):
            assert math.isnan(td.cols[f"position.{nm}"][i])


def test_repair_truncated_mcap_and_uncommitted_sqlite(tmp_path, quad_run):
    """A bag without metadata.yaml and with a truncated MCAP tail is rebuilt from its chunks."""
    exp, res = quad_run
    bag = write_bag(tmp_path / "cut", run_streams(res), storage="mcap", ros2_layout=False)
    f = bag / "cut.mcap"
    data = f.read_bytes()
    # cut the file inside a chunk record, drop the metadata (like a SIGKILL)
    f.write_bytes(data[:int(len(data) * 0.7)])
    (bag / "metadata.yaml").unlink()
    with pytest.raises(ba.BagError, match="repair"):
        ba.analyze_bag(bag)
    rep = ba.repair_bag(bag)
    assert rep.status == "repaired" and rep.messages > 0
    assert (bag / "cut.mcap.damaged").exists()
    td = ba.read_topics(bag)
    n = td["/J_true"].n
    assert 0 < n < res.t.size
    assert np.array_equal(td["/J_true"].cols["data"], res.J[:n])      # a prefix, exactly
    assert ba.repair_bag(bag).status == "complete"                    # idempotent


def test_analyze_cli_several_bags_overlay_csv(tmp_path, quad_run):
    from escvs_ros.cli.analyze import main

    exp, res = quad_run
    exp2 = exp.with_overrides(delay_s=0.0)
    res2 = simulate(exp2)
    b1 = write_bag(tmp_path / "bags" / "d002", run_streams(res), run_info=run_info_of(exp, [QUAD]))
    b2 = write_bag(tmp_path / "bags" / "d0", run_streams(res2), storage="sqlite3",
                   run_info=run_info_of(exp2, [QUAD]))
    out = tmp_path / "out"
    assert main([str(tmp_path / "bags"), "--out", str(out), "--csv", "--quiet"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["differing"] == ["delay_s"]
    assert (out / "J_overlay.png").stat().st_size > 10_000
    for b, r in ((b1, res), (b2, res2)):
        m = json.loads((out / b.name / "metrics.json").read_text())
        assert m["J_tail_mean"] == sim_metrics(r)["J_tail_mean"]
        assert (out / b.name / "quadcopter_panels.png").exists()
        assert (out / b.name / "quadcopter_J.png").exists()
        csv = (out / b.name / "csv" / "J_true.csv").read_text().splitlines()
        assert csv[0] == "t,data" and len(csv) == r.t.size + 1
        head = (out / b.name / "csv" / "escvs_controller_state.csv").read_text().splitlines()[0].split(",")
        assert head[:3] == ["t", "stamp_t", "position.J_used"]
    assert "| d0 |" in (out / "summary.md").read_text()


def test_analyze_cli_errors(tmp_path):
    from escvs_ros.cli.analyze import main

    assert main([str(tmp_path / "missing"), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    (tmp_path / "empty").mkdir()
    assert main([str(tmp_path / "empty"), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    assert main([str(tmp_path)]) == 2                      # --out missing


def test_loop_latency_matches_each_output_to_the_plant_sample_whose_j_it_used():
    """The age of the J each output used: matched by exact value to the latest plant sample not
    after the output; repeated J values pick the latest; unmatched outputs (noise) are left out."""
    from escvs_ros.analysis.runs import loop_latency

    plant_ns = np.arange(0, 10_000_000, 1_000_000, dtype=np.int64)          # 1 kHz, 10 samples
    plant_j = np.array([5.0, 4.0, 3.0, 3.0, 2.0, 1.5, 1.0, 0.5, 0.25, 0.125])
    # outputs 300 us after each sample, using that sample's J; one output with a noisy J
    ctrl_ns = plant_ns + 300_000
    ctrl_j = plant_j.copy()
    ctrl_j[5] += 1e-9
    lat = loop_latency(plant_ns, plant_j, ctrl_ns, ctrl_j)
    assert lat["matched"] == 9 and lat["outputs"] == 10
    assert lat["p50_s"] == pytest.approx(300e-6) and lat["max_s"] == pytest.approx(300e-6)
    # a timer-triggered controller that used J one sample late: age 1.3 ms
    lat2 = loop_latency(plant_ns, plant_j, ctrl_ns[1:], plant_j[:-1])
    # J = 3.0 appears at samples 2 and 3: the output after sample 3 (using 3.0) is 0.3 ms old
    assert lat2["max_s"] == pytest.approx(1.3e-3) and lat2["matched"] == 9
    assert sorted(round(x * 1e6) for x in [lat2["p50_s"]]) == [1300]
    # lockstep: outputs stamped with their J's own step -> 0
    assert loop_latency(plant_ns, plant_j, plant_ns, plant_j)["max_s"] == 0.0
    # a controller whose first J arrived late: its outputs before it (flag 16, J_used the law's
    # placeholder 0.0) used no J; left out with the flags, counted as unmatched without them
    late_ns = np.concatenate([plant_ns[:6] + 100_000, plant_ns[6:] + 300_000])
    late_j = np.concatenate([np.zeros(6), plant_j[6:]])
    flags = np.array([16.0] * 6 + [0.0] * 4)
    assert loop_latency(plant_ns, plant_j, late_ns, late_j)["unmatched"] == 5     # 1 in the settling window
    lat3 = loop_latency(plant_ns, plant_j, late_ns, late_j, flags)
    assert (lat3["matched"], lat3["unmatched"], lat3["no_j"], lat3["outputs"]) == (4, 0, 6, 4)


def test_plant_times_of_samples_time_a_dropout_by_the_plant_stamps_not_a_starved_reception():
    """A 1 kHz J forwarded by an injector with a 0.5 s dropout (samples 1000-1499 not published),
    received 0.4 ms after each plant stamp, except that the recorder was starved from 0.9 s to
    1.2 s, into the dropout: samples 900-999 are all received at 1.2 s. By reception times the
    dropout reads 0.3 s (after a 0.3 s gap that is the starved spell); by the plant's stamps 0.5 s,
    and nothing else. A non-finite sample (an outlier) gets its reception time less the median
    lag; a stream with noise (no value matches) gives None."""
    from escvs_ros.analysis.fault_episodes import stream_gaps
    from escvs_ros.analysis.runs import plant_times_of_samples

    n = 3000
    plant_ns = np.arange(n, dtype=np.int64) * 1_000_000
    plant_j = 1.0 + np.exp(-np.arange(n) / 700.0)          # distinct values
    keep = np.r_[0:1000, 1500:n]
    recv = plant_ns[keep] + 400_000
    recv[900:1000] = 1_200_000_000                          # the starved spell
    vals = plant_j[keep].copy()
    vals[2000] = np.nan
    gaps_recv = stream_gaps(recv / 1e9, min_gap_s=0.05, gap_factor=10.0)
    src = plant_times_of_samples(plant_ns, plant_j, recv, vals)
    gaps_src = stream_gaps(src / 1e9, min_gap_s=0.05, gap_factor=10.0)
    assert [(round(a, 3), round(d, 3)) for a, d in gaps_recv] == [(0.899, 0.301), (1.2, 0.3)]    # too short
    assert [(round(a, 3), round(d, 3)) for a, d in gaps_src] == [(0.999, 0.501)]
    assert src[2000] == recv[2000] - 400_000                # unmatched: reception less the median lag
    assert plant_times_of_samples(plant_ns, plant_j, recv, vals + 1e-9) is None


def test_analyze_averaged_overlay_failure_is_an_error_with_its_cause(tmp_path, quad_run, monkeypatch, capsys):
    """escvs-analyze's averaged overlay raising: an error line with the cause and exit 4, the
    metrics and summary still written (it was swallowed into a note before)."""
    import escvs_ros.offline.averaging as averaging
    from escvs_ros.cli.analyze import EXIT_OUTPUT, main

    def broken(exp, t_eval):
        raise RuntimeError("planted failure of the averaged system")

    monkeypatch.setattr(averaging, "simulate_averaged", broken)
    exp, res = quad_run
    bag = write_bag(tmp_path / "bags" / "avg", run_streams(res), run_info=run_info_of(exp, [QUAD]))
    out = tmp_path / "out"
    assert main([str(bag), "--out", str(out), "--quiet"]) == EXIT_OUTPUT
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"escvs-analyze: error: {bag}: averaged prediction failed: RuntimeError: "
                   "planted failure of the averaged system"], err
    m = json.loads((out / "avg" / "metrics.json").read_text())
    assert m["output_errors"] == ["averaged prediction failed: RuntimeError: planted failure of the averaged system"]
    assert (out / "avg" / "quadcopter_J.png").exists() and (out / "summary.md").exists()
    # without a config the overlay does not apply: a note, not an error
    bag2 = write_bag(tmp_path / "bags2" / "noinfo", run_streams(res))
    avg, note = ba.averaged_prediction(ba.analyze_bag(bag2))
    assert avg is None and "config of the run unknown" in note


def test_failed_run_bag_is_failed_and_diverged_in_every_output(tmp_path):
    """A run its plant stopped (singularity): metrics.json and summary.md say failed and diverged,
    with the metrics of the part before the failure (as escvs-sim's) and relative figures."""
    from escvs_ros.cli.analyze import main
    from escvs_ros.core.metrics import TAIL_FRACTION

    cfg = tmp_path / "spin.yaml"
    cfg.write_text(QUAD.read_text().replace("omega0: [0.0, 0.0, 0.0]", "omega0: [0.0, 20.0, 0.0]"))
    exp = Experiment.from_files([cfg], duration_s=5.0)
    res = simulate(exp)
    assert not res.completed
    bag = write_bag(tmp_path / "bags" / "spin", run_streams(res), run_info=run_info_of(exp, [cfg]))
    (bag / "escvs_run_end.json").write_text(json.dumps({"completed": False, "plant_error": res.error}))
    out = tmp_path / "out"
    assert main([str(bag), "--out", str(out), "--quiet", "--no-plots"]) == 0
    m = json.loads((out / "spin" / "metrics.json").read_text())
    sim = res.metrics()
    assert m["completed"] is False and m["diverged"] is True
    assert m["failed_at_s"] == sim["failed_at_s"] == float(res.t[-1])
    assert m["metrics_span_s"] == sim["metrics_span_s"] == [0.0, float(res.t[-1])]
    tail = res.J[res.t >= (1 - TAIL_FRACTION) * float(res.t[-1]) - 1e-12]
    assert m["J_tail_mean"] == sim["J_tail_mean"] == pytest.approx(float(np.mean(tail)), rel=1e-12)
    table = (out / "summary.md").read_text()
    head = [c.strip() for c in table.splitlines()[2].split("|")[1:-1]]
    row = dict(zip(head, [c.strip() for c in table.splitlines()[4].split("|")[1:-1]]))
    assert row["diverged"] == "yes" and row["completed"] == "no"
    assert row["metrics_span"] == f"0-{res.t[-1]:.4g} s (failed at {res.t[-1]:.4g} s)"
    assert row["J_tail_mean/J0"] == f"{m['J_tail_mean'] / m['J0']:.4g}"
    assert row["J_final/J0"] == f"{m['J_final'] / m['J0']:.4g}"
