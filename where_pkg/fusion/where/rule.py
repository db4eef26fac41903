"""The ``where`` rule: each step of docs/method.md, over the parts of this package."""
from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from ...detections import DetectionBatch
from ...sensors import SURFACE
from ..interface import FusionResult
from ..common import close_pairs, component_labels, group_means, \
    owners_from_labels, sorted_by_rank, units_in_groups
from .assignment import Pairs, assign, chunks, inverse2, mahalanobis2, matrices
from .calibration import (SEPARATION, NearestBySensor, OffsetEstimator, VelocityMemory,
                          consensus_pairs, unambiguous)
from .errors import ErrorModel
from .existence import SPLIT_RADIUS, ExistenceModel
from .memory import AssociationMemory, PairHistory, multi_member_groups
from .options import ISOLATION_RADIUS, WhereOptions
from . import kernels
from .visibility import LEAST_PROBABILITY, SensorViews, log_probability

if TYPE_CHECKING:
    from ...layout import Layout


#: Prior sigma of the bias along the rays of a unit that declares it reports body centres,
#: and of one that declares nothing (it may report a near surface 0.1-0.2 m in front),
#: metres.
DECLARED_CENTRE_SIGMA = 0.03
UNDECLARED_BIAS_SIGMA = 0.1


class WhereRule:
    """The generalised WHERE fusion; keeps state (stream evidence, learnt errors) between
    frames."""

    def __init__(self, layout: Layout, options: WhereOptions | None = None):
        self.layout = layout
        self.options = o = options or WhereOptions()
        self.gate = o.gate_value
        translation = o.calibration_error.translation
        rotation = math.radians(o.calibration_error.rotation)
        self.views = SensorViews(layout, o.view_margin, translation, rotation)
        self.sensor_xy = layout.stacked_position[:, :2]
        measurements = [layout.sensors[sid].measurement for sid in layout.sensor_ids]
        #: How far each sensor's reports lie in front of the body centre, as declared.
        self.surface_offset = np.array([m.surface_offset for m in measurements])
        noise = np.array([o.position_noise if m.noise is None else m.noise
                          for m in measurements])
        surface = np.array([o.surface_sigma if m.point == SURFACE else 0.0
                            for m in measurements])
        # How well each unit's bias along its rays is known before it learns it: as
        # declared (a surface offset varies by surface_sigma), or not declared at all.
        bias_sigma = np.array([(o.surface_sigma if m.point == SURFACE else DECLARED_CENTRE_SIGMA)
                               if m.declared else UNDECLARED_BIAS_SIGMA for m in measurements])
        # The prior noise model: each report's noise in every direction, the near-surface
        # offset's spread and depth noise (z^2) along the ray. The calibration error is not
        # noise: it is the offsets' posterior (OffsetEstimator), which shrinks as they learn.
        zeros = np.zeros(len(noise))
        self.prior_along = np.stack([noise ** 2 + surface ** 2, zeros,
                                     np.full(len(noise), o.depth_noise ** 2)], axis=1)
        self.prior_across = np.stack([noise ** 2, zeros], axis=1)
        self.translation, self.rotation, self.bias_sigma = translation, rotation, bias_sigma
        kernels.compiled()      # loaded now, not at the first frame (a quarter of a second)
        self.reset()

    #: Frames between those the offsets and the error model learn from once warmed up:
    #: consecutive frames of a stream tell nearly the same, and learning from each would
    #: cost a third of the fusion time. During the first WARM_UP frames (and so in a short
    #: set of snapshots) every frame teaches, so that the model converges within seconds.
    LEARN_EVERY = 3
    WARM_UP = 300

    def reset(self) -> None:
        """Forget the stream: association memory, learnt offsets and error model."""
        o = self.options
        self.frame = 0
        self.memory = AssociationMemory(o.memory_frames)
        self.history = PairHistory(o.memory_frames)
        self.velocities = VelocityMemory()
        window = max(1, o.calibration_window // self.LEARN_EVERY)   # in frames learnt from
        #                                                              once warmed up
        self.offsets = OffsetEstimator(self.sensor_xy, window, o.calibration_min_pairs,
                                       self.translation, self.rotation, self.bias_sigma)
        self.errors = ErrorModel(self.prior_along, self.prior_across, self.views.depth_min,
                                 self.views.depth_max, window,
                                 o.calibration_min_pairs)
        self.existence = ExistenceModel(self.views, o.calibration_window)

    # -- fusion -----------------------------------------------------------------------------
    def fuse(self, batch: DetectionBatch) -> FusionResult:
        self.settle()
        n = len(batch)
        if n == 0:
            self.memory.update([], [], {})
            return FusionResult(np.zeros(0, dtype=np.intp))
        o = self.options
        sensor = batch.sensor
        keys = [(d.sensor, d.name) for d in batch.detections]
        position, centred, velocity, ray, r2, cut_sigma = self._centres(batch, keys)
        xy = position[:, :2]
        known = self.offsets.uncertainty(xy, sensor, velocity)
        noise = self.errors.covariance(sensor, ray, r2, cut_sigma ** 2)
        cov = noise + known
        remembered = self.memory.pairs(keys)
        # Pairs that could be one person: other sensors, within the error gate less the
        # credit of a remembered association and the view evidence.
        all_i, all_j, dist = close_pairs(xy, o.max_distance)
        other = sensor[all_i] != sensor[all_j]
        i, j, pair_dist = all_i[other], all_j[other], dist[other]
        bonus = self.memory.bonus(remembered, i, j, o.memory_bonus)
        d2 = self._robust_d2(i, j, xy, cov, sensor)
        window = self._window_d2(i, j, keys, xy, noise, known, sensor)
        bonus = np.maximum(bonus, d2 - window)
        # Pairs to learn from are chosen by distance, not by the gate (a unit off by more than
        # its prior is what they must teach): keep them before the gate cuts.
        close = pair_dist < o.calibration_radius
        learning = (i[close], j[close], pair_dist[close])
        reach = d2 - bonus < self.gate
        i, j, d2, bonus = i[reach], j[reach], d2[reach], bonus[reach]
        candidates = (i, j)
        evidence = self._view_evidence(i, j, position, cov, sensor)
        within = d2 - bonus - evidence < self.gate
        pairs = Pairs(i[within], j[within], bonus[within], evidence[within])
        labels = component_labels(n, pairs.i, pairs.j)
        # A lone detection, or two of different sensors that only have each other, need no
        # assignment; larger groups of candidates are solved sensor by sensor.
        crowded = np.bincount(labels)[labels] >= 3
        if crowded.any():
            fresh = labels.max() + 1
            for chunk in chunks(np.flatnonzero(crowded), labels, xy, o.chunk_size):
                chunk = sorted_by_rank(chunk, batch.rank)
                local = assign(chunk, labels[chunk], sensor, xy, cov, pairs, n, batch.rank,
                               self.errors.inflation, self.gate)
                labels[chunk] = local + fresh
                fresh += int(local.max()) + 1
        self.frame += 1
        sigma = np.sqrt(0.5 * (cov[0] + cov[2]))
        teaching = self.frame <= self.WARM_UP or self.frame % self.LEARN_EVERY == 0
        if (o.self_calibration or o.learn_errors) and teaching:
            self._learn(*learning, labels, position, centred, velocity, sensor, known)
        false = held = into = np.zeros(0, dtype=np.intp)
        if o.reject_false:
            labels = np.unique(labels, return_inverse=True)[1]    # 0 .. groups - 1
            apart = self._groups_apart(labels, position, cov, sensor, remembered)
            labels, false, held, into = self.existence.judge(
                labels, sensor, position, sigma, keys, candidates, remembered, teaching,
                batch.present, apart, self.gate, self.views.height_sides(batch))
        self.memory.update(keys, multi_member_groups(labels), remembered)
        owner = owners_from_labels(labels, batch.order)
        # The person's position: the mean of the group's centred, corrected detections.
        estimate = group_means(owner, position, n)
        owner[false] = -1
        owner[held] = owner[into]
        return FusionResult(owner, estimate)

    def settle(self) -> None:
        """Solve the offsets anew if the frames learnt from have made it due. ``fuse`` does it
        first, so calling it is optional: a live fusion calls it once its output is out,
        which takes the solution's few ms out of that frame's latency (the next frame uses
        the same offsets either way; the error model, which the frame's own judging uses, is
        solved within it)."""
        self.offsets.settle()

    def _groups_apart(self, labels, position, cov, sensor, remembered):
        """Pairs of groups (labels a, b) that could be one person the assignment kept
        apart (a pair of reports beyond the gate, one of each): no unit in both, centres
        within SPLIT_RADIUS; and their cost as the assignment counts a detection joining a
        group, the groups' fused positions apart (or their worst pair of reports, if less)
        less the strongest stream credit and the weakest view evidence of their pairs."""
        xy = position[:, :2]
        groups = labels.max() + 1
        count = np.bincount(labels, minlength=groups)
        a, b, _ = close_pairs(group_means(labels, xy, groups), SPLIT_RADIUS)
        units = units_in_groups(labels, sensor, groups, len(self.sensor_xy))
        keep = ~(units[a] & units[b]).any(axis=1)
        a, b = a[keep], b[keep]
        if not len(a):
            return a, b, np.zeros(0)
        miss = self.existence.miss_cost(np.ones(len(self.sensor_xy)))
        fast = kernels.compiled()
        if fast is not None:
            e, v = self.errors, self.views
            keys, strengths = self.memory.sorted_pairs(remembered, len(labels))
            hope, cost = fast.groups_apart(
                a, b, labels, position, cov, sensor, e.inflation, e.tail_share,
                e.tail_variance, keys, strengths, self.options.memory_bonus, units, miss,
                self.gate, v.packed, v.translation_sigma, v.rotation_sigma,
                float(v.view_margin), LEAST_PROBABILITY)
            return a[hope], b[hope], cost[hope]
        # Every pair of reports across each pair of groups (i < j).
        order = np.argsort(labels, kind="stable")
        start = np.cumsum(count) - count
        members = {g: order[start[g]:start[g] + count[g]] for g in set(a) | set(b)}
        i = np.concatenate([np.repeat(members[g], count[h]) for g, h in zip(a, b)])
        j = np.concatenate([np.tile(members[h], count[g]) for g, h in zip(a, b)])
        i, j = np.minimum(i, j), np.maximum(i, j)
        pair = np.repeat(np.arange(len(a)), count[a] * count[b])
        worst = np.full(len(a), -np.inf)
        np.maximum.at(worst, pair, self._robust_d2(i, j, xy, cov, sensor))
        credit = np.zeros(len(a))
        np.maximum.at(credit, pair, self.memory.bonus(remembered, i, j,
                                                      self.options.memory_bonus))
        # The groups' fused positions (information form) and how far apart they are.
        both = np.concatenate([a, b])
        rows = np.flatnonzero(np.isin(labels, both))
        info = inverse2(matrices(cov[:, rows]))
        g_info = np.zeros((groups, 2, 2))
        np.add.at(g_info, labels[rows], info)
        g_vec = np.zeros((groups, 2))
        np.add.at(g_vec, labels[rows], np.einsum("nij,nj->ni", info, xy[rows]))
        g_cov = inverse2(g_info[both])
        g_mean = np.einsum("gij,gj->gi", g_cov, g_vec[both])
        delta = g_mean[:len(a)] - g_mean[len(a):]
        total = g_cov[:len(a)] + g_cov[len(a):]
        widen = np.ones(len(a))
        np.maximum.at(widen, pair, self.errors.inflation[sensor[i], sensor[j]])
        fused = np.minimum(mahalanobis2(delta[:, 0], delta[:, 1], total[:, 0, 0],
                                        total[:, 0, 1], total[:, 1, 1]) / widen, worst)
        # The view evidence (the dearest part) only where the witnesses' absences could
        # outweigh the rest: at most each unit of either group a miss of the other's person.
        most = ((units[a] | units[b]) * miss[None]).sum(axis=1)
        hope = fused - credit < self.gate + most
        a, b, cost, pair_hope = a[hope], b[hope], (fused - credit)[hope], hope[pair]
        evidence = np.zeros(len(a))
        np.minimum.at(evidence, np.cumsum(hope)[pair[pair_hope]] - 1,
                      self._view_evidence(i[pair_hope], j[pair_hope], position, cov, sensor))
        return a, b, cost - evidence

    def _window_d2(self, i, j, keys, xy, noise, known, sensor) -> np.ndarray:
        """Pairs' Mahalanobis^2 over their tracks' recent frames: the mean difference
        against the noise averaged over those frames plus what no averaging removes (the
        calibration's uncertainty)."""
        mean, frames = self.history.update(keys, i, j, xy[i] - xy[j])
        total = (((noise[:, i] + noise[:, j]) / frames + known[:, i] + known[:, j])
                 * self.errors.inflation[sensor[i], sensor[j]])
        return mahalanobis2(*mean.T, *total)

    def _robust_d2(self, i, j, xy, cov, sensor) -> np.ndarray:
        """Pairs' cost: -2 ln of their residual's likelihood (less its constant) under each
        unit's learnt error model, a Gaussian with a broad tail (jumps, wrong boxes): a
        large residual costs less than the Gaussian alone says, never less than the tail."""
        fast = kernels.compiled()
        if fast is not None:
            e = self.errors
            return fast.robust_d2(i, j, xy, cov, sensor, e.inflation, e.tail_share,
                                  e.tail_variance)
        delta = xy[i] - xy[j]
        total = (cov[:, i] + cov[:, j]) * self.errors.inflation[sensor[i], sensor[j]]
        core = mahalanobis2(*delta.T, *total)
        share, wide = self.errors.tail(sensor[i], sensor[j])
        wide = wide + 0.5 * (total[0] + total[2])
        det = total[0] * total[2] - total[1] ** 2
        log_tail = (np.log(share) + 0.5 * np.log(det) - np.log(wide)
                    - 0.5 * np.sum(delta ** 2, axis=1) / wide)
        return -2.0 * np.logaddexp(np.log1p(-share) - 0.5 * core, log_tail)

    def _centres(self, batch: DetectionBatch, keys: list[tuple]):
        """Where each detection puts the person's centre: moved back along the ray by the
        declared near-surface offset, outwards when its box is cut by the image border,
        then corrected by its sensor's learnt offsets. Returns (position (N, 3), the
        uncorrected floor points, their tracks' velocities, ray from the sensor, its
        length^2, border sigma)."""
        sensor = batch.sensor
        position = batch.position.copy()
        ray, r2 = self._rays(position[:, :2], sensor)
        position[:, :2] += ray * (self.surface_offset[sensor] / np.sqrt(r2))[:, None]
        shift, cut_sigma = self.views.border_cut(batch)
        position[:, :2] += shift
        centred = position[:, :2].copy()
        velocity = self.velocities.update(keys, centred, batch.stamp)
        if self.options.self_calibration:
            position[:, :2] = self.offsets.correct(centred, sensor, velocity)
        ray, r2 = self._rays(position[:, :2], sensor)
        return position, centred, velocity, ray, r2, cut_sigma

    def _rays(self, xy: np.ndarray, sensor: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The floor ray from each detection's sensor to it, and its length^2 (kept off 0)."""
        ray = xy - self.sensor_xy[sensor]
        return ray, np.maximum(ray[:, 0] ** 2 + ray[:, 1] ** 2, 0.01)

    def _view_evidence(self, i, j, position, cov, sensor):
        """Evidence for pairs (i, j) being one person, from who could see whom, in
        Mahalanobis^2 units (never for, only against): 2 ln of the likelihood ratio's view
        terms. One person at the fused point must lie in both views; two people at i and
        at j must each lie in their own unit's view.
        """
        if not len(i):
            return np.zeros(0)
        fast = kernels.compiled()
        if fast is not None:
            v = self.views
            return fast.view_evidence(i, j, position, cov, sensor, v.packed,
                                      v.translation_sigma, v.rotation_sigma,
                                      float(v.view_margin), LEAST_PROBABILITY)
        a, b = sensor[i], sensor[j]
        var_i = 0.5 * (cov[0, i] + cov[2, i])
        var_j = 0.5 * (cov[0, j] + cov[2, j])
        w = var_j / (var_i + var_j)
        fused = position[i] * w[:, None] + position[j] * (1.0 - w)[:, None]
        fused_sigma = np.sqrt(var_i * var_j / (var_i + var_j))
        p = self.views.probability
        both = (log_probability(p(fused, a, fused_sigma))
                + log_probability(p(fused, b, fused_sigma))
                - log_probability(p(position[i], a, np.sqrt(var_i)))
                - log_probability(p(position[j], b, np.sqrt(var_j))))
        return 2.0 * np.minimum(both, 0.0)

    # -- learning ---------------------------------------------------------------------------
    def _learn(self, i, j, pair_dist, labels, position, centred, velocity, sensor,
               known) -> None:
        """Teach the offsets and the error model from this frame's pairs that are surely
        one person: unambiguous lone pairs in both units' overlap, and detections that join
        a consensus of three or more units."""
        o = self.options
        # Two people in line between facing units, each hidden from the other's unit by the
        # other: each unit's absence of the other is explained, and they are no lesson.
        xy = position[:, :2]
        hidden = (self.views.occluded(position[i], sensor[j], xy, sensor)
                  & self.views.occluded(position[j], sensor[i], xy, sensor))
        li, lj, ld = i[~hidden], j[~hidden], pair_dist[~hidden]
        if len(li):
            near = ld < ISOLATION_RADIUS
            lone = NearestBySensor(len(labels), len(self.sensor_xy), sensor, li[near],
                                   lj[near], ld[near], ISOLATION_RADIUS)
            keep = unambiguous(lone, li, lj, ld, sensor)
            li, lj = li[keep], lj[keep]
            # How far apart each could have been and still be chosen (ErrorModel.near_scale).
            reach = np.minimum.reduce([np.full(len(li), o.calibration_radius),
                                       lone.second(li, sensor[lj]) - SEPARATION,
                                       lone.second(lj, sensor[li]) - SEPARATION])
            surely = self.views.in_view(position[np.concatenate([li, lj])],
                                        np.concatenate([sensor[lj], sensor[li]]))
            overlap = surely[:len(li)] & surely[len(li):]
            li, lj, reach = li[overlap], lj[overlap], reach[overlap]
        else:
            reach = np.zeros(0)
        ci, cj, tight = consensus_pairs(labels, sensor, xy, o.calibration_radius)
        a, b = np.concatenate([li, ci]), np.concatenate([lj, cj])
        if o.self_calibration:
            self.offsets.add(sensor[a], sensor[b], centred[a], centred[b], velocity[a],
                             velocity[b])
        # The noise's Gaussian core only from the consensus pairs as near as the members' own
        # scatter: a far one is a unit off (the offsets learn it), a jump (the tail counts
        # it) or a hidden neighbour, not noise.
        core = np.concatenate([np.ones(len(li), dtype=bool), tight])
        if o.learn_errors:
            origin = self.sensor_xy[sensor]
            self.errors.add(sensor[a], sensor[b], xy[a] - xy[b], xy[a] - origin[a],
                            xy[b] - origin[b], known[:, a] + known[:, b], core,
                            np.concatenate([reach, np.full(len(ci), np.nan)]))
            rows, step = self.velocities.steps
            self.errors.add_steps(sensor[rows], step, xy[rows] - origin[rows])
            self.errors.settle()

    # -- what it learnt ---------------------------------------------------------------------
    def report(self) -> dict[str, dict]:
        """What the rule has learnt of each unit, by sensor id (for diagnostics and
        ``where_fuse --report``): the pairs it learnt from, its offsets, its noise at
        the typical range of its pairs, how it detects and reports falsely, and the band of
        heights its people are reported at (None before it is learnt)."""
        out = {}
        trusted = self.offsets.trusted
        detection_rate = self.existence.detection_rate
        witness = self.existence.witness
        repeat = self.existence.repeat_miss_rate
        acquire = self.existence.acquire_miss_rate
        lone_false = self.existence.lifetimes.false_share()[0]
        for k, sid in enumerate(self.layout.sensor_ids):
            rng = self.errors.typical_range(k)
            along, across = self.errors.sigma(k, rng)
            band = self.existence.heights.band(k)
            out[sid] = {
                "pairs": int(self.offsets.pairs[k]),
                "corrected": bool(trusted[k]),
                "shift_m": [round(float(v), 3) for v in self.offsets.shift[k]],
                "turn_deg": round(math.degrees(float(self.offsets.turn[k])), 2),
                "bias_m": round(float(self.offsets.bias[k]), 3),
                "lag_frames": round(float(self.offsets.lag[k]), 2),
                "range_m": round(rng, 2),
                "sigma_along_m": round(along, 3),
                "sigma_across_m": round(across, 3),
                "widened_by_steps": [round(float(v), 2)
                                     for v in np.sqrt(self.errors.step_scale[k])],
                "widened_by_near_pairs": round(float(np.sqrt(self.errors.near_scale[k])), 2),
                "detection_rate": round(float(detection_rate[k]), 3),
                "witness": bool(witness[k]),
                "repeat_miss_rate": round(float(repeat[k]), 3),
                "acquire_miss_rate": round(float(acquire[k]), 3),
                "lone_false_share": round(float(lone_false[k]), 3),
                "height_m": None if band is None else round(band[0], 3),
                "height_spread_m": None if band is None else round(band[1], 3),
                "rejected": int(self.existence.rejected[k]),
                "held_jumps": int(self.existence.held[k]),
            }
        return out
