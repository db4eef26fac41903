"""Each fusion rule on constructed cases: the paper's equations, the baseline, and where."""
import math

import numpy as np
import pytest

from where_pkg.detections import Detection, to_batch
from where_pkg.fusion import RULES, Fuser, FusionRule, build_rule
from where_pkg.fusion.where import WhereOptions
from where_pkg.layout import layout_from_dict
from where_pkg.sensors import DEFAULT_SURFACE_OFFSET

ROI_BIG, ROI_SMALL = (100, 50, 80, 300), (100, 50, 60, 200)


#: Depth detectors that report a person's near surface: this far in front of the centre
#: (what a sensor's ``measurement: {point: surface}`` stands for unless it says).
SURFACE = DEFAULT_SURFACE_OFFSET


def seen(layout, sensor, name, psn, roi=ROI_SMALL, surface=0.0):
    """The detection of a person centred at psn point ``psn`` by ``sensor`` (perfect
    calibration), ``surface`` metres towards the sensor along the floor: 0 for units that
    report the body centre, as the paper's skeleton trackers did."""
    geo = layout.geometry(sensor)
    point = np.asarray(psn, dtype=float)
    ray = point[:2] - geo.position[:2]
    point[:2] -= surface * ray / np.linalg.norm(ray)
    return Detection(sensor, name, tuple(geo.to_optical(point)), roi)


def centre_reporting(layout, method):
    """The layout with ``method``; where is told the units report body centres."""
    data = layout.with_fusion(method).to_dict()
    for body in data["sensors"].values():
        body["measurement"] = {"point": "centre"}
    return layout_from_dict(data)


def gate_only(layout, centres=True):
    """``where`` on ``layout`` (told its units report centres, with ``centres``) without the
    judging of the units' absences (docs/method.md step 7): the gate and its evidence
    alone. Two people whom two units both look at, each reported by one unit only, are one
    person by the absences: the hand-made scenes of the gate's own tests are such."""
    data = (centre_reporting(layout, "where") if centres
            else layout.with_fusion("where")).to_dict()
    data["fusion"]["where"] = {"reject_false": False}
    return layout_from_dict(data)


def fuse(layout, method, detections):
    humans = Fuser(centre_reporting(layout, method)).fuse(detections)
    return sorted((h.kept.sensor, h.kept.name, tuple(sorted((d.sensor, d.name) for d in h.merged)))
                  for h in humans)


# -- the paper's angle (eqs. 1-3) -----------------------------------------------------------
def test_top_view_angle_is_the_papers_formula(paper_layout):
    # tan(theta_i^n) = (O k^n - |x_i|) / |z_i| for the symmetric pair: O k^1 = 1.5 m.
    geo = paper_layout.geometry("id1")
    for lateral, depth in [(0.0, 3.0), (0.7, 2.0), (1.2, 4.0)]:
        expected = math.atan((1.5 - lateral) / depth)
        assert geo.top_view_angle(np.array([depth, lateral, 1.0])) == pytest.approx(expected)


@pytest.mark.parametrize("method", ["paper", "where"])
def test_eq1_eq2_people_in_one_view_each_stay_two(paper_layout, method):
    # 0.36 m apart, close to the border: each in one view only (Fig. 7's trap).
    a = seen(paper_layout, "id1", "p01", [2.9, 0.05, 1.0], ROI_BIG)    # id2 cannot see here
    b = seen(paper_layout, "id2", "p01", [2.9, -0.31, 1.0])            # id1 cannot see here
    geo1, geo2 = paper_layout.geometry("id1"), paper_layout.geometry("id2")
    assert geo2.top_view_angle(np.array([2.9, 0.05, 1.0])) <= geo2.half_fov[0]
    assert geo1.top_view_angle(np.array([2.9, -0.31, 1.0])) > geo1.half_fov[0]
    assert len(fuse(paper_layout, method, [a, b])) == 2
    assert len(fuse(paper_layout, "distance", [a, b])) == 1


@pytest.mark.parametrize("method", ["paper", "where", "distance"])
def test_eq3_one_person_in_the_overlap_keeps_bigger_roi(paper_layout, method):
    a = seen(paper_layout, "id1", "p09", [3.8, 0.1, 1.0], ROI_BIG)
    b = seen(paper_layout, "id2", "p04", [3.85, 0.05, 1.0], ROI_SMALL)
    assert fuse(paper_layout, method, [b, a]) == [("id1", "p09", (("id2", "p04"),))]
    bigger_b = seen(paper_layout, "id2", "p04", [3.85, 0.05, 1.0], (0, 0, 100, 400))
    assert fuse(paper_layout, method, [a, bigger_b]) == [("id2", "p04", (("id1", "p09"),))]


