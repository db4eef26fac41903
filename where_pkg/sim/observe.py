"""How the units see simulated people: true poses, visibility, occlusion, noise, track names.

Every unit observes with its *true* pose (the calibrated pose perturbed once per run) and
reports in its own optical frame, so fusing with the calibration shows the calibration
error, as with real sensors.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..detections import Detection
from ..geometry import SensorGeometry
from ..layout import Layout

#: Samples per axis of a person's visible box when measuring how much of it is occluded.
OCCLUSION_SAMPLES = 8
#: Body size of a false positive (a person-sized blob), metres.
GHOST_WIDTH, GHOST_HEIGHT = 0.45, 1.7
#: Nearest optical depth at which a point is still projected (avoids dividing by ~0).
MIN_PROJECTION_DEPTH = 0.05


#: Calibration error models: one sigma per axis, or an exact size in a random direction.
CALIBRATION_MODELS = ("gaussian", "fixed")


@dataclass(frozen=True)
class CalibrationNoise:
    """Error of each unit's calibration: psn translation (m) and angles (deg).

    ``rotation`` is the yaw error, the one that matters most on the floor plane. With the
    ``gaussian`` model the values are one sigma per axis; with ``fixed`` every sensor is off
    by exactly ``translation`` on the floor plane in a random direction and by exactly
    ``rotation`` (``pitch``, ``roll``) degrees in a random sense: "calibration off by 10 cm
    and 2 degrees" as a user would state it, the same for every sensor.
    """

    translation: float = 0.0
    rotation: float = 0.0
    pitch: float = 0.0
    roll: float = 0.0
    model: str = "gaussian"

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
    """

    depth_noise: float = 0.0015
    lateral_noise: float = 0.03
    surface_bias: float = 0.5
    miss_rate: float = 0.0
    false_positive_rate: float = 0.0
    false_positive_frames: float = 10.0
    min_visible: float = 0.4
    min_visible_height: float = 0.25
    max_occlusion: float = 0.65
    track_gap: int = 5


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
    """

    def __init__(self, truth: dict[str, SensorGeometry], model: ObservationModel,
                 rng: np.random.Generator, ghost_rng: np.random.Generator):
        self.ids = sorted(truth)
        self.model = model
        self.rng = rng
        self.ghost_rng = ghost_rng
        geos = [truth[sid] for sid in self.ids]
        self.geometries = geos
        self.rotation = np.stack([g.optical_to_psn for g in geos])
        self.position = np.stack([g.position for g in geos])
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

        The centre of the visible part for people cut by the image border, pulled towards
        the sensor by the visible-surface bias, plus depth and lateral noise.
        """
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
        along = rng.normal(0.0, 1.0, c.shape[:2]) * m.depth_noise * c[..., 2] ** 2
        across = rng.normal(0.0, m.lateral_noise, c.shape)
        across -= np.sum(across * ray, axis=-1, keepdims=True) * ray
        return out + along[..., None] * ray + across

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
        views = self.views(torso, radius, height, torso_height)
        reported = self.reported_positions(views, radius)
        hit = views.detectable & (self.rng.random(views.detectable.shape) >= self.model.miss_rate)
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
        life = max(m.false_positive_frames, 1.0)
        for _ in range(self.ghost_rng.poisson(m.false_positive_rate / life)):
            alive.append(self._new_ghost(s, int(self.ghost_rng.geometric(1.0 / life))))
        for ghost in alive:
            ghost.frames_left -= 1
        self.ghosts[s] = alive
        return alive

    def _new_ghost(self, s: int, frames: int) -> Ghost:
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


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product over the last axis (broadcasting), without np.cross's overhead."""
    return np.stack([a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
                     a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
                     a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]], axis=-1)
