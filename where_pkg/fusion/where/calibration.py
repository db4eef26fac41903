"""Learning each sensor's systematic error from the stream: which pairs teach, and the offsets.

Calibration error is not noise: a sensor that is 15 cm or 1.5 degrees off is off in every
frame, and a yaw error moves what it sees by more the farther it is. A unit that reports the
near surface of a body rather than its centre is off along its rays, in every frame too.
"""
from __future__ import annotations

import numpy as np

from .options import ISOLATION_RADIUS

#: Any other detection of a learning pair's sensors near it lies this much farther, metres.
SEPARATION = 0.3
#: Fewest units whose detections make a group a consensus (see consensus_pairs).
CONSENSUS_UNITS = 3


class OffsetEstimator:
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

    RESOLVE_EVERY = 30    # frames between solutions
    RESOLVE_EARLY = 5     # ... during the first WARM_UP frames
    ROBUST_M = 0.2        # least residual at which a pair counts half, metres
    WARM_UP = 300
    #: The scale of one pair's residual, metres: the prior of an unknown with sigma s is
    #: worth (RESIDUAL_M / s)^2 pairs, and the posterior covariance is RESIDUAL_M^2 times
    #: the inverse of the normal matrix.
    RESIDUAL_M = 0.1
    #: Prior sigma of a unit's lag, frames.
    LAG_SIGMA = 3.0
    UNKNOWNS = 5          # shift x, shift y, turn, bias along the ray, lag
    POSTERIOR_FLOOR = 0.25
    #: Sigmas of the ridge the corrections are solved with: shift (m), turn (rad), bias
    #: (m), lag (frames).
    LEARN_SIGMA = (0.1, 0.1, 0.03, 0.1, 1.5)

    def __init__(self, sensor_xy: np.ndarray, window: int, min_pairs: int,
                 translation: float = 0.05, rotation_rad: float = 0.0175,
                 bias_sigma: np.ndarray | float = 0.03):
        n = len(sensor_xy)
        k = self.UNKNOWNS
        self.sensor_xy, self.min_pairs = sensor_xy, min_pairs
        self.fade = 1.0 - 1.0 / window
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
        self.frames = self.folded = 0
        self.pending: list[tuple] = []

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
            va: np.ndarray, vb: np.ndarray) -> bool:
        """Keep the pairs (sensor a[k] saw pa[k] moving va[k], sensor b[k] saw pb[k] moving
        vb[k]) of one frame; they are folded in at the next solution (so a frame costs next
        to nothing). True when the corrections were solved anew."""
        if len(a):
            self.pending.append((self.frames, a, b, pa, pb, va, vb))
        self.frames += 1
        # Often while the first corrections build up, then at the steady pace.
        every = self.RESOLVE_EVERY if self.frames > self.WARM_UP else self.RESOLVE_EARLY
        if self.frames % every:
            return False
        self._fold()
        self._solve()
        return True

    def _fold(self) -> None:
        """Fade the accumulated equations by the frames gone by, add the pending pairs."""
        self.normal *= self.fade ** (self.frames - self.folded)
        self.rhs *= self.fade ** (self.frames - self.folded)
        self.folded = self.frames
        if not self.pending:
            return
        frame, a, b, pa, pb, va, vb = (np.concatenate(v) for v in zip(*[
            (np.full(len(x[1]), x[0]), *x[1:]) for x in self.pending]))
        self.pending.clear()
        # Robust: a pair that the current corrections leave much farther apart than its
        # sensors' other pairs is most likely two people (one seen by each unit only), and
        # weighs little (Cauchy weight).
        residual = self.correct(pa, a, va) - self.correct(pb, b, vb)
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
        k = self.UNKNOWNS
        rows = np.concatenate([self._jacobian(pa, a, va), -self._jacobian(pb, b, vb)], axis=2)
        rows *= np.sqrt(weight)[:, None, None]
        target = (pb - pa) * np.sqrt(weight)[:, None]
        index = np.concatenate([k * a[:, None] + np.arange(k), k * b[:, None] + np.arange(k)],
                               axis=1)
        np.add.at(self.normal, (index[:, :, None], index[:, None, :]),
                  np.einsum("kri,krj->kij", rows, rows))
        np.add.at(self.rhs, index, np.einsum("kri,kr->ki", rows, target))
        np.add.at(self.pairs, np.concatenate([a, b]), 1)

    def _solve(self) -> None:
        n, k = len(self.sensor_xy), self.UNKNOWNS
        trusted = self.trusted[:, None]
        solution = np.linalg.solve(self.normal + np.diag(self.ridge), self.rhs)
        self.solution = np.where(trusted, solution.reshape(n, k), 0.0)
        inverse = np.linalg.inv(self.normal + np.diag(self.prior))
        blocks = self.RESIDUAL_M ** 2 * np.stack([inverse[k * s:k * s + k, k * s:k * s + k]
                                                  for s in range(n)])
        # Never surer than POSTERIOR_FLOOR of the prior's variance, unknown by unknown: the
        # model (a shift, a turn, a bias, a lag) can fit what is not calibration, and some
        # of its combinations are seen by no pair (facing units on a line), and would then
        # be confidently wrong.
        prior = np.diagonal(self.prior_posterior, axis1=1, axis2=2)
        short = np.maximum(self.POSTERIOR_FLOOR * prior
                           - np.diagonal(blocks, axis1=1, axis2=2), 0.0)
        blocks = blocks + short[:, :, None] * np.eye(k)[None]
        self.posterior = np.where(trusted[:, :, None], blocks, self.prior_posterior)


