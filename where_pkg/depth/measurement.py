"""Each piece of a frame measured as a person (step 4 of detector.py): whether it is one
(height, width, surface), its torso centre behind the visible surface, its ROI, head and
hands; which sides are cut by the image border or hidden by something nearer; and who is
hidden behind the people found (for the tracker)."""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable, Sequence

import numpy as np

from .camera import Intrinsics
from .floor import FloorPlane
from .segmentation import TORSO_BAND, Pieces

if TYPE_CHECKING:
    from .detector_config import DetectorConfig

#: Shoulder height as a fraction of the body height, and its distance from the body axis (m).
SHOULDER_RATIO, SHOULDER_OFFSET = 0.82, 0.18
#: Points within this distance of the body axis (m) give the top of the head: a hand raised
#: straight up is above the shoulder, farther out.
HEAD_RADIUS = 0.10
#: A point is part of a raised arm, however near the body, if it lies this much above the
#: shoulder and this far from the body axis (m): clear of the shoulder's top and of the head.
RAISED_ABOVE_SHOULDER, HEAD_CLEAR = 0.1, 0.2
#: A hand is the part of an arm within this distance (m) of its farthest point from the shoulder.
HAND_SPAN = 0.08
#: A track is hidden behind a detection if its predicted centre lies in the detection's
#: bearing span and farther than the detection's centre by more than this (m): about a body's
#: front-to-back depth, so that a person is not taken as hidden behind their own detection.
HIDDEN_BEHIND = 0.25
#: Points farther than this (m) across the ray from the body axis are no torso (arms out).
CORE_HALF_WIDTH = 0.35
#: Least working-grid points of a hand (fewer: noise at the body's edge).
MIN_HAND_POINTS = 3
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


@dataclass
class Person:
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


class PersonMeasurer:
    """Measures the pieces of frames on one unit's working grid (``step``-th pixels,
    ``shape`` rows and columns) against its floor plane (``floor``, set again when the
    detector refines it)."""

    def __init__(self, intrinsics: Intrinsics, depth_range: tuple[float, float],
                 config: DetectorConfig, step: int, shape: tuple[int, int],
                 floor: FloorPlane):
        self.intrinsics = intrinsics
        self.depth_range = depth_range
        self.config = config
        self.step = step
        self.shape = shape
        self.floor = floor

    def _occluded_sides(self, p: Pieces, rows: np.ndarray, cols: np.ndarray,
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

    def measure(self, p: Pieces, z: np.ndarray) -> list[Person]:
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
              & (torso[:, 2] >= self.depth_range[0])
              & (torso[:, 2] <= self.depth_range[1]))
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
            people.append(Person(np.array([ca[k], cb[k]]), torso[k],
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

    def _hands(self, p: Pieces, lat: np.ndarray, along: np.ndarray, body: np.ndarray,
               head_top: np.ndarray, ok: np.ndarray, edge: np.ndarray
               ) -> dict[int, list[tuple[str, tuple[float, float, float]]]]:
        """Hands away from the body, by piece: (name, (lat, along, height)) from the axis
        (``along`` measured from the torso's centre, ``head_top`` inf where unknown); none
        where the arm's far end touches the image border (the hand may be out of it)."""
        cfg = self.config
        seg = p.seg
        away = (np.hypot(lat, along) > cfg.hand_reach) | (p.h > head_top[seg] + cfg.hand_above_head)
        # A hand raised beside the head, closer than hand_reach (a wave swinging in): above
        # the shoulder and clear of the head.
        away |= (p.h > SHOULDER_RATIO * body[seg] + RAISED_ABOVE_SHOULDER) & \
            (np.abs(lat) > HEAD_CLEAR)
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


def hidden_behind(people: Sequence[Person], ground: np.ndarray
                  ) -> Callable[[np.ndarray], np.ndarray]:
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
