"""How tall each tracked person is, as evidence of who is who (issue 16).

Two people whose paths cross, or who come back into view after a while, are told apart by
where they are and how they move; when those fail (someone turned or paused unseen), their
height still differs. A report's height is its torso centre's z in psn. It carries each
unit's own error (its calibration's height and pitch, a few centimetres), the same in every
frame, so every unit's offset is learnt here as it goes: a human stands for the mean
offset of the units that saw it, measured against its track's height. Reports are compared
with a track once corrected.

Nothing is assumed about the units' noise or the people: the spread of one report about its
track's height, and the spread of heights among the people, are learnt from the stream,
starting from priors (``HeightModel.PRIOR_NOISE``, ``PRIOR_SPREAD``).
"""
from __future__ import annotations

import math
from typing import Sequence

import numpy as np

#: Reports a track's height must have averaged before it is evidence.
MIN_REPORTS = 10
#: Reports the running means (a track's height, a unit's offset, the noise) average over.
WINDOW = 60
#: Most one report moves the offsets, metres: someone bending or half hidden is one report
#: far off, a unit's calibration is every report a little.
OFFSET_STEP = 0.1
#: Largest share of the cost one report's height may add or take, in squared sigmas: a
#: person bending, or a report half hidden, must not outweigh where they are.
CAP = 16.0
#: Reports a track's drift (the running mean of its reports' misses) averages over.
DRIFT_REPORTS = 15


