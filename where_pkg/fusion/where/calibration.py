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
    """Each sensor's systematic floor-plane error: a shift, a small turn about the sensor and
    a bias along its rays (reports nearer or farther than the body centre).

    Pairs of detections of two sensors that are surely one person should coincide once
    corrected: p_a + c_a + t_a J d_a + b_a u_a = p_b + c_b + t_b J d_b + b_b u_b, with c a
    shift, t a small turn, J the 90-degree rotation, d = p - s the ray from the sensor s and
    u = d / |d|. These equations are accumulated (least squares, fading over ``window``
    frames) and solved every RESOLVE_EVERY frames, every unknown pulled towards zero so that
    what no pair constrains stays as calibrated and declared.
    """

    RESOLVE_EVERY = 30    # frames between solutions
    RESOLVE_EARLY = 10    # ... during the first WARM_UP frames
    ROBUST_M = 0.2        # least residual at which a pair counts half, metres
    WARM_UP = 300
    PRIOR_WEIGHT = 5.0    # pull of each correction towards 0, in pairs' worth
    LEVER_M = 3.0         # a turn is weighed in the prior as the shift it makes this far out
    UNKNOWNS = 4          # shift x, shift y, turn, bias along the ray

    def __init__(self, sensor_xy: np.ndarray, window: int, min_pairs: int):
        n = len(sensor_xy)
        k = self.UNKNOWNS
        self.sensor_xy, self.min_pairs = sensor_xy, min_pairs
        self.fade = 1.0 - 1.0 / window
        self.normal = np.zeros((k * n, k * n))
        self.rhs = np.zeros(k * n)
        self.pairs = np.zeros(n)          # pairs each sensor took part in
        self.shift = np.zeros((n, 2))
        self.turn = np.zeros(n)
        self.bias = np.zeros(n)
        self.frames = self.folded = 0
        self.pending: list[tuple] = []

    @property
    def trusted(self) -> np.ndarray:
        """(S,) whether each sensor took part in enough pairs to be corrected."""
        return self.pairs >= self.min_pairs

    def correct(self, xy: np.ndarray, sensor: np.ndarray) -> np.ndarray:
        """Floor points (N, 2) of detections of ``sensor`` (N,) with the corrections."""
        d = xy - self.sensor_xy[sensor]
        turn = self.turn[sensor]
        unit = d / np.maximum(np.linalg.norm(d, axis=1), 0.1)[:, None]
        return (xy + self.shift[sensor] + np.stack([-turn * d[:, 1], turn * d[:, 0]], axis=1)
                + self.bias[sensor][:, None] * unit)

    def add(self, a: np.ndarray, b: np.ndarray, pa: np.ndarray, pb: np.ndarray) -> bool:
        """Keep the pairs (sensor a[k] saw pa[k], sensor b[k] saw pb[k]) of one frame; they
        are folded in at the next solution (so a frame costs next to nothing). True when
        the corrections were solved anew."""
        if len(a):
            self.pending.append((self.frames, a, b, pa, pb))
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
        ua = da / np.maximum(np.linalg.norm(da, axis=1), 0.1)[:, None]
        ub = db / np.maximum(np.linalg.norm(db, axis=1), 0.1)[:, None]
        k = self.UNKNOWNS
        rows = np.zeros((len(a), 2, 2 * k))  # c_a (x, y), t_a, b_a, c_b (x, y), t_b, b_b
        rows[:, 0, 0], rows[:, 0, 2], rows[:, 0, 3] = 1, -da[:, 1], ua[:, 0]
        rows[:, 1, 1], rows[:, 1, 2], rows[:, 1, 3] = 1, da[:, 0], ua[:, 1]
        rows[:, 0, 4], rows[:, 0, 6], rows[:, 0, 7] = -1, db[:, 1], -ub[:, 0]
        rows[:, 1, 5], rows[:, 1, 6], rows[:, 1, 7] = -1, -db[:, 0], -ub[:, 1]
        rows *= np.sqrt(weight)[:, None, None]
        target = (pb - pa) * np.sqrt(weight)[:, None]
        index = np.concatenate([k * a[:, None] + np.arange(k), k * b[:, None] + np.arange(k)],
                               axis=1)
        np.add.at(self.normal, (index[:, :, None], index[:, None, :]),
                  np.einsum("kri,krj->kij", rows, rows))
        np.add.at(self.rhs, index, np.einsum("kri,kr->ki", rows, target))
        np.add.at(self.pairs, np.concatenate([a, b]), 1)

    def _solve(self) -> None:
        n = len(self.sensor_xy)
        w = self.PRIOR_WEIGHT
        prior = np.tile([w, w, w * self.LEVER_M ** 2, w], n)
        solution = np.linalg.solve(self.normal + np.diag(prior), self.rhs).reshape(n, -1)
        trusted = self.trusted[:, None]
        self.shift = np.where(trusted, solution[:, :2], 0.0)
        self.turn = np.where(trusted[:, 0], solution[:, 2], 0.0)
        self.bias = np.where(trusted[:, 0], solution[:, 3], 0.0)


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


__all__ = ["ISOLATION_RADIUS", "NearestBySensor", "OffsetEstimator", "consensus_pairs",
           "unambiguous"]
