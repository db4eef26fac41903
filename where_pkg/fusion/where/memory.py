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
