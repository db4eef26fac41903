"""Scoring fused people against ground truth: counts, MODA, position RMSE, merges, duplicates.

Per frame, fused humans are matched to the true people that at least one unit reported
(nobody can fuse a person no unit saw), on the floor plane, one to one, by the Hungarian
algorithm with a distance gate. Provenance (which true person each unit detection is) gives
the false merges and duplicates, whatever the positions. Where provenance is unknown (a
recorded ROS run), they are judged by position instead (:func:`geometric_errors`).
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Iterable, Mapping, Sequence

import numpy as np
from scipy.optimize import linear_sum_assignment

from ..detections import FusedHuman
from ..records import TruthFrame

#: Farthest a fused human may be from a true person and still match them, metres.
DEFAULT_GATE = 0.5


@dataclass(frozen=True)
class FrameScore:
    """The tallies of one frame."""

    truth: int               # true people seen by at least one unit
    fused: int               # fused humans
    matches: int             # fused humans matched to a true person within the gate
    misses: int              # seen true people left unmatched (FN)
    false_positives: int     # fused humans left unmatched (FP)
    false_merges: int        # extra true people inside fused humans (provenance)
    duplicates: int          # extra fused humans kept from one true person (provenance)
    squared_error: float     # sum of squared floor distances of the matches, m^2


@dataclass(frozen=True)
class ScoreResult:
    """Totals over a run, and the rates derived from them."""

    frames: int = 0
    truth: int = 0
    fused: int = 0
    matches: int = 0
    misses: int = 0
    false_positives: int = 0
    false_merges: int = 0
    duplicates: int = 0
    exact_count_frames: int = 0
    count_error: int = 0            # sum over frames of |fused - truth|
    squared_error: float = 0.0

    @property
    def count_exact_rate(self) -> float:
        """Fraction of frames with as many fused humans as seen true people (nan: no frames)."""
        return self.exact_count_frames / self.frames if self.frames else math.nan

    @property
    def count_mae(self) -> float:
        """Mean absolute count error per frame (nan: no frames)."""
        return self.count_error / self.frames if self.frames else math.nan

    @property
    def moda(self) -> float:
        """1 - (FN + FP) / GT over the run (nan when no true person was ever seen)."""
        return 1.0 - (self.misses + self.false_positives) / self.truth if self.truth else math.nan

    @property
    def rmse(self) -> float:
        """Root mean square floor distance of the matches, metres (nan: no match)."""
        return math.sqrt(self.squared_error / self.matches) if self.matches else math.nan

    def to_dict(self) -> dict:
        """Totals and rates, for reports."""
        out = asdict(self)
        out.update(count_exact_rate=self.count_exact_rate, count_mae=self.count_mae,
                   moda=self.moda, rmse=self.rmse)
        return out


def score_frame(fused: Sequence[FusedHuman], truth: TruthFrame,
                gate: float = DEFAULT_GATE) -> FrameScore:
    """Score one frame's fused humans against its ground truth."""
    seen = truth.seen()
    n_fused, n_truth = len(fused), len(seen)
    squared, n_matches = 0.0, 0
    rows = cols = np.zeros(0, dtype=int)
    dist = np.zeros((n_fused, n_truth))
    if n_fused and n_truth:
        a = np.array([h.position[:2] for h in fused], dtype=float)
        b = np.array([p.floor[:2] for p in seen], dtype=float)
        dist = np.linalg.norm(a[:, None, :] - b[None, :, :], axis=-1)
        rows, cols = gated_matches(dist, gate)
        n_matches = len(rows)
        squared = float(np.sum(dist[rows, cols] ** 2))
    if truth.sources:
        merges, duplicates = provenance_errors(fused, truth.sources)
    else:
        merges, duplicates = geometric_errors(dist, rows, cols, gate)
    return FrameScore(n_truth, n_fused, n_matches, n_truth - n_matches, n_fused - n_matches,
                      merges, duplicates, squared)


