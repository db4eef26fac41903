"""Each unit's error model, learnt online: noise along and across its rays as range grows.

A unit's reports scatter about the person by an amount no layout states well: a Kinect's
depth noise grows with depth squared, a floor point from a camera box's foot with range
squared, a skeleton jumps, a box is wrong. The fusion's gate must follow each unit's real
scatter, so it is learnt from the pairs of detections that are surely one person.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.optimize import nnls

from .fading import FadingPairs, add_at

#: Powers of (range / the sensor's far range) whose sum, weighted, is the variance.
ALONG_POWERS = (0, 2, 4)
ACROSS_POWERS = (0, 2)
#: Share of a Gaussian's pairs beyond ErrorModel.CAP (chi-square(2) 99 %).
GAUSSIAN_BEYOND = 0.01
#: Median of a chi-square with one degree of freedom.
CHI2_1_MEDIAN = 0.454936


def _basis(scaled: np.ndarray, powers) -> np.ndarray:
    return np.stack([scaled ** p for p in powers], axis=-1)


def chosen_share(reach: np.ndarray, variance: np.ndarray) -> np.ndarray:
    """E[|e|^2 | |e| < reach] / E[|e|^2] for a 2-D Gaussian residual e of ``variance`` per
    axis: 1 - x / (e^x - 1), x = reach^2 / (2 variance). The pairs are chosen by being near
    (within the calibration radius, and SEPARATION nearer than any other report), so the
    chosen ones show only this share of the noise: with people 0.45 m apart, a pair next to
    a neighbour is chosen within 0.15 m, whatever the noise."""
    x = np.square(reach) / (2.0 * np.maximum(variance, 1e-12))
    with np.errstate(over="ignore", invalid="ignore"):
        share = 1.0 - x / np.expm1(x)
    return np.where(np.isfinite(x) & (x < 700.0), np.nan_to_num(share, nan=0.0), 1.0)


def _truncated_scale(r2: np.ndarray, reach: np.ndarray, variance: np.ndarray, cap: float,
                     most: float, steps: int = 24) -> float:
    """The kappa in [1, most] at which residuals of squared length ``r2``, each seen only
    within its ``reach`` and within ``cap`` of kappa ``variance`` (per axis), have the mean
    a Gaussian of kappa ``variance`` has so truncated (bisection on log kappa; 1 if the
    model is already as wide)."""
    def excess(kappa: float) -> float:
        scaled = kappa * variance
        cut = np.minimum(reach, np.sqrt(cap * scaled))
        seen = r2 < cut ** 2
        return float(np.sum(scaled[seen] * chosen_share(cut[seen], scaled[seen])
                            - 0.5 * r2[seen]))
    if excess(1.0) >= 0.0:
        return 1.0
    if excess(most) < 0.0:
        return most
    low, high = 0.0, math.log(most)
    for _ in range(steps):
        mid = 0.5 * (low + high)
        if excess(math.exp(mid)) < 0.0:
            low = mid
        else:
            high = mid
    return math.exp(0.5 * (low + high))


def _ray_covariance(along: np.ndarray, across: np.ndarray, ray: np.ndarray,
                    r2: np.ndarray) -> np.ndarray:
    """(3, N) floor-plane covariance (xx, xy, yy) of variances ``along`` and ``across``
    rays ``ray`` (N, 2) of squared length ``r2``."""
    coef = (along - across) / r2
    rx, ry = ray[:, 0], ray[:, 1]
    return np.stack([across + coef * rx * rx, coef * rx * ry, across + coef * ry * ry])


def _keep_latest(ring: np.ndarray, count: np.ndarray, unit: np.ndarray,
                 rows: np.ndarray) -> None:
    """Write ``rows`` into each one's ``unit``'s ring (S, N, C), oldest first overwritten,
    in their order; ``count`` (S,): how many each unit has had (updated)."""
    order = np.argsort(unit, kind="stable")
    unit = unit[order]
    within = np.arange(len(unit)) - np.searchsorted(unit, unit)
    ring[unit, (count[unit] + within) % ring.shape[1]] = rows[order]
    count += np.bincount(unit, minlength=len(count))


class ErrorModel(FadingPairs):
    """Per sensor, the variance of a report along its ray and across it, each a non-negative
    combination of powers of the range, learnt from pairs of one person's detections.

    A pair (a, b) with residual e has E[e e^T] = Sigma_a + Sigma_b. Each sensor's part is
    taken as e e^T less the other's current model, projected on its own ray and across it,
    and fitted by least squares (non-negative) over the pairs of the last ``window`` frames
    (fading), solved every few frames. With three or more sensors each one's share is
    identified; with two, the prior decides how the sum is split. The configured noise is a
    prior worth PRIOR_PAIRS pairs spread over the sensor's range. Heavy tails (a skeleton
    jump, a wrong box, two people taken for one) must not blow the model up: a pair's
    e e^T is capped at CAP in Mahalanobis^2 units of the current model, which costs a
    Gaussian 1 % of its variance.
    """

    PRIOR_PAIRS = 20.0
    CAP = 9.21                   # chi-square(2) 99 % quantile
    #: Least variance in any direction, m^2. Two people stand at least ~0.35 m apart, and a
    #: gate of 3.5 sigma of a pair cannot separate them better for being tighter than half
    #: that; tighter only turns the rare large error of precise units (a skeleton jump)
    #: into a duplicate.
    FLOOR = 0.05 ** 2
    #: The share of the prior's variance the learnt one may not go below (its sigma's half).
    PRIOR_FLOOR = 0.25
    PRIOR_RANGES = 5             # ranges over the depth range at which the prior is set
    #: An error can belong to a pair of units rather than to either: one whose frames lag
    #: the other's by a few frames disagrees with it by the walkers' motion. Each pair's
    #: mean Mahalanobis^2 (capped at PAIR_CAP, prior PAIR_PRIOR pairs at the model's 2)
    #: over 2 widens its covariance, never narrows it.
    PAIR_CAP, PAIR_PRIOR = 4.0 * 9.21, 20.0
    #: The tail: reports that stand far off (a jump, a wrong box) are a share of a unit's
    #: reports, learnt as the share of its pairs beyond CAP ...
    TAIL_PRIOR, TAIL_PRIOR_PAIRS = 0.02, 50.0
    TAIL_LEAST, TAIL_MOST = 0.002, 0.3
    #: ... and scattered by a broad Gaussian of this sigma (learnt from them), metres.
    TAIL_SIGMA, TAIL_SIGMA_MOST = 0.25, 0.5
    #: Steps along tracks kept per unit (its latest), and how many it needs before they count.
    STEP_SAMPLES = 600
    STEP_LEAST = 50
    #: Lone pairs kept per unit (its latest) with how near they had to be to be chosen, how
    #: many it needs before they count, and the most they may widen its variance.
    NEAR_SAMPLES, NEAR_LEAST, NEAR_MOST = 600, 30, 25.0

    def __init__(self, prior_along: np.ndarray, prior_across: np.ndarray,
                 near: np.ndarray, far: np.ndarray, window: int, min_pairs: int):
        """``prior_along`` (S, 3) and ``prior_across`` (S, 2): coefficients of the prior
        variance on ALONG_POWERS / ACROSS_POWERS of range in metres; ``near``, ``far``: each
        sensor's depth range."""
        super().__init__(window)
        self.scale = np.maximum(far, 1.0)
        self.min_pairs = min_pairs
        # Coefficients on powers of range / scale.
        self.prior = [np.asarray(prior_along) * self.scale[:, None] ** np.array(ALONG_POWERS),
                      np.asarray(prior_across) * self.scale[:, None] ** np.array(ACROSS_POWERS)]
        self.theta = [p.copy() for p in self.prior]
        self.prior_normal, self.prior_rhs = [], []
        for powers, prior in zip((ALONG_POWERS, ACROSS_POWERS), self.prior):
            scaled = np.linspace(near, far, self.PRIOR_RANGES, axis=1) / self.scale[:, None]
            rows = _basis(scaled, powers)                                  # (S, R, P)
            target = np.einsum("srp,sp->sr", rows, prior)
            w = self.PRIOR_PAIRS / self.PRIOR_RANGES
            self.prior_normal.append(w * np.einsum("srp,srq->spq", rows, rows))
            self.prior_rhs.append(w * np.einsum("srp,sr->sp", rows, target))
        self.normal = [np.zeros_like(m) for m in self.prior_normal]
        self.rhs = [np.zeros_like(v) for v in self.prior_rhs]
        self.pairs = np.zeros(len(far))
        self.range_sum = np.zeros(len(far))
        # Faded counts of pairs, of pairs beyond CAP and of their squared size (per axis).
        self.tail_counts = np.zeros((3, len(far)))
        self.tail_share = np.full(len(far), self.TAIL_PRIOR)
        self.tail_variance = np.full(len(far), self.TAIL_SIGMA ** 2)
        # Faded counts and sums of capped Mahalanobis^2 per (ordered) pair of units.
        self.pair_counts = np.zeros((2, len(far), len(far)))
        #: (S, S) factor on the covariance of pairs of each two units (>= 1).
        self.inflation = np.ones((len(far), len(far)))
        # Each unit's latest steps along its tracks: squared along its ray and across it, and
        # the range; and how many it has had.
        self.steps = np.zeros((len(far), self.STEP_SAMPLES, 3))
        self.step_count = np.zeros(len(far), dtype=np.int64)
        #: (S, 2) factor (>= 1) on each unit's variance along and across its rays: how much
        #: wider its reports scatter along its own tracks than the pairs taught.
        self.step_scale = np.ones((len(far), 2))
        # Each unit's latest lone pairs: |residual|^2, the reach it was chosen within, its own
        # range, the other unit and its range; and how many it has had.
        self.near = np.zeros((len(far), self.NEAR_SAMPLES, 5))
        self.near_count = np.zeros(len(far), dtype=np.int64)
        #: (S,) factor (>= 1) on each unit's variance: how much wider its lone pairs scatter,
        #: as far as their being chosen near lets them show it, than the model says.
        self.near_scale = np.ones(len(far))

    # -- the model --------------------------------------------------------------------------
    def variances(self, sensor: np.ndarray, rng: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(N,) variance along and across the ray of reports of ``sensor`` at floor range
        ``rng`` (metres)."""
        return self._widened(sensor, *self._paired_variances(sensor, rng))

    def _widened(self, sensor: np.ndarray, along: np.ndarray, across: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray]:
        """Paired variances of reports of ``sensor`` widened by the steps and the lone
        pairs' reach."""
        widen = self.step_scale[sensor] * self.near_scale[sensor, None]
        return along * widen[:, 0], across * widen[:, 1]

    def _paired_variances(self, sensor: np.ndarray, rng: np.ndarray
                          ) -> tuple[np.ndarray, np.ndarray]:
        """``variances`` as the pairs taught them, before the steps or the lone pairs'
        reach widen them."""
        scaled = rng / self.scale[sensor]
        out = []
        for theta, prior, powers in zip(self.theta, self.prior, (ALONG_POWERS, ACROSS_POWERS)):
            basis = _basis(scaled, powers)
            learnt = np.einsum("np,np->n", basis, theta[sensor])
            # Never below half the prior's sigma: the pairs it learns from are chosen by
            # distance and by being unambiguous, which favours the small errors, so a
            # learnt spread far below the stated one is not trusted; but a prior that is
            # far too wide (a Kinect's depth law on cameras 20 m away) must give way.
            out.append(np.maximum(learnt, self.PRIOR_FLOOR
                                  * np.einsum("np,np->n", basis, prior[sensor])))
        return np.maximum(out[0], self.FLOOR), np.maximum(out[1], self.FLOOR)

    def covariance(self, sensor: np.ndarray, ray: np.ndarray, r2: np.ndarray,
                   extra_across: np.ndarray | float = 0.0) -> np.ndarray:
        """(3, N) floor-plane covariance (xx, xy, yy) of reports along ``ray`` (N, 2, from
        the sensor), ``extra_across`` (variance) added across the ray."""
        along, across = self.variances(sensor, np.sqrt(r2))
        return _ray_covariance(along, across + extra_across, ray, r2)

    def tail(self, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(share, variance per axis) of the broad part of pairs of sensors a[k], b[k]."""
        share = 1.0 - (1.0 - self.tail_share[a]) * (1.0 - self.tail_share[b])
        return share, self.tail_variance[a] + self.tail_variance[b]

    def sigma(self, sensor: int, rng: float) -> tuple[float, float]:
        """Sigma along and across the ray of one sensor's reports at range ``rng``, metres."""
        along, across = self.variances(np.array([sensor]), np.array([rng]))
        return float(np.sqrt(along[0])), float(np.sqrt(across[0]))

    def typical_range(self, sensor: int) -> float:
        """Mean floor range of the sensor's learning pairs (half its far range before any)."""
        if self.pairs[sensor] <= 0:
            return 0.5 * float(self.scale[sensor])
        return float(self.range_sum[sensor] / self.pairs[sensor])

    # -- learning ---------------------------------------------------------------------------
    def add(self, a: np.ndarray, b: np.ndarray, residual: np.ndarray, ray_a: np.ndarray,
            ray_b: np.ndarray, known: np.ndarray, core: np.ndarray,
            reach: np.ndarray | None = None) -> None:
        """Keep one frame's pairs: sensors a[k] and b[k] saw one person ``residual[k]`` (2,)
        apart, along rays ray_a[k], ray_b[k] (from each sensor to its report); ``known``
        (3, K): the part of the residual's covariance that is not the reports' noise (how
        far the corrections may still be off); ``core`` (K,): the pairs that teach the
        Gaussian part, the others count only towards the tail; ``reach`` (K,): for a pair
        chosen by being near, the longest residual at which it would still have been chosen
        (nan: not chosen so). Folded in and solved at ``settle``."""
        self.queue(a, b, residual, ray_a, ray_b, known.T, core)
        if reach is not None:
            self._keep_near(a, b, residual, ray_a, ray_b, np.asarray(reach, dtype=float))

    def _keep_near(self, a, b, residual, ray_a, ray_b, reach) -> None:
        """Keep the pairs with a reach in both units' rings of lone pairs."""
        ok = np.isfinite(reach) & (reach > 0.0)
        if not ok.any():
            return
        r2 = np.sum(residual[ok] ** 2, axis=1)
        range_a, range_b = np.hypot(*ray_a[ok].T), np.hypot(*ray_b[ok].T)
        unit = np.concatenate([a[ok], b[ok]])
        rows = np.column_stack([np.tile(r2, 2), np.tile(reach[ok], 2),
                                np.concatenate([range_a, range_b]),
                                np.concatenate([b[ok], a[ok]]),
                                np.concatenate([range_b, range_a])])
        _keep_latest(self.near, self.near_count, unit, rows)

    def add_steps(self, sensor: np.ndarray, step: np.ndarray, ray: np.ndarray) -> None:
        """Keep one frame's steps along unit tracks (VelocityMemory.steps): ``step`` (K, 2)
        of reports of ``sensor`` along ``ray`` (K, 2, from the sensor to the report)."""
        if not len(sensor):
            return
        rng = np.maximum(np.hypot(ray[:, 0], ray[:, 1]), 0.1)
        ux, uy = ray[:, 0] / rng, ray[:, 1] / rng
        sx, sy = step[:, 0], step[:, 1]
        _keep_latest(self.steps, self.step_count, sensor, np.column_stack([
            (sx * ux + sy * uy) ** 2, (sx * uy - sy * ux) ** 2, rng]))

    def _fold(self) -> None:
        fade, batch = self.take()
        for k in range(2):
            self.normal[k] *= fade
            self.rhs[k] *= fade
        self.tail_counts *= fade
        self.pair_counts *= fade
        if batch is None:
            return
        frame, a, b, e, ray_a, ray_b, known, core = batch
        known = known.T
        r2a = np.maximum(np.sum(ray_a ** 2, axis=1), 0.01)
        r2b = np.maximum(np.sum(ray_b ** 2, axis=1), 0.01)
        # Residuals are judged (capped, the tail, each pair of units) against the model
        # the gate uses; each unit's share is what is left after the other's model as
        # the pairs taught it, so that what steps and reach add does not feed back.
        paired_a = self._paired_variances(a, np.sqrt(r2a))
        paired_b = self._paired_variances(b, np.sqrt(r2b))
        total = (_ray_covariance(*self._widened(a, *paired_a), ray_a, r2a)
                 + _ray_covariance(*self._widened(b, *paired_b), ray_b, r2b) + known)
        cov_a = _ray_covariance(*paired_a, ray_a, r2a)
        cov_b = _ray_covariance(*paired_b, ray_b, r2b)
        d2 = ((total[2] * e[:, 0] ** 2 - 2 * total[1] * e[:, 0] * e[:, 1]
               + total[0] * e[:, 1] ** 2) / (total[0] * total[2] - total[1] ** 2))
        capped = np.minimum(1.0, self.CAP / np.maximum(d2, 1e-12))
        moment = np.stack([e[:, 0] ** 2, e[:, 0] * e[:, 1], e[:, 1] ** 2]) * capped - known
        age = self.age(frame)
        # Each pair of units: how much larger its residuals are than their model says.
        ratio = np.minimum(d2, self.PAIR_CAP) * age * core
        add_at(self.pair_counts[0], (a, b), age * core)
        add_at(self.pair_counts[1], (a, b), ratio)
        beyond = (d2 > self.CAP) * age
        size = 0.5 * np.sum(e ** 2, axis=1) * beyond
        for mine in (a, b):
            add_at(self.tail_counts[0], mine, age)
            add_at(self.tail_counts[1], mine, beyond)
            add_at(self.tail_counts[2], mine, size)
        for mine, other, ray, r2 in ((a, cov_b, ray_a, r2a), (b, cov_a, ray_b, r2b)):
            share = moment - other
            ux, uy = ray[:, 0] / np.sqrt(r2), ray[:, 1] / np.sqrt(r2)
            along = share[0] * ux * ux + 2 * share[1] * ux * uy + share[2] * uy * uy
            across = share[0] * uy * uy - 2 * share[1] * ux * uy + share[2] * ux * ux
            scaled = np.sqrt(r2) / self.scale[mine]
            for k, (powers, target) in enumerate(((ALONG_POWERS, along),
                                                  (ACROSS_POWERS, across))):
                rows = _basis(scaled, powers)
                add_at(self.normal[k], mine, (age * core)[:, None, None]
                       * np.einsum("np,nq->npq", rows, rows))
                add_at(self.rhs[k], mine, (age * core * target)[:, None] * rows)
            add_at(self.pairs, mine, core.astype(float))
            add_at(self.range_sum, mine, np.sqrt(r2) * core)

    def _solve(self) -> None:
        count = self.pair_counts[0] + self.pair_counts[0].T
        summed = self.pair_counts[1] + self.pair_counts[1].T
        # E[d^2] = 2 for two dimensions; PAIR_PRIOR pairs of the model's own say.
        self.inflation = np.maximum(1.0, (summed + 2.0 * self.PAIR_PRIOR)
                                    / (2.0 * (count + self.PAIR_PRIOR)))
        total, beyond, size = self.tail_counts
        # A pair beyond CAP is one unit's far report (either), or the Gaussian's own 1 %:
        # each unit's share is half of what is left.
        excess = np.maximum(beyond - GAUSSIAN_BEYOND * total, 0.0) / 2.0
        self.tail_share = np.clip((excess + self.TAIL_PRIOR * self.TAIL_PRIOR_PAIRS)
                                  / (total + self.TAIL_PRIOR_PAIRS),
                                  self.TAIL_LEAST, self.TAIL_MOST)
        # Each unit's share of a pair's broad scatter: half of it.
        self.tail_variance = np.minimum(
            (0.5 * size + self.TAIL_SIGMA ** 2 * 5.0) / (beyond + 5.0), self.TAIL_SIGMA_MOST ** 2)
        for k in range(2):
            normal = self.normal[k] + self.prior_normal[k]
            rhs = self.rhs[k] + self.prior_rhs[k]
            learnt = np.flatnonzero(self.pairs >= self.min_pairs)
            if not len(learnt):
                continue
            # Unconstrained least squares for all at once; non-negative ones only where
            # that went below zero.
            theta = np.linalg.solve(normal[learnt], rhs[learnt][..., None])[..., 0]
            for row in np.flatnonzero((theta < 0.0).any(axis=1)):
                s = learnt[row]
                lower = np.linalg.cholesky(normal[s])
                theta[row] = nnls(lower.T, np.linalg.solve(lower, rhs[s]))[0]
            self.theta[k][learnt] = theta
        self._solve_steps()
        self._solve_near()

    def _solve_near(self) -> None:
        """Each unit's near_scale: the factor kappa >= 1 on its pairs' variance V (per axis,
        both units' model as the pairs taught it, the other's widened by its steps) at which
        the lone pairs' mean |e|^2 / 2 is what a Gaussian of kappa V shows within each pair's
        reach: V kappa chosen_share(reach, kappa V). Pairs beyond CAP of kappa V are the
        tail, and left out. The others' kappa is not in V: each unit's is its own estimate
        of how much wider all its pairs scatter, whatever order the units are solved in.
        Only for units without steps: where a unit's tracks show its noise, they are the
        better measure (nothing chose them; a lone pair of two people taken for one,
        frequent when the noise nears their spacing, would widen it further)."""
        have = np.minimum(self.near_count, self.NEAR_SAMPLES)
        stepped = np.minimum(self.step_count, self.STEP_SAMPLES) >= self.STEP_LEAST
        self.near_scale[:] = 1.0
        for unit in np.flatnonzero((have >= self.NEAR_LEAST) & ~stepped).tolist():
            r2, reach, own, other, other_range = self.near[unit, :have[unit]].T
            other = other.astype(np.intp)
            mine = self._paired_variances(np.full(len(own), unit), own)
            theirs = self._paired_variances(other, other_range)
            widen = self.step_scale[other]
            v = 0.5 * (mine[0] + mine[1] + theirs[0] * widen[:, 0] + theirs[1] * widen[:, 1])
            self.near_scale[unit] = _truncated_scale(r2, reach, v, self.CAP, self.NEAR_MOST)

    def _solve_steps(self) -> None:
        """Each unit's step_scale: the median of its steps' squares over what the pairs'
        model says, along and across, as a share of a Gaussian's median (at least 1)."""
        have = np.minimum(self.step_count, self.STEP_SAMPLES)
        for unit in np.flatnonzero(have >= self.STEP_LEAST).tolist():
            kept = self.steps[unit, :have[unit]]
            along, across = self._paired_variances(np.full(len(kept), unit), kept[:, 2])
            ratio = np.median(kept[:, :2] / np.column_stack([along, across]), axis=0)
            self.step_scale[unit] = np.maximum(ratio / CHI2_1_MEDIAN, 1.0)
