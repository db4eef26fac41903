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

This module runs the steps; each has its own: background.py (1), floor.py (2),
segmentation.py (3), measurement.py (4), tracking/unit_tracker.py (5); the settings are
detector_config.py.
"""
from __future__ import annotations

import logging
from typing import Sequence

import numpy as np

from ..detections import Detection
from ..geometry import SensorGeometry
from ..tracking.unit_tracker import Tracker
from .background import BackgroundModel
from .camera import Intrinsics
from .detector_config import DetectorConfig, detector_config
from .floor import FLOOR_FIT_POINTS, FLOOR_LEVEL_COS, FloorPlane
from .measurement import Person, PersonMeasurer, hidden_behind
from .segmentation import pieces_of_points

LOG = logging.getLogger(__name__)

__all__ = ["DetectorConfig", "HumanDetector", "detector_config"]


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
        self.measurer = PersonMeasurer(intrinsics, geometry.depth_range, config, step,
                                       self.shape, self.floor)
        self._set_floor(self.floor)
        self.tracker = Tracker(config.tracker)
        #: Frames detected so far.
        self.frames = 0

    # -- set-up --------------------------------------------------------------------------------
    def _set_floor(self, plane: FloorPlane) -> None:
        """Per working pixel, height / across / along of its point at depth 1 m."""
        self.floor = self.measurer.floor = plane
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
                                    heights=heights, hidden=hidden_behind(people, ground))
        self._place_torsos(people, names)
        bg.update(z, classes, self._protected(people))
        self.frames += 1
        return [Detection(self.sensor, name, tuple(float(v) for v in p.position), p.roi,
                          p.confidence, tuple(p.joints), tuple(p.joint_names))
                for name, p in zip(names, people)]

    def _place_torsos(self, people: Sequence[Person], names: Sequence[str]) -> None:
        """Where a person's head is out of view (too near the sensor), put the torso centre
        at the body height the tracker remembers for their track."""
        for person, name in zip(people, names):
            if person.height is None:
                known = self.tracker.height_of(name)
                if known is not None:
                    person.position = self.floor.point(person.ground[0], person.ground[1],
                                                       self.config.torso_ratio * known)

    def _protected(self, people: Sequence[Person]) -> np.ndarray:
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

    def _find_people(self, z: np.ndarray, foreground: np.ndarray) -> list[Person]:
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
        pieces = pieces_of_points(flat, surface, h, a, b, cfg, self.shape[1])
        return [] if pieces is None else self.measurer.measure(pieces, z)
