"""One detection per sensor per person: compatible pairs grouped by a global assignment."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

#: Scale of the rank tie-break added to assignment costs (Mahalanobis^2 units).
TIE_BREAK = 1e-6


@dataclass
class Pairs:
    """Candidate pairs (i < j) of a frame that could be one person: the stream credit of
    each (association memory, >= 0) and the view evidence (visibility, absence and
    occlusion, either sign), both in Mahalanobis^2 units taken off its cost."""

    i: np.ndarray
    j: np.ndarray
    bonus: np.ndarray
    evidence: np.ndarray


def inverse2(cov: np.ndarray) -> np.ndarray:
    """Inverses of (..., 2, 2) matrices in closed form (np.linalg.inv is slow on tiny ones)."""
    a, b, c, d = cov[..., 0, 0], cov[..., 0, 1], cov[..., 1, 0], cov[..., 1, 1]
    det = a * d - b * c
    out = np.empty_like(cov)
    out[..., 0, 0], out[..., 0, 1] = d / det, -b / det
    out[..., 1, 0], out[..., 1, 1] = -c / det, a / det
    return out


def matrices(cov: np.ndarray) -> np.ndarray:
    """(N, 2, 2) symmetric matrices from their (3, N) entries (xx, xy, yy)."""
    out = np.empty((cov.shape[1], 2, 2))
    out[:, 0, 0], out[:, 1, 1] = cov[0], cov[2]
    out[:, 0, 1] = out[:, 1, 0] = cov[1]
    return out


def mahalanobis2(dx, dy, sxx, sxy, syy) -> np.ndarray:
    """(dx, dy) Sigma^-1 (dx, dy)^T for symmetric Sigma = [[sxx, sxy], [sxy, syy]], by the
    closed-form 2x2 inverse (arrays of any matching shape)."""
    return (syy * dx * dx - 2.0 * sxy * dx * dy + sxx * dy * dy) / (sxx * syy - sxy * sxy)


def chunks(members: np.ndarray, labels: np.ndarray, xy: np.ndarray, chunk_size: int):
    """The crowded components, packed into chunks of about ``chunk_size`` detections.

    Components never share a candidate pair, so they can be solved in any grouping;
    packing neighbours together (3 m floor cells) keeps few sensors per chunk.
    """
    by_label = members[np.argsort(labels[members], kind="stable")]
    if len(by_label) <= chunk_size:
        return [by_label]
    comps = np.split(by_label, np.flatnonzero(np.diff(labels[by_label])) + 1)
    cells = [tuple(np.floor(xy[c].mean(axis=0) / 3.0)) for c in comps]
    out, current, filled = [], [], 0
    for k in sorted(range(len(comps)), key=cells.__getitem__):
        if current and filled + len(comps[k]) > chunk_size:
            out.append(np.concatenate(current))
            current, filled = [], 0
        current.append(comps[k])
        filled += len(comps[k])
    out.append(np.concatenate(current))
    return out


def assign(idx, component, sensor_of, xy_all, cov_all, pairs: Pairs, n: int,
           global_rank: np.ndarray, inflation: np.ndarray, gate: float) -> np.ndarray:
    """Group one chunk's detections sensor by sensor (in each component the unit with the
    most reports first, then by id), each sensor by a global (Hungarian) assignment against
    the groups so far; returns a group label per detection.

    A detection may join a group when it is within the gate of the group's fused position
    (less the strongest stream credit and the weakest view evidence of its pairs with the
    members) and a compatible pair with every member. Components never mix, so step k
    takes the k-th sensor (in that order) of every component at once: a chunk needs as many
    steps as its most-seen component has sensors, not as the chunk has sensors.
    ``inflation`` (S, S): the factor on the covariance of a pair of units' detections; a
    detection and a group take the largest with the group's units.
    """
    n_sensors = len(inflation)
    m = len(idx)
    sensor, pts = sensor_of[idx], xy_all[idx]
    cov = matrices(cov_all[:, idx])
    info = inverse2(cov)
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
    evidence = np.zeros((m, m))
    evidence[li, lj] = evidence[lj, li] = pairs.evidence[inside]
    label = np.full(m, -1, dtype=np.intp)
    # Group state, preallocated: information form, who is compatible with every member,
    # stream credit, view evidence.
    g_info = np.zeros((m, 2, 2))
    g_vec = np.zeros((m, 2))
    g_compatible = np.zeros((m, m), dtype=bool)
    g_bonus = np.zeros((m, m))
    g_evidence = np.zeros((m, m))
    g_rank = np.zeros(m)
    g_units = np.zeros((m, n_sensors), dtype=bool)
    rank = global_rank[idx]
    count = 0
    codes, which, reports = np.unique(component * n_sensors + sensor, return_inverse=True,
                                      return_counts=True)
    comp_of_code = codes // n_sensors
    # Within a component, the unit with the most reports goes first: it tells the most
    # people apart, and the groups it seeds are what the others join (in id order, two units
    # that each saw one of two close people paired first, and the unit that saw both was
    # left with two lone reports).
    order = np.lexsort((codes % n_sensors, -reports, comp_of_code))
    turn = np.empty(len(codes), dtype=np.intp)
    turn[order] = np.arange(len(codes))
    first_of_comp = np.searchsorted(comp_of_code, comp_of_code)
    step = (turn - first_of_comp)[which]
    by_step = np.argsort(step, kind="stable")
    for rows in np.split(by_step, np.flatnonzero(np.diff(step[by_step])) + 1):
        if count:
            feasible = g_compatible[:count, rows].T
            if feasible.any():
                g_cov = inverse2(g_info[:count])
                g_mean = np.einsum("gij,gj->gi", g_cov, g_vec[:count])
                delta = pts[rows][:, None, :] - g_mean[None]
                total = cov[rows][:, None] + g_cov[None]
                widen = np.max(np.where(g_units[None, :count, :],
                                        inflation[sensor[rows]][:, None, :], 1.0), axis=2)
                d2 = (mahalanobis2(delta[..., 0], delta[..., 1], total[..., 0, 0],
                                   total[..., 0, 1], total[..., 1, 1]) / widen
                      - g_bonus[:count, rows].T - g_evidence[:count, rows].T)
                feasible &= d2 < gate
                # A tiny cost by canonical rank makes ties (identical detections) break
                # the same way whatever else shares the chunk.
                tie = (TIE_BREAK / n ** 2) * np.outer(rank[rows] + 1, g_rank[:count] + 1)
                r, c = linear_sum_assignment(np.where(feasible, d2 + tie, gate))
                keep = feasible[r, c]
                r, c = rows[r[keep]], c[keep]
                label[r] = c
                g_info[c] += info[r]
                g_vec[c] += info_vec[r]
                g_compatible[c] &= compatible[r]
                g_bonus[c] = np.maximum(g_bonus[c], bonus[r])
                g_evidence[c] = np.minimum(g_evidence[c], evidence[r])
                g_units[c, sensor[r]] = True
        new = rows[label[rows] < 0]
        end = count + len(new)
        label[new] = np.arange(count, end)
        g_rank[count:end] = rank[new]
        g_info[count:end] = info[new]
        g_vec[count:end] = info_vec[new]
        g_compatible[count:end] = compatible[new]
        g_bonus[count:end] = bonus[new]
        g_evidence[count:end] = evidence[new]
        g_units[np.arange(count, end), sensor[new]] = True
        count = end
    return label
