"""The baseline of the paper's refs. 12-14: detections closer than Td are one person."""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..detections import DetectionBatch
from .common import close_pairs, component_labels, owners_from_labels
from .interface import FusionResult

if TYPE_CHECKING:
    from ..layout import Layout


@dataclass(frozen=True)
class DistanceOptions:
    """The baseline has no options beyond the layout's ``distance_threshold``."""


class DistanceRule:
    """Any two detections closer than Td (3D, psn) are the same person, whoever saw them;
    the chain of such pairs is one person, and the biggest ROI is kept."""

    def __init__(self, layout: Layout, options: DistanceOptions | None = None):
        self.threshold = layout.fusion.distance_threshold

    def fuse(self, batch: DetectionBatch) -> FusionResult:
        if len(batch) == 0:
            return FusionResult(np.zeros(0, dtype=np.intp))
        # close_pairs keeps pairs with distance <= r; the paper's test is strict (< Td).
        i, j, _ = close_pairs(batch.position, np.nextafter(self.threshold, 0.0))
        labels = component_labels(len(batch), i, j)
        return FusionResult(owners_from_labels(labels, batch.order))

    def settle(self) -> None:
        """Learns nothing."""

    def reset(self) -> None:
        """Stateless."""

    def report(self) -> dict[str, dict]:
        """Learns nothing."""
        return {}
