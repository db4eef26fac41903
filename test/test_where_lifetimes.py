"""``where``'s prior that a lone report is false, learnt from how long a unit's lone tracks
live (fusion/where/lifetimes.py): pure core, no ROS."""
from __future__ import annotations

import math

import numpy as np

from where_pkg.fusion.where.lifetimes import YOUNG_FRAMES, Lifetimes

PRIOR = 0.005
PRIOR_ODDS = math.log((1.0 - PRIOR) / PRIOR)


def feed(lifetimes, frames):
    """Each frame a list of (key, unit, joined); returns each frame's odds by key."""
    out = []
    for reports in frames:
        keys = [r[0] for r in reports]
        odds, _ = lifetimes.update(keys, np.array([r[1] for r in reports], dtype=np.intp),
                                   np.array([r[2] for r in reports], dtype=bool))
        out.append(dict(zip(keys, odds.tolist())))
    return out


def stream(frames, ghost_every, ghost_life):
    """Two units that both see people who stay, a new one every 20 frames (each for 120
    frames), and unit 0's lone ghosts: one every ``ghost_every`` frames, each for
    ``ghost_life`` frames."""
    out = []
    for t in range(frames):
        reports = []
        for start in range(-120, t + 1, 20):
            if t - start < 120:
                reports += [((f"u0-{start}",), 0, True), ((f"u1-{start}",), 1, True)]
        for born in range(0, t + 1, ghost_every):
            if t - born < ghost_life:
                reports.append(((f"ghost-{born}",), 0, False))
        out.append(reports)
    return out


def test_a_unit_whose_lone_tracks_flicker_has_its_lone_newcomers_taken_as_false():
    lifetimes = Lifetimes(2, 1.0 - 1.0 / 300, PRIOR)
    odds = feed(lifetimes, stream(600, ghost_every=6, ghost_life=3))
    share = lifetimes.false_share()
    print("false share by age, unit 0:", np.round(share[:, 0], 3))
    assert share[0, 0] > 0.5 and share[0, 1] == PRIOR      # unit 1 has no lone tracks
    # A ghost's first frame: more likely false than a person (ln odds person : false < 0).
    assert odds[-6][("ghost-594",)] < 0.0
    # Tracks others join keep the fixed prior.
    assert odds[-1][("u1-580",)] == PRIOR_ODDS
    # Past the young age, a lone track that lasted is judged by the fixed prior again.
    lone = Lifetimes(2, 1.0 - 1.0 / 300, PRIOR)
    lone.counts[:] = lifetimes.counts
    ages = feed(lone, [[(("walker",), 0, False)]] * (YOUNG_FRAMES + 2))
    assert ages[0][("walker",)] < 0.0 and ages[-1][("walker",)] == PRIOR_ODDS


def test_lone_tracks_that_last_as_long_as_the_others_keep_the_fixed_prior():
    # The same stream with unit 0's lone tracks real people seen by it alone (they stay
    # 120 frames, as the joined ones do).
    lifetimes = Lifetimes(2, 1.0 - 1.0 / 300, PRIOR)
    odds = feed(lifetimes, stream(600, ghost_every=40, ghost_life=120))
    assert np.all(lifetimes.false_share() == PRIOR)
    assert all(v == PRIOR_ODDS for frame in odds for v in frame.values())


def test_tracks_that_never_last_say_nothing():
    # Independent snapshots: every name is new each frame, lone or joined alike.
    lifetimes = Lifetimes(2, 1.0 - 1.0 / 300, PRIOR)
    frames = [[((f"a{t}",), 0, True), ((f"b{t}",), 1, True), ((f"c{t}",), 0, False)]
              for t in range(300)]
    odds = feed(lifetimes, frames)
    assert np.all(lifetimes.false_share() == PRIOR)
    # Nor in the first frames, before the joined tracks' deaths are counted, is a lone
    # report ever more likely false than a person.
    assert min(v for frame in odds for v in frame.values()) > 0.0


def test_a_unit_that_names_every_frame_afresh_where_no_other_unit_sees_keeps_its_reports():
    # No joined track has shown how long its tracks last: that they all die young says
    # nothing (test_fusion_guard's steady units, each frame a new name, found it).
    lifetimes = Lifetimes(2, 1.0 - 1.0 / 300, PRIOR)
    odds = feed(lifetimes, [[((f"f{t}",), 0, False)] for t in range(600)])
    assert np.all(lifetimes.false_share() == PRIOR)
    assert all(v == PRIOR_ODDS for frame in odds for v in frame.values())
