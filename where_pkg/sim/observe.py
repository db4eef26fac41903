"""How the units see simulated people: true poses, visibility, occlusion, noise, track names.

Every unit observes with its *true* pose (the calibrated pose perturbed once per run) and
reports in its own optical frame, so fusing with the calibration shows the calibration
error, as with real sensors.

Two kinds of unit: a ``depth`` unit (a Kinect-like person detector) reports the torso centre
it measures, with depth and lateral noise and the near-surface bias; a ``camera`` unit
reports the floor point under the person, the bottom-centre pixel of the person's box
back-projected onto the floor through the pose it *believes* (its calibration), so its
error grows with range and shows the calibration error through the image.
"""
from __future__ import annotations

import math
import typing
from dataclasses import dataclass
from typing import Literal, Sequence

import numpy as np

from ..config import setting
from ..detections import Detection
from ..geometry import SensorGeometry
from ..layout import Layout

#: Samples per axis of a person's visible box when measuring how much of it is occluded.
OCCLUSION_SAMPLES = 8
#: Body size of a false positive (a person-sized blob), metres.
GHOST_WIDTH, GHOST_HEIGHT = 0.45, 1.7
#: Foot pixels drawn for a camera's false box before giving up (its floor may be out of view).
GHOST_TRIES = 20
#: Nearest optical depth at which a point is still projected (avoids dividing by ~0).
MIN_PROJECTION_DEPTH = 0.05


#: Unit kinds: a depth detector reporting torso centres, or a camera reporting foot points.
DEPTH, CAMERA = "depth", "camera"
UNIT_KINDS = (DEPTH, CAMERA)
#: Largest surface_offset, metres.
MAX_SURFACE_OFFSET = 0.5
#: A camera's foot ray must point at least this far below the horizon (its psn z per unit
#: length of the optical ray) to meet the floor.
MIN_FOOT_RAY_DROP = 1e-6


#: Calibration error models: one sigma per axis, or an exact size in a random direction.
CalibrationModel = Literal["gaussian", "fixed"]
CALIBRATION_MODELS = typing.get_args(CalibrationModel)
#: Angle errors (yaw, pitch, roll) stay below this, degrees: beyond it a "calibration" no
#: longer points the sensor at its room.
MAX_ANGLE_ERROR = 45.0


@dataclass(frozen=True)
class CalibrationNoise:
    """Error of each unit's calibration: psn translation (m) and angles (deg).

    ``rotation`` is the yaw error, the one that matters most on the floor plane. With the
    ``gaussian`` model the values are one sigma per axis; with ``fixed`` every sensor is off
    by exactly ``translation`` on the floor plane in a random direction and by exactly
    ``rotation`` (``pitch``, ``roll``) degrees in a random sense: "calibration off by 10 cm
    and 2 degrees" as a user would state it, the same for every sensor.
    """

    translation: float = setting(0.0, minimum=0.0, unit="m")
    rotation: float = setting(0.0, minimum=0.0, below=MAX_ANGLE_ERROR, unit="degrees")
    pitch: float = setting(0.0, minimum=0.0, below=MAX_ANGLE_ERROR, unit="degrees")
    roll: float = setting(0.0, minimum=0.0, below=MAX_ANGLE_ERROR, unit="degrees")
    model: CalibrationModel = "gaussian"

    def true_geometries(self, layout: Layout,
                        rng: np.random.Generator) -> dict[str, SensorGeometry]:
        """Each sensor's true pose: its calibrated pose with one random error drawn."""
        out = {}
        angles = np.array([self.roll, self.pitch, self.rotation])
        for sid in layout.sensor_ids:
            cfg = layout.sensors[sid]
            draw = rng.normal(0.0, 1.0, 6)
            if self.model == "fixed":
                heading = math.atan2(draw[1], draw[0])
                shift = self.translation * np.array([math.cos(heading), math.sin(heading), 0])
                roll, pitch, yaw = np.where(draw[3:] < 0, -1.0, 1.0) * angles
            else:
                shift = draw[:3] * self.translation
                roll, pitch, yaw = draw[3:] * angles
            out[sid] = SensorGeometry(np.add(cfg.position, shift),
                                      np.add(cfg.orientation, (roll, pitch, yaw)),
                                      cfg.fov, cfg.range, cfg.image_size)
        return out


