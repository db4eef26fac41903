"""Learning each sensor's systematic error from the stream: which pairs teach, and the offsets.

Calibration error is not noise: a sensor that is 15 cm or 1.5 degrees off is off in every
frame, and a yaw error moves what it sees by more the farther it is. A unit that reports the
near surface of a body rather than its centre is off along its rays, in every frame too.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.special import fdtri

from ..common import group_means
from .fading import FadingPairs, add_at
from .options import ISOLATION_RADIUS

#: Any other detection of a learning pair's sensors near it lies this much farther, metres.
SEPARATION = 0.3
#: Fewest units whose detections make a group a consensus (see consensus_pairs).
CONSENSUS_UNITS = 3
#: Level of the test of a consensus pair against the members' own scatter (the share of
#: that person's reports it keeps; see consensus_pairs).
CONSENSUS_LEVEL = 0.99


class OffsetEstimator(FadingPairs):
    """Each sensor's systematic floor-plane error: a shift, a small turn about the sensor, a
    bias along its rays (reports nearer or farther than the body centre), and a lag (its
    frames older or newer than the others', which moves what it sees along each walker's
    velocity).

    Pairs of detections of two sensors that are surely one person should coincide once
    corrected: p_a + c_a + t_a J d_a + b_a u_a + l_a v_a = (the same for b), with c a shift,
    t a small turn, J the 90-degree rotation, d = p - s the ray from the sensor s, u = d / |d|,
    l a lag in frames and v the detection's velocity (metres a frame, from its unit's track;
    0 when unknown). These equations are accumulated (least squares, fading over ``window``
    frames) and solved every RESOLVE_EVERY frames, every unknown pulled towards zero by its
    prior (the configured calibration error, the declared or guessed bias, LAG_SIGMA) so
    that what no pair constrains stays as calibrated and declared; how sure the corrections
    are (their posterior) enters the gate.
    """

    ROBUST_M = 0.2        # least residual at which a pair counts half, metres
    #: The scale of one pair's residual, metres: the prior of an unknown with sigma s is
    #: worth (RESIDUAL_M / s)^2 pairs, and the posterior covariance is RESIDUAL_M^2 times
    #: the inverse of the normal matrix.
    RESIDUAL_M = 0.1
    #: Prior sigma of a unit's lag, frames.
    LAG_SIGMA = 3.0
    UNKNOWNS = 5          # shift x, shift y, turn, bias along the ray, lag
    POSTERIOR_FLOOR = 0.25
    FULL_INVERSE = 32
    #: Sigmas of the ridge the corrections are solved with: shift (m), turn (rad), bias
    #: (m), lag (frames).
    LEARN_SIGMA = (0.1, 0.1, 0.03, 0.1, 1.5)

    def __init__(self, sensor_xy: np.ndarray, window: int, min_pairs: int,
                 translation: float = 0.05, rotation_rad: float = 0.0175,
                 bias_sigma: np.ndarray | float = 0.03):
        n = len(sensor_xy)
        k = self.UNKNOWNS
        super().__init__(window)
        self.sensor_xy, self.min_pairs = sensor_xy, min_pairs
        sigma = np.tile([translation, translation, rotation_rad, 0.0, self.LAG_SIGMA], (n, 1))
        sigma[:, 3] = bias_sigma
        self.prior = ((self.RESIDUAL_M / np.maximum(sigma, 1e-3)) ** 2).ravel()
        # What the corrections are pulled towards 0 by when solved: far weaker than what
        # the gate assumes before it learns (a user's calibration may be off by far more
        # than stated, and it must still be learnt), the same for every unit.
        self.ridge = np.tile((self.RESIDUAL_M / np.array(self.LEARN_SIGMA)) ** 2, n)
        self.normal = np.zeros((k * n, k * n))
        self.rhs = np.zeros(k * n)
        self.pairs = np.zeros(n)          # pairs each sensor took part in
        #: (S, 5) the corrections: shift x, y (m), turn (rad), bias (m), lag (frames).
        self.solution = np.zeros((n, k))
        #: (S, 5, 5) covariance of each sensor's corrections (the prior's until it learns).
        self.prior_posterior = np.stack([np.diag(row) for row in
                                         self.RESIDUAL_M ** 2 / self.prior.reshape(n, k)])
        self.posterior = self.prior_posterior.copy()

    @property
    def shift(self) -> np.ndarray:
        return self.solution[:, :2]

    @property
    def turn(self) -> np.ndarray:
        return self.solution[:, 2]

    @property
    def bias(self) -> np.ndarray:
        return self.solution[:, 3]

    @property
    def lag(self) -> np.ndarray:
        return self.solution[:, 4]

    @property
    def trusted(self) -> np.ndarray:
        """(S,) whether each sensor took part in enough pairs to be corrected."""
        return self.pairs >= self.min_pairs

    def _jacobian(self, xy: np.ndarray, sensor: np.ndarray, velocity: np.ndarray) -> np.ndarray:
        """(N, 2, 5) how each correction moves each floor point."""
        d = xy - self.sensor_xy[sensor]
        jac = np.zeros((len(xy), 2, self.UNKNOWNS))
        jac[:, 0, 0] = jac[:, 1, 1] = 1.0
        jac[:, 0, 2], jac[:, 1, 2] = -d[:, 1], d[:, 0]
        jac[:, :, 3] = d / np.maximum(np.linalg.norm(d, axis=1), 0.1)[:, None]
        jac[:, :, 4] = velocity
        return jac

    def correct(self, xy: np.ndarray, sensor: np.ndarray, velocity: np.ndarray) -> np.ndarray:
        """Floor points (N, 2) of detections of ``sensor`` (N,) with the corrections."""
        return xy + np.einsum("nik,nk->ni", self._jacobian(xy, sensor, velocity),
                              self.solution[sensor])

    def uncertainty(self, xy: np.ndarray, sensor: np.ndarray,
                    velocity: np.ndarray) -> np.ndarray:
        """(3, N) covariance (xx, xy, yy) of the corrections at floor points ``xy`` of
        ``sensor``'s detections: how far off its calibration, bias and lag may still be."""
        jac = self._jacobian(xy, sensor, velocity)
        cov = np.einsum("nik,nkl,njl->nij", jac, self.posterior[sensor], jac)
        return np.stack([cov[:, 0, 0], cov[:, 0, 1], cov[:, 1, 1]])

    def add(self, a: np.ndarray, b: np.ndarray, pa: np.ndarray, pb: np.ndarray,
            va: np.ndarray, vb: np.ndarray) -> None:
        """Keep the pairs (sensor a[k] saw pa[k] moving va[k], sensor b[k] saw pb[k] moving
        vb[k]) of one frame; they are folded in at the next solution (so a frame costs next
        to nothing), which ``settle`` makes."""
        self.queue(a, b, pa, pb, va, vb)

    def _fold(self) -> None:
        """Fade the accumulated equations by the frames gone by, add the pending pairs."""
        fade, batch = self.take()
        self.normal *= fade
        self.rhs *= fade
        if batch is None:
            return
        frame, a, b, pa, pb, va, vb = batch
        # Robust: a pair that the current corrections leave much farther apart than its
        # sensors' other pairs is most likely two people (one seen by each unit only), and
        # weighs little (Cauchy weight).
        residual = self.correct(pa, a, va) - self.correct(pb, b, vb)
        r2 = np.sum(residual ** 2, axis=1)
        # The scale: ROBUST_M, or the median residual of the sensor pair's pairs in this
        # batch if larger (a pair of sensors far off before its corrections build up).
        n = len(self.sensor_xy)
        pair_key = np.minimum(a, b) * n + np.maximum(a, b)
        scale2 = np.maximum(self.ROBUST_M ** 2, _medians_by_key(pair_key, r2))
        weight = self.age(frame) / (1.0 + r2 / scale2)
        k = self.UNKNOWNS
        rows = np.concatenate([self._jacobian(pa, a, va), -self._jacobian(pb, b, vb)], axis=2)
        rows *= np.sqrt(weight)[:, None, None]
        target = (pb - pa) * np.sqrt(weight)[:, None]
        index = np.concatenate([k * a[:, None] + np.arange(k), k * b[:, None] + np.arange(k)],
                               axis=1)
        add_at(self.normal, (index[:, :, None], index[:, None, :]),
               np.einsum("kri,krj->kij", rows, rows))
        add_at(self.rhs, index, np.einsum("kri,kr->ki", rows, target))
        add_at(self.pairs, np.concatenate([a, b]), 1.0)

    def _solve(self) -> None:
        n, k = len(self.sensor_xy), self.UNKNOWNS
        trusted = self.trusted[:, None]
        solution = np.linalg.solve(self.normal + np.diag(self.ridge), self.rhs)
        self.solution = np.where(trusted, solution.reshape(n, k), 0.0)
        # Each unit's block of the inverse; above FULL_INVERSE units, the inverse of its own
        # block (its spread were the others' corrections known, a little smaller) instead of
        # one inverse of the whole system, which grows as S^3.
        full = self.normal + np.diag(self.prior)
        if n <= self.FULL_INVERSE:
            inverse = np.linalg.inv(full)
            blocks = np.stack([inverse[k * s:k * s + k, k * s:k * s + k] for s in range(n)])
        else:
            blocks = np.linalg.inv(np.stack([full[k * s:k * s + k, k * s:k * s + k]
                                             for s in range(n)]))
        blocks = self.RESIDUAL_M ** 2 * blocks
        # Never surer than POSTERIOR_FLOOR of the prior's variance, unknown by unknown: the
        # model (a shift, a turn, a bias, a lag) can fit what is not calibration, and some
        # of its combinations are seen by no pair (facing units on a line), and would then
        # be confidently wrong.
        prior = np.diagonal(self.prior_posterior, axis1=1, axis2=2)
        short = np.maximum(self.POSTERIOR_FLOOR * prior
                           - np.diagonal(blocks, axis1=1, axis2=2), 0.0)
        blocks = blocks + short[:, :, None] * np.eye(k)[None]
        self.posterior = np.where(trusted[:, :, None], blocks, self.prior_posterior)


