# Copyright 2026 escvs_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Scenario batches that draw plant parameters (initial states included) over a region.

The distributions are checked with Kolmogorov-Smirnov tests on many draws of the real
batch builder (fixed seeds): uniform rotations by their angle, whose density on SO(3) is
(1 - cos a) / pi on [0, pi]; the annulus by its radius (r^2 uniform); boxes and balls.
Each test also shows that it can fail: the same statistic rejects a wrong sampler.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy import stats

from escvs_ros.errors import ConfigError
from escvs_ros.offline.sim import Experiment
from escvs_ros.tuning.objective import experiment_for
from escvs_ros.tuning.region import uniform_quaternion
from escvs_ros.tuning.scenarios import ScenarioSpec, build_scenarios, load_spec, spec_from_mapping, write_scenario_file
from escvs_ros.verify.runs import coordinates

REPO = Path(__file__).resolve().parent.parent
CFG = {s: str(REPO / "config" / f"{s}.yaml") for s in ("quad", "satellite", "unicycle")}
N = 3000


def _batch(system: str, doc: dict, count: int = N):
    exp = Experiment.from_files(CFG[system])
    spec = spec_from_mapping({"count": count, "method": "random", "include_nominal": False, "seed": 3, **doc})
    return exp, build_scenarios(spec, exp.plant_cls, exp.plant_values, float(exp.plant().objective()))


def _angle_cdf(a: np.ndarray) -> np.ndarray:
    """CDF of the rotation angle of a uniform rotation: integral of (1 - cos a)/pi."""
    return (a - np.sin(a)) / math.pi


@pytest.mark.parametrize("method", ["random", "lhs"])
def test_uniform_rotations_have_the_haar_angle_distribution(method):
    exp = Experiment.from_files(CFG["satellite"])
    spec = spec_from_mapping({"count": N, "method": method, "include_nominal": False, "seed": 11,
                              "region": {"q0": {"rotation": "uniform"}}})
    scs = build_scenarios(spec, exp.plant_cls, exp.plant_values, 1.0)
    values = exp.plant_cls.SCHEMA.resolve(exp.plant_values)
    q = np.array([sc.plant["q0"] for sc in scs])
    assert np.allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-12)
    ang = np.radians([coordinates("satellite", {**values, **sc.plant})["angle_deg"] for sc in scs])
    assert stats.kstest(ang, _angle_cdf).pvalue > 0.01
    # the axis is uniform on the sphere: its z component uniform on [-1, 1]
    el = np.radians([coordinates("satellite", {**values, **sc.plant})["axis_elevation_deg"] for sc in scs])
    assert stats.kstest(np.sin(el), stats.uniform(-1, 2).cdf).pvalue > 0.01
    # each scenario's noise is relative to its own J0 (J at the drawn attitude)
    for sc in scs[:20]:
        assert sc.J0 == pytest.approx(float(exp.plant_cls({**exp.plant_values, **sc.plant}).objective()))
        assert sc.noise_std == pytest.approx(sc.noise_std_rel * sc.J0)


def test_the_angle_test_rejects_a_non_uniform_rotation_sampler():
    rng = np.random.default_rng(0)
    # a normalised uniform cube is a classic wrong sampler (too many rotations near the diagonals)
    bad = rng.uniform(-1, 1, (N, 4))
    bad /= np.linalg.norm(bad, axis=1)[:, None]
    ang = 2 * np.arccos(np.minimum(1.0, np.abs(bad[:, 3])))
    assert stats.kstest(ang, _angle_cdf).pvalue < 0.01
    good = np.array([uniform_quaternion(*u) for u in rng.random((N, 3))])
    assert stats.kstest(2 * np.arccos(np.minimum(1.0, np.abs(good[:, 3]))), _angle_cdf).pvalue > 0.01


def test_annulus_is_uniform_in_area_around_the_target_with_any_heading():
    exp, scs = _batch("unicycle", {"region": {"position0": {"annulus": [0.5, 10.0], "about": "target"},
                                              "heading0": {"range": [-math.pi, math.pi]}}})
    target = np.array(exp.plant_values["target"])
    r = np.array([np.hypot(*(np.array(sc.plant["position0"]) - target)) for sc in scs])
    assert r.min() >= 0.5 - 1e-12 and r.max() <= 10.0 + 1e-12
    assert stats.kstest(r, lambda x: (x ** 2 - 0.25) / (100.0 - 0.25)).pvalue > 0.01
    # uniform in radius is not uniform in area: the test rejects it
    assert stats.kstest(r, stats.uniform(0.5, 9.5).cdf).pvalue < 0.01
    ang = np.array([math.atan2(*(np.array(sc.plant["position0"]) - target)[::-1]) for sc in scs])
    assert stats.kstest(ang, stats.uniform(-math.pi, 2 * math.pi).cdf).pvalue > 0.01
    h = np.array([sc.plant["heading0"] for sc in scs])
    assert isinstance(scs[0].plant["heading0"], float)
    assert stats.kstest(h, stats.uniform(-math.pi, 2 * math.pi).cdf).pvalue > 0.01


