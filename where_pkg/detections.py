"""Plain data of the pipeline: unit detections, frames, fused humans, and their array form."""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Iterable, Sequence

import numpy as np

if TYPE_CHECKING:
    from .layout import Layout


class DetectionError(ValueError):
    """A detection that cannot be fused (unknown sensor, non-finite position, bad ROI)."""


@dataclass(frozen=True)
class Detection:
    """One human as one unit saw it.

    ``position`` is the torso centre in the unit's optical frame (x right, y down,
    z forward, metres); ``roi`` is (x, y, w, h) in that unit's image, pixels.
    """

    sensor: str
    name: str
    position: tuple[float, float, float]
    roi: tuple[float, float, float, float]
    confidence: float = 1.0
    joints: tuple[tuple[float, float, float], ...] = ()   # same frame as position, metres
    joint_names: tuple[str, ...] = ()                      # one per joint (head, left_hand...)

    @property
    def roi_size(self) -> float:
        """The paper's ROI size: w * h."""
        return self.roi[2] * self.roi[3]


@dataclass(frozen=True)
class Frame:
    """The detections of all units that are fused together, with their capture stamp."""

    stamp: float
    detections: tuple[Detection, ...] = ()


@dataclass(frozen=True)
class FusedHuman:
    """One person: the kept detection (``position`` in psn) and those it replaced."""

    kept: Detection
    position: tuple[float, float, float]
    merged: tuple[Detection, ...] = ()
    #: The kept detection's joints in psn (its ``joint_names``); empty when it has none.
    joints: tuple[tuple[float, float, float], ...] = ()
    #: The global tracker's name for the person ("" until confirmed) and velocity, psn m/s.
    name: str = ""
    velocity: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass
class DetectionBatch:
    """A frame's detections as arrays, positions already in psn, for the fusion rules."""

    detections: Sequence[Detection]
    sensor: np.ndarray          # (N,) index into layout.sensor_ids
    position: np.ndarray        # (N, 3) psn, metres
    optical: np.ndarray         # (N, 3) the unit's optical frame, metres
    roi: np.ndarray             # (N, 4) x, y, w, h pixels
    roi_size: np.ndarray = field(init=False)
    #: (S,) the units whose frame this is, with reports or none (None: not known; a rule
    #: then takes the units with a report): a unit with no frame is no evidence of absence.
    present: np.ndarray | None = None

    def __post_init__(self):
        self.roi_size = self.roi[:, 2] * self.roi[:, 3]

    def __len__(self) -> int:
        return len(self.detections)

    @functools.cached_property
    def order(self) -> np.ndarray:
        """Detection indices, biggest ROI first; ties by sensor, name, then position.

        Rules walk detections in this order so that their result never depends on the
        order in which the units' detections arrived.
        """
        if not self.detections:
            return np.zeros(0, dtype=np.intp)
        names = np.array([d.name for d in self.detections])
        return np.lexsort((self.roi[:, 1], self.roi[:, 0], self.position[:, 2],
                           self.position[:, 1], self.position[:, 0], names, self.sensor,
                           -self.roi_size))

    @functools.cached_property
    def rank(self) -> np.ndarray:
        """Inverse of ``order``: rank[i] is detection i's place in it."""
        rank = np.empty_like(self.order)
        rank[self.order] = np.arange(len(self.order))
        return rank


def validate_detection(det: Detection, layout: Layout) -> None:
    """Raise DetectionError naming what is wrong with one detection."""
    if det.sensor not in layout.index:
        raise DetectionError(f"detection {det.name!r}: unknown sensor {det.sensor!r} "
                             f"(calibrated: {layout.sensor_ids})")
    if len(det.position) != 3 or not all(math.isfinite(v) for v in det.position):
        raise DetectionError(f"detection {det.sensor}/{det.name}: position must be 3 finite "
                             f"numbers, got {list(det.position)}")
    if len(det.roi) != 4 or not all(math.isfinite(v) for v in det.roi):
        raise DetectionError(f"detection {det.sensor}/{det.name}: roi must be 4 finite numbers "
                             f"(x, y, w, h), got {list(det.roi)}")
    if det.roi[2] <= 0 or det.roi[3] <= 0:
        raise DetectionError(f"detection {det.sensor}/{det.name}: roi width and height must be "
                             f"positive, got {list(det.roi)}")


def to_batch(detections: Sequence[Detection], layout: Layout,
             present: Iterable[str] | None = None) -> DetectionBatch:
    """Validate detections and put them in psn with the calibration; ``present``: the ids
    of the units whose frames these are (reports or none), where known."""
    for det in detections:
        validate_detection(det, layout)
    n = len(detections)
    sensor = np.fromiter((layout.index[d.sensor] for d in detections), dtype=np.intp, count=n)
    optical = np.array([d.position for d in detections], dtype=float).reshape(n, 3)
    roi = np.array([d.roi for d in detections], dtype=float).reshape(n, 4)
    rotation = layout.stacked_rotation[sensor]
    position = np.einsum("nij,nj->ni", rotation, optical) + layout.stacked_position[sensor]
    mask = None
    if present is not None:
        mask = np.zeros(len(layout.sensor_ids), dtype=bool)
        mask[[layout.index[sid] for sid in present if sid in layout.index]] = True
        mask[sensor] = True
    return DetectionBatch(detections, sensor, position, optical, roi, present=mask)
