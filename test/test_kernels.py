"""The compiled kernels (numba) against the numpy reference they replace: each kernel on
random layouts and inputs (hypothesis), and whole streams fused both ways."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from where_pkg.fusion import Fuser
from where_pkg.fusion.where import existence, kernels
from where_pkg.fusion.where.calibration import _medians_by_key
from where_pkg.fusion.where.errors import ErrorModel
from where_pkg.fusion.where.rule import WhereRule
from where_pkg.fusion.where.visibility import SensorViews
from where_pkg.layout import layout_from_dict

from test_where_learning import simulated

pytest.importorskip("numba")

PROPERTY = settings(max_examples=60, derandomize=True, deadline=None)
#: The kernels do each operation of their reference in the same order; the normal CDF is
#: the one place they differ (math.erfc against scipy's ndtr), by a few ulps.
TOLERANCE = dict(rtol=1e-12, atol=1e-14)


@pytest.fixture(autouse=True)
def restore_choice():
    yield
    kernels.use("compiled")


def both(call):
    """``call()`` with the numpy reference, then with the compiled kernels."""
    kernels.use("numpy")
    reference = call()
    kernels.use("compiled")
    assert kernels.name() == "compiled"
    return reference, call()


@st.composite
def layouts(draw):
    """2-6 sensors anywhere in a 10 m square, any yaw, tilted up to 30 degrees down."""
    count = draw(st.integers(2, 6))
    sensors = {}
    for k in range(count):
        sensors[f"s{k}"] = {
            "position": [draw(st.floats(-5, 5)), draw(st.floats(-5, 5)),
                         draw(st.floats(0.5, 3.0))],
            "orientation": [0.0, draw(st.floats(0, 30)), draw(st.floats(-180, 180))]}
    return layout_from_dict({"sensors": sensors})


@st.composite
def view_inputs(draw):
    layout = draw(layouts())
    seed = draw(st.integers(0, 2 ** 31))
    count = draw(st.integers(0, 40))
    rng = np.random.default_rng(seed)
    views = SensorViews(layout, draw(st.floats(0.0, 0.3)), draw(st.floats(0.0, 0.2)),
                        np.radians(draw(st.floats(0.0, 3.0))))
    points = rng.uniform([-7, -7, 0.0], [7, 7, 2.0], (count, 3))
    sensors = rng.integers(0, len(layout.sensor_ids), count)
    sigma = rng.uniform(0.0, 0.5, count)
    return views, points, sensors, sigma, rng


@PROPERTY
@given(view_inputs(), st.one_of(st.none(), st.floats(-0.5, 0.5)), st.booleans())
def test_view_probability_matches_numpy(inputs, margin, vertical):
    views, points, sensors, sigma, _ = inputs
    reference, fast = both(lambda: views.probability(points, sensors, sigma, margin,
                                                     vertical))
    np.testing.assert_allclose(fast, reference, **TOLERANCE)


@PROPERTY
@given(view_inputs(), st.integers(0, 30), st.floats(0.0, 1.0))
def test_clearance_matches_numpy(inputs, hiders, depth):
    views, points, sensors, _, rng = inputs
    xy = rng.uniform(-7, 7, (hiders, 2))
    sensor_of = rng.integers(0, len(views.sensor_xy), hiders)
    reference, fast = both(lambda: views.clearance(points, sensors, xy, sensor_of, depth))
    np.testing.assert_array_equal(fast, reference)


@st.composite
def pair_inputs(draw):
    """A rule on a random layout with a learnt-looking error model, a frame of reports and
    random pairs of them from different sensors."""
    layout = draw(layouts())
    rng = np.random.default_rng(draw(st.integers(0, 2 ** 31)))
    count, pairs = draw(st.integers(0, 40)), draw(st.integers(0, 60))
    rule = WhereRule(layout)
    errors: ErrorModel = rule.errors
    n_units = len(layout.sensor_ids)
    errors.inflation = 1.0 + rng.uniform(0, 2, (n_units, n_units))
    errors.tail_share = rng.uniform(0.002, 0.3, n_units)
    errors.tail_variance = rng.uniform(0.01, 0.25, n_units)
    points = rng.uniform([-7, -7, 0.0], [7, 7, 2.0], (count, 3))
    sensors = rng.integers(0, n_units, count)
    sxx, syy = rng.uniform(0.0, 0.25, (2, count)) + 1e-4
    cov = np.stack([sxx, rng.uniform(-0.9, 0.9, count) * np.sqrt(sxx * syy), syy])
    i, j = rng.integers(0, max(count, 1), (2, pairs if count else 0))
    keep = sensors[i] != sensors[j]
    return rule, points, cov, sensors, i[keep], j[keep]


@PROPERTY
@given(pair_inputs())
def test_pair_costs_match_numpy(inputs):
    rule, points, cov, sensors, i, j = inputs
    reference, fast = both(lambda: rule._robust_d2(i, j, points[:, :2], cov, sensors))
    np.testing.assert_allclose(fast, reference, **TOLERANCE)
    reference, fast = both(lambda: rule._view_evidence(i, j, points, cov, sensors))
    np.testing.assert_allclose(fast, reference, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("name, overrides", [
    ("paper_crowd.yaml", {}),
    ("ring6_crowd.yaml", {"position_noise": 0.15, "false_positive_rate": 0.05}),
])
def test_a_stream_fuses_alike_both_ways(name, overrides):
    """Every frame of a 20 s stream: the same people, kept detections and positions."""
    layout, frames = simulated(name, duration=20.0, **overrides)

    def run():
        fuser = Fuser(layout.with_fusion("where"))
        return [fuser.fuse(frame.detections) for frame in frames]

    reference, fast = both(run)
    for frame, (want, got) in enumerate(zip(reference, fast)):
        assert [(h.kept.sensor, h.kept.name) for h in got] == \
            [(h.kept.sensor, h.kept.name) for h in want], f"frame {frame}"
        np.testing.assert_allclose([h.position for h in got], [h.position for h in want],
                                   rtol=0, atol=1e-9, err_msg=f"frame {frame}")


@PROPERTY
@given(pair_inputs(), st.integers(1, 12), st.floats(0.0, 30.0))
def test_groups_apart_matches_numpy(inputs, groups, gate):
    """Random groups (reports of distinct units about a centre) close together in a 3 m
    square, a random association memory and gate."""
    rule, _, _, _, _, _ = inputs
    n_units = len(rule.sensor_xy)
    rng = np.random.default_rng(groups * 7919 + int(gate * 100))
    centres = rng.uniform(0, 3, (groups, 2))
    labels, sensors = [], []
    for g in range(groups):
        units = rng.choice(n_units, rng.integers(1, min(n_units, 3) + 1), replace=False)
        labels += [g] * len(units)
        sensors += units.tolist()
    labels, sensors = np.array(labels), np.array(sensors)
    points = np.column_stack([centres[labels] + rng.normal(0, 0.3, (len(labels), 2)),
                              rng.uniform(0.5, 1.5, len(labels))])
    sxx, syy = rng.uniform(0.001, 0.1, (2, len(labels)))
    cov = np.stack([sxx, rng.uniform(-0.9, 0.9, len(labels)) * np.sqrt(sxx * syy), syy])
    pairs = rng.integers(0, len(labels), (2, 3 * len(labels)))
    remembered = {(int(x), int(y)): float(rng.uniform(0, 1)) for x, y in pairs.T if x < y}
    rule.gate = gate
    rule.existence.looked[:] = rng.uniform(0, 40, n_units)
    reference, fast = both(lambda: rule._groups_apart(labels, points, cov, sensors,
                                                      remembered))
    for want, got in zip(reference[:2], fast[:2]):
        np.testing.assert_array_equal(got, want)
    np.testing.assert_allclose(fast[2], reference[2], rtol=1e-9, atol=1e-9)


@PROPERTY
@given(st.integers(0, 200), st.integers(17, 60), st.floats(1.0, 8.0), st.booleans())
def test_within_reach_matches_numpy(points, units, far, tree):
    """Above DENSE_UNITS units, the (point, unit) pairs within a unit's far range: the
    compiled loop, every distance in numpy, and the k-d tree (``tree``) alike."""
    rng = np.random.default_rng(points * 100 + units)
    sensors = {f"s{k}": {"position": [float(x), float(y), 1.5], "orientation": [0, 0, 0],
                         "range": [0.5, far]}
               for k, (x, y) in enumerate(rng.uniform(0, 30, (units, 2)))}
    rule = WhereRule(layout_from_dict({"sensors": sensors}))
    floor = np.column_stack([rng.uniform(-5, 35, (points, 2)), np.ones(points)])
    dense = existence.DENSE_PAIRS
    existence.DENSE_PAIRS = 0 if tree else dense
    try:
        reference, fast = both(lambda: rule.existence._within_reach(floor))
    finally:
        existence.DENSE_PAIRS = dense
    for want, got in zip(reference, fast):
        np.testing.assert_array_equal(got, want)


@PROPERTY
@given(st.lists(st.tuples(st.integers(0, 6), st.floats(0, 10)), min_size=1, max_size=60))
def test_medians_by_key_are_numpys_medians(entries):
    """The offsets' robust scale: each sensor pair's median residual, all pairs in one sort."""
    key = np.array([k for k, _ in entries])
    value = np.array([v for _, v in entries])
    want = np.array([np.median(value[key == k]) for k in key])
    np.testing.assert_array_equal(_medians_by_key(key, value), want)