def test_euler_box_per_element_and_rate_ball():
    box = [[-2.6, 2.6], [-1.3, 1.3], [-0.5, 0.1]]
    _, scs = _batch("quad", {"region": {"euler0": {"range": box}, "omega0": {"ball": 0.5}}})
    e = np.array([sc.plant["euler0"] for sc in scs])
    for j, (lo, hi) in enumerate(box):
        assert e[:, j].min() >= lo and e[:, j].max() <= hi
        assert stats.kstest(e[:, j], stats.uniform(lo, hi - lo).cdf).pvalue > 0.01
    w = np.array([sc.plant["omega0"] for sc in scs])
    r = np.linalg.norm(w, axis=1)
    assert r.max() <= 0.5
    assert stats.kstest(r, lambda x: (x / 0.5) ** 3).pvalue > 0.01          # uniform in the ball
    assert stats.kstest(w[:, 2] / r, stats.uniform(-1, 2).cdf).pvalue > 0.01   # isotropic
    # the rest of the batch is drawn as before: default +-30 % on inertia and k_r
    f = np.array([sc.factors["inertia"] for sc in scs])
    assert f.min() >= 0.7 and f.max() <= 1.3


def test_without_region_the_batch_and_its_description_are_unchanged():
    exp = Experiment.from_files(CFG["quad"])
    spec = ScenarioSpec(count=5)
    assert "region" not in spec.describe()        # studies made before keep their signature
    scs = build_scenarios(spec, exp.plant_cls, exp.plant_values, 2.0)
    assert all(sc.region == {} and sc.J0 is None for sc in scs)
    assert all(sc.noise_std == pytest.approx(sc.noise_std_rel * 2.0) for sc in scs)
    # adding a region does not change the perturbation columns' meaning, only adds values
    with_r = build_scenarios(spec_from_mapping({"count": 5, "region": {"omega0": {"ball": 0.1}}}),
                             exp.plant_cls, exp.plant_values, 2.0)
    assert set(with_r[1].plant) == set(scs[1].plant) | {"omega0"}


def test_scenario_file_reruns_the_drawn_initial_state(tmp_path):
    exp, scs = _batch("satellite", {"region": {"q0": {"rotation": "uniform"}, "omega0": {"ball": 0.05}}}, count=3)
    sc = scs[1]
    f = write_scenario_file(tmp_path / "s.yaml", sc, exp.plant_cls.NODE_NAME, 2.0, "uniform", tool="test")
    doc = yaml.safe_load(f.read_text())
    assert doc["satellite_sim"]["ros__parameters"]["q0"] == sc.plant["q0"]
    rerun = Experiment.from_files([CFG["satellite"], f])
    direct = experiment_for(exp, {}, sc, 2.0, "uniform")
    assert rerun.plant().x.tolist() == direct.plant().x.tolist()
    assert rerun.noise == direct.noise and rerun.delay_s == direct.delay_s


def test_shipped_region_files_are_scenario_files_for_escvs_tune():
    for system in ("quad", "satellite", "unicycle"):
        spec = load_spec(REPO / "config" / "regions" / f"{system}.yaml")
        assert spec.region
        exp = Experiment.from_files(CFG[system])
        scs = build_scenarios(spec, exp.plant_cls, exp.plant_values, 1.0)
        assert len(scs) == spec.count
        Experiment.from_files(CFG[system]).with_overrides(plant=scs[-1].plant).plant()   # valid plant values


BAD = [
    ({"region": {"q0": {"rotation": "euler"}}}, "satellite", "q0"),
    ({"region": {"q0": {"spin": 1}}}, "satellite", "q0"),
    ({"region": {"omega0": {"ball": -1}}}, "satellite", "omega0"),
    ({"region": {"omega0": {"ball": 1, "about": "target"}}}, "satellite", "omega0"),
    ({"region": {"position0": {"annulus": [3, 1]}}}, "unicycle", "position0"),
    ({"region": {"position0": {"annulus": [0.5, 1], "about": "nowhere"}}}, "unicycle", "position0"),
    ({"region": {"heading0": {"annulus": [0.5, 1]}}}, "unicycle", "heading0"),
    ({"region": {"omega0": {"rotation": "uniform"}}}, "satellite", "omega0"),
    ({"region": {"euler0": {"range": [[0, 1], [0, 1]]}}}, "quad", "euler0"),
    ({"region": {"euler0": {"range": [1, 0]}}}, "quad", "euler0"),
    ({"region": {"no_such": {"range": [0, 1]}}}, "quad", "no_such"),
    ({"region": {"inertia": {"range": [0.5, 1]}}, "perturb": {"inertia": 0.3}}, "quad", "inertia"),
    ({"region": {"euler0": {"ball": 0.1}}, "method": "grid"}, "quad", "method"),
    ({"region": []}, "quad", "region"),
]


@pytest.mark.parametrize("doc,system,key", BAD)
def test_bad_region_entries_are_refused_with_one_line_naming_the_key(doc, system, key):
    exp = Experiment.from_files(CFG[system])
    with pytest.raises(ConfigError) as ei:
        spec = spec_from_mapping({"count": 2, **doc})
        build_scenarios(spec, exp.plant_cls, exp.plant_values, 1.0)
    msg = str(ei.value)
    assert "\n" not in msg and key in msg, msg
    assert ei.value.parameter == key
