"""``where`` on reports that are not people: false detections the other units, looking,
contradict, and reports of one person gone astray (jumps). Simulated units whose errors the
layout does not state; each case against the same frames with the judgement off."""
from __future__ import annotations

import numpy as np
import pytest

from where_pkg.detections import Detection
from where_pkg.fusion import Fuser
from where_pkg.fusion.where.existence import ExistenceModel, visible_share
from where_pkg.fusion.where.visibility import BODY_WIDTH, SensorViews
from where_pkg.layout import layout_from_dict

from test_rules import centre_reporting, seen
from test_where_learning import learnt, simulated


def truth_errors(fuser, frames):
    """Per frame: fused count less the people some unit saw; and how many of the reports
    judged false were a person's (truth) and how many were false."""
    errors, real, false = [], 0, 0
    for frame in frames:
        humans = fuser.fuse(frame.detections)
        errors.append(len(humans) - sum(1 for p in frame.people if p.seen_by))
        for det in fuser.rejected:
            if frame.sources.get((det.sensor, det.name)) is None:
                false += 1
            else:
                real += 1
    return np.array(errors), real, false


def fuser_for(layout, **options):
    data = layout.with_fusion("where").to_dict()
    data["fusion"]["where"] = options
    return Fuser(layout_from_dict(data))


def test_false_reports_in_plain_view_of_other_units_are_dropped():
    # Six wall units around a room; each reports 0.1 false people a frame, living about
    # ten frames each, anywhere in its view.
    layout, frames = simulated("ring6_crowd.yaml", false_positive_rate=0.1, duration=10.0)
    errors_off, _, _ = truth_errors(fuser_for(layout, reject_false=False), frames)
    fuser = fuser_for(layout)
    errors, real, false = truth_errors(fuser, frames)
    ghosts = sum(1 for f in frames for d in f.detections
                 if f.sources.get((d.sensor, d.name)) is None)
    print(f"exact {np.mean(errors == 0):.3f} (off {np.mean(errors_off == 0):.3f}); "
          f"rejected {false} false of {ghosts}, {real} real")
    # Most false reports live a few frames and many lie where no witness looks (outside the
    # room, behind someone); until the repeat-miss rates are learnt (tens of seconds), two
    # absences or more are needed.
    assert false >= 0.2 * ghosts
    assert real <= 0.05 * false
    assert np.mean(errors == 0) >= np.mean(errors_off == 0) + 0.03
    report = fuser.report()
    assert all(v["witness"] for v in report.values()), report
    assert sum(v["rejected"] for v in report.values()) == real + false


def test_nobody_real_is_dropped_when_units_only_miss():
    # 30 % of people missed by each unit every frame: absences that are misses, not false
    # reports. The learnt miss rates must explain them.
    layout, frames = simulated("ring6_crowd.yaml", miss_rate=0.3, duration=10.0)
    fuser = fuser_for(layout)
    _, real, _ = truth_errors(fuser, frames)
    reports = sum(len(f.detections) for f in frames)
    rates = {sid: v["detection_rate"] for sid, v in fuser.report().items()}
    # 0.7 is what the units report of the people they see; the prior (0.9, worth 30 people)
    # still weighs after 10 s, and more for the units that see fewer people.
    assert all(0.55 < r < 0.85 for r in rates.values()), rates
    assert real <= 0.001 * reports, (real, reports)


def test_reports_that_jump_stay_with_their_person():
    # 5 % of reports thrown 0.5 m (sigma per axis): skeleton jumps, wrong boxes.
    layout, frames = simulated("ring6_crowd.yaml", outlier_rate=0.05, outlier_noise=0.5,
                               duration=10.0)
    fuser_off, errors_off = learnt(layout, frames, reject_false=False)
    fuser, errors = learnt(layout, frames)
    held = sum(v["held_jumps"] for v in fuser.report().values())
    print(f"exact {np.mean(errors == 0):.3f} (off {np.mean(errors_off == 0):.3f}), held {held}")
    assert held > 0
    assert np.mean(errors > 0) <= 0.5 * np.mean(errors_off > 0)


