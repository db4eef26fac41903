"""Fusion of unit detections into one set of people; rules are picked by name (registry)."""
from __future__ import annotations

from typing import TYPE_CHECKING, Iterable, Sequence

import numpy as np

from ..detections import Detection, DetectionBatch, FusedHuman, to_batch
from .interface import FusionResult, FusionRule, RuleSpec
from .registry import RULES

if TYPE_CHECKING:
    from ..layout import Layout

__all__ = ["Fuser", "FusionResult", "FusionRule", "RULES", "RuleSpec", "build_rule",
           "humans_from_owners"]


def build_rule(layout: Layout) -> FusionRule:
    """The rule the layout's ``fusion.method`` names, with its parsed option block."""
    return RULES[layout.fusion.method].build(layout, layout.fusion.rule_options())


def humans_from_owners(batch: DetectionBatch, owner: np.ndarray,
                       position: np.ndarray | None = None,
                       layout: Layout | None = None) -> list[FusedHuman]:
    """One FusedHuman per kept detection (owner[i] == i), biggest ROI first (owner -1: a
    detection the rule judged false, in no human); its position
    from ``position`` (the rule's estimate) or else the kept detection's own; with the
    ``layout``, the kept detection's joints in psn."""
    position = batch.position if position is None else position
    order = batch.order.tolist()
    merged: dict[int, list[Detection]] = {}
    for i in order:
        if owner[i] != i and owner[i] >= 0:
            merged.setdefault(int(owner[i]), []).append(batch.detections[i])
    return [FusedHuman(batch.detections[i], tuple(float(v) for v in position[i]),
                       tuple(merged.get(i, ())), _psn_joints(batch.detections[i], layout))
            for i in order if owner[i] == i]


def _psn_joints(det: Detection, layout: Layout | None) -> tuple:
    if layout is None or not det.joints:
        return ()
    points = layout.geometry(det.sensor).to_psn(np.asarray(det.joints, dtype=float))
    return tuple(tuple(float(v) for v in p) for p in points)


class Fuser:
    """A layout's fusion rule applied frame after frame (some rules use the stream)."""

    def __init__(self, layout: Layout):
        self.layout = layout
        self.method = layout.fusion.method
        self.rule = build_rule(layout)
        #: The last frame's detections the rule judged false (in no human), canonical order.
        self.rejected: list[Detection] = []

    def fuse(self, detections: Sequence[Detection],
             present: Iterable[str] | None = None,
             stamp: float | None = None) -> list[FusedHuman]:
        """Fuse one frame; raises DetectionError naming a bad detection. ``present``: the
        units whose frames these are, reports or none (a live fusion knows; offline, the
        units with a report are taken as the frame's). ``stamp``: the frame's time in
        seconds, where known (``where`` learns noise from tracks only where a unit's
        sightings are at most 0.6 s apart)."""
        batch = to_batch(detections, self.layout, present, stamp).in_order()
        result = self.rule.fuse(batch)
        self.rejected = [det for det, owner in zip(batch.detections, result.owner.tolist())
                         if owner < 0]
        return humans_from_owners(batch, result.owner, result.position, self.layout)

    def settle(self) -> None:
        """The learning the rule put off until this frame's output is out (optional: the
        next ``fuse`` does it first)."""
        self.rule.settle()

    def reset(self) -> None:
        self.rule.reset()

    def report(self) -> dict[str, dict]:
        """What the rule learnt of each unit, by sensor id (empty for rules that learn
        nothing)."""
        return self.rule.report()
