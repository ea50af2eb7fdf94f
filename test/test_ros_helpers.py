# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""In-process checks of the rclpy helpers (no second process): wrench axes, descriptors,
declare_schema (unknown keys, empty arrays, validation) and the validated parameter callback."""

from __future__ import annotations

import math

import pytest
import rclpy
from geometry_msgs.msg import Vector3, Wrench
from rclpy.context import Context
from rclpy.node import Node
from rclpy.parameter import Parameter

from escvs_ros.errors import ConfigError
from escvs_ros.ros.node_params import add_validated_param_callback, declare_schema, descriptor_for
from escvs_ros.ros.wrench import AxisReader, AxisWriter, get_axis, set_axis
from escvs_ros.schemas.injector import NOISE_SCHEMA
from escvs_ros.schemas.params import ParamSpec, Schema

SCHEMA = Schema(node="helper_test", specs=(
    ParamSpec("gain", "double", None, "a gain [1/s]", min=0.0, dynamic=True),
    ParamSpec("fixed", "double", 1.0, "fixed value [m]"),
    ParamSpec("vec", "double_array", [], "vector", allow_empty=True, dynamic=True),
    ParamSpec("count", "integer", 3, "count", min=1, max=10),
))


@pytest.fixture
def ctx():
    c = Context()
    rclpy.init(context=c)
    yield c
    rclpy.try_shutdown(context=c)


def make_node(ctx, tmp_path, yaml_text: str) -> Node:
    f = tmp_path / "p.yaml"
    f.write_text(yaml_text)
    return Node("helper_test", context=ctx, cli_args=["--ros-args", "--params-file", str(f)])


def test_wrench_axes():
    w = Wrench()
    AxisWriter(["torque.x", "none", "force.z"]).write(w, [1.0, 2.0, 3.0])
    assert (w.torque.x, w.force.z, w.force.x, w.torque.z) == (1.0, 3.0, 0.0, 0.0)
    assert AxisReader(["force.z", "none", "torque.x"]).read(w) == [3.0, 0.0, 1.0]
    set_axis(w, "torque.y", 5.0)
    assert get_axis(w, "torque.y") == 5.0
    v = Vector3()
    AxisWriter(["torque.z", "torque.x"], "vector3").write(v, [7.0, 8.0])
    assert (v.x, v.y, v.z) == (8.0, 0.0, 7.0)
    with pytest.raises(ConfigError):
        AxisWriter(["force.x"], "vector3")


def test_descriptors():
    d = descriptor_for(NOISE_SCHEMA.spec("std"))
    assert d.floating_point_range[0].from_value == 0.0
    assert math.isinf(d.floating_point_range[0].to_value)
    assert not d.read_only and "fixed after start-up" in d.additional_constraints
    d = descriptor_for(NOISE_SCHEMA.spec("seed"))
    assert d.integer_range[0].from_value == 0 and d.integer_range[0].to_value == 2 ** 63 - 1
    assert descriptor_for(NOISE_SCHEMA.spec("distribution")).floating_point_range == []


def test_declare_schema_unknown_empty_array_and_runtime(ctx, tmp_path):
    node = make_node(ctx, tmp_path, "helper_test:\n  ros__parameters:\n"
                     "    gain: 2.0\n    vec: []\n    typo: 1.0\n")
    try:
        vals = declare_schema(node, SCHEMA)
        assert vals == {"gain": 2.0, "fixed": 1.0, "vec": [], "count": 3}
        assert node.get_parameter("vec").type_ == Parameter.Type.DOUBLE_ARRAY
        applied = []

        def cross(v):
            if len(v["vec"]) == 2:
                raise ConfigError("vec must not have 2 entries")
            return len(v["vec"])

        add_validated_param_callback(node, SCHEMA, applied.append, cross, values=vals)
        r = node.set_parameters_atomically([Parameter("gain", value=3.0),
                                            Parameter("vec", value=[1.0])])
        assert r.successful and applied[-1].changed == {"gain", "vec"} and applied[-1].checked == 1
        r = node.set_parameters_atomically([Parameter("gain", value=4.0),
                                            Parameter("vec", value=[1.0, 2.0])])
        assert not r.successful and "2 entries" in r.reason
        assert node.get_parameter("gain").value == 3.0 and len(applied) == 1
        r = node.set_parameters([Parameter("fixed", value=2.0)])[0]
        assert not r.successful and "run time" in r.reason
        assert node.set_parameters([Parameter("fixed", value=1.0)])[0].successful
        assert node.set_parameters([Parameter("use_sim_time", value=True)])[0].successful
        assert len(applied) == 1
    finally:
        node.destroy_node()


@pytest.mark.parametrize("text, words", [
    ("    fixed: 1.0\n", ["'helper_test.gain'", "required"]),
    ("    gain: 2\n", ["'helper_test.gain'", "integer"]),
    ("    gain: 1.0\n    count: 11\n", ["'helper_test.count'", "11", "maximum"]),
])
def test_declare_schema_errors(ctx, tmp_path, text, words):
    node = make_node(ctx, tmp_path, "helper_test:\n  ros__parameters:\n" + text)
    try:
        with pytest.raises(ConfigError) as ei:
            declare_schema(node, SCHEMA)
        for w in words:
            assert w in str(ei.value)
    finally:
        node.destroy_node()
