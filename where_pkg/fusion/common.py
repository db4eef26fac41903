"""Pieces every fusion rule shares: canonical order, keep-the-biggest-ROI, groups and pairs."""
from __future__ import annotations

import functools

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree
from scipy.spatial.distance import pdist


def sorted_by_rank(indices: np.ndarray, rank: np.ndarray) -> np.ndarray:
    """``indices`` reordered by canonical rank."""
    return indices[np.argsort(rank[indices], kind="stable")]


def owners_from_labels(labels: np.ndarray, order: np.ndarray) -> np.ndarray:
    """For group labels (N,), the index of each group's first member in the canonical
    ``order``, per detection: the one the paper keeps, the biggest ROI."""
    first: dict[int, int] = {}
    label_list = labels.tolist()
    for index in order.tolist():
        first.setdefault(label_list[index], index)
    return np.array([first[label] for label in label_list], dtype=np.intp)


def group_means(labels: np.ndarray, points: np.ndarray, groups: int) -> np.ndarray:
    """(groups, D) the mean of each group's points (N, D) by label (0 for an empty one)."""
    count = np.bincount(labels, minlength=groups)
    sums = np.stack([np.bincount(labels, points[:, k], minlength=groups)
                     for k in range(points.shape[1])], axis=1)
    return sums / np.maximum(count, 1)[:, None]


def group_maxima(labels: np.ndarray, values: np.ndarray, groups: int) -> np.ndarray:
    """(groups, ...) the largest of each group's rows of ``values`` (N, ...) by label, and
    not below 0 (0 for an empty group): one sort and a reduce, where ``np.maximum.at`` is
    slow on the rows of a large frame."""
    out = np.zeros((groups,) + values.shape[1:])
    if not len(labels):
        return out
    order = np.argsort(labels, kind="stable")
    starts = np.flatnonzero(np.r_[True, np.diff(labels[order]) > 0])
    out[labels[order[starts]]] = np.maximum(np.maximum.reduceat(values[order], starts, axis=0),
                                            0.0)
    return out


def units_in_groups(labels: np.ndarray, sensor: np.ndarray, groups: int,
                    n_units: int) -> np.ndarray:
    """(groups, n_units) whether each group (by label) holds a report of each unit."""
    units = np.zeros((groups, n_units), dtype=bool)
    units[labels, sensor] = True
    return units


#: Below this many points a dense distance matrix beats building a k-d tree.
DENSE_LIMIT = 64
#: Up to this many edges, components are found by a Python union-find.
SMALL_EDGE_COUNT = 64


def close_pairs(points: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Index pairs (i < j) of points at most ``radius`` apart, and their distances.

    Dense for small frames (k-d tree set-up costs more than it saves there), a k-d tree
    above, so large frames stay near-linear.
    """
    n = len(points)
    if n <= DENSE_LIMIT:
        dist = pdist(points)
        close = np.flatnonzero(dist <= radius)
        upper_i, upper_j = _upper_pairs(n)
        return upper_i[close], upper_j[close], dist[close]
    pairs = cKDTree(points).query_pairs(radius, output_type="ndarray")
    i, j = pairs[:, 0], pairs[:, 1]
    return i, j, np.linalg.norm(points[i] - points[j], axis=1)


@functools.lru_cache(maxsize=DENSE_LIMIT + 1)
def _upper_pairs(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Row and column of each entry of a condensed (pdist) distance vector."""
    return np.triu_indices(n, 1)


def component_labels(n: int, i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """Connected-component label of each of n nodes, given undirected edges (i, j)."""
    if len(i) <= SMALL_EDGE_COUNT:
        # Union-find in plain Python: for a handful of edges it beats scipy's sparse set-up.
        parent = list(range(n))

        def root(a):
            while parent[a] != a:
                parent[a] = parent[parent[a]]
                a = parent[a]
            return a

        for a, b in zip(i.tolist(), j.tolist()):
            ra, rb = root(a), root(b)
            if ra != rb:
                parent[max(ra, rb)] = min(ra, rb)
        return np.array([root(a) for a in range(n)], dtype=np.intp)
    graph = coo_matrix((np.ones(len(i)), (i, j)), shape=(n, n))
    return connected_components(graph, directed=False)[1]