def test_a_report_that_jumped_away_and_stays_there_is_held_while_it_stays(paper_layout):
    # One person in the overlap of id1 and id2 for 30 frames; then id1's skeleton jumps
    # 1 m to where id2 cannot see, beyond the gate, and stays there 4 frames before it comes
    # back (a KinectMultiTrack skeleton stayed two frames). Only the jump frame moves it
    # 0.3 m or more. On 065fe6b the last three were a second person.
    fuser = Fuser(centre_reporting(paper_layout, "where"))
    counts = []
    for t in range(40):
        centre = np.array([3.6 + 0.01 * t, 0.1, 1.0])
        a = centre.copy()
        if 30 <= t < 34:
            a[1] += 1.0 + 0.02 * (t - 30)
        counts.append(len(fuser.fuse([seen(paper_layout, "id1", "p", a),
                                      seen(paper_layout, "id2", "q", centre)])))
    assert counts == [1] * 40
    assert fuser.report()["id1"]["held_jumps"] == 4


def test_a_lone_report_where_no_unit_has_learnt_its_rate_is_kept():
    # One frame, nothing learnt: a report no other unit confirms is a person.
    layout, frames = simulated("paper_crowd.yaml", duration=1.0)
    fuser = fuser_for(layout)
    frame = frames[0]
    lone = Detection(layout.sensor_ids[0], "extra", (0.0, 0.0, 2.0), (300.0, 100.0, 40.0, 200.0))
    humans = fuser.fuse([*frame.detections, lone])
    assert fuser.rejected == []
    assert any(h.kept.name == "extra" or any(d.name == "extra" for d in h.merged)
               for h in humans)


@pytest.mark.parametrize("told", [False, True])
def test_a_unit_that_goes_silent_is_no_witness(told):
    # id2 is cut off after 5 s (its frames stop: a dead link, a crashed node). Its learnt
    # rate must not turn the people only it confirmed (the paper layout: most people seen
    # by two units) into false reports. A live fusion says which units delivered frames
    # (``present``); offline, a unit with no report has no frame. (test_multihost caught it:
    # /where 6 % right while a link was cut.)
    layout, frames = simulated("paper_crowd.yaml", duration=10.0)
    fuser = fuser_for(layout)
    cut = len(frames) // 2
    others = [s for s in layout.sensor_ids if s != "id2"]
    right = []
    for k, frame in enumerate(frames):
        if k == cut:
            assert fuser.report()["id2"]["witness"]     # what it says would count
        detections = [d for d in frame.detections if k < cut or d.sensor != "id2"]
        humans = fuser.fuse(detections, others if (told and k >= cut) else None)
        if k >= cut:
            seen = sum(1 for p in frame.people if set(p.seen_by) - {"id2"})
            right.append(len(humans) == seen)
    assert np.mean(right) >= 0.95, np.mean(right)


def test_one_persons_reports_beyond_the_gate_are_one_when_the_others_saw_nobody_else():
    # Every report 0.1 m off (sigma per axis, the layout says 0.05): pairs of one person's
    # reports often fall beyond the gate. Where the other units, looking, reported nobody
    # else, two people would mean that each of them missed one: they are one person.
    layout, frames = simulated("ring6_crowd.yaml", position_noise=0.1, lateral_noise=0.0,
                               duration=10.0)
    _, errors_off = learnt(layout, frames, reject_false=False)
    _, errors = learnt(layout, frames)
    warm = slice(60, None)            # witnesses are learnt in the first two seconds
    over_off, over = np.mean(errors_off[warm] > 0), np.mean(errors[warm] > 0)
    print(f"duplicates in {over:.3f} of the frames (off {over_off:.3f}); "
          f"too few in {np.mean(errors[warm] < 0):.3f}")
    assert over <= over_off / 3
    assert np.mean(errors[warm] < 0) <= 0.02


