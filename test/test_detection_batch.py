"""to_batch checks a frame's detections at once: it must accept, refuse and name exactly what
validating them one by one does (hypothesis, derandomized; no master)."""
import os

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from where_pkg.config import read_yaml
from where_pkg.detections import Detection, to_batch, validate_detection
from where_pkg.layout import layout_from_dict

from conftest import CONFIG

LAYOUT = layout_from_dict(read_yaml(os.path.join(CONFIG, "paper.yaml"), "layout"))
NUMBERS = st.one_of(st.floats(-5.0, 5.0), st.integers(-3, 640), st.booleans(),
                    st.sampled_from([float("nan"), float("inf"), -float("inf"), 0.0, -1.0,
                                     np.float32(1.5), "1.0", None]))


@st.composite
def detection(draw):
    position = draw(st.one_of(st.tuples(st.floats(-2, 2), st.floats(-2, 2), st.floats(0.5, 6)),
                              st.lists(NUMBERS, min_size=2, max_size=4).map(tuple)))
    roi = draw(st.one_of(st.tuples(st.floats(0, 300), st.floats(0, 200), st.floats(1, 100),
                                   st.floats(1, 200)),
                         st.lists(NUMBERS, min_size=3, max_size=5).map(tuple)))
    sensor = draw(st.sampled_from(list(LAYOUT.sensor_ids) + ["nobody"]))
    return Detection(sensor, draw(st.sampled_from(["k1", "k2"])), position, roi)


def one_by_one(detections):
    """The reference: every detection validated, then the arrays built."""
    for det in detections:
        validate_detection(det, LAYOUT)
    n = len(detections)
    return (np.array([LAYOUT.index[d.sensor] for d in detections], dtype=np.intp),
            np.array([d.position for d in detections], dtype=float).reshape(n, 3),
            np.array([d.roi for d in detections], dtype=float).reshape(n, 4))


def outcome(call):
    try:
        return call()
    except Exception as err:   # noqa: BLE001 (the kind and message are what is compared)
        return type(err), str(err)


@settings(max_examples=400, derandomize=True, deadline=None)
@given(st.lists(detection(), max_size=6))
def test_a_frame_checked_at_once_is_refused_or_taken_as_one_by_one(detections):
    expected = outcome(lambda: one_by_one(detections))

    def batched():
        batch = to_batch(detections, LAYOUT)
        return batch.sensor, batch.optical, batch.roi

    got = outcome(batched)
    if isinstance(expected[0], type):
        assert got == expected
    else:
        assert not isinstance(got[0], type), got
        for mine, theirs in zip(got, expected):
            np.testing.assert_array_equal(mine, theirs)