def gated_matches(dist: np.ndarray, gate: float,
                  inclusive: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """One-to-one matches (rows, cols) of a distance matrix within ``gate`` (``<=``, or ``<``
    when not ``inclusive``): the most matches first, then the least total distance."""
    feasible = dist <= gate if inclusive else dist < gate
    # Gated pairs cost more than all feasible ones together: the assignment first maximises
    # the number of matches, then minimises their distance.
    big = gate * (dist.shape[0] + dist.shape[1]) + 1.0
    rows, cols = linear_sum_assignment(np.where(feasible, dist, big))
    ok = feasible[rows, cols]
    return rows[ok], cols[ok]


def provenance_errors(fused: Sequence[FusedHuman],
                      sources: Mapping[tuple[str, str], str | None]) -> tuple[int, int]:
    """False merges and duplicates of one frame, from whose each detection is.

    A fused human standing for detections of k > 1 different true people is k - 1 false
    merges; a true person whose detections are the kept one of n > 1 fused humans is n - 1
    duplicates. False positives (person None) and unknown detections count for nobody.
    """
    merges = 0
    kept_by: dict[str, int] = {}
    for human in fused:
        people = {sources.get((d.sensor, d.name)) for d in (human.kept, *human.merged)}
        people.discard(None)
        merges += max(len(people) - 1, 0)
        owner = sources.get((human.kept.sensor, human.kept.name))
        if owner is not None:
            kept_by[owner] = kept_by.get(owner, 0) + 1
    return merges, sum(n - 1 for n in kept_by.values())


def geometric_errors(dist: np.ndarray, rows: np.ndarray, cols: np.ndarray,
                     gate: float) -> tuple[int, int]:
    """False merges and duplicates of one frame judged by position, without provenance.

    ``dist`` (fused x true) floor distances, ``rows``/``cols`` the matched pairs. An unmatched
    true person within ``gate`` of a matched fused human is a false merge (it was most likely
    fused into that one); an unmatched fused human within ``gate`` of a matched true person is
    a duplicate of them. Both undercount what provenance would find when people are far apart
    from their fused stand-ins, which is also when the gate would not match them anyway.
    """
    if not dist.size:
        return 0, 0
    free_truth = np.ones(dist.shape[1], bool)
    free_truth[cols] = False
    free_fused = np.ones(dist.shape[0], bool)
    free_fused[rows] = False
    near = dist <= gate
    merges = int(np.sum(near[rows][:, free_truth].any(axis=0))) if len(rows) else 0
    duplicates = int(np.sum(near[free_fused][:, cols].any(axis=1))) if len(cols) else 0
    return merges, duplicates


class Scorer:
    """Accumulates frame scores over a stream.

    Parameters
    ----------
    gate : farthest match on the floor plane, metres.
    """

    def __init__(self, gate: float = DEFAULT_GATE):
        if not (isinstance(gate, (int, float)) and math.isfinite(gate) and gate > 0):
            raise ValueError(f"gate: must be a positive number of metres, got {gate!r}")
        self.gate = float(gate)
        self.totals = ScoreResult()

    def add(self, fused: Sequence[FusedHuman], truth: TruthFrame) -> FrameScore:
        """Score one frame and add it to the totals."""
        frame = score_frame(fused, truth, self.gate)
        t = self.totals
        self.totals = ScoreResult(
            frames=t.frames + 1, truth=t.truth + frame.truth, fused=t.fused + frame.fused,
            matches=t.matches + frame.matches, misses=t.misses + frame.misses,
            false_positives=t.false_positives + frame.false_positives,
            false_merges=t.false_merges + frame.false_merges,
            duplicates=t.duplicates + frame.duplicates,
            exact_count_frames=t.exact_count_frames + (frame.fused == frame.truth),
            count_error=t.count_error + abs(frame.fused - frame.truth),
            squared_error=t.squared_error + frame.squared_error)
        return frame

    def result(self) -> ScoreResult:
        """The totals so far."""
        return self.totals


def score_run(fused_frames: Iterable[Sequence[FusedHuman]], truth_frames: Iterable[TruthFrame],
              gate: float = DEFAULT_GATE) -> ScoreResult:
    """Score paired lists (or streams) of fused frames and truth frames.

    Raises ValueError if one runs out before the other.
    """
    scorer = Scorer(gate)
    fused_iter, truth_iter = iter(fused_frames), iter(truth_frames)
    done = object()
    while True:
        fused, truth = next(fused_iter, done), next(truth_iter, done)
        if fused is done and truth is done:
            return scorer.result()
        if fused is done or truth is done:
            raise ValueError(f"score_run: {scorer.totals.frames} frames scored, then the "
                             f"{'fused' if fused is done else 'truth'} frames ran out first")
        scorer.add(fused, truth)
