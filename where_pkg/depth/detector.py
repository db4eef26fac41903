"""People in one fixed depth sensor's images: background model, floor removal, clustering.

The method is that of OpenPTrack's ground-based people detector, on depth alone:

1. a per-pixel background model (the static scene) gives the foreground: readings nearer
   than the background by more than the sensor's noise;
2. foreground pixels (subsampled) become 3-D points; the floor plane (the calibrated pose,
   refined on the background's floor points) gives each point's height and floor position;
   points near the floor are dropped (feet, shadows, the floor itself);
3. the points fill an occupancy / top-height grid on the floor plane; connected components
   of it are groups of people; a component with several head peaks (local maxima of the
   height map far enough apart and separated by a dip) is split between them;
4. each piece is kept as a person if its top is at a person's height, its width a body's
   and it shows enough surface for its distance; its torso centre, ROI, head and raised
   hands are estimated from its points;
5. :class:`~where_pkg.tracking.unit_tracker.Tracker` names the people across frames, from
   their floor positions, measured body heights and which of them stands behind whom.

Frames (working grid): the detector works on every ``step``-th pixel; ``lat``/``along`` are
floor-plane coordinates across and along the ray from the sensor to a person.
"""
from __future__ import annotations

import logging
import math
import warnings
from dataclasses import dataclass, field
from typing import Any, Callable, NamedTuple, Sequence

import numpy as np
from scipy import ndimage

from ..detections import Detection
from ..config import parse_settings, require
from ..geometry import SensorGeometry
from .camera import Intrinsics
from ..tracking.unit_tracker import Tracker, TrackerConfig

LOG = logging.getLogger(__name__)

#: 8-connectivity on the floor grid.
_CONNECT8 = np.ones((3, 3), dtype=bool)
#: Body height fractions of the band whose points give the torso's axis and front surface.
TORSO_BAND = (0.35, 0.75)
#: Shoulder height as a fraction of the body height, and its distance from the body axis (m).
SHOULDER_RATIO, SHOULDER_OFFSET = 0.82, 0.18
#: Points within this distance of the body axis (m) give the top of the head: a hand raised
#: straight up is above the shoulder, farther out.
HEAD_RADIUS = 0.10
#: A hand is the part of an arm within this distance (m) of its farthest point from the shoulder.
HAND_SPAN = 0.08
#: Fewest points of a torso band that still give its centre (else the whole piece does).
MIN_BAND_POINTS = 10
#: A track is hidden behind a detection if its predicted centre lies in the detection's
#: bearing span and farther than the detection's centre by more than this (m): about a body's
#: front-to-back depth, so that a person is not taken as hidden behind their own detection.
HIDDEN_BEHIND = 0.25
#: Points farther than this (m) across the ray from the body axis are no torso (arms out).
CORE_HALF_WIDTH = 0.35
#: Least working-grid points of a hand (fewer: noise at the body's edge).
MIN_HAND_POINTS = 3
#: Sampled points kept when fitting the floor plane (enough for a well-determined fit).
FLOOR_FIT_POINTS = 20000
#: Floor points are where the background's surface normal is within 20 degrees of vertical.
FLOOR_LEVEL_COS = math.cos(math.radians(20.0))
#: A reading nearer than a piece's outline point by more than this (m) beside it hides the
#: piece there: more than a body's own front-to-side depth, less than the gap between two
#: people one behind the other.
OCCLUSION_STEP = 0.3
#: Working pixels looked across, beside an outline point, for the reading next to it: the
#: projector's shadow of a nearer body (no readings) lies between it and the far one's
#: outline, up to ~4 working pixels wide for bodies 1 m and 4 m away (the same at every
#: capture resolution, as the working grid is).
OCCLUDER_SEARCH = 4
#: A piece's side is hidden by something nearer if at least this fraction of its outline
#: points on that side, in the torso band, are.
OCCLUDED_SIDE = 0.5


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


# -- the floor ---------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class FloorPlane:
    """The floor in a sensor's optical frame: height over it is ``normal . p + offset``.

    ``across`` and ``along`` are unit vectors on the plane (the optical x axis and the
    forward direction, projected), so that (across . p, along . p) are floor coordinates
    with the sensor above the origin.
    """

    normal: np.ndarray
    offset: float
    across: np.ndarray = field(init=False, repr=False)
    along: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        normal = np.asarray(self.normal, dtype=float) / np.linalg.norm(self.normal)
        across = np.array([1.0, 0.0, 0.0]) - normal[0] * normal
        across /= np.linalg.norm(across)
        object.__setattr__(self, "normal", normal)
        object.__setattr__(self, "offset", float(self.offset))
        object.__setattr__(self, "across", across)
        object.__setattr__(self, "along", np.cross(normal, across))

    @classmethod
    def from_geometry(cls, geometry: SensorGeometry) -> "FloorPlane":
        """The floor z = 0 of the psn frame, seen from a sensor's (calibrated) pose."""
        return cls(geometry.optical_to_psn[2, :].copy(), float(geometry.position[2]))

    def height(self, points: np.ndarray) -> np.ndarray:
        """Height over the floor of optical points (..., 3)."""
        return np.asarray(points) @ self.normal + self.offset

    def point(self, across: float, along: float, height: float) -> np.ndarray:
        """The optical point (3,) at floor coordinates (across, along) and ``height``."""
        return across * self.across + along * self.along + (height - self.offset) * self.normal

    def angle_to(self, other: "FloorPlane") -> float:
        """Angle between the two planes' normals, degrees."""
        return math.degrees(math.acos(float(np.clip(self.normal @ other.normal, -1.0, 1.0))))

    def fit(self, points: np.ndarray, search: float, max_tilt: float, max_shift: float,
            min_points: int = 200) -> "FloorPlane | None":
        """The floor refined on optical points (N, 3) of the static scene, starting from this
        plane; None if too few points lie near it or the fit strays too far from it.

        Points within ``search`` of the plane are fitted (least squares, orthogonal), then
        the band shrinks round the new plane, twice, so that wall feet and furniture legs
        drop out.
        """
        plane: FloorPlane = self
        for band in (search, 0.4 * search, 0.2 * search):
            near = points[np.abs(plane.height(points)) < band]
            if len(near) < min_points:
                return None
            centre = near.mean(axis=0)
            normal = np.linalg.svd(near - centre, full_matrices=False)[2][2]
            if normal @ self.normal < 0.0:
                normal = -normal
            plane = FloorPlane(normal, float(-normal @ centre))
        if plane.angle_to(self) > max_tilt or abs(plane.offset - self.offset) > max_shift:
            return None
        return plane


