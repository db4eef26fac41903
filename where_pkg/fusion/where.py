"""``where``: the paper's rules generalised to any layout (docs/method.md explains each step).

- Which sensor could have seen a person comes from each sensor's real frustum (horizontal
  angle and depth range), widened by a body half-width and the expected calibration error:
  two detections are one person only if each lies where the other's sensor could see it.
  This is the paper's angle rule (eqs. 1-3), for any poses.
- A person is seen at most once per sensor: detections are grouped sensor by sensor with a
  global (Hungarian) assignment against the groups so far, never two of one sensor.
- The gate follows the expected error of each detection, on the floor plane: detector
  noise, depth noise growing with z^2 along the ray, calibration translation, and rotation
  error growing with range across the ray; a Mahalanobis test, not a single Td.
- Units name their tracks; an association of two unit tracks that held over past frames
  lowers their cost now (stream evidence), and fades when it stops holding.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import linear_sum_assignment

from ..detections import DetectionBatch
from ..layout import Layout
from .common import (close_pairs, component_labels, options_from_mapping, owners_from_labels,
                     require, sorted_by_rank)
from .registry import RuleSpec, register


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
    """Options of the ``where`` rule (the ``fusion.where`` block of a layout)."""

    calibration_error: CalibrationError = field(default_factory=CalibrationError)
    depth_noise: float = 0.0015    # sigma of depth at 1 m, metres; grows with depth^2
    position_noise: float = 0.05   # sigma of a detector's torso centre, metres
    surface_sigma: float = 0.10    # sigma along the ray of where a detector puts the centre:
    #                                depth sees the near surface, a body is ~0.25 m deep
    gate: float = 0.95             # probability inside the association gate (chi-square, 2 dof)
    max_distance: float = 1.5      # never associate farther apart than this, metres
    view_margin: float = 0.10      # a sensor still sees a person whose centre is this far
    #                                outside its view (part of a body half-width), metres
    memory_frames: int = 15        # frames of agreement for full stream evidence; 0 = off
    memory_bonus: float = 6.0      # cost credit (Mahalanobis^2) of full stream evidence
    chunk_size: int = 128          # detections solved together (bounds the dense work)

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

    @property
    def gate_value(self) -> float:
        """Chi-square quantile for 2 degrees of freedom."""
        return -2.0 * math.log(1.0 - self.gate)


class AssociationMemory:
    """How consistently two unit tracks (sensor, name) have been fused together lately.

    Strength rises by 1/frames each frame the two are fused, falls twice as fast each frame
    both are seen but not fused, and is forgotten with a track unseen for 4 x frames.
    """

    def __init__(self, frames: int):
        self.step = 1.0 / frames if frames else 0.0
        self.partners: dict[tuple, dict[tuple, float]] = {}
        self.last_seen: dict[tuple, int] = {}
        self.frame = 0
        self.forget_after = 4 * frames

    def pairs(self, keys: list[tuple]) -> dict[tuple[int, int], float]:
        """{(i, j): strength} (i < j) for remembered pairs among the detection keys."""
        if not self.partners:
            return {}
        where = {k: i for i, k in enumerate(keys)}
        out = {}
        for i, key in enumerate(keys):
            for other, value in self.partners.get(key, {}).items():
                j = where.get(other)
                if j is not None and j > i:
                    out[(i, j)] = value
        return out

    def update(self, keys: list[tuple], groups: list[list[int]],
               remembered: dict[tuple[int, int], float]) -> None:
        """Strengthen the pairs fused this frame, weaken the ``remembered`` ones (from
        ``pairs(keys)`` this frame) that were not."""
        if not self.step:
            return
        self.frame += 1
        together = {(a, b) for members in groups for a in members for b in members if a < b}
        for i, j in remembered.keys() - together:
            self._add(keys[i], keys[j], -2.0 * self.step)
        for i, j in together:
            self._add(keys[i], keys[j], self.step)
        self.last_seen.update(dict.fromkeys(keys, self.frame))
        if self.frame % 30 == 0:
            self._forget_stale()

    def _add(self, a: tuple, b: tuple, change: float) -> None:
        for one, two in ((a, b), (b, a)):
            partners = self.partners.setdefault(one, {})
            value = min(1.0, partners.get(two, 0.0) + change)
            if value > 0.0:
                partners[two] = value
            else:
                partners.pop(two, None)

    def _forget_stale(self) -> None:
        stale = [k for k, seen in self.last_seen.items() if self.frame - seen > self.forget_after]
        for key in stale:
            del self.last_seen[key]
            for other in self.partners.pop(key, {}):
                self.partners.get(other, {}).pop(key, None)


class WhereRule:
    """The generalised WHERE fusion; keeps state (stream evidence) between frames."""

    def __init__(self, layout: Layout, options: WhereOptions | None = None):
        self.layout = layout
        self.options = options or WhereOptions()
        o = self.options
        self.gate = o.gate_value
        self.rotation_sigma = math.radians(o.calibration_error.rotation)
        self.translation_sigma = o.calibration_error.translation
        geos = layout.geometries
        self.tan_half_hfov = np.array([g.tan_half_fov[0] for g in geos])
        self.depth_min = np.array([g.depth_range[0] for g in geos])
        self.depth_max = np.array([g.depth_range[1] for g in geos])
        self.right_edge = np.array([g.image_size[0] - 1.0 for g in geos])
        self.sensor_xy = layout.stacked_position[:, :2]
        # Optical x and z axes in psn, per sensor: a point's optical x = optical_x . (p - t).
        self.optical_x = layout.stacked_rotation[:, :, 0]
        self.optical_z = layout.stacked_rotation[:, :, 2]
        self.margin_base = o.view_margin + 2.0 * self.translation_sigma
        self.margin_per_metre = 2.0 * self.rotation_sigma
        self.iso_variance = o.position_noise ** 2 + self.translation_sigma ** 2
        self.memory = AssociationMemory(o.memory_frames)

    def reset(self) -> None:
        self.memory = AssociationMemory(self.options.memory_frames)

    # -- per-detection error model and visibility -------------------------------------------
    def covariances(self, batch: DetectionBatch) -> np.ndarray:
        """(3, N) floor-plane covariance (xx, xy, yy) of each detection's psn position.

        Sigma = (iso + across) I + (along - across) u u^T, u the unit ray from the sensor:
        detector and translation error in every direction, rotation error across the ray
        (growing with range), depth noise (growing with depth^2) and the near-surface
        offset along it.
        """
        o = self.options
        ray = batch.position[:, :2] - self.sensor_xy[batch.sensor]
        rx, ry = ray[:, 0], ray[:, 1]
        r2 = np.maximum(rx * rx + ry * ry, 0.01)
        depth2 = batch.optical[:, 2] ** 2
        var_along = (o.depth_noise * depth2) ** 2 + o.surface_sigma ** 2
        var_across = self.rotation_sigma ** 2 * r2
        # A box touching the left or right image border shows part of the person: its
        # centre is biased inwards, across the ray, by up to the view margin.
        x0 = batch.roi[:, 0]
        clipped = (x0 <= 1.0) | (x0 + batch.roi[:, 2] >= self.right_edge[batch.sensor])
        var_across += clipped * o.view_margin ** 2
        base = self.iso_variance + var_across
        coef = (var_along - var_across) / r2
        # Three arrays (xx, xy, yy) rather than (N, 2, 2): cheaper on small frames.
        return np.stack([base + coef * rx * rx, coef * rx * ry, base + coef * ry * ry])

    def could_see(self, points: np.ndarray, sensors: np.ndarray) -> np.ndarray:
        """Could sensor ``sensors[k]`` have seen a person at psn point ``points[k]``?

        The frustum (horizontal angle, depth range) is widened by the view margin and twice
        the calibration error at that range. The vertical angle is not tested: a person
        spans floor to head height, so the centre may be out of the vertical view.
        """
        rel = points - self.layout.stacked_position[sensors]
        x = (self.optical_x[sensors] * rel).sum(1)
        z = (self.optical_z[sensors] * rel).sum(1)
        rng = np.sqrt(rel[:, 0] ** 2 + rel[:, 1] ** 2)
        margin = self.margin_base + self.margin_per_metre * rng
        return ((z >= self.depth_min[sensors] - margin) & (z <= self.depth_max[sensors] + margin)
                & (np.abs(x) <= self.tan_half_hfov[sensors] * np.maximum(z, 0.0) + margin))

    # -- fusion -----------------------------------------------------------------------------
    def fuse(self, batch: DetectionBatch) -> np.ndarray:
        n = len(batch)
        if n == 0:
            self.memory.update([], [], {})
            return np.zeros(0, dtype=np.intp)
        rank = batch.rank
        sensor, xy = batch.sensor, batch.position[:, :2]
        cov = self.covariances(batch)
        keys = [(d.sensor, d.name) for d in batch.detections]
        remembered = self.memory.pairs(keys)
        # Pairs that could be one person: other sensors, within the error gate (less the
        # credit of a remembered association), each where the other's sensor could see it.
        i, j, _ = close_pairs(xy, self.options.max_distance)
        other = sensor[i] != sensor[j]
        i, j = i[other], j[other]
        bonus = self._remembered_bonus(remembered, i, j)
        dx, dy = (xy[i] - xy[j]).T
        sxx, sxy, syy = cov[:, i] + cov[:, j]
        d2 = (syy * dx * dx - 2.0 * sxy * dx * dy + sxx * dy * dy) / (sxx * syy - sxy * sxy)
        d2 -= bonus
        within = d2 < self.gate
        i, j = i[within], j[within]
        seen = self.could_see(batch.position[np.concatenate([i, j])],
                              np.concatenate([sensor[j], sensor[i]]))
        plausible = seen[:len(i)] & seen[len(i):]
        pairs = _Pairs(i[plausible], j[plausible], bonus[within][plausible])
        labels = component_labels(n, pairs.i, pairs.j)
        # A lone detection, or two of different sensors that only have each other, need no
        # assignment; larger groups of candidates are solved sensor by sensor.
        crowded = np.bincount(labels)[labels] >= 3
        if crowded.any():
            fresh = labels.max() + 1
            for chunk in self._chunks(np.flatnonzero(crowded), labels, xy):
                chunk = sorted_by_rank(chunk, rank)
                local = self._assign(chunk, labels[chunk], sensor, xy, cov, pairs, n)
                labels[chunk] = local + fresh
                fresh += int(local.max()) + 1
        self.memory.update(keys, _multi_member_groups(labels), remembered)
        return owners_from_labels(labels, batch.order)

    def _remembered_bonus(self, remembered, i, j) -> np.ndarray:
        """Cost credit of each candidate pair (i < j) from the association memory."""
        if not remembered or not len(i):
            return np.zeros(len(i))
        credit = self.options.memory_bonus
        return np.array([remembered.get(pair, 0.0) * credit
                         for pair in zip(i.tolist(), j.tolist())])

    def _chunks(self, members: np.ndarray, labels: np.ndarray, xy: np.ndarray):
        """The crowded components, packed into chunks of about chunk_size detections.

        Components never share a candidate pair, so they can be solved in any grouping;
        packing neighbours together (3 m floor cells) keeps few sensors per chunk.
        """
        by_label = members[np.argsort(labels[members], kind="stable")]
        if len(by_label) <= self.options.chunk_size:
            return [by_label]
        comps = np.split(by_label, np.flatnonzero(np.diff(labels[by_label])) + 1)
        cells = [tuple(np.floor(xy[c].mean(axis=0) / 3.0)) for c in comps]
        chunks, current, filled = [], [], 0
        for k in sorted(range(len(comps)), key=cells.__getitem__):
            if current and filled + len(comps[k]) > self.options.chunk_size:
                chunks.append(np.concatenate(current))
                current, filled = [], 0
            current.append(comps[k])
            filled += len(comps[k])
        chunks.append(np.concatenate(current))
        return chunks

    def _assign(self, idx, component, sensor_of, xy_all, cov_all, pairs: "_Pairs",
                n: int) -> np.ndarray:
        """Group one chunk's detections sensor by sensor, each sensor by a global (Hungarian)
        assignment against the groups so far; returns a group label per detection.

        A detection may join a group when it is within the gate of the group's fused
        position and a plausible pair with every member. Components never mix, so step k
        takes the k-th sensor (in id order) of every component at once: a chunk needs as
        many steps as its most-seen component has sensors, not as the chunk has sensors.
        """
        m = len(idx)
        sensor, pts = sensor_of[idx], xy_all[idx]
        cov = np.empty((m, 2, 2))
        cov[:, 0, 0], cov[:, 1, 1] = cov_all[0, idx], cov_all[2, idx]
        cov[:, 0, 1] = cov[:, 1, 0] = cov_all[1, idx]
        info = _inverse2(cov)
        info_vec = np.einsum("nij,nj->ni", info, pts)
        local = np.full(n, -1)
        local[idx] = np.arange(m)
        li, lj = local[pairs.i], local[pairs.j]
        inside = (li >= 0) & (lj >= 0)
        li, lj = li[inside], lj[inside]
        compatible = np.zeros((m, m), dtype=bool)
        compatible[li, lj] = compatible[lj, li] = True
        bonus = np.zeros((m, m))
        bonus[li, lj] = bonus[lj, li] = pairs.bonus[inside]
        label = np.full(m, -1, dtype=np.intp)
        # Group state, preallocated: information form, who is compatible with every member,
        # stream credit.
        g_info = np.zeros((m, 2, 2))
        g_vec = np.zeros((m, 2))
        g_compatible = np.zeros((m, m), dtype=bool)
        g_bonus = np.zeros((m, m))
        count = 0
        n_sensors = len(self.layout.sensor_ids)
        codes, which = np.unique(component * n_sensors + sensor, return_inverse=True)
        comp_of_code = codes // n_sensors
        first_of_comp = np.searchsorted(comp_of_code, comp_of_code)
        step = (np.arange(len(codes)) - first_of_comp)[which]
        by_step = np.argsort(step, kind="stable")
        for rows in np.split(by_step, np.flatnonzero(np.diff(step[by_step])) + 1):
            if count:
                feasible = g_compatible[:count, rows].T
                if feasible.any():
                    g_cov = _inverse2(g_info[:count])
                    g_mean = np.einsum("gij,gj->gi", g_cov, g_vec[:count])
                    d2 = (_mahalanobis2(pts[rows][:, None, :] - g_mean[None],
                                        cov[rows][:, None] + g_cov[None])
                          - g_bonus[:count, rows].T)
                    feasible &= d2 < self.gate
                    r, c = linear_sum_assignment(np.where(feasible, d2, self.gate))
                    keep = feasible[r, c]
                    r, c = rows[r[keep]], c[keep]
                    label[r] = c
                    g_info[c] += info[r]
                    g_vec[c] += info_vec[r]
                    g_compatible[c] &= compatible[r]
                    g_bonus[c] = np.maximum(g_bonus[c], bonus[r])
            new = rows[label[rows] < 0]
            end = count + len(new)
            label[new] = np.arange(count, end)
            g_info[count:end] = info[new]
            g_vec[count:end] = info_vec[new]
            g_compatible[count:end] = compatible[new]
            g_bonus[count:end] = bonus[new]
            count = end
        return label


def _multi_member_groups(labels: np.ndarray) -> list[list[int]]:
    """Index lists of the labels held by more than one detection."""
    groups: dict[int, list[int]] = {}
    for index, label in enumerate(labels.tolist()):
        groups.setdefault(label, []).append(index)
    return [g for g in groups.values() if len(g) > 1]


@dataclass
class _Pairs:
    """Candidate pairs (i < j) of a frame that could be one person, and their stream credit."""

    i: np.ndarray
    j: np.ndarray
    bonus: np.ndarray


def _inverse2(cov: np.ndarray) -> np.ndarray:
    """Inverses of (..., 2, 2) matrices in closed form (np.linalg.inv is slow on tiny ones)."""
    a, b, c, d = cov[..., 0, 0], cov[..., 0, 1], cov[..., 1, 0], cov[..., 1, 1]
    det = a * d - b * c
    out = np.empty_like(cov)
    out[..., 0, 0], out[..., 0, 1] = d / det, -b / det
    out[..., 1, 0], out[..., 1, 1] = -c / det, a / det
    return out


def _mahalanobis2(delta: np.ndarray, cov: np.ndarray) -> np.ndarray:
    """delta^T cov^-1 delta for (..., 2) and (..., 2, 2), by the closed-form 2x2 inverse."""
    a, b, c, d = cov[..., 0, 0], cov[..., 0, 1], cov[..., 1, 0], cov[..., 1, 1]
    det = a * d - b * c
    x, y = delta[..., 0], delta[..., 1]
    return (d * x * x - (b + c) * x * y + a * y * y) / det


register(RuleSpec("where", WhereRule,
                  lambda raw, where: options_from_mapping(WhereOptions, raw, where),
                  "ours: frustum visibility, error-following gate, one detection per sensor, "
                  "global assignment, stream evidence"))
