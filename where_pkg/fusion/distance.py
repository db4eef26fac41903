"""The baseline of the paper's refs. 12-14: detections closer than Td are one person."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from ..detections import DetectionBatch
from ..layout import Layout
from .common import canonical_order, options_from_mapping, owners_from_labels, rank_of
from .registry import RuleSpec, register


@dataclass(frozen=True)
class DistanceOptions:
    """The baseline has no options beyond the layout's ``distance_threshold``."""


def close_pair_components(points: np.ndarray, radius: float) -> np.ndarray:
    """Component label per point of the graph 'closer than radius' (transitively)."""
    n = len(points)
    if n == 0:
        return np.zeros(0, dtype=np.intp)
    pairs = cKDTree(points).query_pairs(radius, output_type="ndarray")
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    return connected_components(graph, directed=False)[1]


class DistanceRule:
    """Any two detections closer than Td (3D, psn) are the same person, whoever saw them;
    the chain of such pairs is one person, and the biggest ROI is kept."""

    def __init__(self, layout: Layout, options: DistanceOptions | None = None):
        self.threshold = layout.fusion.distance_threshold

    def fuse(self, batch: DetectionBatch) -> np.ndarray:
        # query_pairs keeps pairs with distance <= r; the paper's test is strict (< Td).
        labels = close_pair_components(batch.position, np.nextafter(self.threshold, 0.0))
        return owners_from_labels(labels, rank_of(canonical_order(batch)))

    def reset(self) -> None:
        """Stateless."""


register(RuleSpec("distance", DistanceRule,
                  lambda raw, where: options_from_mapping(DistanceOptions, raw, where),
                  "baseline: merge every pair closer than Td, keep the biggest ROI"))
