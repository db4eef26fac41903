"""``where``'s per-pair and per-(point, unit) arithmetic as compiled loops (numba).

Imported only through kernels.py, which falls back to the numpy code beside each caller
(the reference) when numba is missing or WHERE_KERNELS=numpy. Each loop does what its
numpy twin does, operation for operation, so the two agree to rounding
(test/test_kernels.py). No fastmath: it would reorder the sums and the two would differ.

Each kernel has one signature, given here, with arrays of any layout (a view such as
``position[:, :2]`` or a copy alike): numba compiles it, or loads it from its cache, when
this module is imported (WhereRule's construction), never in the middle of a stream, where
a new compilation would hold up a frame for a quarter of a second or more.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit
from numba.core.types import boolean, float64, int64

SQRT2 = math.sqrt(2.0)
#: Argument types: any-layout float and index arrays, bool matrices.
F1, F2, I1, B2 = float64[:], float64[:, :], int64[:], boolean[:, :]


@njit(cache=True, inline="always")
def _ndtr(x):
    return 0.5 * math.erfc(-x / SQRT2)


@njit(cache=True, inline="always")
def _log_probability(p, least):
    return math.log(max(p, least))


@njit(cache=True)
def _probability_one(s, px, py, pz, sigma, frustum, t_sigma, r_sigma, margin, vertical):
    """SensorViews.probability for one point and one sensor (``frustum``: SensorViews.packed)."""
    f = frustum[s]
    rx, ry, rz = px - f[0], py - f[1], pz - f[2]
    x = abs(f[3] * rx + f[4] * ry + f[5] * rz)
    z = f[9] * rx + f[10] * ry + f[11] * rz
    rng = math.sqrt(rx ** 2 + ry ** 2)
    spread = math.sqrt(sigma ** 2 + t_sigma ** 2 + (r_sigma * rng) ** 2)
    side = (f[12] * z - x) * f[13]
    p = (_ndtr((side + margin) / spread)
         * _ndtr((z - f[16] + margin) / spread)
         * _ndtr((f[17] - z + margin) / spread))
    if vertical:
        y = abs(f[6] * rx + f[7] * ry + f[8] * rz)
        up = (f[14] * z - y) * f[15]
        p = p * _ndtr((up + margin) / spread)
    return p


@njit(float64[:](F2, I1, F1, F2, float64, float64, float64, boolean), cache=True)
def view_probability(points, sensors, sigma, frustum, t_sigma, r_sigma, margin, vertical):
    out = np.empty(len(sensors))
    for k in range(len(sensors)):
        out[k] = _probability_one(sensors[k], points[k, 0], points[k, 1], points[k, 2],
                                  sigma[k], frustum, t_sigma, r_sigma, margin, vertical)
    return out


@njit(cache=True)
def _view_evidence_one(a, b, position, cov, sensor, frustum, t_sigma, r_sigma, margin, least):
    sa, sb = sensor[a], sensor[b]
    var_i = 0.5 * (cov[0, a] + cov[2, a])
    var_j = 0.5 * (cov[0, b] + cov[2, b])
    w = var_j / (var_i + var_j)
    fx = position[a, 0] * w + position[b, 0] * (1.0 - w)
    fy = position[a, 1] * w + position[b, 1] * (1.0 - w)
    fz = position[a, 2] * w + position[b, 2] * (1.0 - w)
    fused_sigma = math.sqrt(var_i * var_j / (var_i + var_j))
    fused_a = _probability_one(sa, fx, fy, fz, fused_sigma, frustum, t_sigma, r_sigma,
                               margin, False)
    fused_b = _probability_one(sb, fx, fy, fz, fused_sigma, frustum, t_sigma, r_sigma,
                               margin, False)
    own_a = _probability_one(sa, position[a, 0], position[a, 1], position[a, 2],
                             math.sqrt(var_i), frustum, t_sigma, r_sigma, margin, False)
    own_b = _probability_one(sb, position[b, 0], position[b, 1], position[b, 2],
                             math.sqrt(var_j), frustum, t_sigma, r_sigma, margin, False)
    both = (_log_probability(fused_a, least) + _log_probability(fused_b, least)
            - _log_probability(own_a, least) - _log_probability(own_b, least))
    return 2.0 * min(both, 0.0)


@njit(float64[:](I1, I1, F2, F2, I1, F2, float64, float64, float64, float64), cache=True)
def view_evidence(i, j, position, cov, sensor, frustum, t_sigma, r_sigma, margin, least):
    out = np.empty(len(i))
    for k in range(len(i)):
        out[k] = _view_evidence_one(i[k], j[k], position, cov, sensor, frustum, t_sigma,
                                    r_sigma, margin, least)
    return out


@njit(cache=True)
def _buckets(keys, n_keys):
    """(start, members): the indices of ``keys`` (each in 0 .. n_keys - 1) sorted by key, in
    index order within a key (a counting sort); key k's are members[start[k]:start[k + 1]]."""
    start = np.zeros(n_keys + 1, dtype=np.intp)
    for index in range(len(keys)):
        start[keys[index] + 1] += 1
    for key in range(n_keys):
        start[key + 1] += start[key]
    slot = start[:-1].copy()
    members = np.empty(len(keys), dtype=np.intp)
    for index in range(len(keys)):
        members[slot[keys[index]]] = index
        slot[keys[index]] += 1
    return start, members


