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
from .common import (FusionResult, close_pairs, component_labels, options_from_mapping,
                     owners_from_labels, require, sorted_by_rank)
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
    surface_offset: float = 0.10   # a depth detector's centre lies this far in front of the
    #                                person's (it sees the near surface), metres; 0 for
    #                                detectors that report the body centre (skeletons)
    surface_sigma: float = 0.08    # sigma of that offset along the ray, metres
    gate: float = 0.95             # probability inside the association gate (chi-square, 2 dof)
    max_distance: float = 1.5      # never associate farther apart than this, metres
    view_margin: float = 0.10      # a sensor still sees a person whose centre is this far
    #                                outside its view (part of a body half-width), metres
    memory_frames: int = 15        # frames of agreement for full stream evidence; 0 = off
    memory_bonus: float = 6.0      # cost credit (Mahalanobis^2) of full stream evidence
    chunk_size: int = 128          # detections solved together (bounds the dense work)
    self_calibration: bool = True  # learn each sensor's systematic offset from the stream
    calibration_radius: float = 0.6  # farthest apart a lone pair it learns from may be, m
    calibration_window: int = 300  # frames the offset estimates average over
    calibration_min_pairs: int = 10  # pairs a sensor took part in before it is corrected

    def validate(self, where: str) -> None:
        for key in ("depth_noise", "position_noise", "surface_offset", "surface_sigma",
                    "view_margin", "memory_bonus"):
            value = getattr(self, key)
            require(value >= 0, where, key, value, "must be >= 0")
        require(0 < self.gate < 1, where, "gate", self.gate, "must be a probability in (0, 1)")
        require(self.max_distance > 0, where, "max_distance", self.max_distance,
                "must be > 0 m")
        require(self.memory_frames >= 0, where, "memory_frames", self.memory_frames,
                "must be >= 0")
        require(self.chunk_size >= 2, where, "chunk_size", self.chunk_size, "must be >= 2")
        require(0 < self.calibration_radius <= WhereRule.ISOLATION_RADIUS, where,
                "calibration_radius", self.calibration_radius,
                f"must be in (0, {WhereRule.ISOLATION_RADIUS}] m (the isolation radius)")
        for key in ("calibration_window", "calibration_min_pairs"):
            value = getattr(self, key)
            require(value >= 1, where, key, value, "must be >= 1")

    @property
    def gate_value(self) -> float:
        """Chi-square quantile for 2 degrees of freedom."""
        return -2.0 * math.log(1.0 - self.gate)