def test_eq3_overlap_pairs_one_to_one(paper_layout):
    # Two people in the overlap, both seen by both units: two pairs, never one group.
    people = [[3.9, 0.35, 1.0], [3.9, -0.35, 1.0]]
    dets = [seen(paper_layout, s, f"p{i}", p) for s in ("id1", "id2")
            for i, p in enumerate(people)]
    out = fuse(paper_layout, "paper", dets)
    assert len(out) == 2 and all(len(merged) == 1 for _, _, merged in out)


# -- the paper's distance rule (eqs. 4-5) ---------------------------------------------------
def test_eq4_eq5_facing_pair_within_td_is_one(paper_layout):
    a = seen(paper_layout, "id1", "p01", [2.5, 1.5, 1.0], ROI_BIG)
    b = seen(paper_layout, "id3", "p01", [2.8, 1.4, 1.1])   # 0.33 m off: calibration error
    assert fuse(paper_layout, "paper", [a, b]) == [("id1", "p01", (("id3", "p01"),))]
    far = seen(paper_layout, "id3", "p01", [3.05, 1.5, 1.0])  # 0.55 m > Td
    assert len(fuse(paper_layout, "paper", [a, far])) == 2


def test_eq5_nearest_of_each_sensor_only(paper_layout):
    a = seen(paper_layout, "id1", "p01", [2.5, 1.5, 1.0], ROI_BIG)
    near = seen(paper_layout, "id3", "p01", [2.6, 1.5, 1.0])
    second = seen(paper_layout, "id3", "p02", [2.5, 1.9, 1.0])   # also < Td, but farther
    assert fuse(paper_layout, "paper", [second, a, near]) == sorted(
        [("id1", "p01", (("id3", "p01"),)), ("id3", "p02", ())])
    # The baseline takes both.
    assert len(fuse(paper_layout, "distance", [second, a, near])) == 1


@pytest.mark.parametrize("method", ["paper", "where"])
def test_same_sensor_never_merged(paper_layout, method):
    a = seen(paper_layout, "id1", "p01", [2.5, 1.5, 1.0])
    b = seen(paper_layout, "id1", "p02", [2.5, 1.7, 1.0])
    assert len(fuse(paper_layout, method, [a, b])) == 2
    assert len(fuse(paper_layout, "distance", [a, b])) == 1


def test_distance_baseline_is_transitive_and_strict(paper_layout):
    chain = [seen(paper_layout, s, "p01", [2.0 + 0.4 * i, 1.5, 1.0])
             for i, s in enumerate(["id1", "id3", "id1"])]
    assert len(fuse(paper_layout, "distance", chain)) == 1
    exactly_td = [seen(paper_layout, "id1", "p01", [2.0, 1.5, 1.0]),
                  seen(paper_layout, "id3", "p01", [2.5, 1.5, 1.0])]
    assert len(fuse(paper_layout, "distance", exactly_td)) == 2   # dist < Td, not <=


# -- where ----------------------------------------------------------------------------------
SIDE_BY_SIDE_SENSORS = {"a": {"position": [0.0, 0.25, 1.0], "orientation": [0, 0, 0]},
                        "b": {"position": [0.0, -0.25, 1.0], "orientation": [0, 0, 0]}}
SIDE_BY_SIDE = layout_from_dict({"sensors": SIDE_BY_SIDE_SENSORS})


def test_where_keeps_two_people_in_line_between_facing_units(paper_layout):
    # Each hides the other from the unit behind them, so each unit's absence of the other is
    # explained: a pair 0.3-0.55 m apart on the axis is no lesson for the calibration
    # learning (which would pull the two units together, then merge them).
    fuser = Fuser(centre_reporting(paper_layout, "where"))
    for step in range(300):
        gap = 0.425 + 0.125 * np.sin(step / 10)
        humans = fuser.fuse([seen(paper_layout, "id1", "p01", [2.5 - gap / 2, 1.5, 1.0]),
                             seen(paper_layout, "id3", "p02", [2.5 + gap / 2, 1.5, 1.0])])
        assert len(humans) == 2, step
    assert fuser.rule.report()["id1"]["pairs"] == 0


def test_where_gate_grows_with_range():
    # The same 0.33 m disagreement across the rays: a calibration error at 4 m, two
    # people at 1.5 m, by the gate alone. Judged by the units' absences as well, 1.5 m is
    # one person: both units look clearly at both places, and two people would mean that
    # each missed one.
    def count(depth, layout):
        return len(Fuser(layout).fuse([seen(SIDE_BY_SIDE, "a", "p1", [depth, 0.165, 1.0]),
                                       seen(SIDE_BY_SIDE, "b", "p1", [depth, -0.165, 1.0])]))
    assert count(4.2, gate_only(SIDE_BY_SIDE)) == 1
    assert count(1.5, gate_only(SIDE_BY_SIDE)) == 2
    assert count(1.5, centre_reporting(SIDE_BY_SIDE, "where")) == 1


