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
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from ..detections import DetectionBatch
from ..layout import Layout
from .common import canonical_order, options_from_mapping, rank_of, require, sorted_by_rank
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
    gate: float = 0.95             # probability inside the association gate (chi-square, 2 dof)
    max_distance: float = 1.5      # never associate farther apart than this, metres
    view_margin: float = 0.10      # a sensor still sees a person whose centre is this far
    #                                outside its view (part of a body half-width), metres
    memory_frames: int = 15        # frames of agreement for full stream evidence; 0 = off
    memory_bonus: float = 6.0      # cost credit (Mahalanobis^2) of full stream evidence
    chunk_size: int = 64           # detections solved together (bounds the dense work)

    def validate(self, where: str) -> None:
        for key in ("depth_noise", "position_noise", "view_margin", "memory_bonus"):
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
    """How consistently two unit tracks (sensor, name) have been fused together lately."""

    def __init__(self, frames: int):
        self.step = 1.0 / frames if frames else 0.0
        self.strength: dict[tuple, dict[tuple, float]] = {}
        self.last_seen: dict[tuple, int] = {}
        self.frame = 0
        self.forget_after = 4 * frames

    def pairs(self, keys: list[tuple]) -> list[tuple[int, int, float]]:
        """(i, j, strength) for remembered pairs among the given detection keys."""
        if not self.strength:
            return []
        where = {k: i for i, k in enumerate(keys)}
        out = []
        for i, key in enumerate(keys):
            for other, value in self.strength.get(key, {}).items():
                j = where.get(other)
                if j is not None and j > i:
                    out.append((i, j, value))
        return out

    def update(self, keys: list[tuple], clusters: list[np.ndarray]) -> None:
        """Strengthen pairs fused this frame, weaken remembered pairs that were not."""
        if not self.step:
            return
        self.frame += 1
        together = set()
        for members in clusters:
            for a in members.tolist():
                for b in members.tolist():
                    if a != b:
                        together.add((keys[a], keys[b]))
        present = set(keys)
        for key in keys:
            self.last_seen[key] = self.frame
            partners = self.strength.setdefault(key, {})
            for other in list(partners):
                if other in present and (key, other) not in together:
                    partners[other] -= 2 * self.step
                    if partners[other] <= 0:
                        del partners[other]
        for a, b in together:
            partners = self.strength[a]
            partners[b] = min(1.0, partners.get(b, 0.0) + self.step)
        stale = [k for k, seen in self.last_seen.items() if self.frame - seen > self.forget_after]
        for key in stale:
            del self.last_seen[key]
            for other in self.strength.pop(key, {}):
                self.strength.get(other, {}).pop(key, None)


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
        self.image_width = np.array([g.image_size[0] for g in geos], dtype=float)
        self.memory = AssociationMemory(o.memory_frames)

    def reset(self) -> None:
        self.memory = AssociationMemory(self.options.memory_frames)

    # -- per-detection error model and visibility -------------------------------------------
    def covariances(self, batch: DetectionBatch) -> np.ndarray:
        """(N, 2, 2) floor-plane covariance of each detection's psn position."""
        o = self.options
        ray = batch.position[:, :2] - self.layout.stacked_position[batch.sensor, :2]
        rng = np.maximum(np.linalg.norm(ray, axis=1), 0.1)
        along = ray / rng[:, None]
        across = np.stack([-along[:, 1], along[:, 0]], axis=1)
        depth = np.abs(batch.optical[:, 2])
        var_along = (o.depth_noise * depth ** 2) ** 2
        var_across = (self.rotation_sigma * rng) ** 2
        # A box touching the left or right image border shows part of the person: its
        # centre is biased inwards by up to a body half-width.
        width = self.image_width[batch.sensor]
        clipped = (batch.roi[:, 0] <= 1.0) | (batch.roi[:, 0] + batch.roi[:, 2] >= width - 1.0)
        var_across = var_across + np.where(clipped, o.view_margin ** 2, 0.0)
        iso = o.position_noise ** 2 + self.translation_sigma ** 2
        cov = (var_along[:, None, None] * along[:, :, None] * along[:, None, :]
               + var_across[:, None, None] * across[:, :, None] * across[:, None, :])
        cov[:, 0, 0] += iso
        cov[:, 1, 1] += iso
        return cov

    def visibility(self, batch: DetectionBatch) -> np.ndarray:
        """(N, S): could sensor s have seen a person at detection i's position?

        The frustum is widened by the body half-width and twice the calibration error at
        that range. The vertical angle is not tested: a person spans floor to head height.
        """
        layout = self.layout
        rel = batch.position[None, :, :] - layout.stacked_position[:, None, :]
        optical = np.einsum("sji,snj->sni", layout.stacked_rotation, rel)
        x, z = optical[..., 0], optical[..., 2]
        rng = np.linalg.norm(rel[..., :2], axis=-1)
        margin = (self.options.view_margin
                  + 2.0 * (self.translation_sigma + self.rotation_sigma * rng))
        inside = (z >= self.depth_min[:, None] - margin) & (z <= self.depth_max[:, None] + margin)
        inside &= np.abs(x) <= self.tan_half_hfov[:, None] * np.maximum(z, 0.0) + margin
        return inside.T

    # -- fusion -----------------------------------------------------------------------------
    def fuse(self, batch: DetectionBatch) -> np.ndarray:
        n = len(batch)
        owner = np.arange(n)
        if n == 0:
            self.memory.update([], [])
            return owner
        rank = rank_of(canonical_order(batch))
        xy = batch.position[:, :2]
        cov = self.covariances(batch)
        visible = self.visibility(batch)
        keys = [(d.sensor, d.name) for d in batch.detections]
        remembered = self.memory.pairs(keys)
        clusters: list[np.ndarray] = []
        for chunk in self._chunks(xy):
            clusters += self._assign(sorted_by_rank(chunk, rank), batch.sensor, xy, cov, visible,
                                     remembered)
        for members in clusters:
            owner[members] = members[np.argmin(rank[members])]
        self.memory.update(keys, [m for m in clusters if len(m) > 1])
        return owner

    def _chunks(self, xy: np.ndarray) -> list[np.ndarray]:
        """Index sets that can be solved apart: no feasible pair crosses two of them."""
        n = len(xy)
        size = self.options.chunk_size
        if n <= size:
            return [np.arange(n)]
        pairs = cKDTree(xy).query_pairs(self.options.max_distance, output_type="ndarray")
        graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
        labels = connected_components(graph, directed=False)[1]
        by_label = np.argsort(labels, kind="stable")
        bounds = np.flatnonzero(np.diff(labels[by_label])) + 1
        chunks, current = [], []
        for comp in np.split(by_label, bounds):
            if current and sum(map(len, current)) + len(comp) > size:
                chunks.append(np.concatenate(current))
                current = []
            current.append(comp)
        chunks.append(np.concatenate(current))
        return chunks

    def _assign(self, idx, sensor_of, xy, cov, visible, remembered) -> list[np.ndarray]:
        """Group one chunk's detections, sensor by sensor, by global assignment."""
        o = self.options
        m = len(idx)
        local_sensor = sensor_of[idx]
        pts = xy[idx]
        near = (np.linalg.norm(pts[:, None] - pts[None], axis=-1) <= o.max_distance)
        bonus = np.zeros((m, m))
        if remembered:
            where = {g: i for i, g in enumerate(idx.tolist())}
            for gi, gj, value in remembered:
                li, lj = where.get(gi), where.get(gj)
                if li is not None and lj is not None:
                    bonus[li, lj] = bonus[lj, li] = value * o.memory_bonus
        vis = visible[idx]
        n_sensors = visible.shape[1]
        members: list[list[int]] = []
        mean = np.zeros((0, 2))
        ccov = np.zeros((0, 2, 2))
        cmask = np.zeros((0, n_sensors), dtype=bool)
        cvis = np.zeros((0, n_sensors), dtype=bool)
        cnear = np.zeros((0, m), dtype=bool)
        cbonus = np.zeros((0, m))
        for s in np.unique(local_sensor).tolist():
            rows = np.flatnonzero(local_sensor == s)
            assigned = np.zeros(len(rows), dtype=bool)
            if members:
                delta = pts[rows][:, None, :] - mean[None]
                total = cov[idx[rows]][:, None] + ccov[None]
                d2 = _mahalanobis2(delta, total) - cbonus[:, rows].T
                feasible = ((d2 < self.gate) & cvis[None, :, s]
                            & (vis[rows][:, None, :] | ~cmask[None]).all(-1)
                            & cnear[:, rows].T)
                cost = np.where(feasible, d2, self.gate)
                r, c = linear_sum_assignment(cost)
                for ri, ci in zip(r.tolist(), c.tolist()):
                    if not feasible[ri, ci]:
                        continue
                    li = rows[ri]
                    assigned[ri] = True
                    members[ci].append(li)
                    mean[ci], ccov[ci] = _fuse_gaussians(mean[ci], ccov[ci], pts[li],
                                                         cov[idx[li]])
                    cmask[ci, s] = True
                    cvis[ci] &= vis[li]
                    cnear[ci] &= near[li]
                    cbonus[ci] = np.maximum(cbonus[ci], bonus[li])
            new = rows[~assigned]
            if len(new):
                members += [[li] for li in new.tolist()]
                mean = np.concatenate([mean, pts[new]])
                ccov = np.concatenate([ccov, cov[idx[new]]])
                mask = np.zeros((len(new), n_sensors), dtype=bool)
                mask[:, s] = True
                cmask = np.concatenate([cmask, mask])
                cvis = np.concatenate([cvis, vis[new]])
                cnear = np.concatenate([cnear, near[new]])
                cbonus = np.concatenate([cbonus, bonus[new]])
        return [idx[np.array(g)] for g in members]


def _mahalanobis2(delta: np.ndarray, cov: np.ndarray) -> np.ndarray:
    """delta^T cov^-1 delta for (..., 2) and (..., 2, 2), by the closed-form 2x2 inverse."""
    a, b, c, d = cov[..., 0, 0], cov[..., 0, 1], cov[..., 1, 0], cov[..., 1, 1]
    det = a * d - b * c
    x, y = delta[..., 0], delta[..., 1]
    return (d * x * x - (b + c) * x * y + a * y * y) / det


def _fuse_gaussians(mean_a, cov_a, mean_b, cov_b):
    """Product of two Gaussian estimates of the same floor point."""
    info_a, info_b = np.linalg.inv(cov_a), np.linalg.inv(cov_b)
    cov = np.linalg.inv(info_a + info_b)
    return cov @ (info_a @ mean_a + info_b @ mean_b), cov


register(RuleSpec("where", WhereRule,
                  lambda raw, where: options_from_mapping(WhereOptions, raw, where),
                  "ours: frustum visibility, error-following gate, one detection per sensor, "
                  "global assignment, stream evidence"))