class OffsetEstimator:
    """Each sensor's systematic floor-plane error, learned from the stream: a small turn
    about the sensor and a shift.

    Calibration error is not noise: a sensor that is 15 cm or 1.5 degrees off is off in
    every frame, and a yaw error moves what it sees by more the farther it is. Pairs of
    detections of two sensors that are surely one person (see WhereRule._learn_offsets)
    should coincide once corrected: p_a + c_a + t_a J (p_a - s_a) = p_b + c_b + t_b J (p_b -
    s_b), with c a shift, t a small turn, J the 90-degree rotation and s the sensor's
    position. These equations are accumulated (least squares, fading over ``window``
    frames) and solved every RESOLVE_EVERY frames, every shift and turn pulled towards zero
    so that what no pair constrains stays as calibrated.
    """

    RESOLVE_EVERY = 30    # frames between solutions
    RESOLVE_EARLY = 10    # ... during the first WARM_UP frames
    ROBUST_M = 0.2        # least residual at which a pair counts half, metres
    WARM_UP = 300
    PRIOR_WEIGHT = 5.0    # pull of each correction towards 0, in pairs' worth
    LEVER_M = 3.0         # a turn is weighed in the prior as the shift it makes this far out

    def __init__(self, sensor_xy: np.ndarray, window: int, min_pairs: int):
        n = len(sensor_xy)
        self.sensor_xy, self.min_pairs = sensor_xy, min_pairs
        self.fade = 1.0 - 1.0 / window
        self.normal = np.zeros((3 * n, 3 * n))
        self.rhs = np.zeros(3 * n)
        self.pairs = np.zeros(n)          # pairs each sensor took part in
        self.shift = np.zeros((n, 2))
        self.turn = np.zeros(n)
        self.frames = self.folded = 0
        self.pending: list[tuple] = []

    def correct(self, xy: np.ndarray, sensor: np.ndarray) -> np.ndarray:
        """Floor points (N, 2) of detections of ``sensor`` (N,) with the corrections."""
        d = xy - self.sensor_xy[sensor]
        turn = self.turn[sensor]
        return xy + self.shift[sensor] + np.stack([-turn * d[:, 1], turn * d[:, 0]], axis=1)

    def add(self, a: np.ndarray, b: np.ndarray, pa: np.ndarray, pb: np.ndarray) -> None:
        """Keep the pairs (sensor a[k] saw pa[k], sensor b[k] saw pb[k]) of one frame; they
        are folded in at the next solution (so a frame costs next to nothing)."""
        if len(a):
            self.pending.append((self.frames, a, b, pa, pb))
        self.frames += 1
        # Often while the first corrections build up, then at the steady pace.
        every = self.RESOLVE_EVERY if self.frames > self.WARM_UP else self.RESOLVE_EARLY
        if self.frames % every == 0:
            self._fold()
            self._solve()

    def _fold(self) -> None:
        """Fade the accumulated equations by the frames gone by, add the pending pairs."""
        self.normal *= self.fade ** (self.frames - self.folded)
        self.rhs *= self.fade ** (self.frames - self.folded)
        self.folded = self.frames
        if not self.pending:
            return
        frame, a, b, pa, pb = (np.concatenate(v) for v in zip(*[
            (np.full(len(x[1]), x[0]), *x[1:]) for x in self.pending]))
        self.pending.clear()
        # Robust: a pair that the current corrections leave much farther apart than its
        # sensors' other pairs is most likely two people (one seen by each unit only), and
        # weighs little (Cauchy weight).
        residual = self.correct(pa, a) - self.correct(pb, b)
        r2 = np.sum(residual ** 2, axis=1)
        # The scale: ROBUST_M, or the median residual of the sensor pair's pairs in this
        # batch if larger (a pair of sensors far off before its corrections build up).
        n = len(self.sensor_xy)
        pair_key = np.minimum(a, b) * n + np.maximum(a, b)
        scale2 = np.full(len(a), self.ROBUST_M ** 2)
        for key in np.unique(pair_key):
            mine = pair_key == key
            scale2[mine] = max(self.ROBUST_M ** 2, float(np.median(r2[mine])))
        weight = self.fade ** (self.frames - frame) / (1.0 + r2 / scale2)
        da, db = pa - self.sensor_xy[a], pb - self.sensor_xy[b]
        rows = np.zeros((len(a), 2, 6))    # unknowns: c_a (x, y), t_a, c_b (x, y), t_b
        rows[:, 0, 0], rows[:, 0, 2], rows[:, 0, 3], rows[:, 0, 5] = 1, -da[:, 1], -1, db[:, 1]
        rows[:, 1, 1], rows[:, 1, 2], rows[:, 1, 4], rows[:, 1, 5] = 1, da[:, 0], -1, -db[:, 0]
        rows *= np.sqrt(weight)[:, None, None]
        target = (pb - pa) * np.sqrt(weight)[:, None]
        index = np.concatenate([3 * a[:, None] + np.arange(3), 3 * b[:, None] + np.arange(3)],
                               axis=1)
        np.add.at(self.normal, (index[:, :, None], index[:, None, :]),
                  np.einsum("kri,krj->kij", rows, rows))
        np.add.at(self.rhs, index, np.einsum("kri,kr->ki", rows, target))
        np.add.at(self.pairs, np.concatenate([a, b]), 1)

    def _solve(self) -> None:
        n = len(self.sensor_xy)
        prior = np.tile([self.PRIOR_WEIGHT, self.PRIOR_WEIGHT,
                         self.PRIOR_WEIGHT * self.LEVER_M ** 2], n)
        solution = np.linalg.solve(self.normal + np.diag(prior), self.rhs).reshape(n, 3)
        trusted = (self.pairs >= self.min_pairs)[:, None]
        self.shift = np.where(trusted, solution[:, :2], 0.0)
        self.turn = np.where(trusted[:, 0], solution[:, 2], 0.0)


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

    #: Neighbourhood of a pair the offset estimator learns from, metres.
    ISOLATION_RADIUS = 0.8
    #: Any other detection of the pair's sensors there lies this much farther, metres.
    SEPARATION = 0.3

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
        self.fx = np.array([g.fx for g in geos])
        self.sensor_xy = layout.stacked_position[:, :2]
        # Optical x and z axes in psn, per sensor: a point's optical x = optical_x . (p - t).
        self.optical_x = layout.stacked_rotation[:, :, 0]
        self.optical_z = layout.stacked_rotation[:, :, 2]
        self.margin_base = o.view_margin + 2.0 * self.translation_sigma
        self.margin_per_metre = 2.0 * self.rotation_sigma
        self.iso_variance = o.position_noise ** 2 + self.translation_sigma ** 2
        self.reset()

    def reset(self) -> None:
        """Forget the stream: association memory and learned offsets."""
        o = self.options
        self.memory = AssociationMemory(o.memory_frames)
        self.offsets = OffsetEstimator(self.sensor_xy, o.calibration_window,
                                       o.calibration_min_pairs)

    # -- per-detection error model and visibility -------------------------------------------
    def covariances(self, batch: DetectionBatch, ray: np.ndarray | None = None,
                    r2: np.ndarray | None = None,
                    border_bias: np.ndarray | None = None) -> np.ndarray:
        """(3, N) floor-plane covariance (xx, xy, yy) of each detection's psn position.

        Sigma = (iso + across) I + (along - across) u u^T, u the unit ray from the sensor:
        detector and translation error in every direction, rotation error across the ray
        (growing with range), depth noise (growing with depth^2) and the near-surface
        offset along it.
        """
        o = self.options
        if ray is None:
            ray = batch.position[:, :2] - self.sensor_xy[batch.sensor]
            r2 = np.maximum(ray[:, 0] ** 2 + ray[:, 1] ** 2, 0.01)
        rx, ry = ray[:, 0], ray[:, 1]
        depth2 = batch.optical[:, 2] ** 2
        var_along = (o.depth_noise * depth2) ** 2 + o.surface_sigma ** 2
        var_across = self.rotation_sigma ** 2 * r2
        # A box touching the left or right image border shows part of the person: its
        # centre is biased inwards, across the ray, by up to half the width that is cut off
        # (a body is about BODY_WIDTH wide), and at least the view margin.
        var_across += (self.border_bias(batch) if border_bias is None else border_bias) ** 2
        base = self.iso_variance + var_across
        coef = (var_along - var_across) / r2
        # Three arrays (xx, xy, yy) rather than (N, 2, 2): cheaper on small frames.
        return np.stack([base + coef * rx * rx, coef * rx * ry, base + coef * ry * ry])

    def border_bias(self, batch: DetectionBatch) -> np.ndarray:
        """(N,) how far each detection's centre may be off across the ray because its box is
        cut by the left or right image border, metres (0 for whole boxes).

        The box shows part of the person, so its centre lies inwards of theirs by up to half
        the width cut off (a body is about BODY_WIDTH wide), and at least the view margin.
        """
        x0, width = batch.roi[:, 0], batch.roi[:, 2]
        clipped = np.flatnonzero((x0 <= 1.0) | (x0 + width >= self.right_edge[batch.sensor]))
        bias = np.zeros(len(x0))
        if len(clipped):
            depth = np.maximum(batch.optical[clipped, 2], 0.1)
            seen_m = width[clipped] * depth / self.fx[batch.sensor[clipped]]
            bias[clipped] = np.maximum(self.options.view_margin, 0.5 * (BODY_WIDTH - seen_m))
        return bias

    def could_see(self, points: np.ndarray, sensors: np.ndarray,
                  slack: np.ndarray | float = 0.0) -> tuple[np.ndarray, ...]:
        """Could sensor ``sensors[k]`` have seen a person at psn point ``points[k]``?

        Returns (could, surely): in the frustum (horizontal angle, depth range) widened by
        the view margin, twice the calibration error at that range and ``slack[k]`` (how far
        the point itself may be off); and in the frustum itself. The vertical angle is not
        tested: a person spans floor to head height, so the centre may be out of the
        vertical view.
        """
        rel = points - self.layout.stacked_position[sensors]
        x = np.abs((self.optical_x[sensors] * rel).sum(1))
        z = (self.optical_z[sensors] * rel).sum(1)
        rng = np.sqrt(rel[:, 0] ** 2 + rel[:, 1] ** 2)
        margin = self.margin_base + self.margin_per_metre * rng + slack
        near, far = self.depth_min[sensors], self.depth_max[sensors]
        edge = self.tan_half_hfov[sensors] * np.maximum(z, 0.0)
        could = (z >= near - margin) & (z <= far + margin) & (x <= edge + margin)
        return could, could & (z >= near) & (z <= far) & (x <= edge)

    # -- fusion -----------------------------------------------------------------------------
    def fuse(self, batch: DetectionBatch) -> FusionResult:
        n = len(batch)
        if n == 0:
            self.memory.update([], [], {})
            return FusionResult(np.zeros(0, dtype=np.intp))
        rank = batch.rank
        sensor = batch.sensor
        # The person's centre: the detection pushed back along the ray by the near-surface
        # offset, then corrected by its sensor's learned calibration offset.
        position = batch.position.copy()
        ray = position[:, :2] - self.sensor_xy[sensor]
        r2 = np.maximum(ray[:, 0] ** 2 + ray[:, 1] ** 2, 0.01)
        position[:, :2] += ray * (self.options.surface_offset / np.sqrt(r2))[:, None]
        if self.options.self_calibration:
            centred = position[:, :2].copy()
            position[:, :2] = self.offsets.correct(position[:, :2], sensor)
        xy = position[:, :2]
        bias = self.border_bias(batch)
        cov = self.covariances(batch, ray, r2, bias)
        keys = [(d.sensor, d.name) for d in batch.detections]
        remembered = self.memory.pairs(keys)
        # Pairs that could be one person: other sensors, within the error gate (less the
        # credit of a remembered association), each where the other's sensor could see it.
        all_i, all_j, dist = close_pairs(xy, self.options.max_distance)
        other = sensor[all_i] != sensor[all_j]
        i, j = all_i[other], all_j[other]
        bonus = self._remembered_bonus(remembered, i, j)
        d2 = _mahalanobis2(*(xy[i] - xy[j]).T, *(cov[:, i] + cov[:, j]))
        within = d2 - bonus < self.gate
        # Pairs to learn calibration from are chosen by distance, not by the gate (a sensor
        # off by more than the expected error is what they must teach), and must be
        # unambiguous (see _unambiguous).
        learn = np.zeros(len(i), dtype=bool)
        if self.options.self_calibration:
            pair_dist = dist[other]
            close = np.flatnonzero(pair_dist < self.options.calibration_radius)
            if len(close):
                learn[close] = self._unambiguous(i[close], j[close], pair_dist[close], sensor,
                                                 all_i, all_j, dist, other)
        candidate = within | learn
        i, j, within, learn = i[candidate], j[candidate], within[candidate], learn[candidate]
        seen, surely = self.could_see(position[np.concatenate([i, j])],
                                      np.concatenate([sensor[j], sensor[i]]),
                                      bias[np.concatenate([i, j])])
        plausible = seen[:len(i)] & seen[len(i):]
        if self.options.self_calibration:
            # Learn only where both units surely see the place: in their overlap. The pairs
            # are chosen on corrected positions; the residual is of the calibrated ones.
            learn &= surely[:len(i)] & surely[len(i):]
            a, b = i[learn], j[learn]
            self.offsets.add(sensor[a], sensor[b], centred[a], centred[b])
        keep = within & plausible
        pairs = _Pairs(i[keep], j[keep], bonus[candidate][keep])
        labels = component_labels(n, pairs.i, pairs.j)
        # A lone detection, or two of different sensors that only have each other, need no
        # assignment; larger groups of candidates are solved sensor by sensor.
        crowded = np.bincount(labels)[labels] >= 3
        if crowded.any():
            fresh = labels.max() + 1
            for chunk in self._chunks(np.flatnonzero(crowded), labels, xy):
                chunk = sorted_by_rank(chunk, rank)
                local = self._assign(chunk, labels[chunk], sensor, xy, cov, pairs, n, rank)
                labels[chunk] = local + fresh
                fresh += int(local.max()) + 1
        self.memory.update(keys, _multi_member_groups(labels), remembered)
        owner = owners_from_labels(labels, batch.order)
        # The person's position: the mean of the group's centred, corrected detections.
        count = np.bincount(owner, minlength=n)
        estimate = np.stack([np.bincount(owner, position[:, k], minlength=n) for k in range(3)],
                            axis=1) / np.maximum(count, 1)[:, None]
        return FusionResult(owner, estimate)

    def _unambiguous(self, i, j, d, sensor, all_i, all_j, dist, other) -> np.ndarray:
        """Which pairs (i, j), ``d`` apart, are surely one person, to learn calibration from.

        A pair is when each is the other's nearest detection of the other's sensor, and
        every other detection of those sensors within ISOLATION_RADIUS is at least
        SEPARATION farther: two people side by side could look like one person seen with an
        offset, but not with a third detection so much farther. Other sensors' detections
        do not count (in a ring of sensors everyone is seen by several). ``all_i``,
        ``all_j``, ``dist``: every close pair of the frame; ``other``: of two sensors.
        """
        near = other & (dist < self.ISOLATION_RADIUS)
        nearest = _NearestBySensor(len(sensor), len(self.sensor_xy), sensor, all_i[near],
                                   all_j[near], dist[near], self.ISOLATION_RADIUS)
        a, b = sensor[i], sensor[j]
        clear = d + self.SEPARATION
        return ((nearest.index(i, b) == j) & (nearest.index(j, a) == i)
                & (nearest.second(i, b) >= clear) & (nearest.second(j, a) >= clear))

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
                n: int, global_rank: np.ndarray) -> np.ndarray:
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
        g_rank = np.zeros(m)
        rank = global_rank[idx]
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
                    delta = pts[rows][:, None, :] - g_mean[None]
                    total = cov[rows][:, None] + g_cov[None]
                    d2 = (_mahalanobis2(delta[..., 0], delta[..., 1], total[..., 0, 0],
                                        total[..., 0, 1], total[..., 1, 1])
                          - g_bonus[:count, rows].T)
                    feasible &= d2 < self.gate
                    # A tiny cost by canonical rank makes ties (identical detections) break
                    # the same way whatever else shares the chunk.
                    tie = (TIE_BREAK / n ** 2) * np.outer(rank[rows] + 1, g_rank[:count] + 1)
                    r, c = linear_sum_assignment(np.where(feasible, d2 + tie, self.gate))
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
            g_rank[count:end] = rank[new]
            g_info[count:end] = info[new]
            g_vec[count:end] = info_vec[new]
            g_compatible[count:end] = compatible[new]
            g_bonus[count:end] = bonus[new]
            count = end
        return label