def _medians_by_key(key: np.ndarray, value: np.ndarray) -> np.ndarray:
    """(N,) the median of ``value`` over the entries of each one's ``key``, as np.median
    gives it (the mean of the middle two of an even count), for all keys in one sort."""
    order = np.lexsort((value, key))
    ordered = value[order]
    starts = np.flatnonzero(np.r_[True, np.diff(key[order]) != 0])
    counts = np.diff(np.r_[starts, len(key)])
    middle = (ordered[starts + (counts - 1) // 2] + ordered[starts + counts // 2]) / 2.0
    out = np.empty(len(key))
    out[order] = np.repeat(middle, counts)
    return out


class VelocityMemory:
    """Each unit track's floor velocity, metres a frame, from its own earlier positions: the
    mean over up to SPAN frames before this one (a frame's noise would swamp a walker's
    2-5 cm a frame, and a velocity that held this frame's own error would let a lag smooth
    the noise instead of finding a lag).

    Also each track's step of this frame (``steps``): its second difference over its last
    three distinct sightings, scaled to one report's noise. A walker's velocity hardly
    changes from one frame to the next (1 m/s^2 moves a report 1 mm in a 30 Hz frame), so
    the scatter of these steps is the noise of the unit's reports, whichever pairs of units
    are chosen and however far apart their errors put them. The walker's turns and changes
    of pace grow with the square of the time between sightings: at 2 Hz (Wildtrack's
    annotations) a turn of 30 degrees in 2 s at 1.3 m/s moves a step by 3.5 cm, less than
    a camera's error there; at 1 Hz by 14 cm. Where the frames' stamps put sightings more
    than STEP_INTERVAL_S apart, no steps."""

    SPAN = 10
    LEAST_SPAN = 4
    #: A track unseen for more frames than this starts afresh.
    GAP = 2
    #: The longest time between two sightings that a step spans, seconds (2 Hz, jittered).
    STEP_INTERVAL_S = 0.6

    def __init__(self):
        self.index: dict[tuple, int] = {}
        # Per track: the frames and floor points of its last SPAN + 1 sightings (a ring),
        # how many it holds, and where the newest is.
        self.frames = np.zeros((0, self.SPAN + 1), dtype=np.int64)
        self.points = np.zeros((0, self.SPAN + 1, 2))
        self.count = np.zeros(0, dtype=np.intp)
        self.newest = np.zeros(0, dtype=np.intp)
        self.frame = 0
        # Per track: the frame, stamp and floor point of its last two distinct sightings
        # (the newer second): a report fused again unchanged (a live fusion's frame without
        # a new one of that unit) is no new sighting.
        self.distinct_frames = np.zeros((0, 2), dtype=np.int64)
        self.distinct_stamps = np.zeros((0, 2))
        self.distinct_points = np.zeros((0, 2, 2))
        #: (rows, steps): the detections of the last update whose tracks had two distinct
        #: sightings before it, and their steps (see the class).
        self.steps = (np.zeros(0, dtype=np.intp), np.zeros((0, 2)))

    def update(self, keys: list[tuple], xy: np.ndarray,
               stamp: float | None = None) -> np.ndarray:
        """(N, 2) velocity of each detection's track (0 where too short), then this frame's
        positions are added; ``stamp``: the frame's time in seconds, where known."""
        self.frame += 1
        ids = np.fromiter((self.index.setdefault(key, len(self.index)) for key in keys),
                          dtype=np.intp, count=len(keys))
        self._grow(len(self.index))
        newest = self.newest[ids]
        last = self.frames[ids, newest]
        self.count[ids[self.frame - last > self.GAP]] = 0
        count = self.count[ids]
        oldest = (newest - np.minimum(count, self.SPAN + 1) + 1) % (self.SPAN + 1)
        span = last - self.frames[ids, oldest]
        out = np.zeros((len(keys), 2))
        known = (count > 0) & (span >= self.LEAST_SPAN)
        if known.any():
            k = ids[known]
            out[known] = ((self.points[k, newest[known]] - self.points[k, oldest[known]])
                          / span[known][:, None])
        self.steps = self._steps(ids, xy, math.nan if stamp is None else float(stamp))
        slot = (newest + 1) % (self.SPAN + 1)
        self.frames[ids, slot] = self.frame
        self.points[ids, slot] = xy
        self.newest[ids] = slot
        self.count[ids] = np.minimum(count + 1, self.SPAN + 1)
        if len(self.index) > 4 * max(len(keys), 64) and self.frame % 30 == 0:
            self._forget()
        return out

    def _steps(self, ids: np.ndarray, xy: np.ndarray,
               stamp: float) -> tuple[np.ndarray, np.ndarray]:
        """(rows, steps) of this frame's detections ``xy`` whose tracks (``ids``) have two
        distinct sightings before it, each at most GAP frames (and STEP_INTERVAL_S, where
        the stamps are known) from the next: (p3 - p2) / g2 - (p2 - p1) / g1 over sightings
        g1 and g2 frames apart, divided by its noise's factor, sqrt(1/g1^2 + 1/g2^2 + (1/g1
        + 1/g2)^2), so that it scatters as one report does. Then the distinct sightings
        move on."""
        frames, stamps, points = self.distinct_frames, self.distinct_stamps, self.distinct_points
        p1, p2 = points[ids, 0], points[ids, 1]
        fresh = (xy != p2).any(axis=1)
        g1 = (frames[ids, 1] - frames[ids, 0]).astype(float)
        g2 = (self.frame - frames[ids, 1]).astype(float)
        spans = np.column_stack([stamps[ids, 1] - stamps[ids, 0], stamp - stamps[ids, 1]])
        usable = (fresh & (g1 >= 1) & (g1 <= self.GAP) & (g2 <= self.GAP)
                  & ~(spans > self.STEP_INTERVAL_S).any(axis=1))
        rows = np.flatnonzero(usable)
        p1, p2, p3, g1, g2 = p1[rows], p2[rows], xy[rows], g1[rows], g2[rows]
        factor = np.sqrt(1.0 / g1 ** 2 + 1.0 / g2 ** 2 + (1.0 / g1 + 1.0 / g2) ** 2)
        step = ((p3 - p2) / g2[:, None] - (p2 - p1) / g1[:, None]) / factor[:, None]
        moved = ids[fresh]
        for arr, value in ((frames, self.frame), (stamps, stamp), (points, xy[fresh])):
            arr[moved, 0] = arr[moved, 1]
            arr[moved, 1] = value
        return rows, step

    def _grow(self, n: int) -> None:
        have = len(self.count)
        if n <= have:
            return
        more = max(n - have, have)
        self.frames = np.concatenate([self.frames, np.full((more, self.SPAN + 1), -10 ** 9)])
        self.points = np.concatenate([self.points, np.zeros((more, self.SPAN + 1, 2))])
        self.count = np.concatenate([self.count, np.zeros(more, dtype=np.intp)])
        self.newest = np.concatenate([self.newest, np.zeros(more, dtype=np.intp)])
        self.distinct_frames = np.concatenate([self.distinct_frames,
                                               np.full((more, 2), -10 ** 9)])
        self.distinct_stamps = np.concatenate([self.distinct_stamps, np.full((more, 2), np.nan)])
        self.distinct_points = np.concatenate([self.distinct_points, np.zeros((more, 2, 2))])

    def _forget(self) -> None:
        """Drop the tracks unseen for a while (unit names are never reused, so they pile
        up), keeping the others' histories."""
        last = self.frames[np.arange(len(self.count)), self.newest]
        keep = [(key, i) for key, i in self.index.items() if self.frame - last[i] <= self.GAP]
        old = np.array([i for _, i in keep], dtype=np.intp)
        self.index = {key: j for j, (key, _) in enumerate(keep)}
        self.frames, self.points = self.frames[old], self.points[old]
        self.count, self.newest = self.count[old], self.newest[old]
        self.distinct_frames = self.distinct_frames[old]
        self.distinct_stamps = self.distinct_stamps[old]
        self.distinct_points = self.distinct_points[old]


class NearestBySensor:
    """For each detection and sensor: the nearest and second-nearest of that sensor's
    detections among the given edges (p, q, distance), both directions."""

    def __init__(self, n: int, n_sensors: int, sensor: np.ndarray, p: np.ndarray,
                 q: np.ndarray, d: np.ndarray, radius: float):
        self.n_sensors = n_sensors
        src, dst, dd = np.concatenate([p, q]), np.concatenate([q, p]), np.concatenate([d, d])
        key = src * n_sensors + sensor[dst]
        # One float sort key: the group, then the distance (every d <= radius) within it.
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


def unambiguous(nearest: NearestBySensor, i, j, d, sensor) -> np.ndarray:
    """Which pairs (i, j), ``d`` apart, are surely one person, to learn from.

    A pair is when each is the other's nearest detection of the other's sensor, and every
    other detection of those sensors within the isolation radius is at least SEPARATION
    farther: two people side by side could look like one person seen with an offset, but
    not with a third detection so much farther. Other sensors' detections do not count (in
    a ring of sensors everyone is seen by several). ``nearest``: over the frame's pairs of
    two sensors closer than the isolation radius.
    """
    a, b = sensor[i], sensor[j]
    clear = d + SEPARATION
    return ((nearest.index(i, b) == j) & (nearest.index(j, a) == i)
            & (nearest.second(i, b) >= clear) & (nearest.second(j, a) >= clear))


def consensus_pairs(labels: np.ndarray, sensor: np.ndarray, xy: np.ndarray,
                    radius: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pairs (i, j) to learn from in a dense crowd, where few pairs are lone, and which of
    them are tight (see below).

    A group that CONSENSUS_UNITS or more units agree on fixes where that person is. A
    detection of another unit near that consensus, within ``radius``, the nearest of its
    unit's detections with every other one of them SEPARATION farther, and with no other
    consensus as near, saw that person, however far off its sensor is: it is a pair with
    each member. (The members' pairs with each other are not used: the gate chose them,
    and with units whose frames lag others' they taught the offsets the lag.)
    """
    empty = np.zeros(0, dtype=np.intp)
    n_sensors = int(sensor.max()) + 1 if len(sensor) else 1
    # Groups seen by CONSENSUS_UNITS units or more, and where they are.
    seen = np.unique(labels * n_sensors + sensor)
    units = np.bincount(seen // n_sensors)
    anchors = np.flatnonzero(units >= CONSENSUS_UNITS)
    if not len(anchors):
        return empty, empty, np.zeros(0, dtype=bool)
    anchor_of = np.full(len(units), -1)
    anchor_of[anchors] = np.arange(len(anchors))
    member = anchor_of[labels] >= 0
    k_of = anchor_of[labels[member]]
    centre = group_means(k_of, xy[member], len(anchors))
    dist = np.linalg.norm(xy[:, None, :] - centre[None], axis=2)     # (N, K)
    # Per (anchor, sensor): the sensor's nearest detection and the next one's distance.
    i, k = np.nonzero(dist < radius + SEPARATION)
    d = dist[i, k]
    key = k * n_sensors + sensor[i]
    order = np.lexsort((d, key))
    i, k, d, key = i[order], k[order], d[order], key[order]
    first = np.ones(len(key), dtype=bool)
    first[1:] = key[1:] != key[:-1]
    second = np.full(len(key), np.inf)
    follows = np.flatnonzero(~first[1:]) + 1      # a second entry of its key
    follows = follows[first[follows - 1]]
    second[follows - 1] = d[follows]
    best, k, d, second = i[first], k[first], d[first], second[first]
    # Its own unit is not already in the group, it is clear of its unit's others and of
    # every other consensus.
    in_group = np.zeros(len(anchors) * n_sensors, dtype=bool)
    in_group[k_of * n_sensors + sensor[member]] = True
    nearest_other = np.sort(dist[best], axis=1)
    other = np.where(np.argmin(dist[best], axis=1) == k,
                     nearest_other[:, 1] if dist.shape[1] > 1 else np.inf, 0.0)
    gap = d + SEPARATION
    take = ((d < radius) & (second >= gap) & (other >= gap)
            & ~in_group[k * n_sensors + sensor[best]])
    best, k, d = best[take], k[take], d[take]
    if not len(best):
        return empty, empty, np.zeros(0, dtype=bool)
    # Tight: as near the centre as the members' own scatter allows. Were it that person's,
    # the outsider's d^2 / (1 + 1/n) over the members' sum of squares / (n - 1) would be
    # F(2, 2n - 2). A tight consensus and a far outsider is a unit off, or the hidden
    # neighbour (two people side by side, each hidden from the other's units), not noise.
    sizes = np.bincount(k_of, minlength=len(anchors))
    spread = np.bincount(k_of, np.sum((xy[member] - centre[k_of]) ** 2, axis=1),
                         minlength=len(anchors))
    n = sizes[k]
    ratio = (d ** 2 / (1.0 + 1.0 / n)) / np.maximum(spread[k] / (n - 1), 1e-12)
    tight = ratio < fdtri(2.0, 2.0 * (n - 1), CONSENSUS_LEVEL)
    members = np.flatnonzero(member)
    by_anchor = members[np.argsort(k_of, kind="stable")]
    starts = np.cumsum(sizes) - sizes
    repeat = sizes[k]
    out_i = np.repeat(best, repeat)
    offsets = np.arange(repeat.sum()) - np.repeat(np.cumsum(repeat) - repeat, repeat)
    out_j = by_anchor[np.repeat(starts[k], repeat) + offsets]
    return out_i, out_j, np.repeat(tight, repeat)


__all__ = ["ISOLATION_RADIUS", "NearestBySensor", "OffsetEstimator", "VelocityMemory",
           "consensus_pairs", "unambiguous"]
