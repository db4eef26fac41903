"""Foreground points into people: an occupancy and top-height grid on the floor plane, its
connected groups, and a group with several head peaks split between them (step 3 of
detector.py); the points of each piece, grouped for the measurement."""
from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from scipy import ndimage

if TYPE_CHECKING:
    from .detector_config import DetectorConfig

#: 8-connectivity on the floor grid.
_CONNECT8 = np.ones((3, 3), dtype=bool)
#: Body height fractions of the band whose points give the torso's axis and front surface.
TORSO_BAND = (0.35, 0.75)
#: Fewest points of a torso band that still give its centre (else the whole piece does).
MIN_BAND_POINTS = 10


class Pieces(NamedTuple):
    """A frame's foreground points that belong to candidate people, grouped by piece."""

    flat: np.ndarray     # working-grid pixel index
    surface: np.ndarray  # visible surface each stands for, m^2
    h: np.ndarray        # height over the floor, m
    a: np.ndarray        # floor coordinates (across, along), m
    b: np.ndarray
    seg: np.ndarray      # piece of each point, 0..n-1, ascending
    starts: np.ndarray   # (n,) first point of each piece

    @property
    def count(self) -> np.ndarray:
        """(n,) points per piece."""
        return np.diff(np.append(self.starts, len(self.seg)))

    def total(self, values: np.ndarray) -> np.ndarray:
        """(n,) sum of per-point values over each piece (pieces are contiguous runs)."""
        return np.add.reduceat(values, self.starts, dtype=np.float64)

    def band(self, height: np.ndarray, mask: np.ndarray | None = None) -> np.ndarray:
        """(N,) the points of each piece's torso band (body heights (n,) given), within
        ``mask``; a piece whose band holds few points keeps all its masked points."""
        hs = height[self.seg]
        band = (self.h >= TORSO_BAND[0] * hs) & (self.h <= TORSO_BAND[1] * hs)
        if mask is not None:
            band &= mask
        few = (self.total(band) < MIN_BAND_POINTS)[self.seg]
        return np.where(few, True if mask is None else mask, band)

    def mean(self, values: np.ndarray, mask: np.ndarray) -> np.ndarray:
        """(n,) mean of per-point values over each piece's points in ``mask`` (0 if none)."""
        return self.total(values * mask) / np.maximum(self.total(mask), 1)


#: Least share of two peaks' distance that must lie across the sensor's view for the lower
#: to be judged a raised hand (see PieceGrid._raised_hand).
HAND_ACROSS = 0.7
#: How far below the top of a head its shoulders are at most, and how far below them a body
#: reaches at least in the same floor cells (its chest), metres: together the depth of body
#: that a head has under it and a raised hand has not.
SHOULDER_DROP = 0.45
BODY_BELOW = 0.4
#: A raised hand's peak lies within HAND_NEAR_HEAD of its head's top (waving, or raised
#: out to the side), or higher only within OVER_HEAD_REACH of it (raised over the
#: shoulder), metres: a lower peak beside a head is a shorter person, a higher one farther
#: out a taller one.
HAND_NEAR_HEAD, OVER_HEAD_REACH = 0.1, 0.45
#: Most visible surface a raised hand and its forearm show in the 25 cm square round the
#: hand's peak, m^2 (a head and its shoulders show more).
HAND_SURFACE = 0.05
#: How far in front of a head (towards the sensor) its chest may lie on the floor, metres.
UNDER_REACH = 0.25


def _dilate3(mask: np.ndarray) -> np.ndarray:
    """3x3 binary dilation (bridges one-cell holes), by shifted ORs: cheaper than scipy's."""
    out = mask.copy()
    out[1:] |= mask[:-1]
    out[:-1] |= mask[1:]
    rows = out.copy()
    out[:, 1:] |= rows[:, :-1]
    out[:, :-1] |= rows[:, 1:]
    return out


def _cell_extremes(cell: np.ndarray, h: np.ndarray, size: int
                   ) -> tuple[np.ndarray, np.ndarray]:
    """(size,) highest and (size,) lowest h of each cell, 0 where empty; h in [0, 4) m, to
    the millimetre.

    One sort of (cell, height) integer keys: much faster than ``np.maximum.at``.
    """
    key = cell.astype(np.int64) << 12 | np.clip(h * 1000.0, 0, 4095).astype(np.int64)
    key.sort()
    cells = key >> 12
    last = np.empty(len(key), dtype=bool)
    last[:-1] = cells[1:] != cells[:-1]
    last[-1] = True
    first = np.roll(last, 1)
    top, bottom = np.zeros(size), np.zeros(size)
    top[cells[last]] = (key[last] & 4095) * 0.001
    bottom[cells[first]] = (key[first] & 4095) * 0.001
    return top, bottom