#: Width of a person's body seen from any side, metres (shoulders to arms, about).
BODY_WIDTH = 0.5
#: Scale of the rank tie-break added to assignment costs (Mahalanobis^2 units).
TIE_BREAK = 1e-6


def _multi_member_groups(labels: np.ndarray) -> list[list[int]]:
    """Index lists of the labels held by more than one detection."""
    groups: dict[int, list[int]] = {}
    for index, label in enumerate(labels.tolist()):
        groups.setdefault(label, []).append(index)
    return [g for g in groups.values() if len(g) > 1]


class _NearestBySensor:
    """For each detection and sensor: the nearest and second-nearest of that sensor's
    detections among the given edges (p, q, distance), both directions."""

    def __init__(self, n: int, n_sensors: int, sensor: np.ndarray, p: np.ndarray,
                 q: np.ndarray, d: np.ndarray, radius: float):
        self.n_sensors = n_sensors
        src, dst, dd = np.concatenate([p, q]), np.concatenate([q, p]), np.concatenate([d, d])
        key = src * n_sensors + sensor[dst]
        # One float sort key: the group, then the distance (every d < radius) within it.
        order = np.argsort(key + dd / (radius * (1.0 + 1e-9)), kind="stable")
        key, dst, dd = key[order], dst[order], dd[order]
        first = np.ones(len(key), dtype=bool)
        first[1:] = key[1:] != key[:-1]
        second = np.zeros(len(key), dtype=bool)
        second[1:] = ~first[1:] & first[:-1]
        self.nearest = np.full(n * n_sensors, -1)
        self.nearest[key[first]] = dst[first]
        self.next = np.full(n * n_sensors, np.inf)
        self.next[key[second]] = dd[second]

    def index(self, k: np.ndarray, s: np.ndarray) -> np.ndarray:
        """The nearest detection of sensor s[i] to detection k[i] (-1: none)."""
        return self.nearest[k * self.n_sensors + s]

    def second(self, k: np.ndarray, s: np.ndarray) -> np.ndarray:
        """Distance from k[i] to the second-nearest detection of sensor s[i] (inf: none)."""
        return self.next[k * self.n_sensors + s]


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


def _mahalanobis2(dx, dy, sxx, sxy, syy) -> np.ndarray:
    """(dx, dy) Sigma^-1 (dx, dy)^T for symmetric Sigma = [[sxx, sxy], [sxy, syy]], by the
    closed-form 2x2 inverse (arrays of any matching shape)."""
    return (syy * dx * dx - 2.0 * sxy * dx * dy + sxx * dy * dy) / (sxx * syy - sxy * sxy)


register(RuleSpec("where", WhereRule,
                  lambda raw, where: options_from_mapping(WhereOptions, raw, where),
                  "ours: frustum visibility, error-following gate, one detection per sensor, "
                  "global assignment, stream evidence"))
