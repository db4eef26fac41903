"""The paper's rules, faithfully: the angle rule for parallel pairs (eqs. 1-3), the distance
rule with sensor-id and nearest-match constraints for facing pairs (eqs. 4-5).

How the rules combine for any layout (docs/method.md, decision 4): every pair of sensors
gets the rule its geometry (or the layout's ``pairs:``) calls for, and people are grouped
biggest ROI first, each group holding at most one detection per sensor.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from scipy.optimize import linear_sum_assignment

from ..detections import DetectionBatch
from ..sensors import PARALLEL
from .common import close_pairs
from .interface import FusionResult

if TYPE_CHECKING:
    from ..layout import Layout


@dataclass(frozen=True)
class PaperOptions:
    """The paper's rule takes Td from the layout and each sensor's horizontal FOV."""


def parallel_partners(batch: DetectionBatch, layout: Layout, a: int, b: int,
                      of_a: np.ndarray, of_b: np.ndarray) -> list[tuple]:
    """Eqs. 1-3 for one parallel pair: the (i, j) detection pairs that are one person.

    A detection of sensor a lies in the overlap when its top-view angle from sensor b's
    axis is within b's half horizontal FOV (and vice versa): it is also in b's view. Such
    detections of a and of b are paired one to one (decision 3), nearest overall.
    Detections of a outside b's view are a's alone (eq. 1), and likewise for b (eq. 2).
    ``of_a``, ``of_b``: the sensors' detections in canonical order, so that ties in the
    assignment never depend on arrival order.
    """
    geo_a, geo_b = layout.geometries[a], layout.geometries[b]
    overlap_a = of_a[geo_b.top_view_angle(batch.position[of_a]) <= geo_b.half_fov[0]]
    if len(overlap_a) == 0:
        return []
    overlap_b = of_b[geo_a.top_view_angle(batch.position[of_b]) <= geo_a.half_fov[0]]
    if len(overlap_b) == 0:
        return []
    diff = batch.position[overlap_a][:, None, :] - batch.position[overlap_b][None, :, :]
    rows, cols = linear_sum_assignment(np.sqrt((diff ** 2).sum(-1)))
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
        # Parallel pairs whose views can share a person at all (within both depth ranges).
        reach = np.array([g.depth_range[1] for g in layout.geometries])
        apart = np.linalg.norm(layout.stacked_position[:, None] - layout.stacked_position[None],
                               axis=-1)
        self.parallel_pairs = [(a, b) for a, b in zip(*np.nonzero(np.triu(
            self.parallel & (apart <= reach[:, None] + reach[None, :]), 1)))]

    def fuse(self, batch: DetectionBatch) -> FusionResult:
        n = len(batch)
        owner = np.arange(n)
        if n == 0:
            return FusionResult(owner)
        order = batch.order
        sensor = batch.sensor.tolist()
        by_sensor: dict[int, list[int]] = {}
        for i in order.tolist():
            by_sensor.setdefault(sensor[i], []).append(i)
        partners: list[list[int]] = [[] for _ in range(n)]
        for a, b in self.parallel_pairs:
            if a in by_sensor and b in by_sensor:
                for i, j in parallel_partners(batch, self.layout, int(a), int(b),
                                              np.array(by_sensor[a]), np.array(by_sensor[b])):
                    partners[i].append(j)
                    partners[j].append(i)
        close_i, close_j, dist = close_pairs(batch.position, np.nextafter(self.threshold, 0.0))
        rank = batch.rank.tolist()
        neighbours: list[list[tuple]] = [[] for _ in range(n)]
        for i, j, d in zip(close_i.tolist(), close_j.tolist(), dist.tolist()):
            if sensor[i] != sensor[j] and not self.parallel[sensor[i], sensor[j]]:
                neighbours[i].append((d, rank[j], j))
                neighbours[j].append((d, rank[i], i))
        grouped = [False] * n
        for i in order.tolist():
            if grouped[i]:
                continue
            grouped[i] = True
            # Eq. 5: per other (facing) sensor, the nearest ungrouped detection within Td.
            nearest: dict[int, tuple] = {}
            for candidate in neighbours[i]:
                j = candidate[2]
                if not grouped[j] and (sensor[j] not in nearest
                                       or candidate < nearest[sensor[j]]):
                    nearest[sensor[j]] = candidate
            members = [c[2] for c in nearest.values()]
            members += [j for j in partners[i] if not grouped[j]]
            for j in members:
                grouped[j] = True
                owner[j] = i
        return FusionResult(owner)

    def settle(self) -> None:
        """Learns nothing."""

    def reset(self) -> None:
        """Stateless."""

    def report(self) -> dict[str, dict]:
        """Learns nothing."""
        return {}
