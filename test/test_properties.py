"""Properties of every rule on random frames (hypothesis): counts, partition, order, sensors."""
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from where_pkg.detections import Detection
from where_pkg.fusion import Fuser
from where_pkg.layout import layout_from_dict, load_layout

from conftest import CONFIG, METHODS

LAYOUT = load_layout(f"{CONFIG}/paper.yaml")
FUSERS = {m: LAYOUT.with_fusion(m) for m in METHODS}

coordinate = st.floats(0.0, 1.0, allow_nan=False)
raw_detection = st.tuples(st.sampled_from(LAYOUT.sensor_ids),
                          st.floats(0.5, 4.5), st.floats(-2.5, 2.5), st.floats(0.6, 1.6),
                          st.integers(0, 600), st.integers(1, 200), st.integers(1, 480))


@st.composite
def frames(draw, max_size=14):
    raw = draw(st.lists(raw_detection, max_size=max_size))
    counters, detections = {}, []
    for sensor, x, y, z, u, w, h in raw:
        counters[sensor] = counters.get(sensor, 0) + 1
        optical = LAYOUT.geometry(sensor).to_optical(np.array([x, y, z]))
        detections.append(Detection(sensor, f"p{counters[sensor]:02d}", tuple(optical),
                                    (float(u), 0.0, float(w), float(h))))
    return detections


def fused(method, detections, rejected=None):
    fuser = Fuser(FUSERS[method])
    humans = fuser.fuse(detections)
    if rejected is not None:
        rejected.extend(fuser.rejected)
    return humans


def key(det):
    return (det.sensor, det.name)


@settings(max_examples=150, deadline=None)
@given(frames(), st.sampled_from(METHODS))
def test_every_detection_kept_merged_or_rejected_exactly_once(detections, method):
    rejected = []
    humans = fused(method, detections, rejected)
    listed = [key(d) for h in humans for d in (h.kept, *h.merged)] + [key(d) for d in rejected]
    assert sorted(listed) == sorted(key(d) for d in detections)
    assert len(humans) <= len(detections)
    assert (len(humans) == 0) == (len(detections) == 0)


@settings(max_examples=150, deadline=None)
@given(frames(), st.sampled_from(("paper", "where")))
def test_one_sensor_never_merged_with_itself(detections, method):
    for human in fused(method, detections):
        sensors = [d.sensor for d in (human.kept, *human.merged)]
        assert len(sensors) == len(set(sensors))


@settings(max_examples=150, deadline=None)
@given(frames(), st.sampled_from(METHODS), st.randoms(use_true_random=False))
def test_result_does_not_depend_on_detection_order(detections, method, rng):
    shuffled = list(detections)
    rng.shuffle(shuffled)

    def groups(humans):
        return sorted((key(h.kept), tuple(sorted(map(key, h.merged)))) for h in humans)

    assert groups(fused(method, detections)) == groups(fused(method, shuffled))


def test_a_report_between_two_alike_joins_the_same_one_in_any_order():
    # Found by the property above: id4's report could be one person with either of id3's
    # two identical reports (sensor frames below), and which one it joined followed the
    # order of arrival.
    alike = [Detection("id1", f"p0{k}", (0.5, 0.0, 1.0), (0.0, 0.0, 1.0, 1.0))
             for k in (1, 2, 3, 4, 6, 7)]
    detections = alike + [
        Detection("id1", "p05", (1.5, 0.0, 0.5), (0.0, 0.0, 1.0, 1.0)),
        Detection("id3", "p01", (-1.5, 0.0, 4.0), (2.0, 0.0, 1.0, 1.0)),
        Detection("id3", "p02", (-1.5, 0.0, 4.0), (2.0, 0.0, 1.0, 1.0)),
        Detection("id4", "p01", (1.5, 0.0, 3.5), (2.0, 0.0, 1.0, 1.0))]

    def groups(humans):
        return sorted((key(h.kept), tuple(sorted(map(key, h.merged)))) for h in humans)
    first = groups(fused("where", detections))
    assert [g for g in first if g[1]] == [(("id3", "p01"), (("id4", "p01"),))]
    assert groups(fused("where", detections[::-1])) == first
    assert groups(fused("where", detections[-1:] + detections[:-1])) == first


@settings(max_examples=100, deadline=None)
@given(frames(), st.sampled_from(METHODS))
def test_kept_detection_has_the_biggest_roi_of_its_group(detections, method):
    for human in fused(method, detections):
        assert all(human.kept.roi_size >= d.roi_size for d in human.merged)


def _where_with(**options):
    data = LAYOUT.to_dict()
    data["fusion"] = {"method": "where", "where": options}
    return layout_from_dict(data)


@settings(max_examples=60, deadline=None)
@given(frames(max_size=90))
def test_where_chunked_solution_equals_dense(detections):
    # Large frames are split into independent chunks; that must not change the result.
    def groups(layout):
        return sorted((key(h.kept), tuple(sorted(map(key, h.merged))))
                      for h in Fuser(layout).fuse(detections))

    assert groups(_where_with(chunk_size=2)) == groups(_where_with(chunk_size=10_000))
