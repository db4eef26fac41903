"""Who could see whom: each sensor's frustum, boxes cut by the image border, occlusion.

These give the view evidence of a pair of detections: the paper's angle rule (a person is
seen only by the sensors whose view holds them), made soft by the position error; and who
is hidden from a unit by someone nearer to it (which explains why it reports nobody there).
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from scipy.special import ndtr

from ...detections import DetectionBatch
from . import kernels

if TYPE_CHECKING:
    from ...layout import Layout

#: Width of a person's body seen from any side, metres (shoulders to arms, about).
BODY_WIDTH = 0.45
#: A person hides what lies this much farther behind them, metres ...
OCCLUDER_DEPTH = 0.3
#: ... and within this distance of the line of sight through them, metres.
OCCLUDER_HALF_WIDTH = 0.25
#: Least probability used in logarithms.
LEAST_PROBABILITY = 1e-4


class SensorViews:
    """The layout's frustums as arrays, for vectorised view tests."""

    def __init__(self, layout: Layout, view_margin: float, translation_sigma: float,
                 rotation_sigma_rad: float):
        geos = layout.geometries
        self.position = layout.stacked_position
        self.sensor_xy = self.position[:, :2]
        self.tan_half_hfov = np.array([g.tan_half_fov[0] for g in geos])
        self.cos_half_hfov = np.cos(np.arctan(self.tan_half_hfov))
        self.tan_half_vfov = np.array([g.tan_half_fov[1] for g in geos])
        self.cos_half_vfov = np.cos(np.arctan(self.tan_half_vfov))
        self.depth_min = np.array([g.depth_range[0] for g in geos])
        self.depth_max = np.array([g.depth_range[1] for g in geos])
        self.right_edge = np.array([g.image_size[0] - 1.0 for g in geos])
        self.bottom_edge = np.array([g.image_size[1] - 1.0 for g in geos])
        self.fx = np.array([g.fx for g in geos])
        # Optical x and z axes in psn, per sensor: a point's optical x = optical_x . (p - t).
        self.optical_x = layout.stacked_rotation[:, :, 0]
        self.optical_y = layout.stacked_rotation[:, :, 1]
        self.optical_z = layout.stacked_rotation[:, :, 2]
        lateral = self.optical_x[:, :2]
        self.lateral = lateral / np.maximum(np.linalg.norm(lateral, axis=1), 1e-9)[:, None]
        self.view_margin = view_margin
        self.translation_sigma = translation_sigma
        self.rotation_sigma = rotation_sigma_rad
        #: The frustums packed for the compiled kernels, one row per sensor (a single array
        #: is typed at each call in a fraction of the time of a tuple of arrays): position,
        #: optical x, y, z axes, tan and cos of the half fields of view (horizontal,
        #: vertical), depth range.
        self.packed = np.ascontiguousarray(np.column_stack([
            self.position, self.optical_x, self.optical_y, self.optical_z,
            self.tan_half_hfov, self.cos_half_hfov, self.tan_half_vfov, self.cos_half_vfov,
            self.depth_min, self.depth_max]), dtype=float)

    def border_cut(self, batch: DetectionBatch) -> tuple[np.ndarray, np.ndarray]:
        """How each detection's box is cut by the left or right image border.

        Returns (shift (N, 2), sigma (N,)): a cut box shows part of the person, and a
        detector centres what it sees, so the person's centre lies outwards, towards the
        cut, by half the width hidden (a body is about BODY_WIDTH wide; the width seen is
        the box's at the detection's depth); sigma is how far that may be off, across the
        ray. Zero for whole boxes, and for boxes cut on both sides.
        """
        x0, width = batch.roi[:, 0], batch.roi[:, 2]
        sensor = batch.sensor
        left, right = x0 <= 1.0, x0 + width >= self.right_edge[sensor]
        cut = np.flatnonzero(left ^ right)
        shift = np.zeros((len(x0), 2))
        sigma = np.zeros(len(x0))
        if len(cut):
            depth = np.maximum(batch.optical[cut, 2], 0.1)
            seen_m = width[cut] * depth / self.fx[sensor[cut]]
            hidden = np.maximum(BODY_WIDTH - seen_m, 0.0)
            outwards = np.where(left[cut], -1.0, 1.0)
            shift[cut] = (0.5 * hidden * outwards)[:, None] * self.lateral[sensor[cut]]
            sigma[cut] = 0.25 * hidden + 0.5 * self.view_margin
        return shift, sigma

    def height_sides(self, batch: DetectionBatch) -> tuple[np.ndarray, np.ndarray]:
        """(N,) (low, high): whether a detection's height may be told too low or too high.
        A box the image's top cuts shows a body without its head, and the detector's centre
        of it lies lower than the body's: too low says nothing, too high does. The bottom
        cut the other way round. A box cut at both, or overlapped by a nearer detection's
        of its unit (a body partly hidden), says nothing."""
        y0, high, sensor = batch.roi[:, 1], batch.roi[:, 3], batch.sensor
        top, bottom = y0 <= 1.0, y0 + high >= self.bottom_edge[sensor]
        x0, x1, depth = batch.roi[:, 0], batch.roi[:, 0] + batch.roi[:, 2], batch.optical[:, 2]
        i, j = _pairs_within_units(sensor)
        nearer = (depth[j] < depth[i]) & (x0[j] < x1[i]) & (x0[i] < x1[j])
        hidden = np.zeros(len(sensor), dtype=bool)
        hidden[i[nearer]] = True
        return ~(top | hidden), ~(bottom | hidden)

    def _frustum(self, points: np.ndarray, sensors: np.ndarray):
        rel = points - self.position[sensors]
        x = np.abs((self.optical_x[sensors] * rel).sum(1))
        z = (self.optical_z[sensors] * rel).sum(1)
        rng = np.sqrt(rel[:, 0] ** 2 + rel[:, 1] ** 2)
        return x, z, rng

    def in_view(self, points: np.ndarray, sensors: np.ndarray) -> np.ndarray:
        """(N,) whether psn point ``points[k]`` lies in the view of ``sensors[k]``: inside
        its depth range and horizontal angle. (The vertical angle is not tested: a person
        spans floor to head height, so the centre may be out of the vertical view.)"""
        x, z, _ = self._frustum(points, sensors)
        edge = self.tan_half_hfov[sensors] * np.maximum(z, 0.0)
        return (z >= self.depth_min[sensors]) & (z <= self.depth_max[sensors]) & (x <= edge)

    def probability(self, points: np.ndarray, sensors: np.ndarray,
                    sigma: np.ndarray, margin: float | None = None,
                    vertical: bool = False) -> np.ndarray:
        """(N,) chance that a person at ``points[k]`` (psn, known to ``sigma[k]`` metres)
        lies in the view of ``sensors[k]``, with the calibration error of the frustum
        itself, counting a centre up to the view margin outside as seen (part of the body
        is); a negative ``margin`` asks instead for the centre that far inside, and
        ``vertical`` for the point (a torso centre) inside the vertical view too (a tilted
        unit sees only the head of someone close)."""
        margin = self.view_margin if margin is None else margin
        fast = kernels.compiled()
        if fast is not None:
            return fast.view_probability(points, sensors, sigma, self.packed,
                                         self.translation_sigma, self.rotation_sigma,
                                         float(margin), bool(vertical))
        x, z, rng = self._frustum(points, sensors)
        spread = np.sqrt(sigma ** 2 + self.translation_sigma ** 2
                         + (self.rotation_sigma * rng) ** 2)
        side = (self.tan_half_hfov[sensors] * z - x) * self.cos_half_hfov[sensors]
        p = (ndtr((side + margin) / spread)
             * ndtr((z - self.depth_min[sensors] + margin) / spread)
             * ndtr((self.depth_max[sensors] - z + margin) / spread))
        if vertical:
            rel = points - self.position[sensors]
            y = np.abs((self.optical_y[sensors] * rel).sum(1))
            up = (self.tan_half_vfov[sensors] * z - y) * self.cos_half_vfov[sensors]
            p = p * ndtr((up + margin) / spread)
        return p

    def occluded(self, points: np.ndarray, sensors: np.ndarray, xy: np.ndarray,
                 sensor_of: np.ndarray, depth: float = OCCLUDER_DEPTH,
                 half_width: float = OCCLUDER_HALF_WIDTH) -> np.ndarray:
        """(M,) whether a person at floor point ``points[k]`` would be hidden from
        ``sensors[k]`` by one of the detections listed for that sensor (``xy``,
        ``sensor_of``; a detection may be listed for several): one ``depth`` nearer, within
        ``half_width`` of the line of sight."""
        return self.clearance(points, sensors, xy, sensor_of, depth) < half_width

    def clearance(self, points: np.ndarray, sensors: np.ndarray, xy: np.ndarray,
                  sensor_of: np.ndarray, depth: float) -> np.ndarray:
        """(M,) how far across the line of sight from ``sensors[k]`` to ``points[k]`` the
        nearest of that sensor's listed detections (``xy``, ``sensor_of``) more than
        ``depth`` nearer stands, metres; inf where none is."""
        if not len(points) or not len(xy):
            return np.full(len(points), np.inf)
        fast = kernels.compiled()
        if fast is not None:
            return fast.clearance(points, sensors, self.sensor_xy, xy, sensor_of, float(depth))
        origin = self.sensor_xy[sensors]
        # Each sensor's detections in a padded table, so every query meets only its own
        # sensor's: (S, most a sensor has, 2), NaN where a sensor has fewer.
        order = np.argsort(sensor_of, kind="stable")
        counts = np.bincount(sensor_of, minlength=len(self.sensor_xy))
        slot = np.arange(len(order)) - np.repeat(np.cumsum(counts) - counts, counts)
        table = np.full((len(self.sensor_xy), max(int(counts.max()), 1), 2), np.nan)
        table[sensor_of[order], slot] = xy[order]
        rel = table[sensors] - origin[:, None, :]                       # (M, D, 2)
        sight = points[:, :2] - origin
        reach = np.maximum(np.linalg.norm(sight, axis=1), 1e-9)
        unit = sight / reach[:, None]
        along = rel[..., 0] * unit[:, None, 0] + rel[..., 1] * unit[:, None, 1]
        off = np.abs(rel[..., 0] * unit[:, None, 1] - rel[..., 1] * unit[:, None, 0])
        with np.errstate(invalid="ignore"):
            nearer = (along > 0.0) & (along < reach[:, None] - depth)
        return np.where(nearer, off, np.inf).min(axis=1)


def log_probability(p: np.ndarray) -> np.ndarray:
    """ln p, with p kept off zero."""
    return np.log(np.maximum(p, LEAST_PROBABILITY))


def _pairs_within_units(sensor: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Every ordered pair (i, j) of detections of one unit, i == j included: the work grows
    with each unit's own reports squared, not the frame's (a hall of 128 units)."""
    order = np.argsort(sensor, kind="stable")
    counts = np.bincount(sensor)
    start = np.cumsum(counts) - counts
    size = counts[sensor[order]]                    # each sorted detection's unit's count
    first = np.cumsum(size) - size
    offset = np.arange(int(size.sum())) - np.repeat(first, size)
    i = np.repeat(order, size)
    j = order[np.repeat(start[sensor[order]], size) + offset]
    return i, j


__all__ = ["BODY_WIDTH", "SensorViews", "log_probability"]
