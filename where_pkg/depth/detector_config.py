"""The depth detector's settings (``~detector`` of a unit, ``detector:`` of a scenario)."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from ..config import parse_settings, require
from ..tracking.unit_tracker import TrackerConfig


@dataclass(frozen=True)
class DetectorConfig:
    """Settings of :class:`HumanDetector`; every length in metres.

    Attributes
    ----------
    sample_width : columns of the working grid; the detector uses every
        ``max(1, width // sample_width)``-th pixel of each row and column (80: every 4th
        pixel of 320x240, every 8th of 640x480, so both capture modes detect alike; points
        are then 2.7 cm apart on a person 4 m away, two per floor cell).
    point_spacing : nearer people are thinned to about this spacing of their points (every
        2nd or 4th working pixel), so that the work per person does not grow as 1 / z^2.
    bg_tolerance, bg_tolerance_z2 : a reading is foreground if nearer than the background
        by more than ``bg_tolerance + bg_tolerance_z2 * z**2`` (a Kinect's depth noise and
        quantisation step grow with z^2).
    bg_alpha : weight of a new reading in the running mean of a matching background pixel.
    stable_frames : frames a farther reading (something that was in front has left) or a
        first reading of a pixel must repeat before it becomes the background.
    absorb_frames : frames a nearer reading that is no person must stay (a chair moved)
        before it becomes the background.
    floor_cut : points lower than this over the floor are dropped.
    floor_search : distance from the calibrated floor within which background points are
        taken as floor when the floor plane is refined.
    max_floor_tilt, max_floor_shift : a refined floor plane further from the calibrated one
        than these (degrees, metres at the sensor) is refused (the calibration is kept).
    cell : side of a cell of the floor grid.
    head_separation : least distance between two people's head peaks.
    head_prominence : least dip of the height map between two peaks for them to be two
        people (shoulders are about 0.3 m below the top of the head).
    body_reach : farthest a point of a person lies from their head peak on the floor.
    min_height, max_height : a person's top (head or raised hand) lies between these.
    min_width, max_width : the width of a person seen from the sensor lies between these.
    min_area : least visible surface of a person, square metres (a body seen whole shows
        about 0.6; a person half cut by the image border about 0.3).
    full_area : visible surface of confidence 1, square metres.
    torso_ratio : torso centre height as a fraction of the body height.
    default_height : body height assumed when the top of the head is out of the image.
    half_width, half_depth : half a body's width (shoulders and arms) and its front-back
        half depth at the torso. The body's cross-section is taken as an ellipse of these
        semi-axes: its visible half width tells how the person is turned, and so how far
        behind the visible surface the centre lies. ``half_depth`` is an effective value:
        the arms hanging beside the torso (at the centre's depth) flatten what a frontal
        view sees, 0.09 m against the torso's own 0.12 m. The centre of people cut at one
        side, by the image border or by someone nearer in front of them, lies
        ``half_width`` from the edge of what is seen.
    hand_reach : a hand is away from the body if farther than this from the body axis ...
    hand_above_head : ... or higher than this above the top of the head.
    tracker : settings of the per-unit tracker.
    """

    sample_width: int = 80
    point_spacing: float = 0.03
    bg_tolerance: float = 0.05
    bg_tolerance_z2: float = 0.01
    bg_alpha: float = 0.05
    stable_frames: int = 3
    absorb_frames: int = 300
    floor_cut: float = 0.12
    floor_search: float = 0.25
    max_floor_tilt: float = 5.0
    max_floor_shift: float = 0.25
    cell: float = 0.05
    head_separation: float = 0.3
    head_prominence: float = 0.15
    body_reach: float = 1.0
    min_height: float = 1.0
    max_height: float = 2.3
    min_width: float = 0.1
    max_width: float = 1.2
    min_area: float = 0.08
    full_area: float = 0.5
    torso_ratio: float = 0.575
    default_height: float = 1.75
    half_width: float = 0.22
    half_depth: float = 0.09
    hand_reach: float = 0.4
    hand_above_head: float = 0.1
    tracker: TrackerConfig = field(default_factory=TrackerConfig)

    def validate(self, where: str) -> None:
        """ConfigError naming the key and value of a setting out of range."""
        require(self.sample_width >= 8, where, "sample_width", self.sample_width,
                "must be >= 8 columns")
        for key in ("stable_frames", "absorb_frames"):
            value = getattr(self, key)
            require(value >= 1, where, key, value, "must be >= 1 frame")
        require(0 < self.bg_alpha <= 1, where, "bg_alpha", self.bg_alpha, "must be in (0, 1]")
        for key in ("point_spacing", "bg_tolerance", "floor_cut", "floor_search",
                    "max_floor_shift", "cell", "head_separation", "body_reach", "min_height",
                    "min_width", "min_area", "full_area", "torso_ratio", "default_height",
                    "half_width", "half_depth", "hand_reach"):
            value = getattr(self, key)
            require(value > 0, where, key, value, "must be > 0")
        for key in ("bg_tolerance_z2", "head_prominence", "hand_above_head"):
            value = getattr(self, key)
            require(value >= 0, where, key, value, "must be >= 0")
        require(0 < self.max_floor_tilt < 45, where, "max_floor_tilt", self.max_floor_tilt,
                "must be in (0, 45) degrees")
        require(self.max_height > self.min_height, where, "max_height", self.max_height,
                f"must be > min_height ({self.min_height})")
        require(self.max_width > self.min_width, where, "max_width", self.max_width,
                f"must be > min_width ({self.min_width})")
        require(self.torso_ratio < 1, where, "torso_ratio", self.torso_ratio, "must be < 1")
        require(self.cell <= 0.5 * self.head_separation, where, "cell", self.cell,
                f"must be at most half head_separation ({self.head_separation})")
        self.tracker.validate(f"{where}.tracker")


def detector_config(raw: Any, where: str = "detector") -> DetectorConfig:
    """A validated DetectorConfig from a mapping (ROS parameters; ``tracker`` a nested
    mapping); ConfigError naming the key and value of anything unknown or out of range."""
    return parse_settings(DetectorConfig, raw, where)
