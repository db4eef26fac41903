"""Association memory: which unit tracks have been fused together lately (stream evidence)."""
from __future__ import annotations

import numpy as np


class AssociationMemory:
    """How consistently two unit tracks (sensor, name) have been fused together lately.

    Strength rises by 1/frames each frame the two are fused, falls twice as fast each frame
    both are seen but not fused, and is forgotten with a track unseen for 4 x frames.
    """

    def __init__(self, frames: int):
        self.step = 1.0 / frames if frames else 0.0
        self.partners: dict[tuple, dict[tuple, float]] = {}
        self.last_seen: dict[tuple, int] = {}
        self.frame = 0
        self.forget_after = 4 * frames

    def pairs(self, keys: list[tuple]) -> dict[tuple[int, int], float]:
        """{(i, j): strength} (i < j) for remembered pairs among the detection keys."""
        if not self.partners:
            return {}
        where = {k: i for i, k in enumerate(keys)}
        out = {}
        for i, key in enumerate(keys):
            for other, value in self.partners.get(key, {}).items():
                j = where.get(other)
                if j is not None and j > i:
                    out[(i, j)] = value
        return out

    def update(self, keys: list[tuple], groups: list[list[int]],
               remembered: dict[tuple[int, int], float]) -> None:
        """Strengthen the pairs fused this frame, weaken the ``remembered`` ones (from
        ``pairs(keys)`` this frame) that were not."""
        if not self.step:
            return
        self.frame += 1
        together = {(a, b) for members in groups for a in members for b in members if a < b}
        for i, j in remembered.keys() - together:
            self._add(keys[i], keys[j], -2.0 * self.step)
        for i, j in together:
            self._add(keys[i], keys[j], self.step)
        self.last_seen.update(dict.fromkeys(keys, self.frame))
        if self.frame % 30 == 0:
            self._forget_stale()

    def bonus(self, remembered: dict[tuple[int, int], float], i: np.ndarray, j: np.ndarray,
              credit: float) -> np.ndarray:
        """Cost credit of each candidate pair (i < j): its strength times ``credit``."""
        if not remembered or not len(i):
            return np.zeros(len(i))
        return np.array([remembered.get(pair, 0.0) * credit
                         for pair in zip(i.tolist(), j.tolist())])

    @staticmethod
    def sorted_pairs(remembered: dict[tuple[int, int], float], n: int
                     ) -> tuple[np.ndarray, np.ndarray]:
        """The ``remembered`` pairs as sorted keys i * n + j and their strengths, for a
        binary search in compiled code."""
        keys = np.fromiter((i * n + j for i, j in remembered), dtype=np.int64,
                           count=len(remembered))
        strengths = np.fromiter(remembered.values(), dtype=float, count=len(remembered))
        order = np.argsort(keys)
        return keys[order], strengths[order]

    def _add(self, a: tuple, b: tuple, change: float) -> None:
        for one, two in ((a, b), (b, a)):
            partners = self.partners.setdefault(one, {})
            value = min(1.0, partners.get(two, 0.0) + change)
            if value > 0.0:
                partners[two] = value
            else:
                partners.pop(two, None)

    def _forget_stale(self) -> None:
        stale = [k for k, seen in self.last_seen.items() if self.frame - seen > self.forget_after]
        for key in stale:
            del self.last_seen[key]
            for other in self.partners.pop(key, {}):
                self.partners.get(other, {}).pop(key, None)


def multi_member_groups(labels: np.ndarray) -> list[list[int]]:
    """Index lists of the labels held by more than one detection."""
    groups: dict[int, list[int]] = {}
    for index, label in enumerate(labels.tolist()):
        groups.setdefault(label, []).append(index)
    return [g for g in groups.values() if len(g) > 1]