@njit(float64[:](F2, I1, F2, F2, I1, float64), cache=True)
def clearance(points, sensors, sensor_xy, xy, sensor_of, depth):
    count, listed = _buckets(sensor_of, len(sensor_xy))    # each sensor's detections
    out = np.full(len(sensors), np.inf)
    for k in range(len(sensors)):
        s = sensors[k]
        ox, oy = sensor_xy[s, 0], sensor_xy[s, 1]
        sx, sy = points[k, 0] - ox, points[k, 1] - oy
        reach = max(math.sqrt(sx * sx + sy * sy), 1e-9)
        ux, uy = sx / reach, sy / reach
        best = np.inf
        for m in range(count[s], count[s + 1]):
            d = listed[m]
            rx, ry = xy[d, 0] - ox, xy[d, 1] - oy
            along = rx * ux + ry * uy
            if along > 0.0 and along < reach - depth:
                best = min(best, abs(rx * uy - ry * ux))
        out[k] = best
    return out


@njit(cache=True, inline="always")
def _logaddexp(x, y):
    """numpy's logaddexp, step for step."""
    if x == y:
        return x + math.log(2.0)
    tmp = x - y
    if tmp > 0:
        return x + math.log1p(math.exp(-tmp))
    if tmp <= 0:
        return y + math.log1p(math.exp(tmp))
    return tmp


@njit(cache=True)
def _robust_d2_one(a, b, xy, cov, sensor, inflation, tail_share, tail_variance):
    sa, sb = sensor[a], sensor[b]
    dx, dy = xy[a, 0] - xy[b, 0], xy[a, 1] - xy[b, 1]
    widen = inflation[sa, sb]
    sxx = (cov[0, a] + cov[0, b]) * widen
    sxy = (cov[1, a] + cov[1, b]) * widen
    syy = (cov[2, a] + cov[2, b]) * widen
    det = sxx * syy - sxy * sxy
    core = (syy * dx * dx - 2.0 * sxy * dx * dy + sxx * dy * dy) / det
    share = 1.0 - (1.0 - tail_share[sa]) * (1.0 - tail_share[sb])
    wide = tail_variance[sa] + tail_variance[sb] + 0.5 * (sxx + syy)
    log_tail = (math.log(share) + 0.5 * math.log(det) - math.log(wide)
                - 0.5 * (dx ** 2 + dy ** 2) / wide)
    return -2.0 * _logaddexp(math.log1p(-share) - 0.5 * core, log_tail)


@njit(float64[:](I1, I1, F2, F2, I1, F2, F1, F1), cache=True)
def robust_d2(i, j, xy, cov, sensor, inflation, tail_share, tail_variance):
    out = np.empty(len(i))
    for k in range(len(i)):
        out[k] = _robust_d2_one(i[k], j[k], xy, cov, sensor, inflation, tail_share,
                                tail_variance)
    return out


@njit(cache=True)
def _remembered(keys, values, key):
    """The strength stored under ``key`` in sorted ``keys`` (0 when absent)."""
    at = np.searchsorted(keys, key)
    if at < len(keys) and keys[at] == key:
        return values[at]
    return 0.0


@njit((I1, I1, I1, F2, F2, I1, F2, F1, F1, I1, F1, float64, B2, F1, float64, F2, float64,
       float64, float64, float64), cache=True)