class HeightModel:
    """Each track's mean torso height, each unit's height offset, and the spreads.

    Tracks are rows (the tracker's order; ``add`` and ``keep`` follow its changes).
    """

    #: Start of the spread of one report about its track's height, metres.
    PRIOR_NOISE = 0.04
    #: Start of the spread of torso heights among people, metres.
    PRIOR_SPREAD = 0.06
    #: Least noise believed, metres (a few equal reports must not make it certain).
    LEAST_NOISE = 0.015

    def __init__(self):
        self.mean = np.zeros(0)
        self.count = np.zeros(0, dtype=int)
        self.offset: dict[str, list[float]] = {}     # sensor -> [offset m, reports]
        self.noise2 = self.PRIOR_NOISE ** 2
        self.noise_count = 0
        #: Each track's drift: the running mean of its last ``DRIFT_REPORTS`` misses.
        self.drift = np.zeros(0)
        #: The variance of the drifts: how far the mean of a short run of one person's
        #: reports strays from their height (which units see them, how much of them).
        self.drift2 = self.PRIOR_NOISE ** 2
        self.drift_count = WINDOW       # the prior weighs as much as a window of drifts
        self._spread2: float | None = None  # the people's spread, until the heights change

    def corrected(self, heights: np.ndarray, sensors: Sequence[Sequence[str]]) -> np.ndarray:
        """Each human's height with the mean offset of the units it stands for removed."""
        out = np.array(heights, dtype=float)
        for k, units in enumerate(sensors):
            known = [self.offset[s][0] for s in units if s in self.offset]
            if known:
                out[k] -= sum(known) / len(units)
        return out

    def cost(self, tracks: np.ndarray, heights: np.ndarray) -> np.ndarray:
        """(T, N) minus twice the log-likelihood ratio of each track's height against the
        people's for each human's corrected height; 0 for a track not yet known."""
        out = np.zeros((len(tracks), len(heights)))
        known = self.count[tracks] >= MIN_REPORTS
        if not known.any() or not len(heights):
            return out
        mean, count = self.mean[tracks][known], self.count[tracks][known]
        var = self.noise2 * (1.0 + 1.0 / np.minimum(count, WINDOW))
        d2 = (heights[None, :] - mean[:, None]) ** 2 / var[:, None]
        centre, spread2 = self._people()
        if spread2 <= self.noise2:
            return out      # the people's heights differ no more than one report errs
        people = (heights - centre) ** 2 / spread2
        out[known] = (np.minimum(d2, CAP) + np.log(var)[:, None]
                      - np.minimum(people, CAP)[None, :] - math.log(spread2))
        return out

    def swap_evidence(self, means: tuple[float, float], counts: tuple[int, int],
                      sums: tuple[tuple[float, int], tuple[float, int]]) -> float:
        """Minus twice the log-likelihood ratio of two tracks' humans since some frame (per
        track the ``sums`` of their corrected heights and how many) being the tracks' people
        (``means``, ``counts``: the tracks' heights as they were) against each being the
        other's. Compared as means, each erring by the drift of a run of reports
        (``drift2``) and the noise of so many: reports err alike from frame to frame, and
        many frames of a small difference are no proof. Above 0, the heights say they are
        the other way round; 0 when heights tell nothing (a track not known, people no more
        different than one report errs, or the two tracks' heights not)."""
        if min(counts) < MIN_REPORTS:
            return 0.0
        if self._spread2 is None:
            self._spread2 = self._people()[1]
        if (self._spread2 <= self.noise2
                or (means[0] - means[1]) ** 2 <= self.noise2):
            return 0.0
        evidence = 0.0
        for k, (total, n) in enumerate(sums):
            if n:
                seen = total / n
                # Both means stray: the one since, and the track's as it was (a running
                # mean of a few seconds).
                var = 2.0 * self.drift2 + self.noise2 * (1.0 / n + 1.0 / min(counts[k], WINDOW))
                evidence += min(max(((seen - means[k]) ** 2 - (seen - means[1 - k]) ** 2) / var,
                                    -CAP), CAP)
        return evidence

    def row(self, track: int) -> tuple[float, int]:
        """A track's height and report count as they are now (to restore with ``set_row``)."""
        return float(self.mean[track]), int(self.count[track])

    def set_row(self, track: int, row: tuple[float, int]) -> None:
        """Give a track the height and report count of ``row`` (its drift starts afresh)."""
        self._spread2 = None
        self.mean[track], self.count[track] = row
        self.drift[track] = 0.0

    def learn(self, tracks: np.ndarray, heights: np.ndarray, raw: np.ndarray,
              sensors: Sequence[Sequence[str]]) -> None:
        """Add the matched humans' corrected ``heights`` to their ``tracks``; learn the
        noise and each unit's offset from the known tracks (``raw``: the humans'
        uncorrected heights)."""
        self._spread2 = None
        for t, h, z, units in zip(tracks.tolist(), heights.tolist(), raw.tolist(), sensors):
            n = self.count[t]
            if n >= MIN_REPORTS:
                # Every known report teaches the offsets (a unit 0.3 m off is off by many
                # sigmas until learnt); only those within CAP sigmas teach the noise.
                self._learn_offsets(z - self.mean[t], units)
                residual = h - self.mean[t]
                self.drift[t] += (residual - self.drift[t]) / DRIFT_REPORTS
                if n >= MIN_REPORTS + DRIFT_REPORTS:
                    self.drift_count += 1
                    self.drift2 += (self.drift[t] ** 2 - self.drift2) / min(
                        self.drift_count, 10 * WINDOW)
                if residual * residual < CAP * self.noise2:
                    self.noise_count += 1
                    self.noise2 += (residual * residual - self.noise2) / min(
                        self.noise_count, WINDOW)
                    self.noise2 = max(self.noise2, self.LEAST_NOISE ** 2)
            self.count[t] = n + 1
            self.mean[t] += (h - self.mean[t]) / min(n + 1, WINDOW)

    def _learn_offsets(self, above: float, units: Sequence[str]) -> None:
        """A human ``above`` its track's height stands for the mean offset of its units:
        each moves by its share of what that mean misses (a running mean for a unit alone)."""
        entries = [self.offset.setdefault(s, [0.0, 0]) for s in units]
        miss = above - sum(e[0] for e in entries) / len(entries)
        miss = min(max(miss, -OFFSET_STEP), OFFSET_STEP)
        for entry in entries:
            entry[1] += 1
            entry[0] += miss / min(entry[1], WINDOW)

    def add(self, heights: np.ndarray) -> None:
        """New tracks, each with its first report's corrected height."""
        self._spread2 = None
        self.mean = np.concatenate([self.mean, heights])
        self.count = np.concatenate([self.count, np.ones(len(heights), dtype=int)])
        self.drift = np.concatenate([self.drift, np.zeros(len(heights))])

    def keep(self, keep: np.ndarray) -> None:
        """Only the tracks kept."""
        self._spread2 = None
        self.mean, self.count, self.drift = self.mean[keep], self.count[keep], self.drift[keep]

    def _people(self) -> tuple[float, float]:
        """The centre and variance of the known tracks' heights (the prior spread until
        three are known)."""
        known = self.mean[self.count >= MIN_REPORTS]
        if len(known) < 3:
            return float(np.mean(known)), self.PRIOR_SPREAD ** 2
        return float(np.mean(known)), float(np.var(known))