def test_one_persons_reports_beyond_the_gate_are_one_before_any_unit_is_a_witness():
    # The first two seconds of the same stream (other seeds): the error model has not yet
    # learnt that the units err twice what the prior says, and no unit's detection rate is
    # measured. Counted at the prior rate, the units' absences already tell one person
    # kept twice from two people.
    over = over_off = 0
    for seed in (3, 4, 5, 6):
        layout, frames = simulated("ring6_crowd.yaml", seed=seed, position_noise=0.1,
                                   lateral_noise=0.0, duration=2.0)
        over += int(np.sum(learnt(layout, frames)[1] > 0))
        over_off += int(np.sum(learnt(layout, frames, reject_false=False)[1] > 0))
    print(f"frames with a duplicate: {over} (judging off: {over_off})")
    assert over <= 0.45 * over_off


def test_two_people_in_line_between_facing_units_stay_two_with_witnesses():
    # As test_rules' case, 0.7-1.3 m apart (issue 12: 1.2 m apart in a live /where), once
    # every unit is a witness: each hides the other from the unit behind them, so neither
    # unit's absence of the other is a miss.
    layout, frames = simulated("paper_crowd.yaml", duration=10.0)
    fuser = fuser_for(layout)
    for frame in frames:
        fuser.fuse(frame.detections)
    assert all(v["witness"] for v in fuser.report().values())
    for step in range(60):
        gap = 1.0 + 0.3 * np.sin(step / 10)
        pair = [seen_from(layout, "id1", "q01", [2.5 - gap / 2, 1.5, 1.0]),
                seen_from(layout, "id3", "q02", [2.5 + gap / 2, 1.5, 1.0])]
        assert len(fuser.fuse(pair, layout.sensor_ids)) == 2, step


def seen_from(layout, sensor, name, psn):
    """``sensor``'s report of a person centred at psn point ``psn`` (as calibrated)."""
    geo = layout.geometry(sensor)
    return Detection(sensor, name, tuple(geo.to_optical(np.asarray(psn, dtype=float))),
                     (300.0, 100.0, 60.0, 200.0))


def test_a_place_partly_hidden_is_seen_as_far_as_it_shows(paper_layout):
    # id1 at (0, 1.5) looks along +x. Someone at (2.5, 1.5) hides what stands straight
    # behind them from it; a place beside that line is hidden less the farther aside it
    # is, and not at all where the two are a body width apart across the line of sight.
    views = SensorViews(paper_layout, 0.1, 0.05, np.radians(1.0))
    existence = ExistenceModel(views, 300)
    hider = np.array([[2.5, 1.5, 1.0]])
    aside = np.array([0.0, 0.15, 0.35, 0.45, 0.6, 0.8])
    places = np.column_stack([np.full(len(aside), 3.0), 1.5 + aside, np.ones(len(aside))])
    sigma = np.full(len(aside), 0.05)
    unhidden = existence.clear_view(places, sigma, np.zeros((0, 3)))[:, 0]
    shown = existence.clear_view(places, sigma, hider)[:, 0]
    assert (unhidden > 0.5).all()
    share = shown / unhidden
    print("share seen:", np.round(share, 3))
    assert share[0] == share[1] == 0.0              # half or more of the body covered
    assert 0.0 < share[2] < share[3] < 1.0           # partly: the more aside, the more seen
    assert share[4] == share[5] == 1.0               # a body width apart: wholly seen
    # Apart across id1's line of sight to the place, at the hider.
    sight = places[:, :2] - views.sensor_xy[0]
    across = np.abs(np.cross(sight / np.linalg.norm(sight, axis=1)[:, None],
                             hider[0, :2] - views.sensor_xy[0]))
    assert across[4] >= BODY_WIDTH
    assert np.allclose(share, visible_share(across))
