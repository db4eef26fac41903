"""The ``fusion.where`` block of a layout: the error model's priors and the rule's settings."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from ...config import require

#: Neighbourhood of a pair the learners take from, metres (see calibration.learning_pairs).
ISOLATION_RADIUS = 0.8


@dataclass(frozen=True)
class CalibrationError:
    """Expected calibration error of each sensor, one standard deviation."""

    translation: float = 0.05   # metres, per axis
    rotation: float = 1.0       # degrees

    def validate(self, where: str) -> None:
        require(self.translation >= 0, where, "translation", self.translation, "must be >= 0 m")
        require(0 <= self.rotation < 45, where, "rotation", self.rotation,
                "must be in [0, 45) degrees")


@dataclass(frozen=True)
class WhereOptions:
    """Options of the ``where`` rule (the ``fusion.where`` block of a layout).

    The noise and calibration values are priors: with ``learn_errors`` the rule learns each
    unit's real noise, bias and calibration offset from the stream and gates with those.
    What a unit reports (body centre or near surface) and its noise, where known, are the
    sensor's ``measurement`` entry in the layout.
    """

    calibration_error: CalibrationError = field(default_factory=CalibrationError)
    depth_noise: float = 0.0015    # sigma of depth at 1 m, metres; grows with depth^2
    position_noise: float = 0.05   # sigma of a report, metres, for units that state none
    surface_sigma: float = 0.08    # how much a near-surface report's offset varies, metres
    gate: float = 0.95             # probability inside the association gate (chi-square, 2 dof)
    max_distance: float = 1.5      # never associate farther apart than this, metres
    view_margin: float = 0.10      # a sensor still sees a person whose centre is this far
    #                                outside its view (part of a body half-width), metres
    memory_frames: int = 15        # frames of agreement for full stream evidence; 0 = off
    memory_bonus: float = 6.0      # cost credit (Mahalanobis^2) of full stream evidence
    chunk_size: int = 128          # detections solved together (bounds the dense work)
    self_calibration: bool = True  # learn each sensor's systematic offset from the stream
    learn_errors: bool = True      # learn each sensor's noise along and across its rays
    reject_false: bool = True      # judge by the other units, looking: drop the lone reports
    #                                they contradict, merge what they say is one person
    calibration_radius: float = 0.6  # farthest apart a lone pair it learns from may be, m
    calibration_window: int = 300  # frames the learnt estimates average over
    calibration_min_pairs: int = 10  # pairs a sensor took part in before it is corrected

    def validate(self, where: str) -> None:
        for key in ("depth_noise", "position_noise", "surface_sigma", "view_margin",
                    "memory_bonus"):
            value = getattr(self, key)
            require(value >= 0, where, key, value, "must be >= 0")
        require(0 < self.gate < 1, where, "gate", self.gate, "must be a probability in (0, 1)")
        require(self.max_distance > 0, where, "max_distance", self.max_distance,
                "must be > 0 m")
        require(self.memory_frames >= 0, where, "memory_frames", self.memory_frames,
                "must be >= 0")
        require(self.chunk_size >= 2, where, "chunk_size", self.chunk_size, "must be >= 2")
        require(0 < self.calibration_radius <= ISOLATION_RADIUS, where,
                "calibration_radius", self.calibration_radius,
                f"must be in (0, {ISOLATION_RADIUS}] m (the isolation radius)")
        for key in ("calibration_window", "calibration_min_pairs"):
            value = getattr(self, key)
            require(value >= 1, where, key, value, "must be >= 1")

    @property
    def gate_value(self) -> float:
        """Chi-square quantile for 2 degrees of freedom."""
        return -2.0 * math.log(1.0 - self.gate)