class PieceGrid:
    """Foreground points binned on the floor plane: occupancy, top height, pieces.

    Parameters
    ----------
    a, b : (N,) floor coordinates of the points.
    h : (N,) their heights.
    area : (N,) visible surface each stands for, square metres.
    """

    def __init__(self, a: np.ndarray, b: np.ndarray, h: np.ndarray, area: np.ndarray,
                 config: DetectorConfig, cut: np.ndarray | None = None):
        self.config = config
        cell = config.cell
        ia = np.floor(a / cell).astype(np.intp)
        ib = np.floor(b / cell).astype(np.intp)
        # One empty cell of margin round the points, for the filters.
        self.origin = (int(ia.min()) - 1, int(ib.min()) - 1)
        ia -= self.origin[0]
        ib -= self.origin[1]
        self.shape = (int(ia.max()) + 2, int(ib.max()) + 2)
        self.cell_of = ia * self.shape[1] + ib
        size = self.shape[0] * self.shape[1]
        self.area = np.bincount(self.cell_of, weights=area, minlength=size)
        top, bottom = _cell_extremes(self.cell_of, h, size)
        self.top, self.bottom = top.reshape(self.shape), bottom.reshape(self.shape)
        self.occupied = self.area.reshape(self.shape) > 0
        self._cut_points = cut      # (N,) on the image's top row, or None
        self._cut_cells: np.ndarray | None = None
        self._bridged: np.ndarray | None = None  # top with its holes filled, when needed

    def piece_of_points(self) -> np.ndarray:
        """(N,) candidate person of each point (-1: none): components split by head peaks."""
        cfg = self.config
        labels, n = ndimage.label(_dilate3(self.occupied), _CONNECT8)
        labels *= self.occupied
        flat_labels = labels.ravel()
        comp_area = np.bincount(flat_labels, weights=self.area, minlength=n + 1)
        tall = np.bincount(flat_labels[self.top.ravel() >= cfg.min_height], minlength=n + 1)
        good = (comp_area >= cfg.min_area) & (tall > 0)
        good[0] = False
        if not good.any():
            return np.full(len(self.cell_of), -1)
        heads, head_comp = self._head_cells(labels, good)
        cells = np.flatnonzero(good[flat_labels])
        ci, cj = np.divmod(cells, self.shape[1])
        d2 = ((ci[:, None] - heads[None, :, 0]) ** 2
              + (cj[:, None] - heads[None, :, 1]) ** 2).astype(float)
        d2[flat_labels[cells][:, None] != head_comp[None, :]] = np.inf
        nearest = np.argmin(d2, axis=1)
        reach = d2[np.arange(len(cells)), nearest] <= (cfg.body_reach / cfg.cell) ** 2
        piece_of_cell = np.full(labels.size, -1, dtype=np.intp)
        piece_of_cell[cells[reach]] = nearest[reach]
        self._merge_small(piece_of_cell, heads, head_comp)
        return piece_of_cell[self.cell_of]

    def _head_cells(self, labels: np.ndarray, good: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray]:
        """(K, 2) cells of the people's head peaks and (K,) the component of each."""
        cfg = self.config
        half = max(1, int(round(0.5 * cfg.head_separation / cfg.cell)))
        # Heights are whole millimetres: a tie-breaker far below that keeps a plateau (two
        # cells of one head at the same height) from giving two peaks.
        top = self.top + np.arange(self.top.size).reshape(self.shape) * (1e-5 / self.top.size)
        local_max = ndimage.maximum_filter(top, size=2 * half + 1, mode="constant")
        pi, pj = np.nonzero((top >= local_max) & (self.top >= cfg.min_height) & good[labels])
        comp = labels[pi, pj]
        order = np.lexsort((-top[pi, pj], comp))
        peaks, comp = np.column_stack([pi, pj])[order], comp[order]
        first = np.flatnonzero(np.diff(comp, prepend=-1))
        counts = np.diff(np.append(first, len(comp)))
        if counts.max() == 1:
            return peaks, comp
        heads, head_comp = [peaks[first[counts == 1]]], [comp[first[counts == 1]]]
        # Components with several peaks: which of them are different people.
        for start, count in zip(first[counts > 1].tolist(), counts[counts > 1].tolist()):
            kept = self._heads(peaks[start:start + count], labels, comp[start])
            heads.append(kept)
            head_comp.append(np.full(len(kept), comp[start]))
        return np.concatenate(heads), np.concatenate(head_comp)

    def _heads(self, peaks: np.ndarray, labels: np.ndarray, comp: int) -> np.ndarray:
        """Peaks (cells, highest first, of component ``comp``) that are heads of different
        people.

        A peak is a head of its own if it lies ``head_separation`` from every higher head and
        cannot be reached from any of them without going ``head_prominence`` below it (the
        cells at least that high do not connect them): two heads side by side are parted by
        their shoulders, while one body's crescent of visible surface, or its raised arm,
        is not.

        Points far from the sensor leave empty cells between them: an empty cell takes the
        grey closing (3x3) of the heights round it, which fills a hole between readings but
        does not grow a body outwards. A cell with a reading keeps its own height, so that a
        low reading between two people parts them. (A 3x3 maximum over every cell, as
        before, let chains of empty cells, each bridged from another side, join people
        0.45-0.6 m apart one behind the other: 6 % of such pairs in the paper layout.)
        """
        cfg = self.config
        kept = [peaks[0]]
        min_d2 = (cfg.head_separation / cfg.cell) ** 2
        window = None
        for p in peaks[1:]:
            if min(float(np.sum((p - q) ** 2)) for q in kept) < min_d2:
                continue
            if window is None:
                if self._bridged is None:
                    self._bridged = np.where(self.occupied, self.top, ndimage.grey_closing(
                        self.top, size=3, mode="nearest"))
                    # Where the image's top row cuts a body (near the sensor) its height is
                    # unknown, at least what is seen: no dip there, nor in the empty cells
                    # beside (the cut row's points are as sparse as the others). One body's
                    # cut outline, with a peak at each end, is then one person.
                    cut = self._cut_grid()
                    if cut is not None:
                        self._bridged[cut | (_dilate3(cut) & ~self.occupied)] = np.inf
                region = _dilate3(labels == comp)
                rows, cols = np.nonzero(region)
                r0, c0 = rows.min(), cols.min()
                window = (slice(r0, rows.max() + 1), slice(c0, cols.max() + 1))
                bridged, inside = self._bridged[window], region[window]
            level = self.top[p[0], p[1]] - cfg.head_prominence
            parts = ndimage.label((bridged >= level) & inside, _CONNECT8)[0]
            mine = parts[p[0] - r0, p[1] - c0]
            if all(parts[q[0] - r0, q[1] - c0] != mine for q in kept):
                kept.append(p)
        if len(kept) > 1:
            # A raised hand may be the highest peak, its head the lower one: each is judged.
            heads = [p for k, p in enumerate(kept)
                     if not self._raised_hand(p, kept[:k] + kept[k + 1:])]
            kept = heads or kept[:1]
        return np.array(kept)

    def _raised_hand(self, peak: np.ndarray, heads: list[np.ndarray]) -> bool:
        """Whether ``peak`` is a raised hand rather than a head: it lies beside the nearest of
        ``heads`` across the sensor's view, about as high, no body stands under it (round its
        cell and in front of it towards the sensor, nothing reaches down from shoulder height
        to the chest: under a head are a torso and legs, under a hand raised or waving out to
        the side is air), and it shows less surface round it than a head and shoulders.

        The prominence test takes such a hand for a second person, as high as a head, its arm
        dipping to the shoulder; it took half of the body's cells and was reported beside it.
        One person behind another lies along the ray and is not judged here: their body may
        be hidden by the nearer one.
        """
        head = min(heads, key=lambda q: float(np.sum((peak - q) ** 2)))
        height = self.top[peak[0], peak[1]]
        over = height - self.top[head[0], head[1]]
        far = float(np.hypot(*(peak - head))) * self.config.cell
        cut = self._cut_grid()
        if over < -HAND_NEAR_HEAD or (over > HAND_NEAR_HEAD and far > OVER_HEAD_REACH) or (
                cut is not None and (cut[peak[0], peak[1]] or cut[head[0], head[1]])):
            # Lower than a raised hand, higher than a hand that far out (a taller person),
            # or a top the image cuts: not judged.
            return False
        sensor = -np.array(self.origin, dtype=float) - 0.5     # the sensor's floor cell
        ray = peak - sensor
        ray /= max(float(np.hypot(*ray)), 1e-9)
        apart = peak - head
        across = abs(float(apart[0] * -ray[1] + apart[1] * ray[0]))
        if across < HAND_ACROSS * float(np.hypot(*apart)):
            return False
        # The cells round the peak, and those in front of it up to UNDER_REACH towards the
        # sensor: a head's face is behind its chest, some cells nearer along the ray.
        toward = np.arange(0, int(round(UNDER_REACH / self.config.cell)) + 1)[:, None] * -ray
        beside = np.array([[0.0, 0.0], [-ray[1], ray[0]], [ray[1], -ray[0]], [1, 0], [-1, 0],
                           [0, 1], [0, -1]])
        cells = np.rint(peak + (toward[:, None, :] + beside[None, :, :]).reshape(-1, 2))
        cells = cells.astype(np.intp)
        cells = cells[((cells >= 0) & (cells < np.array(self.shape))).all(axis=1)]
        occupied = self.occupied[cells[:, 0], cells[:, 1]]
        lowest = self.bottom[cells[:, 0], cells[:, 1]][occupied].min()
        if lowest <= height - SHOULDER_DROP - BODY_BELOW:
            return False
        # A hand and forearm show less surface round the peak than a head and shoulders
        # whose body is hidden (from a unit high on a wall, by someone in front).
        rows = slice(max(peak[0] - 2, 0), peak[0] + 3)
        cols = slice(max(peak[1] - 2, 0), peak[1] + 3)
        return float(self.area.reshape(self.shape)[rows, cols].sum()) < HAND_SURFACE

    def _cut_grid(self) -> np.ndarray | None:
        """The cells holding points of the image's top row (what lies there is cut: its top
        is not the body's), or None when no row is taken as cut."""
        if self._cut_points is None:
            return None
        if self._cut_cells is None:
            self._cut_cells = np.bincount(self.cell_of, weights=self._cut_points,
                                          minlength=self.top.size).reshape(self.shape) > 0
        return self._cut_cells

    def _merge_small(self, piece_of_cell: np.ndarray, centres: np.ndarray,
                     comp_of_piece: np.ndarray) -> None:
        """Give the cells of pieces too small to be a person to the nearest piece of the
        same component (an arm stretched out, split from its body by its own peak)."""
        if len(centres) < 2:
            return
        assigned = piece_of_cell >= 0
        area = np.bincount(piece_of_cell[assigned], weights=self.area[assigned],
                           minlength=len(centres))
        small = area < self.config.min_area
        for k in np.flatnonzero(small):
            others = np.flatnonzero((comp_of_piece == comp_of_piece[k]) & ~small)
            if len(others) == 0:
                continue
            target = others[np.argmin(np.sum((centres[others] - centres[k]) ** 2, axis=1))]
            piece_of_cell[piece_of_cell == k] = target


def pieces_of_points(flat: np.ndarray, surface: np.ndarray, h: np.ndarray, a: np.ndarray,
                     b: np.ndarray, config: DetectorConfig, columns: int | None = None
                     ) -> Pieces | None:
    """A frame's foreground points (working-grid pixel ``flat``, visible ``surface`` m^2,
    height ``h`` and floor coordinates ``a``, ``b``, m) grouped into the pieces that may be
    people; None when no point is in one. ``columns``: the working grid's width, to tell
    the points of its top row (None: no row is taken as cut)."""
    cut = None if columns is None else flat < columns
    piece = PieceGrid(a, b, h, surface, config, cut).piece_of_points()
    inside = np.flatnonzero(piece >= 0)
    if len(inside) == 0:
        return None
    order = inside[np.argsort(piece[inside], kind="stable")]
    sorted_piece = piece[order]
    new = np.empty(len(order), dtype=bool)
    new[0] = True
    np.not_equal(sorted_piece[1:], sorted_piece[:-1], out=new[1:])
    starts = np.flatnonzero(new)
    seg = np.cumsum(new) - 1
    return Pieces(flat[order], surface[order], h[order], a[order], b[order], seg, starts)
