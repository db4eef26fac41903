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
    #: The global tracker's id of the person's track, the same from their first frame on,
    #: tentative or named (0: not tracked). Names are given only to confirmed tracks; the
    #: id says that an unnamed human is the one of the frame before.
    track: int = 0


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
    #: The frame's capture stamp, seconds (None: not known; frames are then the clock).
    stamp: float | None = None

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

    def in_order(self) -> "DetectionBatch":
        """This batch with its detections in ``order``: what the fusion gives the rules, so
        that no tie anywhere in them (an argmin, an assignment between equal costs, two
        reports of one unit at one place) is broken by the order they arrived in."""
        order = self.order
        if np.array_equal(order, np.arange(len(order))):
            return self
        ordered = DetectionBatch([self.detections[i] for i in order.tolist()],
                                 self.sensor[order], self.position[order],
                                 self.optical[order], self.roi[order], present=self.present,
                                 stamp=self.stamp)
        ordered.__dict__["order"] = np.arange(len(order))   # known: not sorted again
        return ordered

    @functools.cached_property
    def rank(self) -> np.ndarray:
        """Inverse of ``order``: rank[i] is detection i's place in it."""
        rank = np.empty_like(self.order)
        rank[self.order] = np.arange(len(self.order))
        return rank


#: Largest coordinate (metres) a position or joint may have: farther is a corrupt message (and
#: squared distances stay far from overflow).
MAX_METRES = 1000.0
#: Longest human or joint name, characters.
MAX_NAME = 64


def name_problem(name: str) -> str | None:
    """What is wrong with a human's or joint's name (empty, too long, unprintable), or None."""
    if name and len(name) <= MAX_NAME and name.isprintable():
        return None
    if not name:
        return "must not be empty"
    if len(name) > MAX_NAME:
        return f"longer than {MAX_NAME} characters ({len(name)})"
    return f"has unprintable characters: {name!r}"


def _point_problem(point: Sequence[float]) -> str | None:
    x, y, z = point
    # One chained comparison per axis: NaN fails it as an infinity or a huge value does.
    if -MAX_METRES <= x <= MAX_METRES and -MAX_METRES <= y <= MAX_METRES \
            and -MAX_METRES <= z <= MAX_METRES:
        return None
    axis, value = next((a, v) for a, v in zip("xyz", point)
                       if not -MAX_METRES <= v <= MAX_METRES)
    return f".{axis}: {value!r} (need a finite number of metres within {MAX_METRES:g})"


def detection_problem(det: Detection) -> str | None:
    """What is wrong with one detection in itself (the field, named as in a Human message,
    and its value), or None: its name, a finite and bounded position, a confidence in 0..1,
    named joints. What depends on the calibration is ``calibration_problem``'s, what depends
    on the unit's frame ``frame_problem``'s."""
    problem = name_problem(det.name)
    if problem:
        return f"name {problem}"
    problem = _point_problem(det.position)
    if problem:
        return f"position{problem}"
    if not 0.0 <= det.confidence <= 1.0:     # NaN fails too
        return f"confidence: {det.confidence!r} (need 0..1)"
    if len(det.joints) != len(det.joint_names):
        return f"joints: {len(det.joints)} points but {len(det.joint_names)} joint_names"
    for k, (point, name) in enumerate(zip(det.joints, det.joint_names)):
        problem = name_problem(name)
        if problem:
            return f"joint_names[{k}] {problem}"
        problem = _point_problem(point)
        if problem:
            return f"joints[{k}] ({name}){problem}"
    if len(set(det.joint_names)) != len(det.joint_names):
        return f"joint_names: a name given twice in {list(det.joint_names)}"
    return None


def calibration_problem(det: Detection, layout: Layout) -> str | None:
    """What makes a detection unusable with this calibration (unknown sensor, a position or
    ROI that is no finite numbers, an empty ROI), or None."""
    if det.sensor not in layout.index:
        return (f"detection {det.name!r}: unknown sensor {det.sensor!r} "
                f"(calibrated: {layout.sensor_ids})")
    if len(det.position) != 3 or not all(math.isfinite(v) for v in det.position):
        return (f"detection {det.sensor}/{det.name}: position must be 3 finite numbers, got "
                f"{list(det.position)}")
    if len(det.roi) != 4 or not all(math.isfinite(v) for v in det.roi):
        return (f"detection {det.sensor}/{det.name}: roi must be 4 finite numbers (x, y, w, h), "
                f"got {list(det.roi)}")
    if det.roi[2] <= 0 or det.roi[3] <= 0:
        return (f"detection {det.sensor}/{det.name}: roi width and height must be positive, "
                f"got {list(det.roi)}")
    return None