def test_where_assignment_is_global():
    # Greedy nearest-first would pair a2-b1 (0.2 m) and leave a1, b2 apart: 3 people.
    a1 = seen(SIDE_BY_SIDE, "a", "a1", [3.0, 0.22, 1.0])
    a2 = seen(SIDE_BY_SIDE, "a", "a2", [3.0, -0.2, 1.0])
    b1 = seen(SIDE_BY_SIDE, "b", "b1", [3.0, 0.0, 1.0])
    b2 = seen(SIDE_BY_SIDE, "b", "b2", [3.0, -0.42, 1.0])
    assert fuse(SIDE_BY_SIDE, "where", [a1, a2, b1, b2]) == sorted(
        [("a", "a1", (("b", "b1"),)), ("a", "a2", (("b", "b2"),))])


def test_where_uses_stream_evidence():
    fuser = Fuser(gate_only(SIDE_BY_SIDE, centres=False))
    for _ in range(20):
        assert len(fuser.fuse([seen(SIDE_BY_SIDE, "a", "p1", [2.0, 0.1, 1.0]),
                               seen(SIDE_BY_SIDE, "b", "p7", [2.0, -0.1, 1.0])])) == 1
    apart = [seen(SIDE_BY_SIDE, "a", "p1", [2.0, 0.175, 1.0]),
             seen(SIDE_BY_SIDE, "b", "p7", [2.0, -0.175, 1.0])]
    assert len(Fuser(gate_only(SIDE_BY_SIDE, centres=False)).fuse(apart)) == 2  # at first
    assert len(fuser.fuse(apart)) == 1                                   # after 20 frames


def test_where_partial_view_at_image_border_widens_gate():
    # A box touching the image border shows part of a person: its centre is less sure.
    inside = seen(SIDE_BY_SIDE, "a", "p1", [2.0, 0.16, 1.0])
    lateral = [seen(SIDE_BY_SIDE, "b", "p1", [2.0, -0.16, 1.0], roi)
               for roi in [(200, 50, 60, 200), (0, 50, 40, 200)]]
    assert len(Fuser(gate_only(SIDE_BY_SIDE)).fuse([inside, lateral[0]])) == 2
    assert len(Fuser(gate_only(SIDE_BY_SIDE)).fuse([inside, lateral[1]])) == 1


def test_where_puts_near_surface_detections_back_on_the_body(paper_layout):
    # Facing depth units see opposite sides of one person: their reports are ~0.2 m apart
    # along the line between them, plus calibration error. Units that declare it are moved
    # back onto the body.
    a = seen(paper_layout, "id1", "p01", [2.5, 1.5, 1.0], ROI_BIG, surface=SURFACE)
    b = seen(paper_layout, "id3", "p01", [2.65, 1.6, 1.0], surface=SURFACE)
    data = paper_layout.with_fusion("where").to_dict()
    for body in data["sensors"].values():
        body["measurement"] = {"point": "surface"}
    assert len(Fuser(layout_from_dict(data)).fuse([a, b])) == 1
    # Told the units report centres, the same 0.45 m looks like two people.
    assert len(fuse(paper_layout, "where", [a, b])) == 2


def test_empty_frame_for_every_method(paper_layout):
    for method in ("paper", "where", "distance"):
        assert fuse(paper_layout, method, []) == []


def test_every_listed_rule_follows_the_rule_interface(paper_layout):
    assert list(RULES) == ["where", "paper", "distance"]
    with pytest.raises(TypeError):
        RULES["mine"] = RULES["where"]          # the registry is a listing, not a hook
    for name, spec in RULES.items():
        rule = build_rule(paper_layout.with_fusion(name))
        assert isinstance(rule, FusionRule) and isinstance(rule, spec.rule)
        result = rule.fuse(to_batch([], paper_layout))
        assert result.owner.shape == (0,)
        assert isinstance(rule.report(), dict)
        rule.reset()
        assert spec.parse_options({}, f"fusion.{name}") == spec.options()


def test_the_fusion_block_is_parsed_once_and_kept_typed(paper_layout):
    data = paper_layout.with_fusion("paper").to_dict()
    data["fusion"]["where"] = {"gate": 0.9, "calibration_error": {"rotation": 2}}
    layout = layout_from_dict(data)
    where = layout.fusion.options["where"]
    assert isinstance(where, WhereOptions)
    assert (where.gate, where.calibration_error.rotation) == (0.9, 2.0)
    assert layout.fusion.rule_options() == RULES["paper"].options()
    kept = layout.with_fusion("where")
    assert kept.fusion.rule_options() is where            # not parsed again
    assert layout_from_dict(kept.to_dict()).fusion == kept.fusion
    with pytest.raises(ValueError,
                       match=r"fusion.where: unknown key.*'gat'.*did you mean 'gate'\?"):
        layout_from_dict({**data, "fusion": {"where": {"gat": 0.9}}})
