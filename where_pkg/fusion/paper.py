"""The paper's rules, faithfully: the angle rule for parallel pairs (eqs. 1-3), the distance
rule with sensor-id and nearest-match constraints for facing pairs (eqs. 4-5).

How the rules combine for any layout (docs/method.md, decision 4): every pair of sensors
gets the rule its geometry (or the layout's ``pairs:``) calls for, and people are grouped
biggest ROI first, each group holding at most one detection per sensor.
"""
from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations

import numpy as np
from scipy.optimize import linear_sum_assignment
from scipy.spatial import cKDTree

from ..detections import DetectionBatch
from ..layout import PARALLEL, Layout
from .common import canonical_order, options_from_mapping, rank_of, sorted_by_rank
from .registry import RuleSpec, register


@dataclass(frozen=True)
class PaperOptions:
    """The paper's rule takes Td from the layout and each sensor's horizontal FOV."""


def parallel_partners(batch: DetectionBatch, layout: Layout, a: int, b: int,
                      rank: np.ndarray) -> list[tuple]:
    """Eqs. 1-3 for one parallel pair: the (i, j) detection pairs that are one person.

    A detection of sensor a lies in the overlap when its top-view angle from sensor b's
    axis is within b's half horizontal FOV (and vice versa): it is also in b's view. Such
    detections of a and of b are paired one to one (decision 3), nearest first overall.
    Detections of a outside b's view are a's alone (eq. 1), and likewise for b (eq. 2).
    """
    geo_a, geo_b = layout.geometries[a], layout.geometries[b]
    # Canonical order in, so that ties in the assignment never depend on arrival order.
    ia = sorted_by_rank(np.flatnonzero(batch.sensor == a), rank)
    ib = sorted_by_rank(np.flatnonzero(batch.sensor == b), rank)
    overlap_a = ia[geo_b.top_view_angle(batch.position[ia]) <= geo_b.half_fov[0]]
    overlap_b = ib[geo_a.top_view_angle(batch.position[ib]) <= geo_a.half_fov[0]]
    if len(overlap_a) == 0 or len(overlap_b) == 0:
        return []
    diff = batch.position[overlap_a][:, None, :] - batch.position[overlap_b][None, :, :]
    rows, cols = linear_sum_assignment(np.linalg.norm(diff, axis=-1))
    return list(zip(overlap_a[rows].tolist(), overlap_b[cols].tolist()))


class PaperRule:
    """Groups each detection, biggest ROI first, with its eq.-3 partner from every parallel
    sensor and its nearest detection closer than Td from every facing sensor (eq. 5);
    keeps the group's first (biggest-ROI) detection."""

    def __init__(self, layout: Layout, options: PaperOptions | None = None):
        self.layout = layout
        self.threshold = layout.fusion.distance_threshold
        ids = layout.sensor_ids
        self.parallel = np.array([[a != b and layout.pair_configuration(a, b) == PARALLEL
                                   for b in ids] for a in ids], dtype=bool)

    def fuse(self, batch: DetectionBatch) -> np.ndarray:
        n = len(batch)
        owner = np.arange(n)
        if n == 0:
            return owner
        order = canonical_order(batch)
        rank = rank_of(order)
        sensor = batch.sensor.tolist()
        present = sorted(set(sensor))
        partner: dict[tuple[int, int], int] = {}
        for a, b in combinations(present, 2):
            if self.parallel[a, b]:
                for i, j in parallel_partners(batch, self.layout, a, b, rank):
                    partner[(i, b)] = j
                    partner[(j, a)] = i
        close = cKDTree(batch.position).query_pairs(np.nextafter(self.threshold, 0.0),
                                                    output_type="ndarray")
        neighbours: list[list[int]] = [[] for _ in range(n)]
        for i, j in close.tolist():
            if sensor[i] != sensor[j] and not self.parallel[sensor[i], sensor[j]]:
                neighbours[i].append(j)
                neighbours[j].append(i)
        grouped = np.zeros(n, dtype=bool)
        for i in order.tolist():
            if grouped[i]:
                continue
            grouped[i] = True
            members = self._facing_matches(batch, i, neighbours[i], grouped, rank)
            members += [j for s in present
                        if (j := partner.get((i, s))) is not None and not grouped[j]]
            for j in members:
                grouped[j] = True
                owner[j] = i
        return owner

    def _facing_matches(self, batch, i, candidates, grouped, rank) -> list[int]:
        """Eq. 5: per other (facing) sensor, the nearest ungrouped detection closer than Td."""
        nearest: dict[int, tuple[float, int]] = {}
        for j in candidates:
            if grouped[j]:
                continue
            dist = float(np.linalg.norm(batch.position[i] - batch.position[j]))
            s = int(batch.sensor[j])
            if s not in nearest or (dist, rank[j]) < nearest[s][:2]:
                nearest[s] = (dist, rank[j], j)
        return [j for _, _, j in nearest.values()]

    def reset(self) -> None:
        """Stateless."""


register(RuleSpec("paper", PaperRule,
                  lambda raw, where: options_from_mapping(PaperOptions, raw, where),
                  "the paper: angle rule for parallel pairs, distance + sensor-id + nearest "
                  "rule for facing pairs"))
