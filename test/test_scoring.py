"""Tests of where_pkg.evaluation.scoring on hand-made frames with known answers."""
import math

import pytest

from where_pkg.detections import Detection, FusedHuman
from where_pkg.evaluation.scoring import (ScoreResult, Scorer, provenance_errors, score_frame,
                                          score_run)
from where_pkg.sim import TruthFrame, TruthPerson


def person(pid, x, y, seen_by=("id1",)):
    return TruthPerson(pid, (x, y, 0.0), (x, y, 1.0), tuple(seen_by))


def det(sensor, name):
    return Detection(sensor, name, (0.0, 0.0, 2.0), (0.0, 0.0, 10.0, 20.0))


def human(x, y, kept, *merged):
    """A fused human at floor (x, y) standing for detections given as (sensor, name)."""
    return FusedHuman(det(*kept), (x, y, 1.0), tuple(det(*m) for m in merged))


def truth(people, sources=None, stamp=0.0):
    return TruthFrame(stamp, tuple(people), dict(sources or {}))


TWO = truth([person("h01", 0.0, 0.0), person("h02", 2.0, 0.0)],
            {("id1", "p01"): "h01", ("id1", "p02"): "h02", ("id2", "p01"): "h01",
             ("id2", "p02"): "h02", ("id2", "p09"): None})


def test_perfect_frame():
    fused = [human(0.0, 0.0, ("id1", "p01"), ("id2", "p01")), human(2.0, 0.0, ("id1", "p02"))]
    score = score_frame(fused, TWO)
    assert (score.truth, score.fused, score.matches, score.misses, score.false_positives,
            score.false_merges, score.duplicates) == (2, 2, 2, 0, 0, 0, 0)
    result = score_run([fused], [TWO])
    assert (result.count_exact_rate, result.count_mae, result.moda, result.rmse) == \
        (1.0, 0.0, 1.0, 0.0)


def test_one_miss():
    result = score_run([[human(0.1, 0.0, ("id1", "p01"))]], [TWO])
    assert (result.misses, result.false_positives, result.matches) == (1, 0, 1)
    assert result.moda == pytest.approx(0.5)
    assert result.count_exact_rate == 0.0 and result.count_mae == 1.0
    assert result.rmse == pytest.approx(0.1)


def test_one_false_positive():
    fused = [human(0.0, 0.0, ("id1", "p01")), human(2.0, 0.0, ("id1", "p02")),
             human(1.0, 1.5, ("id2", "p09"))]
    result = score_run([fused], [TWO])
    assert (result.misses, result.false_positives, result.false_merges, result.duplicates) == \
        (0, 1, 0, 0)
    assert result.moda == pytest.approx(0.5)


def test_gate_is_half_a_metre():
    near = score_frame([human(0.49, 0.0, ("id1", "p01"))], truth([person("h01", 0.0, 0.0)]))
    far = score_frame([human(0.51, 0.0, ("id1", "p01"))], truth([person("h01", 0.0, 0.0)]))
    assert (near.matches, near.misses, near.false_positives) == (1, 0, 0)
    assert (far.matches, far.misses, far.false_positives) == (0, 1, 1)
    wide = score_frame([human(0.51, 0.0, ("id1", "p01"))], truth([person("h01", 0.0, 0.0)]),
                       gate=1.0)
    assert wide.matches == 1


def test_one_false_merge():
    # One fused human stands for detections of both people; the other person is missed.
    fused = [human(0.0, 0.0, ("id1", "p01"), ("id1", "p02"), ("id2", "p01"))]
    score = score_frame(fused, TWO)
    assert (score.false_merges, score.duplicates, score.misses) == (1, 0, 1)
    three = truth([person("h01", 0, 0), person("h02", 1, 0), person("h03", 2, 0)],
                  {("a", "1"): "h01", ("a", "2"): "h02", ("a", "3"): "h03"})
    assert score_frame([human(1, 0, ("a", "1"), ("a", "2"), ("a", "3"))], three).false_merges == 2


def test_a_false_positive_merged_is_no_false_merge():
    fused = [human(0.0, 0.0, ("id1", "p01"), ("id2", "p09")), human(2.0, 0.0, ("id1", "p02"))]
    assert score_frame(fused, TWO).false_merges == 0


def test_one_duplicate():
    fused = [human(0.0, 0.0, ("id1", "p01")), human(0.3, 0.0, ("id2", "p01")),
             human(2.0, 0.0, ("id1", "p02"))]
    score = score_frame(fused, TWO)
    assert (score.duplicates, score.false_merges, score.false_positives, score.matches) == \
        (1, 0, 1, 2)
    assert provenance_errors(fused + [human(0.1, 0.1, ("id3", "p05"))],
                             {**TWO.sources, ("id3", "p05"): "h01"}) == (0, 2)


def test_unseen_people_are_not_counted():
    frame = truth([person("h01", 0.0, 0.0), person("h02", 2.0, 0.0, seen_by=())])
    score = score_frame([human(0.0, 0.0, ("id1", "p01"))], frame)
    assert (score.truth, score.misses, score.matches) == (1, 0, 1)


def test_empty_frames():
    result = score_run([[], [], []], [truth([]), truth([], stamp=0.1), truth([], stamp=0.2)])
    assert (result.frames, result.truth, result.fused) == (3, 0, 0)
    assert result.count_exact_rate == 1.0 and result.count_mae == 0.0
    assert math.isnan(result.moda) and math.isnan(result.rmse)
    nothing = ScoreResult()
    assert math.isnan(nothing.count_exact_rate) and math.isnan(nothing.count_mae)


def test_assignment_maximises_matches():
    # Greedy nearest-first would pair the first fused human with h01 and leave h02 unmatched.
    frame = truth([person("h01", 0.0, 0.0), person("h02", 0.5, 0.0)])
    fused = [human(0.1, 0.0, ("id1", "p01")), human(-0.4, 0.0, ("id1", "p02"))]
    score = score_frame(fused, frame)
    assert score.matches == 2
    assert score.squared_error == pytest.approx(0.4 ** 2 + 0.4 ** 2)


def test_stream_totals_and_rates():
    frames = [TWO, TWO, truth([person("h01", 0.0, 0.0)])]
    fused = [[human(0.3, 0.0, ("id1", "p01")), human(2.0, 0.4, ("id1", "p02"))],
             [human(0.0, 0.0, ("id1", "p01"))],
             [human(0.0, 0.0, ("id1", "p01")), human(3.0, 3.0, ("x", "y"))]]
    scorer = Scorer()
    per_frame = [scorer.add(f, t) for f, t in zip(fused, frames)]
    result = scorer.result()
    assert result == score_run(fused, frames)
    assert [s.matches for s in per_frame] == [2, 1, 1]
    assert (result.frames, result.truth, result.fused) == (3, 5, 5)
    assert (result.misses, result.false_positives) == (1, 1)
    assert result.moda == pytest.approx(1 - 2 / 5)
    assert result.count_exact_rate == pytest.approx(1 / 3)
    assert result.count_mae == pytest.approx(2 / 3)
    assert result.rmse == pytest.approx(math.sqrt((0.09 + 0.16) / 4))
    report = result.to_dict()
    assert report["moda"] == result.moda and report["frames"] == 3


def test_run_lengths_must_agree_and_gate_positive():
    with pytest.raises(ValueError, match="truth frames ran out first"):
        score_run([[], []], [truth([])])
    with pytest.raises(ValueError, match="gate: must be a positive number of metres, got -1"):
        Scorer(gate=-1)