def groups_apart(a, b, labels, position, cov, sensor, inflation, tail_share, tail_variance,
                 memory_keys, memory_values, credit_scale, units, miss, gate, frustum,
                 t_sigma, r_sigma, margin, least):
    """WhereRule._groups_apart from its group pairs (a, b) on: (hope, cost) per pair."""
    n, pairs = len(labels), len(a)
    groups = units.shape[0]
    start, members = _buckets(labels, groups)      # each group's members, in index order
    # The groups' fused positions, in information form, over their members in index order.
    info = np.zeros((groups, 3))
    vec = np.zeros((groups, 2))
    for k in range(n):
        g = labels[k]
        sxx, sxy, syy = cov[0, k], cov[1, k], cov[2, k]
        det = sxx * syy - sxy * sxy
        ixx, ixy, iyy = syy / det, -sxy / det, sxx / det
        info[g, 0] += ixx
        info[g, 1] += ixy
        info[g, 2] += iyy
        vec[g, 0] += ixx * position[k, 0] + ixy * position[k, 1]
        vec[g, 1] += ixy * position[k, 0] + iyy * position[k, 1]
    xy = position[:, :2]
    hope = np.zeros(pairs, dtype=np.bool_)
    cost = np.zeros(pairs)
    for p in range(pairs):
        g, h = a[p], b[p]
        worst, credit, widen = -np.inf, 0.0, 1.0
        for u in range(start[g], start[g + 1]):
            for v in range(start[h], start[h + 1]):
                i, j = min(members[u], members[v]), max(members[u], members[v])
                worst = max(worst, _robust_d2_one(i, j, xy, cov, sensor, inflation,
                                                  tail_share, tail_variance))
                credit = max(credit, _remembered(memory_keys, memory_values, i * n + j)
                             * credit_scale)
                widen = max(widen, inflation[sensor[i], sensor[j]])
        mean = np.empty((2, 2))
        total = np.zeros(3)
        for side, group in enumerate((g, h)):
            ixx, ixy, iyy = info[group, 0], info[group, 1], info[group, 2]
            det = ixx * iyy - ixy * ixy
            cxx, cxy, cyy = iyy / det, -ixy / det, ixx / det
            mean[side, 0] = cxx * vec[group, 0] + cxy * vec[group, 1]
            mean[side, 1] = cxy * vec[group, 0] + cyy * vec[group, 1]
            total[0] += cxx
            total[1] += cxy
            total[2] += cyy
        dx, dy = mean[0, 0] - mean[1, 0], mean[0, 1] - mean[1, 1]
        sxx, sxy, syy = total[0], total[1], total[2]
        d2 = (syy * dx * dx - 2.0 * sxy * dx * dy + sxx * dy * dy) / (sxx * syy - sxy * sxy)
        fused = min(d2 / widen, worst)
        most = 0.0
        for k in range(units.shape[1]):
            if units[g, k] or units[h, k]:
                most += miss[k]
        if not fused - credit < gate + most:
            continue
        hope[p] = True
        evidence = 0.0
        for u in range(start[g], start[g + 1]):
            for v in range(start[h], start[h + 1]):
                i, j = min(members[u], members[v]), max(members[u], members[v])
                evidence = min(evidence, _view_evidence_one(
                    i, j, position, cov, sensor, frustum, t_sigma, r_sigma, margin, least))
        cost[p] = fused - credit - evidence
    return hope, cost


@njit((F2, F2, float64), cache=True)
def within_reach(points, sensor_xy, reach):
    """(point, unit) pairs with the point at most ``reach`` from the unit on the floor, in
    point then unit order (ExistenceModel._within_reach)."""
    m, s = len(points), len(sensor_xy)
    near = np.zeros((m, s), dtype=np.bool_)
    total = 0
    for k in range(m):
        for u in range(s):
            dx, dy = points[k, 0] - sensor_xy[u, 0], points[k, 1] - sensor_xy[u, 1]
            if math.sqrt(dx ** 2 + dy ** 2) <= reach:
                near[k, u] = True
                total += 1
    at = np.empty(total, dtype=np.intp)
    units = np.empty(total, dtype=np.intp)
    t = 0
    for k in range(m):
        for u in range(s):
            if near[k, u]:
                at[t], units[t] = k, u
                t += 1
    return at, units