# -- the background ----------------------------------------------------------------------------
class PixelClasses(NamedTuple):
    """How each working pixel's reading relates to the background (boolean masks)."""

    valid: np.ndarray      # a reading (depth > 0)
    near: np.ndarray       # nearer than the background: foreground
    far: np.ndarray        # farther than the background: what was there has gone
    match: np.ndarray      # the background itself
    unknown: np.ndarray    # a reading where the background is not known yet: foreground


class BackgroundModel:
    """Per-pixel depth of the static scene (metres; 0: not known), kept up to date.

    Rules (zero readings change nothing):

    - a reading within the tolerance of the background refines it (running mean);
    - a farther reading repeated ``stable_frames`` times replaces it: a person is always in
      front of the background, so whatever stood there has left (this is how a model begun
      with people in view clears);
    - a first reading of an unknown pixel repeated ``stable_frames`` times becomes it;
    - a nearer reading repeated ``absorb_frames`` times in a row becomes it (furniture
      moved), except where people are (``protect``): there the count starts over, so a
      person standing still for minutes stays foreground.
    """

    def __init__(self, shape: tuple[int, int], config: DetectorConfig):
        self.config = config
        self.depth = np.zeros(shape, dtype=np.float32)
        self.candidate = np.zeros(shape, dtype=np.float32)
        self.count = np.zeros(shape, dtype=np.int32)
        self.ready = False

    def tolerance(self, z: np.ndarray) -> np.ndarray:
        """Largest difference (m) from the background that is still noise, at depth z."""
        c = self.config
        return np.float32(c.bg_tolerance) + np.float32(c.bg_tolerance_z2) * z * z

    def learn(self, frames: Sequence[np.ndarray]) -> None:
        """Start from the per-pixel median of frames (metres) of the scene without people."""
        stack = np.stack([np.asarray(f, dtype=np.float32) for f in frames])
        seen = stack > 0
        stack[~seen] = np.nan
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)    # pixels never read: NaN
            median = np.nanmedian(stack, axis=0)
        self.depth = np.where(seen.any(axis=0), median, 0.0).astype(np.float32)
        self.count[:] = 0
        self.ready = True

    def initialise(self, z: np.ndarray) -> None:
        """Start from one frame (metres) as it is (people in it clear when they move)."""
        self.depth = np.array(z, dtype=np.float32)
        self.count[:] = 0
        self.ready = True

    def classify(self, z: np.ndarray) -> PixelClasses:
        """Each pixel of a frame (metres) against the background."""
        bg = self.depth
        tol = self.tolerance(bg)
        valid = z > 0
        known = bg > 0
        near = valid & known & (z < bg - tol)
        far = valid & known & (z > bg + tol)
        match = valid & known & ~near & ~far
        return PixelClasses(valid, near, far, match, valid & ~known)

    def foreground(self, classes: PixelClasses) -> np.ndarray:
        """Pixels that may be people: nearer than the background, or unknown."""
        return classes.near | classes.unknown

    def update(self, z: np.ndarray, classes: PixelClasses, protect: np.ndarray) -> None:
        """Learn from a frame (metres) after detection; ``protect`` marks people's pixels.

        Only the running mean touches every pixel; the counts are kept on the few pixels
        whose reading differs from the background (numpy's masked ``where=`` paths are many
        times slower than this gathering).
        """
        c = self.config
        bg, cand, count = self.depth.ravel(), self.candidate.ravel(), self.count.ravel()
        self.depth += np.float32(c.bg_alpha) * (z - self.depth) * classes.match
        free = ~protect
        near = classes.near & free
        pending = classes.far | near
        pending |= classes.unknown & free
        # Counts of pixels no longer pending start over where the background is seen or a
        # person stands (so absorbing needs an unbroken run of frames).
        counting = np.flatnonzero(count)
        seen = (classes.match | (classes.valid & protect)).ravel()[counting]
        count[counting[seen & ~pending.ravel()[counting]]] = 0
        idx = np.flatnonzero(pending)
        zp, cp, n = z.ravel()[idx], cand[idx], count[idx]
        same = (n > 0) & (np.abs(zp - cp) <= self.tolerance(zp))
        n = np.where(same, n + 1, 1)
        # A running mean of the repeated reading: the background it becomes is less noisy.
        cp = np.where(same, cp + (zp - cp) / n, zp)
        adopt = n >= np.where(near.ravel()[idx], c.absorb_frames, c.stable_frames)
        bg[idx[adopt]] = cp[adopt]
        n[adopt] = 0
        cand[idx] = cp
        count[idx] = n