class VelocityMemory:
    """Each unit track's floor velocity, metres a frame, from its own earlier positions: the
    mean over up to SPAN frames before this one (a frame's noise would swamp a walker's
    2-5 cm a frame, and a velocity that held this frame's own error would let a lag smooth
    the noise instead of finding a lag)."""

    SPAN = 10
    LEAST_SPAN = 4

    def __init__(self):
        self.history: dict[tuple, list[tuple[int, np.ndarray]]] = {}
        self.frame = 0

    def update(self, keys: list[tuple], xy: np.ndarray) -> np.ndarray:
        """(N, 2) velocity of each detection's track (0 where too short), then this frame's
        positions are added."""
        self.frame += 1
        out = np.zeros((len(keys), 2))
        for k, key in enumerate(keys):
            track = self.history.setdefault(key, [])
            if track and self.frame - track[-1][0] > 2:
                track.clear()
            if track:
                span = track[-1][0] - track[0][0]
                if span >= self.LEAST_SPAN:
                    out[k] = (track[-1][1] - track[0][1]) / span
            track.append((self.frame, xy[k].copy()))
            if len(track) > self.SPAN + 1:
                del track[0]
        if self.frame % 30 == 0:
            stale = [key for key, track in self.history.items()
                     if self.frame - track[-1][0] > 2]
            for key in stale:
                del self.history[key]
        return out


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
                    radius: float) -> tuple[np.ndarray, np.ndarray]:
    """Pairs (i, j) to learn from in a dense crowd, where few pairs are lone.

    A group that CONSENSUS_UNITS or more units agree on fixes where that person is. A
    detection of another unit near that consensus, within ``radius``, the nearest of its
    unit's detections with every other one of them SEPARATION farther, and with no other
    consensus as near, saw that person, however far off its sensor is: it is a pair with
    each member. (The members' pairs with each other are not used: the gate chose them,
    and with units whose frames lag others' they taught the offsets the lag.)
    """
    n = len(labels)
    empty = np.zeros(0, dtype=np.intp)
    count = np.bincount(labels, minlength=n)
    anchors = [g for g in np.flatnonzero(count >= CONSENSUS_UNITS)
               if len(np.unique(sensor[labels == g])) >= CONSENSUS_UNITS]
    if not anchors:
        return empty, empty
    members = [np.flatnonzero(labels == g) for g in anchors]
    centre = np.stack([xy[m].mean(axis=0) for m in members])
    dist = np.linalg.norm(xy[:, None, :] - centre[None], axis=2)     # (N, K)
    out_i, out_j = [empty], [empty]
    for k, group in enumerate(members):
        for s in np.setdiff1d(np.unique(sensor[dist[:, k] < radius]), sensor[group]):
            theirs = np.flatnonzero(sensor == s)
            near = dist[theirs, k]
            order = np.argsort(near)
            best, gap = theirs[order[0]], near[order[0]] + SEPARATION
            second = near[order[1]] if len(order) > 1 else np.inf
            others = np.delete(dist[best], k)
            if second >= gap and (not len(others) or others.min() >= gap):
                out_i.append(np.full(len(group), best))
                out_j.append(group)
    return np.concatenate(out_i), np.concatenate(out_j)


__all__ = ["ISOLATION_RADIUS", "NearestBySensor", "OffsetEstimator", "VelocityMemory",
           "consensus_pairs", "unambiguous"]