@dataclass(frozen=True)
class ObservationModel:
    """What a unit's person detector reports and when.

    Attributes
    ----------
    depth_noise : sigma of the error along the ray is ``depth_noise * z**2`` (m at 1 m).
    lateral_noise : sigma of the error across the ray, metres.
    surface_bias : the reported centre lies this fraction of the body radius towards the
        sensor (a depth sensor sees the front surface).
    miss_rate : probability that a visible person is not reported in a frame.
    false_positive_rate : mean number of false detections per unit and frame.
    false_positive_frames : mean lifetime of one false detection, frames.
    min_visible : least fraction of the body's projected width inside the image.
    min_visible_height : least fraction of the body's projected height inside the image.
    max_occlusion : a person whose visible box is covered more than this by nearer people's
        boxes is not reported.
    track_gap : a unit keeps a person's name across up to this many frames without them.
    position_noise : sigma of an extra isotropic floor-plane error of every report, metres
        (added in psn x and y, on top of the depth and lateral noise).
    surface_offset : every depth report also lies this many metres towards the sensor
        along the ray from the body centre (``surface_bias`` in metres, added to it).
    outlier_rate : probability that a report jumps (a skeleton jump, a wrong box).
    outlier_noise : sigma of that jump on the floor plane, metres per axis.
    unit_kind : ``depth`` (torso centres) or ``camera`` (floor points under the box; its
        error is ``pixel_noise`` in the image, and it ignores depth_noise, lateral_noise,
        surface_bias and surface_offset).
    pixel_noise : sigma of a camera's box-foot pixel, per image axis, pixels.
    """

    depth_noise: float = setting(0.0015, minimum=0.0)
    lateral_noise: float = setting(0.03, minimum=0.0)
    surface_bias: float = setting(0.5, minimum=0.0, maximum=1.0)
    miss_rate: float = setting(0.0, minimum=0.0, below=1.0)
    false_positive_rate: float = setting(0.0, minimum=0.0)
    false_positive_frames: float = setting(10.0, minimum=1.0, unit="frames")
    min_visible: float = setting(0.4, minimum=0.0, maximum=1.0)
    min_visible_height: float = setting(0.25, minimum=0.0, maximum=1.0)
    max_occlusion: float = setting(0.65, minimum=0.0, maximum=1.0)
    track_gap: int = setting(5, minimum=0)
    position_noise: float = setting(0.0, minimum=0.0)
    surface_offset: float = setting(0.0, minimum=0.0, maximum=MAX_SURFACE_OFFSET, unit="m")
    outlier_rate: float = setting(0.0, minimum=0.0, maximum=1.0)
    outlier_noise: float = setting(0.5, minimum=0.0)
    unit_kind: Literal["depth", "camera"] = DEPTH
    pixel_noise: float = setting(2.0, minimum=0.0)

    @property
    def shifted(self) -> bool:
        """Whether any domain-shift knob needs the shift stream (defaults draw nothing)."""
        return (self.position_noise > 0.0 or self.outlier_rate > 0.0
                or self.unit_kind == CAMERA)


@dataclass
class Views:
    """Where each person appears in each unit's image this frame; arrays are (S, n)."""

    centre: np.ndarray       # (S, n, 3) torso centre, true optical frame
    lateral: np.ndarray      # (S, n, 3) unit vector across the ray, horizontal in psn
    edge_u: np.ndarray       # (S, n, 2) u of the body's sides, centre -/+ radius * lateral
    box: np.ndarray          # (S, n, 4) unclipped body box u0, v0, u1, v1, pixels
    visible: np.ndarray      # (S, n, 4) the box clipped to the image
    detectable: np.ndarray   # (S, n) in range, enough in the image, not occluded