# -- the detector ------------------------------------------------------------------------------
@dataclass
class _Person:
    """A person found in one frame, before naming."""

    ground: np.ndarray                     # (2,) across, along on the floor plane
    position: np.ndarray                   # (3,) torso centre, optical frame
    roi: tuple[float, float, float, float]
    confidence: float
    joints: list[tuple[float, float, float]]
    joint_names: list[str]
    box: tuple[int, int, int, int]         # working-grid rows r0:r1, columns c0:c1
    height: float | None                   # body height seen; None: head out of the image
    span: tuple[float, float]              # bearings (rad, atan2(across, along)) covered


class HumanDetector:
    """The people in a fixed depth sensor's frames (see the module docstring).

    Parameters
    ----------
    intrinsics : the frames' image size and pinhole model.
    geometry : the unit's calibrated pose (a few cm and a degree or two off is fine: the
        floor is refined on the background).
    config : settings.
    sensor : the unit's id, put in the detections.

    Detections: ``position`` is the torso centre in the optical frame; ``roi`` the box
    (x, y, w, h) of the person's pixels down to the floor below them, clipped to the image;
    ``confidence`` grows with the visible surface (1 at ``full_area``); joints are ``head``
    (top of the head, when in the image) and ``left_hand``/``right_hand`` when a hand is
    away from the body (raised, or stretched out). Left and right are the person's own
    assuming they face the sensor (as a skeleton tracker does): ``left_hand`` is the hand on
    the image's right (+x). People whose torso centre lies outside the sensor's depth range
    are not reported.
    """

    def __init__(self, intrinsics: Intrinsics, geometry: SensorGeometry,
                 config: DetectorConfig = DetectorConfig(), sensor: str = ""):
        self.intrinsics = intrinsics
        self.geometry = geometry
        self.config = config
        self.sensor = sensor
        step = max(1, intrinsics.width // config.sample_width)
        self.step = step
        self.rows = np.arange(step // 2, intrinsics.height, step)
        self.cols = np.arange(step // 2, intrinsics.width, step)
        self.shape = (len(self.rows), len(self.cols))
        # Surface (m^2) one working pixel covers at 1 m.
        self._pixel_area = np.float32(step * step / (intrinsics.fx * intrinsics.fy))
        # Depths nearer than these are thinned to every 2nd / 4th working pixel.
        spacing = step / intrinsics.fx
        self._thin_depth = (np.float32(config.point_spacing / (2.0 * spacing)),
                            np.float32(config.point_spacing / (4.0 * spacing)))
        self._max_depth = np.float32(geometry.depth_range[1] + 2.0 * config.half_width)
        r, c = np.meshgrid(np.arange(self.shape[0]), np.arange(self.shape[1]), indexing="ij")
        self._every2 = ((r % 2 == 0) & (c % 2 == 0)).ravel()
        self._every4 = ((r % 4 == 0) & (c % 4 == 0)).ravel()
        self.background = BackgroundModel(self.shape, config)
        self.calibrated_floor = FloorPlane.from_geometry(geometry)
        self.floor = self.calibrated_floor
        self._set_floor(self.floor)
        self.tracker = Tracker(config.tracker)
        #: Frames detected so far.
        self.frames = 0

    # -- set-up --------------------------------------------------------------------------------
    def _set_floor(self, plane: FloorPlane) -> None:
        """Per working pixel, height / across / along of its point at depth 1 m."""
        self.floor = plane
        rx = self.intrinsics.ray_x[self.cols].astype(np.float64)
        ry = self.intrinsics.ray_y[self.rows].astype(np.float64)

        def coefficient(v: np.ndarray) -> np.ndarray:
            return (v[0] * rx[None, :] + v[1] * ry[:, None] + v[2]).astype(np.float32).ravel()

        self._kh = coefficient(plane.normal)
        self._ka = coefficient(plane.across)
        self._kb = coefficient(plane.along)

    def _sample(self, depth_mm: np.ndarray) -> np.ndarray:
        """The working grid of a frame, metres, after checking the frame."""
        intr = self.intrinsics
        if not isinstance(depth_mm, np.ndarray) or depth_mm.ndim != 2 \
                or depth_mm.dtype != np.uint16 or depth_mm.shape != (intr.height, intr.width):
            shape = getattr(depth_mm, "shape", None)
            dtype = getattr(depth_mm, "dtype", type(depth_mm).__name__)
            raise ValueError(f"depth image of sensor {self.sensor!r}: need a ({intr.height}, "
                             f"{intr.width}) uint16 array of millimetres, got shape {shape} "
                             f"dtype {dtype}")
        s = self.step
        sub = depth_mm[s // 2::s, s // 2::s]
        return sub.astype(np.float32) * np.float32(0.001)

    def learn_background(self, frames: Sequence[np.ndarray]) -> None:
        """Learn the static scene from frames without people (uint16 mm), and refine the
        floor on it. Raises ValueError for an empty list or a bad frame."""
        if len(frames) == 0:
            raise ValueError(f"learn_background of sensor {self.sensor!r}: no frames given")
        self.background.learn([self._sample(f) for f in frames])
        self.refine_floor()

    def refine_floor(self) -> bool:
        """Fit the floor plane to the background's floor points; False (calibrated floor
        kept) if the background shows too little floor or the fit strays too far."""
        cfg = self.config
        z = self.background.depth.astype(np.float64)
        grid = np.stack([self.intrinsics.ray_x[self.cols][None, :] * z,
                         self.intrinsics.ray_y[self.rows][:, None] * z, z], axis=-1)
        # Only level surfaces: the feet of walls and furniture near the floor would tilt it.
        normal = np.cross(grid[1:-1, 2:] - grid[1:-1, :-2], grid[2:, 1:-1] - grid[:-2, 1:-1])
        length = np.linalg.norm(normal, axis=-1)
        level = np.abs(normal @ self.calibrated_floor.normal) > FLOOR_LEVEL_COS * length
        level &= (z[1:-1, 2:] > 0) & (z[1:-1, :-2] > 0) & (z[2:, 1:-1] > 0) & (z[:-2, 1:-1] > 0)
        points = grid[1:-1, 1:-1][level & (z[1:-1, 1:-1] > 0)]
        if len(points) > FLOOR_FIT_POINTS:
            points = points[:: len(points) // FLOOR_FIT_POINTS + 1]
        plane = self.calibrated_floor.fit(points, cfg.floor_search, cfg.max_floor_tilt,
                                          cfg.max_floor_shift)
        if plane is None:
            LOG.warning("sensor %s: floor not refined (too little floor near the calibrated "
                        "one, or the fit strays too far); using the calibrated floor",
                        self.sensor)
            self._set_floor(self.calibrated_floor)
            return False
        LOG.info("sensor %s: floor refined: %.2f deg and %.3f m from the calibrated one",
                 self.sensor, plane.angle_to(self.calibrated_floor),
                 plane.offset - self.calibrated_floor.offset)
        self._set_floor(plane)
        return True

    # -- per frame -----------------------------------------------------------------------------
    def detect(self, depth_mm: np.ndarray, stamp: float | None = None) -> list[Detection]:
        """The people in one depth frame ((H, W) uint16 mm, 0 = no reading), named.

        ``stamp`` (seconds) times the tracker's prediction; None: frames at the tracker's
        rate. The first frame without a learned background starts the background and
        finds nobody. ValueError naming shape and dtype for a bad frame.
        """
        z = self._sample(depth_mm)
        bg = self.background
        if not bg.ready:
            bg.initialise(z)
            self.refine_floor()
        classes = bg.classify(z)
        people = self._find_people(z, bg.foreground(classes))
        ground = np.array([p.ground for p in people]).reshape(-1, 2)
        heights = [np.nan if p.height is None else p.height for p in people]
        names = self.tracker.update(ground, stamp, payloads=[p.box for p in people],
                                    heights=heights, hidden=_behind(people, ground))
        self._place_torsos(people, names)
        bg.update(z, classes, self._protected(people))
        self.frames += 1
        return [Detection(self.sensor, name, tuple(float(v) for v in p.position), p.roi,
                          p.confidence, tuple(p.joints), tuple(p.joint_names))
                for name, p in zip(names, people)]

    def _place_torsos(self, people: Sequence[_Person], names: Sequence[str]) -> None:
        """Where a person's head is out of view (too near the sensor), put the torso centre
        at the body height the tracker remembers for their track."""
        for person, name in zip(people, names):
            if person.height is None:
                known = self.tracker.height_of(name)
                if known is not None:
                    person.position = self.floor.point(person.ground[0], person.ground[1],
                                                       self.config.torso_ratio * known)

    def _protected(self, people: Sequence[_Person]) -> np.ndarray:
        """Working pixels where people are (this frame's, and tracks coasting on)."""
        mask = np.zeros(self.shape, dtype=bool)
        boxes = [p.box for p in people] + [t.payload for t in self.tracker.coasting()
                                           if t.payload is not None]
        for r0, r1, c0, c1 in boxes:
            mask[max(r0 - 1, 0):r1 + 1, max(c0 - 1, 0):c1 + 1] = True
        return mask

    def foreground(self, depth_mm: np.ndarray) -> np.ndarray:
        """The working-grid pixels (rows ``self.rows``, columns ``self.cols`` of the image)
        of a frame that the background model calls foreground now; changes nothing."""
        classes = self.background.classify(self._sample(depth_mm))
        return self.background.foreground(classes)

    def _find_people(self, z: np.ndarray, foreground: np.ndarray) -> list[_Person]:
        """People among the foreground pixels of a working-grid frame z (metres)."""
        cfg = self.config
        flat = np.flatnonzero(foreground)
        zf = z.ravel()[flat]
        near2, near4 = zf < self._thin_depth[0], zf < self._thin_depth[1]
        keep = (~near2 | self._every2[flat]) & (~near4 | self._every4[flat])
        # Nobody is reported beyond the depth range: their points (and stray far readings,
        # which would stretch the floor grid) are not needed.
        keep &= zf <= self._max_depth
        flat, zf, near2, near4 = flat[keep], zf[keep], near2[keep], near4[keep]
        h = zf * self._kh[flat] + np.float32(self.floor.offset)
        keep = (h > cfg.floor_cut) & (h < cfg.max_height + 0.5)
        flat, zf, h = flat[keep], zf[keep], h[keep]
        if len(flat) == 0:
            return []
        # Each point stands for the surface of the working pixels it was kept for.
        weight = np.where(near4[keep], np.float32(16.0),
                          np.where(near2[keep], np.float32(4.0), np.float32(1.0)))
        a = zf * self._ka[flat]
        b = zf * self._kb[flat]
        surface = zf * zf * self._pixel_area * weight
        piece = _FloorGrid(a, b, h, surface, cfg).piece_of_points()
        inside = np.flatnonzero(piece >= 0)
        if len(inside) == 0:
            return []
        order = inside[np.argsort(piece[inside], kind="stable")]
        sorted_piece = piece[order]
        new = np.empty(len(order), dtype=bool)
        new[0] = True
        np.not_equal(sorted_piece[1:], sorted_piece[:-1], out=new[1:])
        starts = np.flatnonzero(new)
        seg = np.cumsum(new) - 1
        return self._measure(_Pieces(flat[order], surface[order], h[order], a[order],
                                     b[order], seg, starts), z)

    def _occluded_sides(self, p: "_Pieces", rows: np.ndarray, cols: np.ndarray,
                        z: np.ndarray, body: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(n,) whether each piece's left / right side in the image is hidden by something
        nearer (another person, furniture): its outline points in the torso band have, next
        to them across at most :data:`OCCLUDER_SEARCH` pixels without a reading, a reading
        :data:`OCCLUSION_STEP` nearer.

        Such a piece shows a body without that side, like one cut by the image border: its
        mean is off towards the seen side and its narrow visible width is no turned body.
        """
        width = self.shape[1]
        zf = z.ravel()
        hs = body[p.seg]
        pick = np.flatnonzero((p.h >= TORSO_BAND[0] * hs) & (p.h <= TORSO_BAND[1] * hs))
        if len(pick) == 0:
            none = np.zeros(len(p.starts), dtype=bool)
            return none, none
        # A piece's points are in pixel order: its runs of torso-band points on one row
        # start and end at the row's outline points.
        seg, r_all = p.seg[pick], rows[pick]
        run = np.empty(len(pick), dtype=bool)
        run[0] = True
        run[1:] = (seg[1:] != seg[:-1]) | (r_all[1:] != r_all[:-1])
        first = pick[run]
        last = pick[np.append(run[1:], True)]
        n = len(p.starts)
        out = []
        for ends, direction in ((first, -1), (last, 1)):
            r, c, zp = rows[ends], cols[ends], zf[p.flat[ends]]
            hidden = np.zeros(len(ends), dtype=bool)
            looking = np.ones(len(ends), dtype=bool)
            for k in range(1, OCCLUDER_SEARCH + 1):
                cc = c + direction * k
                looking &= (cc >= 0) & (cc < width)
                zn = zf[r * width + np.clip(cc, 0, width - 1)]
                hidden |= looking & (zn > 0) & (zn < zp - OCCLUSION_STEP)
                looking &= zn <= 0
            seg = p.seg[ends]
            out.append(np.bincount(seg, weights=hidden, minlength=n)
                       >= OCCLUDED_SIDE * np.maximum(np.bincount(seg, minlength=n), 1))
        return out[0], out[1]

    def _measure(self, p: "_Pieces", z: np.ndarray) -> list[_Person]:
        """The people among the pieces of a working-grid frame z (metres), with their
        estimates (vectorised over pieces)."""
        cfg, floor = self.config, self.floor
        n = len(p.starts)
        area = p.total(p.surface)
        rows, cols = np.divmod(p.flat, self.shape[1])
        rmin, rmax = np.minimum.reduceat(rows, p.starts), np.maximum.reduceat(rows, p.starts)
        cmin, cmax = np.minimum.reduceat(cols, p.starts), np.maximum.reduceat(cols, p.starts)
        top = np.maximum.reduceat(p.h, p.starts).astype(float)
        cut_top = rmin == 0
        # Floor direction from the sensor to each piece; lat across it, along it.
        am, bm = p.total(p.a) / p.count, p.total(p.b) / p.count
        rm = np.maximum(np.hypot(am, bm), 1e-6)
        ux, uy = am / rm, bm / rm
        lat = p.a * uy[p.seg] - p.b * ux[p.seg]
        along = p.a * ux[p.seg] + p.b * uy[p.seg]
        lo, hi = np.minimum.reduceat(lat, p.starts), np.maximum.reduceat(lat, p.starts)
        axis0 = p.mean(lat, p.band(top))
        near_axis = np.abs(lat - axis0[p.seg])
        head_top = np.maximum.reduceat(np.where(near_axis <= HEAD_RADIUS, p.h, 0.0), p.starts)
        # No head over the axis (a person seen only in part, beside someone nearer): the top.
        head_top = np.where(head_top >= cfg.min_height, head_top, top)
        # The head is out of the image if the image's top row cuts the body near its axis (a
        # raised hand cut by it leaves the head in view).
        head_cut = np.add.reduceat((rows == 0) & (near_axis <= HEAD_RADIUS), p.starts) > 0
        body = np.where(head_cut, np.maximum(cfg.default_height, top), head_top)
        # The torso's points: the band of torso heights, without arms stretched out.
        core = near_axis <= CORE_HALF_WIDTH
        torso_points = p.band(body, core)
        lat_c = p.mean(lat, torso_points)
        # People cut on one side, by the image's border or by someone nearer: their centre
        # lies half a body from the edge that is seen.
        hidden_left, hidden_right = self._occluded_sides(p, rows, cols, z, body)
        cut_left = (cmin == 0) | hidden_left
        cut_right = (cmax == self.shape[1] - 1) | hidden_right
        left, right = cut_left & ~cut_right, cut_right & ~cut_left
        # The centre lies behind the mean visible surface by pi/4 of the half chord of the
        # torso's ellipse along the ray, A B / w for a visible half width w (uniformly spread
        # points: w = sqrt(3) sigma); people cut at a side are taken as facing the sensor.
        half = np.sqrt(3.0 * np.maximum(p.mean(lat * lat, torso_points) - lat_c * lat_c, 0.0))
        half = np.clip(np.where(cut_left | cut_right, cfg.half_width, half),
                       min(cfg.half_depth, cfg.half_width), max(cfg.half_depth, cfg.half_width))
        along_c = p.mean(along, torso_points) + 0.25 * math.pi * cfg.half_width \
            * cfg.half_depth / half
        lat_c = np.where(left, np.minimum(lat_c, hi - cfg.half_width), lat_c)
        lat_c = np.where(right, np.maximum(lat_c, lo + cfg.half_width), lat_c)
        ca, cb = lat_c * uy + along_c * ux, -lat_c * ux + along_c * uy
        torso = self._points(ca, cb, cfg.torso_ratio * body)
        feet = self._points(ca, cb, np.zeros(n))
        ok = ((area >= cfg.min_area) & (top >= cfg.min_height)
              & ((top <= cfg.max_height) | cut_top)
              & ((hi - lo >= cfg.min_width) | cut_left | cut_right)
              & (hi - lo <= cfg.max_width)
              & (torso[:, 2] >= self.geometry.depth_range[0])
              & (torso[:, 2] <= self.geometry.depth_range[1]))
        if not ok.any():
            return []
        edge = (rows == 0) | (rows == self.shape[0] - 1) | (cols == 0) \
            | (cols == self.shape[1] - 1)
        hands = self._hands(p, lat - lat_c[p.seg], along - along_c[p.seg], body,
                            np.where(head_cut, np.inf, head_top), ok, edge)
        # ROI rows reach down to the feet (dropped with the floor) when they are in view.
        with np.errstate(divide="ignore", invalid="ignore"):
            v_feet = self.intrinsics.fy * feet[:, 1] / feet[:, 2] + self.intrinsics.cy
        r1 = np.where(feet[:, 2] > 0.0,
                      np.maximum(rmax + 1, np.minimum(np.ceil(v_feet / self.step),
                                                      self.shape[0])), rmax + 1)
        s, intr = self.step, self.intrinsics
        # The bearings each person covers: lat is r sin(bearing - bearing of the piece).
        bearing = np.arctan2(ux, uy)
        reach = np.maximum(along_c, 1e-6)
        span_lo = bearing + np.arcsin(np.clip(lo / reach, -1.0, 1.0))
        span_hi = bearing + np.arcsin(np.clip(hi / reach, -1.0, 1.0))
        people = []
        for k in np.flatnonzero(ok).tolist():
            box = (int(rmin[k]), int(r1[k]), int(cmin[k]), int(cmax[k]) + 1)
            x0, y0 = box[2] * s, box[0] * s
            x1, y1 = min(box[3] * s, intr.width), min(box[1] * s, intr.height)
            joints, names = [], []
            if not head_cut[k]:
                joints.append(tuple(floor.point(ca[k], cb[k], head_top[k]).tolist()))
                names.append("head")
            for name, (hl, ha, hh) in hands.get(k, ()):
                lk, ak = lat_c[k] + hl, along_c[k] + ha
                joints.append(tuple(floor.point(lk * uy[k] + ak * ux[k],
                                                -lk * ux[k] + ak * uy[k], hh).tolist()))
                names.append(name)
            people.append(_Person(np.array([ca[k], cb[k]]), torso[k],
                                  (float(x0), float(y0), float(x1 - x0), float(y1 - y0)),
                                  min(1.0, float(area[k]) / cfg.full_area), joints, names, box,
                                  None if head_cut[k] else float(head_top[k]),
                                  (float(span_lo[k]), float(span_hi[k]))))
        return people

    def _points(self, across: np.ndarray, along: np.ndarray, height: np.ndarray) -> np.ndarray:
        """(n, 3) optical points at floor coordinates and heights (n,)."""
        f = self.floor
        return (across[:, None] * f.across + along[:, None] * f.along
                + (height - f.offset)[:, None] * f.normal)

    def _hands(self, p: "_Pieces", lat: np.ndarray, along: np.ndarray, body: np.ndarray,
               head_top: np.ndarray, ok: np.ndarray, edge: np.ndarray
               ) -> dict[int, list[tuple[str, tuple[float, float, float]]]]:
        """Hands away from the body, by piece: (name, (lat, along, height)) from the axis
        (``along`` measured from the torso's centre, ``head_top`` inf where unknown); none
        where the arm's far end touches the image border (the hand may be out of it)."""
        cfg = self.config
        seg = p.seg
        away = (np.hypot(lat, along) > cfg.hand_reach) | (p.h > head_top[seg] + cfg.hand_above_head)
        away &= (p.h > 0.55 * body[seg]) & ok[seg]
        # The image's right (+lat) is the left of a person facing the sensor.
        key = 2 * seg + (lat < 0)
        counts = np.bincount(key[away], minlength=2 * len(p.starts))
        out: dict[int, list] = {}
        for k2 in np.flatnonzero(counts >= MIN_HAND_POINTS).tolist():
            k, right = divmod(k2, 2)
            lo, hi = p.starts[k], p.starts[k] + p.count[k]
            arm = lo + np.flatnonzero(away[lo:hi] & ((lat[lo:hi] < 0) == bool(right)))
            side = -1.0 if right else 1.0
            reach = np.sqrt((lat[arm] - side * SHOULDER_OFFSET) ** 2 + along[arm] ** 2
                            + (p.h[arm] - SHOULDER_RATIO * body[k]) ** 2)
            hand = arm[reach >= reach.max() - HAND_SPAN]
            if edge[hand].any():
                continue
            out.setdefault(k, []).append(
                ("right_hand" if right else "left_hand",
                 (float(lat[hand].mean()), float(along[hand].mean()), float(p.h[hand].mean()))))
        return out


def _behind(people: Sequence[_Person], ground: np.ndarray) -> Callable[[np.ndarray], np.ndarray]:
    """The tracker's ``hidden`` test for a frame: a floor position (across, along) is hidden
    if it lies within the bearings some person covers, more than :data:`HIDDEN_BEHIND`
    farther from the sensor than them (bearings taken from the point under the sensor)."""
    spans = np.array([p.span for p in people]).reshape(-1, 2)
    distance = np.hypot(ground[:, 0], ground[:, 1])

    def hidden(points: np.ndarray) -> np.ndarray:
        b = np.arctan2(points[:, 0], points[:, 1])[:, None]
        r = np.hypot(points[:, 0], points[:, 1])[:, None]
        # Bearing differences wrapped to (-pi, pi]: a span may straddle the +-pi cut.
        lo = np.angle(np.exp(1j * (b - spans[None, :, 0])))
        hi = np.angle(np.exp(1j * (spans[None, :, 1] - b)))
        return ((lo >= 0) & (hi >= 0) & (r > distance[None, :] + HIDDEN_BEHIND)).any(axis=1)

    return hidden


class _Pieces(NamedTuple):
    """A frame's foreground points that belong to candidate people, grouped by piece."""

    flat: np.ndarray     # working-grid pixel index
    surface: np.ndarray  # visible surface each stands for, m^2
    h: np.ndarray        # height over the floor, m
    a: np.ndarray        # floor coordinates (across, along), m
    b: np.ndarray
    seg: np.ndarray      # piece of each point, 0..n-1, ascending
    starts: np.ndarray   # (n,) first point of each piece

    @property
    def count(self) -> np.ndarray:
        """(n,) points per piece."""
        return np.diff(np.append(self.starts, len(self.seg)))

    def total(self, values: np.ndarray) -> np.ndarray:
        """(n,) sum of per-point values over each piece (pieces are contiguous runs)."""
        return np.add.reduceat(values, self.starts, dtype=np.float64)

    def band(self, height: np.ndarray, mask: np.ndarray | None = None) -> np.ndarray:
        """(N,) the points of each piece's torso band (body heights (n,) given), within
        ``mask``; a piece whose band holds few points keeps all its masked points."""
        hs = height[self.seg]
        band = (self.h >= TORSO_BAND[0] * hs) & (self.h <= TORSO_BAND[1] * hs)
        if mask is not None:
            band &= mask
        few = (self.total(band) < MIN_BAND_POINTS)[self.seg]
        return np.where(few, True if mask is None else mask, band)

    def mean(self, values: np.ndarray, mask: np.ndarray) -> np.ndarray:
        """(n,) mean of per-point values over each piece's points in ``mask`` (0 if none)."""
        return self.total(values * mask) / np.maximum(self.total(mask), 1)


def _dilate3(mask: np.ndarray) -> np.ndarray:
    """3x3 binary dilation (bridges one-cell holes), by shifted ORs: cheaper than scipy's."""
    out = mask.copy()
    out[1:] |= mask[:-1]
    out[:-1] |= mask[1:]
    rows = out.copy()
    out[:, 1:] |= rows[:, :-1]
    out[:, :-1] |= rows[:, 1:]
    return out


def _cell_max(cell: np.ndarray, h: np.ndarray, size: int) -> np.ndarray:
    """(size,) highest h of each cell, 0 where empty; h in [0, 4) m, to the millimetre.

    One sort of (cell, height) integer keys: much faster than ``np.maximum.at``.
    """
    key = cell.astype(np.int64) << 12 | np.clip(h * 1000.0, 0, 4095).astype(np.int64)
    key.sort()
    cells = key >> 12
    last = np.empty(len(key), dtype=bool)
    last[:-1] = cells[1:] != cells[:-1]
    last[-1] = True
    out = np.zeros(size)
    out[cells[last]] = (key[last] & 4095) * 0.001
    return out


class _FloorGrid:
    """Foreground points binned on the floor plane: occupancy, top height, pieces.

    Parameters
    ----------
    a, b : (N,) floor coordinates of the points.
    h : (N,) their heights.
    area : (N,) visible surface each stands for, square metres.
    """

    def __init__(self, a: np.ndarray, b: np.ndarray, h: np.ndarray, area: np.ndarray,
                 config: DetectorConfig):
        self.config = config
        cell = config.cell
        ia = np.floor(a / cell).astype(np.intp)
        ib = np.floor(b / cell).astype(np.intp)
        # One empty cell of margin round the points, for the filters.
        self.origin = (int(ia.min()) - 1, int(ib.min()) - 1)
        ia -= self.origin[0]
        ib -= self.origin[1]
        self.shape = (int(ia.max()) + 2, int(ib.max()) + 2)
        self.cell_of = ia * self.shape[1] + ib
        size = self.shape[0] * self.shape[1]
        self.area = np.bincount(self.cell_of, weights=area, minlength=size)
        self.top = _cell_max(self.cell_of, h, size).reshape(self.shape)
        self.occupied = self.area.reshape(self.shape) > 0
        self._top3: np.ndarray | None = None    # 3x3 maximum of top, made when needed

    def piece_of_points(self) -> np.ndarray:
        """(N,) candidate person of each point (-1: none): components split by head peaks."""
        cfg = self.config
        labels, n = ndimage.label(_dilate3(self.occupied), _CONNECT8)
        labels *= self.occupied
        flat_labels = labels.ravel()
        comp_area = np.bincount(flat_labels, weights=self.area, minlength=n + 1)
        tall = np.bincount(flat_labels[self.top.ravel() >= cfg.min_height], minlength=n + 1)
        good = (comp_area >= cfg.min_area) & (tall > 0)
        good[0] = False
        if not good.any():
            return np.full(len(self.cell_of), -1)
        heads, head_comp = self._head_cells(labels, good)
        cells = np.flatnonzero(good[flat_labels])
        ci, cj = np.divmod(cells, self.shape[1])
        d2 = ((ci[:, None] - heads[None, :, 0]) ** 2
              + (cj[:, None] - heads[None, :, 1]) ** 2).astype(float)
        d2[flat_labels[cells][:, None] != head_comp[None, :]] = np.inf
        nearest = np.argmin(d2, axis=1)
        reach = d2[np.arange(len(cells)), nearest] <= (cfg.body_reach / cfg.cell) ** 2
        piece_of_cell = np.full(labels.size, -1, dtype=np.intp)
        piece_of_cell[cells[reach]] = nearest[reach]
        self._merge_small(piece_of_cell, heads, head_comp)
        return piece_of_cell[self.cell_of]

    def _head_cells(self, labels: np.ndarray, good: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray]:
        """(K, 2) cells of the people's head peaks and (K,) the component of each."""
        cfg = self.config
        half = max(1, int(round(0.5 * cfg.head_separation / cfg.cell)))
        # Heights are whole millimetres: a tie-breaker far below that keeps a plateau (two
        # cells of one head at the same height) from giving two peaks.
        top = self.top + np.arange(self.top.size).reshape(self.shape) * (1e-5 / self.top.size)
        local_max = ndimage.maximum_filter(top, size=2 * half + 1, mode="constant")
        pi, pj = np.nonzero((top >= local_max) & (self.top >= cfg.min_height) & good[labels])
        comp = labels[pi, pj]
        order = np.lexsort((-top[pi, pj], comp))
        peaks, comp = np.column_stack([pi, pj])[order], comp[order]
        first = np.flatnonzero(np.diff(comp, prepend=-1))
        counts = np.diff(np.append(first, len(comp)))
        if counts.max() == 1:
            return peaks, comp
        heads, head_comp = [peaks[first[counts == 1]]], [comp[first[counts == 1]]]
        # Components with several peaks: which of them are different people.
        for start, count in zip(first[counts > 1].tolist(), counts[counts > 1].tolist()):
            kept = self._heads(peaks[start:start + count], labels, comp[start])
            heads.append(kept)
            head_comp.append(np.full(len(kept), comp[start]))
        return np.concatenate(heads), np.concatenate(head_comp)

    def _heads(self, peaks: np.ndarray, labels: np.ndarray, comp: int) -> np.ndarray:
        """Peaks (cells, highest first, of component ``comp``) that are heads of different
        people.

        A peak is a head of its own if it lies ``head_separation`` from every higher head and
        cannot be reached from any of them without going ``head_prominence`` below it (the
        cells at least that high, holes of one cell bridged, do not connect them): two
        heads side by side are parted by their shoulders, while one body's crescent of
        visible surface, or its raised arm, is not.
        """
        cfg = self.config
        kept = [peaks[0]]
        min_d2 = (cfg.head_separation / cfg.cell) ** 2
        window = None
        for p in peaks[1:]:
            if min(float(np.sum((p - q) ** 2)) for q in kept) < min_d2:
                continue
            if window is None:
                if self._top3 is None:
                    self._top3 = ndimage.maximum_filter(self.top, size=3, mode="nearest")
                region = _dilate3(labels == comp)
                rows, cols = np.nonzero(region)
                r0, c0 = rows.min(), cols.min()
                window = (slice(r0, rows.max() + 1), slice(c0, cols.max() + 1))
                top3, inside = self._top3[window], region[window]
            level = self.top[p[0], p[1]] - cfg.head_prominence
            parts = ndimage.label((top3 >= level) & inside, _CONNECT8)[0]
            mine = parts[p[0] - r0, p[1] - c0]
            if all(parts[q[0] - r0, q[1] - c0] != mine for q in kept):
                kept.append(p)
        return np.array(kept)

    def _merge_small(self, piece_of_cell: np.ndarray, centres: np.ndarray,
                     comp_of_piece: np.ndarray) -> None:
        """Give the cells of pieces too small to be a person to the nearest piece of the
        same component (an arm stretched out, split from its body by its own peak)."""
        if len(centres) < 2:
            return
        assigned = piece_of_cell >= 0
        area = np.bincount(piece_of_cell[assigned], weights=self.area[assigned],
                           minlength=len(centres))
        small = area < self.config.min_area
        for k in np.flatnonzero(small):
            others = np.flatnonzero((comp_of_piece == comp_of_piece[k]) & ~small)
            if len(others) == 0:
                continue
            target = others[np.argmin(np.sum((centres[others] - centres[k]) ** 2, axis=1))]
            piece_of_cell[piece_of_cell == k] = target