def validate_detection(det: Detection, layout: Layout) -> None:
    """Raise DetectionError naming what makes one detection unusable with the calibration
    (what every fusion checks, offline and live)."""
    problem = calibration_problem(det, layout)
    if problem:
        raise DetectionError(problem)


def frame_problem(sensor: str, detections: Sequence[Detection], layout: Layout) -> str | None:
    """Why one unit's frame cannot be fused live, or None, prefixed by its kind:
    ``bad_detection`` (a human of another sensor, one the calibration cannot use, behind the
    sensor, or with a box outside its image) or ``duplicate_name`` (a name twice)."""
    width, height = layout.sensors[sensor].image_size
    for det in detections:
        if det.sensor != sensor:
            return f"bad_detection: human names sensor {det.sensor!r} in {sensor!r}'s frame"
        problem = calibration_problem(det, layout)
        if problem:
            return f"bad_detection: {problem}"
        if not det.position[2] > 0.0:
            return (f"bad_detection: {sensor}/{det.name}: position z (forward) must be > 0 "
                    f"m (in front of the sensor), got {det.position[2]!r}")
        x, y, w, h = det.roi
        # One pixel of slack: boxes scaled from a smaller capture resolution round up.
        if x < 0 or y < 0 or x + w > width + 1 or y + h > height + 1:
            return (f"bad_detection: {sensor}/{det.name}: roi {list(det.roi)} leaves the "
                    f"{width}x{height} image (image_size)")
    names = set()
    for det in detections:
        if det.name in names:
            return f"duplicate_name: {det.name!r} twice in one frame"
        names.add(det.name)
    return None


def _checked_arrays(detections: Sequence[Detection], layout: Layout):
    """(sensor index, optical positions, ROIs) when every detection is plainly usable,
    checked at once (a frame of 70 detections one by one took a tenth of a live fusion);
    None when one may not be, for ``validate_detection`` to say which."""
    n = len(detections)
    try:
        sensor = np.fromiter((layout.index[d.sensor] for d in detections), dtype=np.intp,
                             count=n)
        optical = np.array([d.position for d in detections])
        roi = np.array([d.roi for d in detections])
    except (KeyError, TypeError, ValueError):
        return None
    if n == 0:
        return sensor, np.zeros((0, 3)), np.zeros((0, 4))
    plain = (optical.shape == (n, 3) and roi.shape == (n, 4)
             and optical.dtype.kind in "fiu" and roi.dtype.kind in "fiu")
    if not (plain and np.isfinite(optical).all() and np.isfinite(roi).all()
            and (roi[:, 2:] > 0).all()):
        return None
    return sensor, np.asarray(optical, dtype=float), np.asarray(roi, dtype=float)


def to_batch(detections: Sequence[Detection], layout: Layout,
             present: Iterable[str] | None = None,
             stamp: float | None = None) -> DetectionBatch:
    """Validate detections and put them in psn with the calibration; ``present``: the ids
    of the units whose frames these are (reports or none), where known; ``stamp``: the
    frame's capture time, seconds, where known."""
    n = len(detections)
    arrays = _checked_arrays(detections, layout)
    if arrays is None:
        for det in detections:
            validate_detection(det, layout)   # names the first unusable detection
        sensor = np.fromiter((layout.index[d.sensor] for d in detections), dtype=np.intp,
                             count=n)
        optical = np.array([d.position for d in detections], dtype=float).reshape(n, 3)
        roi = np.array([d.roi for d in detections], dtype=float).reshape(n, 4)
    else:
        sensor, optical, roi = arrays
    rotation = layout.stacked_rotation[sensor]
    position = np.einsum("nij,nj->ni", rotation, optical) + layout.stacked_position[sensor]
    mask = None
    if present is not None:
        mask = np.zeros(len(layout.sensor_ids), dtype=bool)
        mask[[layout.index[sid] for sid in present if sid in layout.index]] = True
        mask[sensor] = True
    return DetectionBatch(detections, sensor, position, optical, roi, present=mask,
                          stamp=None if stamp is None else float(stamp))
