"""One run's figures: counts and provenance (where_pkg.evaluation.scoring) plus CLEAR-MOT and
IDF1 from ``motmetrics``, so the tracking metrics are the community's implementation, not ours.

Ground truth objects are the people at least one unit reported (nobody can fuse a person no
unit saw); hypotheses are the fused humans, identified by the global tracker's track (``track``: the
same from a person's first frame, before and after the tracker names them). Fused humans
with neither a track nor a name (a method run without a tracker) count as a new identity
each frame, which IDF1 and switches then penalise, as they should; a /where recorded before
it carried ``track`` is identified by the name, so each birth there costs two switches (its
unnamed frames are new identities).
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Sequence

import numpy as np

from ..detections import FusedHuman
from .scoring import DEFAULT_GATE, Scorer, ScoreResult
from ..records import TruthFrame

#: The figures a result reports, in table order, with their headings.
METRICS = (("count_exact_rate", "count exact"), ("count_mae", "count MAE"), ("moda", "MODA"),
           ("mota", "MOTA"), ("idf1", "IDF1"), ("precision", "precision"),
           ("recall", "recall"), ("false_merges", "false merges"),
           ("duplicates", "duplicates"), ("rmse", "RMSE m"), ("switches", "ID switches"),
           ("switches_per_person_min", "switches per person-min"))


def _motmetrics():
    """Imported on first use: motmetrics pulls in pandas, slow to import for the other tools."""
    import motmetrics
    return motmetrics


@dataclass(frozen=True)
class RunResult:
    """Totals and rates of one scored run (nan where a rate has no denominator)."""

    frames: int
    truth: int                 # true person-frames (seen by a unit)
    count_exact_rate: float
    count_mae: float
    moda: float
    mota: float
    idf1: float
    precision: float
    recall: float
    false_merges: int
    duplicates: int
    rmse: float
    switches: int
    misses: int
    false_positives: int
    #: Minutes of people seen, summed over them (the frames' seen people times the frame
    #: period, the median step of the truth's stamps); and ID switches per such minute.
    person_minutes: float = math.nan
    switches_per_person_min: float = math.nan

    def to_dict(self) -> dict:
        """Every field, for CSV rows and tables."""
        return asdict(self)


class RunScorer:
    """Scores fused frames against ground truth, frame by frame.

    Parameters
    ----------
    gate : farthest floor-plane distance at which a fused human matches a true person, m.
    """

    def __init__(self, gate: float = DEFAULT_GATE):
        self.counts = Scorer(gate)       # validates the gate
        self.gate = self.counts.gate
        self.accumulator = _motmetrics().MOTAccumulator(auto_id=True)
        # motmetrics 1.4 keeps ids as floats: names are numbered in order of appearance.
        self._truth_ids: dict[str, int] = {}
        self._track_ids: dict[object, int] = {}
        self._stamps: list[float] = []
        self._seen = 0                   # seen people, summed over the frames

    def add(self, fused: Sequence[FusedHuman], truth: TruthFrame) -> None:
        """Score one frame."""
        self.counts.add(fused, truth)
        seen = truth.seen()
        self._stamps.append(truth.stamp)
        self._seen += len(seen)
        truth_ids = [self._truth_ids.setdefault(p.id, len(self._truth_ids)) for p in seen]
        hypotheses = []
        for human in fused:
            # Tracks and names are two kinds of keys (int, str): they never collide.
            key = human.track or human.name or object()   # neither: nobody seen before
            hypotheses.append(self._track_ids.setdefault(key, len(self._track_ids)))
        if seen and fused:
            a = np.array([p.floor[:2] for p in seen], dtype=float)
            b = np.array([h.position[:2] for h in fused], dtype=float)
            squared = np.sum((a[:, None, :] - b[None, :, :]) ** 2, axis=-1)
            squared[squared > self.gate ** 2] = np.nan
        else:
            squared = np.empty((len(seen), len(fused)))
        self.accumulator.update(truth_ids, hypotheses, squared)

    def result(self) -> RunResult:
        """The figures of the frames so far."""
        counts: ScoreResult = self.counts.result()
        mm = _motmetrics()
        names = ["num_objects", "num_misses", "num_false_positives", "num_switches", "mota",
                 "idf1", "precision", "recall"]
        if counts.frames:
            summary = mm.metrics.create().compute(self.accumulator, metrics=names, name="run")
            row = {k: float(summary[k].iloc[0]) for k in names}
        else:
            row = dict.fromkeys(names, math.nan)
        objects, misses, fps = row["num_objects"], row["num_misses"], row["num_false_positives"]
        steps = np.diff(self._stamps)
        steps = steps[steps > 0]
        minutes = self._seen * float(np.median(steps)) / 60.0 if len(steps) else math.nan
        moda = 1.0 - (misses + fps) / objects if objects else math.nan
        return RunResult(
            frames=counts.frames, truth=counts.truth,
            count_exact_rate=counts.count_exact_rate, count_mae=counts.count_mae, moda=moda,
            mota=row["mota"] if objects else math.nan, idf1=row["idf1"],
            precision=row["precision"], recall=row["recall"],
            false_merges=counts.false_merges, duplicates=counts.duplicates, rmse=counts.rmse,
            switches=_whole(row["num_switches"]), misses=_whole(misses),
            false_positives=_whole(fps), person_minutes=minutes,
            switches_per_person_min=(_whole(row["num_switches"]) / minutes if minutes > 0
                                     else math.nan))


def _whole(value: float) -> int:
    """A count from motmetrics' float summary (0 for nan: an empty run)."""
    return 0 if math.isnan(value) else int(round(value))
