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

    def learn(self, tracks: np.ndarray, heights: np.ndarray, raw: np.ndarray,
              sensors: Sequence[Sequence[str]]) -> None:
        """Add the matched humans' corrected ``heights`` to their ``tracks``; learn the
        noise and each unit's offset from the known tracks (``raw``: the humans'
        uncorrected heights)."""
        for t, h, z, units in zip(tracks.tolist(), heights.tolist(), raw.tolist(), sensors):
            n = self.count[t]
            if n >= MIN_REPORTS:
                # Every known report teaches the offsets (a unit 0.3 m off is off by many
                # sigmas until learnt); only those within CAP sigmas teach the noise.
                self._learn_offsets(z - self.mean[t], units)
                residual = h - self.mean[t]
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
        self.mean = np.concatenate([self.mean, heights])
        self.count = np.concatenate([self.count, np.ones(len(heights), dtype=int)])

    def keep(self, keep: np.ndarray) -> None:
        """Only the tracks kept."""
        self.mean, self.count = self.mean[keep], self.count[keep]

    def _people(self) -> tuple[float, float]:
        """The centre and variance of the known tracks' heights (the prior spread until
        three are known)."""
        known = self.mean[self.count >= MIN_REPORTS]
        if len(known) < 3:
            return float(np.mean(known)), self.PRIOR_SPREAD ** 2
        return float(np.mean(known)), float(np.var(known))