class PairHistory:
    """Each pair of unit tracks' recent mean floor difference, and how many frames' worth of
    independent noise it averages (a fading mean over ``frames``).

    One frame's difference of one person's two reports is as noisy as each report; the
    mean over a few frames is not, while two people side by side stay their spacing apart
    whatever the window. A pair whose difference changed by more than RESTART in a frame
    is taken afresh (a unit gave a name to someone else, or swapped two).
    """

    #: Change of a pair's difference in one frame, metres, beyond which it starts afresh.
    RESTART = 0.5
    #: Frames a pair may miss (one of its tracks unreported) before it starts afresh.
    GAP = 3
    #: Frames between clear-outs of the pairs gone stale.
    CLEAR_EVERY = 30

    def __init__(self, frames: int):
        self.keep = 1.0 - 1.0 / frames if frames else 0.0
        self.slot: dict[tuple, int] = {}     # (key a, key b), a < b -> row
        # Per row: the mean difference (a - b), the sum of the weights and of their
        # squares, and the last frame it was seen.
        self.mean = np.zeros((0, 2))
        self.weight = np.zeros(0)
        self.squares = np.zeros(0)
        self.last = np.zeros(0, dtype=np.int64)
        self.frame = 0

    def update(self, keys: list[tuple], i: np.ndarray, j: np.ndarray, delta: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray]:
        """Add this frame's differences ``delta`` (P, 2) = xy[i] - xy[j] of the pairs (i, j),
        and return each pair's mean difference (P, 2) (in the same sense) and the number
        of frames its weights are worth (P,) (1 for a pair new this frame)."""
        self.frame += 1
        if not self.keep or not len(i):
            return np.array(delta, dtype=float), np.ones(len(i))
        first = [keys[a] for a in i.tolist()]
        second = [keys[b] for b in j.tolist()]
        flip = np.fromiter((x > y for x, y in zip(first, second)), dtype=bool, count=len(i))
        slot = self.slot
        rows = np.fromiter((slot.setdefault((y, x) if f else (x, y), len(slot))
                            for x, y, f in zip(first, second, flip.tolist())),
                           dtype=np.intp, count=len(i))
        self._grow(len(slot))
        sense = np.where(flip, -1.0, 1.0)[:, None]
        d = sense * delta
        gap = self.frame - self.last[rows]
        fresh = ((self.weight[rows] == 0.0) | (gap > self.GAP + 1)
                 | (np.hypot(*(d - self.mean[rows]).T) > self.RESTART))
        fade = np.where(fresh, 0.0, self.keep ** gap)
        weight = self.weight[rows] * fade + 1.0
        squares = self.squares[rows] * fade * fade + 1.0
        mean = self.mean[rows] * (fade * self.weight[rows] / weight)[:, None] \
            + d / weight[:, None]
        self.mean[rows], self.weight[rows], self.squares[rows] = mean, weight, squares
        self.last[rows] = self.frame
        if self.frame % self.CLEAR_EVERY == 0:
            self._clear_stale()
        return sense * mean, weight * weight / squares

    def _grow(self, size: int) -> None:
        """Room for ``size`` rows, at least doubling: new pairs come most frames, and
        growing by exactly them would copy the table every frame."""
        have = len(self.weight)
        if size > have:
            extra = max(size - have, have)
            self.mean = np.concatenate([self.mean, np.zeros((extra, 2))])
            self.weight = np.concatenate([self.weight, np.zeros(extra)])
            self.squares = np.concatenate([self.squares, np.zeros(extra)])
            self.last = np.concatenate([self.last, np.zeros(extra, dtype=np.int64)])

    def _clear_stale(self) -> None:
        live = self.frame - self.last <= self.GAP + 1
        pairs = [pair for pair, row in self.slot.items() if live[row]]
        rows = np.array([self.slot[pair] for pair in pairs], dtype=np.intp)
        self.slot = {pair: k for k, pair in enumerate(pairs)}
        self.mean, self.weight = self.mean[rows], self.weight[rows]
        self.squares, self.last = self.squares[rows], self.last[rows]
