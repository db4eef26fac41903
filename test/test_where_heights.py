"""``where``'s band of the heights a unit reports its people at (fusion/where/heights.py):
a lone newcomer far off it is likely false. Pure core, no ROS."""
from __future__ import annotations

import numpy as np
import pytest

from where_pkg.fusion import Fuser
from where_pkg.fusion.where.heights import LEAST_HEIGHTS, LEAST_SPREAD, Heights
from where_pkg.layout import layout_from_dict

from test_rules import seen

#: Two parallel units 3 m apart, looking along x: their views overlap from about 3 m out;
#: near A only A sees.
TWO = {"sensors": {
    sid: {"position": [0.0, y, 1.0], "orientation": [0, 0, 0], "fov": [57.0, 43.0],
          "range": [0.5, 6.0], "image_size": [640, 480], "measurement": {"point": "centre"}}
    for sid, y in (("a", 0.0), ("b", 3.0))}, "fusion": {"method": "where"}}
#: Boxes wholly inside the image (a box its top or bottom cuts says less of a height).
WHOLE, CUT_BELOW = (300, 60, 60, 300), (300, 200, 60, 280)


def test_the_band_is_learnt_from_joined_reports_and_shrugs_off_wrong_ones():
    rng = np.random.default_rng(1)
    heights = Heights(2)
    z = np.where(rng.random(400) < 0.1, rng.uniform(0.0, 2.0, 400),
                 rng.normal(1.0, 0.04, 400))
    heights.learn(np.zeros(LEAST_HEIGHTS - 1, dtype=np.intp), z[:LEAST_HEIGHTS - 1])
    assert heights.band(0) is None                       # too few yet
    assert heights.log_ratio(np.array([0]), np.array([3.0]), *([np.ones(1, bool)] * 2)) == 0
    heights.learn(np.zeros(400 - LEAST_HEIGHTS + 1, dtype=np.intp), z[LEAST_HEIGHTS - 1:])
    centre, spread = heights.band(0)
    assert centre == pytest.approx(1.0, abs=0.02) and 0.03 < spread < 0.07
    assert heights.band(1) is None                       # unit 1 taught nothing


@pytest.mark.parametrize("height, low, high, against", [
    (1.0, True, True, False),       # in the band: no evidence
    (1.6, True, True, True),        # far above
    (0.4, True, True, True),        # far below
    (1.6, True, False, False),      # above, but its box's bottom is cut: it is centred high
    (0.4, False, True, False),      # below, but its box's top is cut
])
def test_a_height_far_off_the_band_counts_against_on_the_side_its_box_measures(
        height, low, high, against):
    heights = Heights(1)
    heights.learn(np.zeros(200, dtype=np.intp), np.random.default_rng(2).normal(1.0, 0.05, 200))
    ratio = heights.log_ratio(np.array([0]), np.array([height]), np.array([low]),
                              np.array([high]))[0]
    assert ratio <= 0.0
    assert (ratio < -3.0) if against else (ratio == 0.0)


def test_a_unit_that_reports_floor_points_has_the_least_spread():
    heights = Heights(1)
    heights.learn(np.zeros(100, dtype=np.intp), np.zeros(100))
    assert heights.band(0) == (0.0, LEAST_SPREAD)
    both = [np.ones(1, dtype=bool)] * 2
    assert heights.log_ratio(np.zeros(1, dtype=np.intp), np.zeros(1), *both) == 0


def frames_with(extra, frames=40, learn_frames=150, roi=WHOLE):
    """Fuse: a person both units see (heights scattered 4 cm about 1.0 m) for
    ``learn_frames``, then that person and, each frame t, A's report ``extra(t)`` (a psn
    point, or None) 1.5 m in front of A, where B does not look. Returns (frames in which A's
    extra report was judged false, the fuser)."""
    layout = layout_from_dict(TWO)
    fuser = Fuser(layout)
    rng = np.random.default_rng(3)
    rejected = []
    for t in range(learn_frames + frames):
        z = 1.0 + rng.normal(0.0, 0.04)
        dets = [seen(layout, "a", "p1", (4.5, 1.5 + rng.normal(0.0, 0.02), z), WHOLE),
                seen(layout, "b", "q1", (4.5, 1.5 + rng.normal(0.0, 0.02), z), WHOLE)]
        point = extra(t - learn_frames) if t >= learn_frames else None
        if point is not None:
            dets.append(seen(layout, "a", "x", point, roi))
        fuser.fuse(dets)
        if any(d.name == "x" for d in fuser.rejected):
            rejected.append(t - learn_frames)
    return rejected, fuser


def test_a_newcomer_at_a_height_no_person_of_its_unit_has_is_judged_false():
    rejected, fuser = frames_with(lambda t: (1.5, 0.0, 2.6) if t < 5 else None)
    assert 0 in rejected
    assert fuser.report()["a"]["height_m"] == pytest.approx(1.0, abs=0.02)
    assert fuser.report()["b"]["height_spread_m"] < 0.08


def test_a_newcomer_at_a_persons_height_is_kept():
    rejected, _ = frames_with(lambda t: (1.5, 0.0, 1.05))
    assert rejected == []


def test_a_newcomer_whose_box_is_cut_below_is_not_judged_by_being_high():
    rejected, _ = frames_with(lambda t: (1.5, 0.0, 2.6) if t < 5 else None, roi=CUT_BELOW)
    assert rejected == []


def test_a_person_seen_by_one_unit_who_falls_is_kept():
    # Walked in at a person's height, lay down on the floor a second later.
    rejected, _ = frames_with(lambda t: (1.5, 0.0, 1.0 if t < 30 else 0.2), frames=60)
    assert rejected == []
