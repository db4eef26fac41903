"""How long each unit's lone tracks live: the prior that a lone newcomer is a false report.

A false report (a flicker of the background, a reflection, a ghost skeleton) is seldom
joined by another unit's report, and it seldom lasts: the unit's tracker drops it within a
few frames. A real person mostly stays for seconds, however few units see them. So among a
unit's tracks that no other unit has joined, the excess that vanish young over the young
deaths of its tracks that others did join is the share of false reports among them. Learnt
per unit and per age (frames lived, all of them lone), it is the prior odds that a lone
report is false, in place of the fixed one in 200, and learnt from the stream alone. Where
a unit's tracks do not last whoever they are (independent snapshots, names not kept), or
before its joined tracks have shown that they last, the young deaths say nothing, and the
fixed prior stays.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: A track gone within this many frames of its first died young.
YOUNG_FRAMES = 10
#: Frames a track may go unreported and still be the same track: a unit that misses someone
#: a few frames running names them the same when it sees them again, and a miss is no death.
LIFE_GAP = 5
#: Prior share of a unit's joined tracks that die young, and the weight in tracks of it and
#: of the lone tracks' prior (the joined tracks' share).
YOUNG_PRIOR = 0.05
YOUNG_WEIGHT = 10.0
#: Below this share of a unit's joined tracks outliving YOUNG_FRAMES its tracks do not last
#: whoever they are, and a young death is no sign of a false report ...
LEAST_LASTING = 0.5
#: ... nor before this many of its joined tracks have shown how long its tracks last (a unit
#: that names each frame afresh and sees a place no other unit sees has none).
LEAST_JOINED = 3.0


@dataclass
class Life:
    """One unit track's life so far."""

    unit: int
    joined_first: bool     # another unit's report joined it in its first frame
    frames: int = 0        # frames it was reported
    lone: int = 0          # of its first frames, how many in a row no other unit joined
    last: int = 0          # the last frame it was reported


class Lifetimes:
    """Per unit, faded counts of how its tracks lived, by whether they were lone in every
    frame so far or joined in their first, for ages 1..YOUNG_FRAMES; and each live track's
    life."""

    def __init__(self, n_units: int, keep: float, false_prior: float):
        self.keep = keep
        self.false_prior = false_prior
        # (lone / joined first, reached / of them died young, age - 1, unit)
        self.counts = np.zeros((2, 2, YOUNG_FRAMES, n_units))
        self.lives: dict[tuple, Life] = {}      # by (sensor, name): the unit is in the key
        self.frame = 0

    def update(self, keys: list[tuple], sensor: np.ndarray, joined: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray]:
        """Count one frame's reports (``joined``: another unit's report is in its group)
        and return, per report (N,), the ln prior odds person : false for it and whether
        it is a newcomer (a track lone in each of its first frames, at most YOUNG_FRAMES)."""
        self.frame += 1
        self.counts *= self.keep
        share = self.false_share()
        odds = np.full(len(keys), math.log((1.0 - self.false_prior) / self.false_prior))
        newcomer = np.zeros(len(keys), dtype=bool)
        rows = zip(keys, sensor.tolist(), joined.tolist())
        for k, (key, unit, together) in enumerate(rows):
            life = self.lives.get(key)
            if life is None:
                life = self.lives[key] = Life(unit, together)
            life.frames += 1
            if not together and life.lone == life.frames - 1:
                life.lone = life.frames
            life.last = self.frame
            if life.lone == life.frames <= YOUNG_FRAMES:
                newcomer[k] = True
                p = share[life.frames - 1, unit]
                odds[k] = math.log((1.0 - p) / p)
            if life.frames == YOUNG_FRAMES + 1:
                self._count(life, young=False)
        for key in [key for key, life in self.lives.items()
                    if self.frame - life.last > LIFE_GAP]:
            life = self.lives.pop(key)
            if life.frames <= YOUNG_FRAMES:
                self._count(life, young=True)
        return odds, newcomer

    def false_share(self) -> np.ndarray:
        """(YOUNG_FRAMES, S) the share of false reports among a unit's tracks lone in each
        of their first a frames (row a - 1), never below the fixed prior."""
        (lone_reached, lone_young), (joined_reached, joined_young) = self.counts
        joined = (joined_young + YOUNG_PRIOR * YOUNG_WEIGHT) / (joined_reached + YOUNG_WEIGHT)
        # A priori the lone die young as the joined do (no false reports beyond the prior).
        lone = (lone_young + joined * YOUNG_WEIGHT) / (lone_reached + YOUNG_WEIGHT)
        lasting = 1.0 - joined
        # Lone tracks: the real ones die young as the joined do, the false ones all do.
        excess = np.clip((lone - joined) / np.maximum(lasting, 1e-9), 0.0, 1.0 - 1e-6)
        informed = (lasting >= LEAST_LASTING) & (joined_reached >= LEAST_JOINED)
        return np.where(informed, np.maximum(excess, self.false_prior), self.false_prior)

    def _count(self, life: Life, young: bool) -> None:
        ages = min(life.frames, YOUNG_FRAMES)
        lone = min(life.lone, ages)
        self.counts[0, 0, :lone, life.unit] += 1.0
        self.counts[0, 1, :lone, life.unit] += young
        if life.joined_first:
            self.counts[1, 0, :ages, life.unit] += 1.0
            self.counts[1, 1, :ages, life.unit] += young