class Namer:
    """One unit's track names p01, p02, ...: kept while seen, new after a long absence."""

    def __init__(self, track_gap: int):
        self.track_gap = track_gap
        self.count = 0
        self.tracks: dict[int, tuple[str, int]] = {}

    def new_name(self) -> str:
        """The next unused name of this unit."""
        self.count += 1
        return f"p{self.count:02d}"

    def name(self, person: int, frame: int) -> str:
        """The name of ``person`` seen in ``frame`` (frames numbered upwards)."""
        track = self.tracks.get(person)
        if track is not None and frame - track[1] <= self.track_gap + 1:
            name = track[0]
        else:
            name = self.new_name()
        self.tracks[person] = (name, frame)
        return name


@dataclass
class Ghost:
    """A false detection: a fixed spot a unit reports as a person for a while."""

    name: str
    position: tuple[float, float, float]
    roi: tuple[float, float, float, float]
    frames_left: int


class Observer:
    """All units of a layout observing people, frame after frame.

    Parameters
    ----------
    truth : each sensor's true geometry, by id (the ids give the order of the units).
    model : the detector model.
    rng : randomness of misses and noise.
    ghost_rng : randomness of false positives (apart, so that their rate leaves the rest of
        a run unchanged).
    shift_rng : randomness of the domain-shift knobs (position noise, outliers, pixel
        noise), drawn only when one is on (default: ``rng``).
    calibrated : each sensor's calibrated geometry, by id, through which a camera unit
        back-projects its foot pixels (default: the true ones, no calibration error).
    snapshot : every frame independent: no name is kept from one frame to the next and a
        false positive lasts one frame.
    """

    def __init__(self, truth: dict[str, SensorGeometry], model: ObservationModel,
                 rng: np.random.Generator, ghost_rng: np.random.Generator,
                 shift_rng: np.random.Generator | None = None,
                 calibrated: dict[str, SensorGeometry] | None = None, snapshot: bool = False):
        self.ids = sorted(truth)
        self.model = model
        self.rng = rng
        self.ghost_rng = ghost_rng
        self.shift_rng = rng if shift_rng is None else shift_rng
        self.snapshot = snapshot
        geos = [truth[sid] for sid in self.ids]
        self.geometries = geos
        self.rotation = np.stack([g.optical_to_psn for g in geos])
        self.position = np.stack([g.position for g in geos])
        believed = [(calibrated or truth)[sid] for sid in self.ids]
        self.calibrated_rotation = np.stack([g.optical_to_psn for g in believed])
        self.calibrated_height = np.array([g.position[2] for g in believed])
        self.focal = np.array([[g.fx, g.fy] for g in geos])
        self.centre_px = np.array([[g.cx, g.cy] for g in geos])
        self.size = np.array([g.image_size for g in geos], dtype=float)
        self.limits = np.tile(self.size, 2)[:, None, :]    # (S, 1, 4) box clipping bounds
        self.depth_range = np.array([g.depth_range for g in geos])
        self.namers = [Namer(model.track_gap) for _ in self.ids]
        self.ghosts: list[list[Ghost]] = [[] for _ in self.ids]
        self.frame = -1

    # -- geometry ------------------------------------------------------------------------------
    def _project(self, points: np.ndarray) -> np.ndarray:
        """(S, n, 2) pixels of (S, n, 3) optical points, depth clamped away from zero."""
        z = np.maximum(points[..., 2], MIN_PROJECTION_DEPTH)
        return points[..., :2] / z[..., None] * self.focal[:, None] + self.centre_px[:, None]

    def views(self, torso: np.ndarray, radius: np.ndarray, height: np.ndarray,
              torso_height: np.ndarray) -> Views:
        """Project every person (torso centres (n, 3) psn) into every unit."""
        centre = np.einsum("nj,sjk->snk", torso, self.rotation)
        centre -= np.einsum("sj,sjk->sk", self.position, self.rotation)[:, None]
        up = self.rotation[:, 2, :]                        # psn z axis in each optical frame
        lateral = _cross(up[:, None, :], centre)
        lateral /= np.maximum(np.linalg.norm(lateral, axis=-1, keepdims=True), 1e-12)
        r = radius[None, :, None]
        u_a = self._project(centre - r * lateral)[..., 0]
        u_b = self._project(centre + r * lateral)[..., 0]
        head = centre + (height - torso_height)[None, :, None] * up[:, None, :]
        feet = centre - torso_height[None, :, None] * up[:, None, :]
        v_a = self._project(head)[..., 1]
        v_b = self._project(feet)[..., 1]
        box = np.stack([np.minimum(u_a, u_b), np.minimum(v_a, v_b),
                        np.maximum(u_a, u_b), np.maximum(v_a, v_b)], axis=-1)
        visible = np.minimum(np.maximum(box, 0.0), self.limits)
        depth = centre[..., 2]
        span = np.maximum(box[..., 2:] - box[..., :2], 1e-9)
        shown = (visible[..., 2:] - visible[..., :2]) / span
        m = self.model
        detectable = ((depth >= self.depth_range[:, 0, None])
                      & (depth <= self.depth_range[:, 1, None])
                      & (shown[..., 0] >= m.min_visible)
                      & (shown[..., 1] >= m.min_visible_height))
        detectable &= self.occlusion(depth, box, visible) <= m.max_occlusion
        if m.unit_kind == CAMERA:
            # A box whose foot the image bottom cuts off gives no foot point: not reported.
            detectable &= box[..., 3] <= self.size[:, None, 1]
        return Views(centre, lateral, np.stack([u_a, u_b], -1), box, visible, detectable)

    @staticmethod
    def occlusion(depth: np.ndarray, box: np.ndarray, visible: np.ndarray) -> np.ndarray:
        """(S, n) fraction of each visible box covered by the boxes of nearer people."""
        k = OCCLUSION_SAMPLES
        frac = (np.arange(k) + 0.5) / k
        su = visible[..., 0, None] + frac * (visible[..., 2] - visible[..., 0])[..., None]
        sv = visible[..., 1, None] + frac * (visible[..., 3] - visible[..., 1])[..., None]
        # nearer[s, i, j]: j stands in front of the camera and nearer than i
        nearer = (depth[:, None, :] < depth[:, :, None]) & (depth[:, None, :] > 0.0)
        in_u = ((su[..., None] >= box[:, None, None, :, 0])
                & (su[..., None] <= box[:, None, None, :, 2]))          # (S, i, k, j)
        in_v = ((sv[..., None] >= box[:, None, None, :, 1])
                & (sv[..., None] <= box[:, None, None, :, 3]))
        covered = (in_u[:, :, :, None, :] & in_v[:, :, None, :, :]
                   & nearer[:, :, None, None, :]).any(-1)                # (S, i, k, k)
        return covered.mean(axis=(-1, -2))

    # -- reports -------------------------------------------------------------------------------
    def reported_positions(self, views: Views, radius: np.ndarray) -> np.ndarray:
        """(S, n, 3) detector outputs in the optical frame, for everyone (noise drawn for all).

        A depth unit: the centre of the visible part for people cut by the image border,
        pulled towards the sensor by the visible-surface bias and offset, plus depth and
        lateral noise. A camera unit: :meth:`foot_points`. Then the floor-plane position
        noise and outlier jumps. NaN where a camera's foot ray misses the floor (no report).
        """
        m = self.model
        if m.unit_kind == CAMERA:
            pixel, floor = self._shift_draws(views.centre.shape[:2])
            return self.foot_points(views, pixel) + self._to_optical(floor, calibrated=True)
        out = self._depth_reports(views, radius)
        if m.shifted:
            out = out + self._to_optical(self._shift_draws(views.centre.shape[:2])[1],
                                         calibrated=False)
        return out

    def _depth_reports(self, views: Views, radius: np.ndarray) -> np.ndarray:
        m, rng = self.model, self.rng
        c, lat, box, vis = views.centre, views.lateral, views.box, views.visible
        r = radius[None, :, None]
        clipped = (vis[..., 0] > box[..., 0]) | (vis[..., 2] < box[..., 2])
        # Where the visible middle lies along the body's width, -1 (one edge) to 1 (other).
        u_a, u_b = views.edge_u[..., 0], views.edge_u[..., 1]
        mid = 0.5 * (vis[..., 0] + vis[..., 2])
        t = np.where(clipped, 2.0 * (mid - u_a) / np.where(u_b != u_a, u_b - u_a, 1.0) - 1.0, 0.0)
        depth = np.linalg.norm(c, axis=-1, keepdims=True)
        ray = c / np.maximum(depth, 1e-12)
        out = c + np.clip(t, -1.0, 1.0)[..., None] * r * lat - m.surface_bias * r * ray
        if m.surface_offset:
            out -= m.surface_offset * ray
        along = rng.normal(0.0, 1.0, c.shape[:2]) * m.depth_noise * c[..., 2] ** 2
        across = rng.normal(0.0, m.lateral_noise, c.shape)
        across -= np.sum(across * ray, axis=-1, keepdims=True) * ray
        return out + along[..., None] * ray + across

    def _shift_draws(self, shape: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
        """(S, n, 2) pixel noise and (S, n, 2) psn floor-plane error (position noise plus
        outlier jumps), all drawn every frame in one order, so one knob leaves the others'
        draws as they were."""
        m, rng = self.model, self.shift_rng
        pixel = rng.normal(0.0, 1.0, (*shape, 2)) * m.pixel_noise
        floor = rng.normal(0.0, 1.0, (*shape, 2)) * m.position_noise
        jumps = rng.random(shape) < m.outlier_rate
        jump = rng.normal(0.0, 1.0, (*shape, 2)) * m.outlier_noise
        return pixel, floor + np.where(jumps[..., None], jump, 0.0)

    def _to_optical(self, floor: np.ndarray, calibrated: bool) -> np.ndarray:
        """(S, n, 3) optical-frame vectors of (S, n, 2) psn floor-plane vectors, through the
        true rotations or the calibrated ones."""
        rotation = self.calibrated_rotation if calibrated else self.rotation
        return np.einsum("snj,sjk->snk", floor, rotation[:, :2, :])

    def foot_points(self, views: Views, pixel_noise: np.ndarray) -> np.ndarray:
        """(S, n, 3) a camera's reports: the bottom-centre pixel of each (clipped) box, plus
        ``pixel_noise`` (S, n, 2), back-projected onto the floor z = 0 through the unit's
        calibrated pose, in that calibrated optical frame; NaN where the ray misses the floor.

        The box spans the body's width at the torso, so its bottom centre lies under the
        torso in the image, not at the feet: a camera looking down sees a person's vertical
        slanted off its optical axis, and the point is off the feet by a few centimetres per
        ten degrees off-axis, as a box detector's is (cut boxes are off more).
        """
        vis = views.visible
        pixel = np.stack([0.5 * (vis[..., 0] + vis[..., 2]), vis[..., 3]], -1) + pixel_noise
        return self._on_floor(pixel)

    def _on_floor(self, pixel: np.ndarray, units: slice = slice(None)) -> np.ndarray:
        """(S, n, 3) the floor points (z = 0, through the calibrated poses) of pixels
        (S, n, 2) of the ``units``, in their calibrated optical frames; NaN where the ray
        misses the floor."""
        ray = np.concatenate([(pixel - self.centre_px[units, None]) / self.focal[units, None],
                              np.ones(pixel.shape[:2] + (1,))], -1)
        drop = np.einsum("snk,sk->sn", ray, self.calibrated_rotation[units, 2, :])
        hits = drop < -MIN_FOOT_RAY_DROP
        scale = np.where(hits, self.calibrated_height[units, None]
                         / np.where(hits, -drop, 1.0), np.nan)
        return ray * scale[..., None]

    @staticmethod
    def roi(visible: np.ndarray) -> np.ndarray:
        """Whole-pixel (..., 4) boxes x, y, w, h covering clipped boxes (..., 4) u0, v0, u1, v1."""
        start = np.floor(visible[..., :2])
        return np.concatenate([start, np.maximum(np.ceil(visible[..., 2:]) - start, 1.0)], -1)

    def observe(self, torso: np.ndarray, radius: np.ndarray, height: np.ndarray,
                torso_height: np.ndarray
                ) -> tuple[list[Detection], list[int | None], list[list[str]]]:
        """One frame: the units' detections, each one's person index (None for a false
        positive), and for each person the ids of the units that reported them.
        """
        self.frame += 1
        if self.snapshot:
            for namer in self.namers:
                namer.tracks.clear()
        views = self.views(torso, radius, height, torso_height)
        reported = self.reported_positions(views, radius)
        hit = views.detectable & (self.rng.random(views.detectable.shape) >= self.model.miss_rate)
        if self.model.unit_kind == CAMERA:
            hit &= np.isfinite(reported).all(axis=-1)
        detections: list[Detection] = []
        persons: list[int | None] = []
        seen_by: list[list[str]] = [[] for _ in range(len(radius))]
        rois = self.roi(views.visible[hit]).tolist()
        positions = reported[hit].tolist()
        for (s, i), pos, roi in zip(np.argwhere(hit).tolist(), positions, rois):
            sid = self.ids[s]
            detections.append(Detection(sid, self.namers[s].name(i, self.frame), tuple(pos),
                                        tuple(roi)))
            persons.append(i)
            seen_by[i].append(sid)
        for s, sid in enumerate(self.ids):
            for ghost in self._ghosts(s):
                detections.append(Detection(sid, ghost.name, ghost.position, ghost.roi))
                persons.append(None)
        return detections, persons, seen_by

    def _ghosts(self, s: int) -> Sequence[Ghost]:
        """The false detections unit ``s`` reports this frame (some new, some expired)."""
        m = self.model
        if m.false_positive_rate <= 0.0:
            return ()
        alive = [g for g in self.ghosts[s] if g.frames_left > 0]
        life = 1.0 if self.snapshot else max(m.false_positive_frames, 1.0)
        for _ in range(self.ghost_rng.poisson(m.false_positive_rate / life)):
            frames = int(self.ghost_rng.geometric(1.0 / life))
            ghost = (self._new_camera_ghost(s, frames) if m.unit_kind == CAMERA
                     else self._new_depth_ghost(s, frames))
            if ghost is not None:
                alive.append(ghost)
        for ghost in alive:
            ghost.frames_left -= 1
        self.ghosts[s] = alive
        return alive

    def _new_depth_ghost(self, s: int, frames: int) -> Ghost:
        """A depth unit's false blob: person-sized, anywhere across the image's middle rows,
        at a depth within range; reported at its centre."""
        rng = self.ghost_rng
        (fx, fy), (cx, cy), (width, high) = self.focal[s], self.centre_px[s], self.size[s]
        z = rng.uniform(*self.depth_range[s])
        u, v = rng.uniform(0.0, width), rng.uniform(0.3 * high, 0.7 * high)
        half_w, half_h = 0.5 * fx * GHOST_WIDTH / z, 0.5 * fy * GHOST_HEIGHT / z
        box = np.clip([u - half_w, v - half_h, u + half_w, v + half_h],
                      0.0, [width, high, width, high])
        position = (float((u - cx) * z / fx), float((v - cy) * z / fy), float(z))
        return Ghost(self.namers[s].new_name(), position,
                     tuple(self.roi(box).tolist()), frames)

    def _new_camera_ghost(self, s: int, frames: int) -> Ghost | None:
        """A camera's false box: like its real ones, a floor point under the box's foot
        (through its calibration) within its depth range. None if GHOST_TRIES foot pixels
        drawn over the image give none (a camera that hardly sees the floor)."""
        rng = self.ghost_rng
        (fx, fy), (width, high) = self.focal[s], self.size[s]
        for _ in range(GHOST_TRIES):
            foot = np.array([[[rng.uniform(0.0, width), rng.uniform(0.0, high)]]])
            point = self._on_floor(foot, slice(s, s + 1))[0, 0]
            if np.isfinite(point).all() and (self.depth_range[s, 0] <= point[2]
                                             <= self.depth_range[s, 1]):
                (u, v), z = foot[0, 0], point[2]
                half_w = 0.5 * fx * GHOST_WIDTH / z
                box = np.clip([u - half_w, v - fy * GHOST_HEIGHT / z, u + half_w, v],
                              0.0, [width, high, width, high])
                return Ghost(self.namers[s].new_name(), tuple(point.tolist()),
                             tuple(self.roi(box).tolist()), frames)
        return None


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product over the last axis (broadcasting), without np.cross's overhead."""
    return np.stack([a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
                     a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
                     a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]], axis=-1)
