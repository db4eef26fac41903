"""`where`'s pair history: a pair of unit tracks judged by its recent frames, not one
frame's noise (docs/method.md, step 5)."""
import numpy as np
import pytest

from where_pkg.fusion import Fuser
from where_pkg.fusion.where.memory import PairHistory

from test_rules import gate_only, seen


def keys(*names):
    return [("a", names[0]), ("b", names[1])]


def test_the_mean_difference_fades_in_and_counts_its_frames():
    history = PairHistory(15)
    rng = np.random.default_rng(1)
    i, j = np.array([0]), np.array([1])
    for frame in range(60):
        delta = np.array([[0.2, -0.1]]) + rng.normal(0.0, 0.05, (1, 2))
        mean, frames = history.update(keys("p", "q"), i, j, delta)
        if frame == 0:
            assert frames[0] == 1.0 and mean[0] == pytest.approx(delta[0])
    # A fading mean (k = 1 - 1/15) of n frames weighs (1 - k^n) / (1 - k) in all and
    # (1 - k^2n) / (1 - k^2) squared, worth their ratio in frames of noise: 28 of 60, and at
    # most (1 + k) / (1 - k) = 29.
    k, n = 14 / 15, 60
    worth = ((1 - k ** n) / (1 - k)) ** 2 / ((1 - k ** (2 * n)) / (1 - k ** 2))
    assert frames[0] == pytest.approx(worth) and 28 < worth < 29
    assert np.abs(mean[0] - [0.2, -0.1]).max() < 3 * 0.05 / np.sqrt(29)


def test_the_pair_keeps_its_sense_whichever_detection_comes_first():
    history = PairHistory(15)
    history.update(keys("p", "q"), np.array([0]), np.array([1]), np.array([[0.3, 0.0]]))
    # The same two tracks, listed the other way round: the difference is the other way.
    listed = [("b", "q"), ("a", "p")]
    mean, frames = history.update(listed, np.array([0]), np.array([1]),
                                  np.array([[-0.3, 0.0]]))
    assert frames[0] > 1.5 and mean[0] == pytest.approx([-0.3, 0.0])


def test_a_pair_that_changes_by_half_a_metre_or_pauses_starts_afresh():
    history = PairHistory(15)
    i, j = np.array([0]), np.array([1])
    for _ in range(10):
        history.update(keys("p", "q"), i, j, np.array([[0.1, 0.0]]))
    # The unit gave the name to someone else 0.6 m away.
    mean, frames = history.update(keys("p", "q"), i, j, np.array([[0.7, 0.0]]))
    assert frames[0] == 1.0 and mean[0] == pytest.approx([0.7, 0.0])
    for _ in range(5):
        history.update(keys("p", "q"), i, j, np.array([[0.7, 0.0]]))
    for _ in range(PairHistory.GAP + 1):
        history.update(keys("x", "y"), i, j, np.array([[0.0, 0.0]]))
    mean, frames = history.update(keys("p", "q"), i, j, np.array([[0.72, 0.0]]))
    assert frames[0] == 1.0


def walk(paper_layout, spacing, frames, jumps=()):
    """Detections of a walk in the overlap of id1 and id2 (parallel units): one person
    (``spacing`` None) seen by both, 2 cm of noise a report, whose two reports fall 0.45 m
    apart across the walk in the frames ``jumps`` (beyond the gate of the units' prior
    noise, however long they have been fused), or two people
    ``spacing`` apart side by side, each unit seeing both."""
    out = []
    rng = np.random.default_rng(7)
    for t in range(frames):
        centre = np.array([3.6 + 0.02 * t, 0.1, 1.0])
        noise = rng.normal(0.0, 0.02, (4, 2))
        if spacing is None:
            a, b = centre.copy(), centre.copy()
            a[:2] += noise[0]
            b[:2] += noise[1]
            if t in jumps:
                a[1] += 0.225
                b[1] -= 0.225
            out.append([seen(paper_layout, "id1", "p", a), seen(paper_layout, "id2", "q", b)])
        else:
            frame = []
            for k, (sensor, name) in enumerate([("id1", "p"), ("id1", "r"), ("id2", "q"),
                                                ("id2", "s")]):
                point = centre.copy()
                point[1] += (k % 2 - 0.5) * spacing
                point[:2] += noise[k]
                frame.append(seen(paper_layout, sensor, name, point))
            out.append(frame)
    return out


def test_one_persons_reports_far_apart_in_one_frame_are_one_by_their_recent_frames(
        paper_layout):
    jumps = range(20, 60, 8)
    fuser = Fuser(gate_only(paper_layout))
    counts = [len(fuser.fuse(frame)) for frame in walk(paper_layout, None, 60, jumps)]
    assert [counts[t] for t in jumps] == [1] * len(jumps)
    assert counts == [1] * 60


@pytest.mark.parametrize("spacing", [0.45, 0.6])
def test_two_people_side_by_side_stay_two_whatever_their_history(paper_layout, spacing):
    fuser = Fuser(gate_only(paper_layout))
    counts = [len(fuser.fuse(frame)) for frame in walk(paper_layout, spacing, 60)]
    assert counts == [2] * 60
