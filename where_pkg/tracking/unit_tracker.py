"""One unit's track names (p01, p02, ...) for the people its depth detector finds, frame to frame.

Each person is a constant-velocity Kalman track on the floor plane, with a running estimate
of their body height. A frame's detections are assigned to the predicted tracks by the
Hungarian method on a cost that is minus twice the log-likelihood of each choice (global
nearest neighbour with missed detections and newcomers):

- track t takes detection d (inside a gate in metres): the Mahalanobis distance of d from
  t's prediction, plus ``ln |S|`` (an unsure, coasting track must not win a detection only
  because its covariance is wide), plus the body-height term (how much likelier d's measured
  height is for t than for anyone), minus ``2 ln p_d``;
- t goes unseen this frame: ``-2 ln(1 - p_d)``;
- d is someone not tracked yet: ``-2 ln new_density``.

``p_d``, the chance that a track is detected, is high for a track in clear view and low for
one whose predicted position is hidden behind something nearer (the caller says which,
through ``hidden``): a hidden track coasts on its prediction for up to ``max_gap`` frames
(a person hidden for a moment by someone crossing in front keeps their name) and does not
grab the detection of the one in front; an unmatched track in clear view has most likely
gone and is dropped after ``max_gap_clear`` frames, before it can hand its name to a
newcomer. A detection no track takes gets a new name; names are never reused.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Sequence

import numpy as np
from scipy.optimize import linear_sum_assignment

from ..config import parse_settings, require
from .kalman import discrete_motion, floor_distance2, kalman_correct, position_cost

#: Cost given to a track-detection pair outside the gate (never chosen over a feasible one).
_INFEASIBLE = 1e9
#: Variance of the median of n normal readings, times n / sigma^2 (large n; pi / 2).
_MEDIAN_EFFICIENCY = 0.5 * math.pi


@dataclass(frozen=True)
class TrackerConfig:
    """Settings of :class:`Tracker`.

    Attributes
    ----------
    rate : frames per second, for the time step when frames come without stamps.
    gate : farthest a detection may lie from a track's predicted position, metres; it grows
        by ``gate_growth`` times the time a track has gone unseen (its position is less sure).
    gate_growth : how fast, m/s, an unseen walker may stray from the constant-velocity
        prediction (a change of pace or a turn). Not the walking speed: the prediction
        already moves with the track's velocity, and a wider gate hands the name of someone
        who left the view to a newcomer entering it nearby.
    max_gap : frames a track coasts without a detection before it is dropped (15 at 30
        frames/s: half a second, about as long as someone walking past in front hides a
        person).
    max_speed : fastest a person is believed to walk, m/s (velocity estimates are clipped to
        it, so one bad association cannot fling a track away).
    accel : one-sigma acceleration of a walker, m/s^2 (the Kalman process noise): people
        start, stop and turn within about a second.
    noise : one-sigma error of a detected floor position, metres.
    max_gap_clear : frames a track coasts while its predicted position is in clear view
        (``hidden`` says it is not behind anything): a walker in plain sight is seldom
        missed two frames running, so one unseen for longer has left (or was a ghost), and
        dropping it keeps its name from passing to a newcomer nearby. Tracks whose view is
        not known (no ``hidden`` given) coast ``max_gap`` frames; so do all if ``max_gap`` is
        the smaller.
    detect_prob : chance that a track in clear view (or of unknown view) is detected in a
        frame.
    detect_prob_hidden : chance that a track hidden behind something nearer is detected (a
        person seen past the edge of whoever is in front): low, so that such a track coasts
        rather than takes the detection of the one in front of it.
    new_density : how likely a detection is someone the tracker does not know (a newcomer,
        a false detection), per square metre of floor: together with ``detect_prob`` it
        sets how far from a prediction a detection is rather someone new (for a fresh track
        in clear view, about 0.33 m with the defaults; a coasting track, less sure of where
        it is, reaches farther, up to its ``gate``). 1e-4: a newcomer every 10 s or so in a
        view of 30 square metres at 30 frames/s.
    height_sigma : one-sigma spread of one person's measured body height from frame to frame
        (gait, head turns, depth noise), metres; 0: body heights are not used.
    height_spread : one-sigma spread of body heights among people, metres: a measured height
        is compared with how likely it is for anyone.
    height_outliers : fraction of measured heights that are wrong (the top of the head hidden
        by someone nearer, so the shoulders are taken for it): a height far from a track's
        costs at most ``-2 ln height_outliers``, so one bad reading cannot force a swap.
    height_memory : the last this many measured heights of a track make its estimate
        (their median: robust to a wrong reading, even the first).
    """

    rate: float = 30.0
    gate: float = 0.5
    gate_growth: float = 1.0
    max_gap: int = 15
    max_speed: float = 2.5
    accel: float = 2.0
    noise: float = 0.05
    max_gap_clear: int = 5
    detect_prob: float = 0.95
    detect_prob_hidden: float = 0.2
    new_density: float = 1e-4
    height_sigma: float = 0.02
    height_spread: float = 0.1
    height_outliers: float = 0.05
    height_memory: int = 10

    def validate(self, where: str) -> None:
        """ConfigError naming the key and value of a setting out of range."""
        for key in ("rate", "gate", "gate_growth", "max_speed", "accel", "noise",
                    "new_density", "height_spread"):
            value = getattr(self, key)
            require(value > 0, where, key, value, "must be > 0")
        for key in ("max_gap", "max_gap_clear"):
            value = getattr(self, key)
            require(value >= 0, where, key, value, "must be >= 0 frames")
        for key in ("detect_prob", "detect_prob_hidden", "height_outliers"):
            value = getattr(self, key)
            require(0 < value < 1, where, key, value, "must be in (0, 1)")
        require(self.height_sigma >= 0, where, "height_sigma", self.height_sigma,
                "must be >= 0 (0: heights unused)")
        require(self.height_memory >= 1, where, "height_memory", self.height_memory,
                "must be >= 1 reading")


def tracker_config(raw: Any, where: str = "tracker") -> TrackerConfig:
    """A validated TrackerConfig from a mapping (ROS parameters); ConfigError naming the key."""
    return parse_settings(TrackerConfig, raw, where)


#: Says, for (T, 2) predicted floor positions, which are hidden behind something nearer.
Hidden = Callable[[np.ndarray], np.ndarray]


@dataclass(frozen=True)
class Track:
    """One person followed by a unit, as the tracker holds them now.

    ``state`` is (x, y, vx, vy) on the floor plane (metres, m/s); ``misses`` the frames since
    they were last seen; ``payload`` whatever the caller gave with that last detection;
    ``height`` their body height estimate, metres (None: never measured).
    """

    name: str
    state: np.ndarray
    misses: int
    payload: Any = None
    height: float | None = None

    @property
    def position(self) -> np.ndarray:
        """(2,) floor position, metres."""
        return self.state[:2]

    @property
    def velocity(self) -> np.ndarray:
        """(2,) floor velocity, m/s."""
        return self.state[2:]


class Tracker:
    """Names one unit's detections consistently over frames (see the module docstring).

    The tracks live in arrays (state (T, 4), covariance (T, 4, 4), the last measured heights
    (T, height_memory)) so that a frame costs a few vectorised steps whatever the number of
    people.
    """

    def __init__(self, config: TrackerConfig = TrackerConfig()):
        self.config = config
        self.count = 0
        self.stamp: float | None = None
        self.names: list[str] = []
        self.payloads: list[Any] = []
        self.state = np.zeros((0, 4))
        self.cov = np.zeros((0, 4, 4))
        self.misses = np.zeros(0, dtype=int)
        #: Frames each track has gone unseen in a row while in clear view.
        self.clear_misses = np.zeros(0, dtype=int)
        #: Each track's last measured heights, newest last (NaN: none yet).
        self.heights = np.full((0, config.height_memory), np.nan)
        noise = config.noise ** 2
        # Unknown velocity of a new track: anything up to walking speed.
        self._new_cov = np.diag([noise, noise, (0.5 * config.max_speed) ** 2,
                                 (0.5 * config.max_speed) ** 2])

    def new_name(self) -> str:
        """The next unused name of this unit."""
        self.count += 1
        return f"p{self.count:02d}"

    @property
    def tracks(self) -> list[Track]:
        """The tracks kept now (seen this frame or coasting)."""
        height = self.height_estimate()[0]
        return [Track(n, s.copy(), int(m), p, None if math.isnan(h) else float(h))
                for n, s, m, p, h in zip(self.names, self.state, self.misses, self.payloads,
                                         height.tolist())]

    def coasting(self) -> list[Track]:
        """Tracks not seen in the last frame but still kept."""
        return [t for t in self.tracks if t.misses > 0]

    def height_of(self, name: str) -> float | None:
        """Body height estimate of the track ``name``, metres (None: unknown or no track)."""
        if name not in self.names:
            return None
        h = self.height_estimate()[0][self.names.index(name)]
        return None if math.isnan(h) else float(h)

    def height_estimate(self) -> tuple[np.ndarray, np.ndarray]:
        """(T,) each track's body height (median of its remembered readings; NaN: none) and
        (T,) its variance."""
        seen = np.isfinite(self.heights)
        k = seen.sum(axis=1)
        if not seen.any():
            return np.full(len(k), np.nan), np.full(len(k), np.inf)
        mean = _row_medians(self.heights, k)
        var = _MEDIAN_EFFICIENCY * self.config.height_sigma ** 2 / np.maximum(k, 1)
        return mean, np.where(k > 0, var, np.inf)

    def update(self, points: np.ndarray, stamp: float | None = None,
               payloads: Sequence[Any] | None = None, heights: Sequence[float] | None = None,
               hidden: Hidden | None = None) -> list[str]:
        """Names of this frame's detections.

        Parameters
        ----------
        points : (N, 2) floor positions of the detections, metres, in one fixed frame.
        stamp : capture time, seconds; None: one frame after the last (``1 / rate``).
        payloads : one object per detection, kept on its track (None: nothing).
        heights : (N,) body height measured of each detection, metres; NaN where it was not
            measured (the top of the head out of view). None: none measured.
        hidden : called with the (T, 2) predicted floor positions of the tracks, gives (T,)
            bool: True where that position is hidden behind something nearer in this frame
            (the track may well go unseen). None: not known (every track is associated as
            one in clear view, and coasts up to ``max_gap`` frames).

        Returns
        -------
        One name per detection; no two the same.
        """
        points = np.asarray(points, dtype=float).reshape(-1, 2)
        n = len(points)
        if payloads is not None and len(payloads) != n:
            raise ValueError(f"tracker: {len(payloads)} payloads for {n} detections")
        if not np.all(np.isfinite(points)):
            raise ValueError(f"tracker: detection positions must be finite, got {points.tolist()}")
        if heights is None:
            measured = np.full(n, np.nan)
        else:
            measured = np.asarray(heights, dtype=float).reshape(-1)
            if len(measured) != n:
                raise ValueError(f"tracker: {len(measured)} heights for {n} detections")
            if np.any(measured <= 0.0) or np.any(np.isinf(measured)):
                raise ValueError(f"tracker: heights must be > 0 and finite (NaN: not "
                                 f"measured), got {measured.tolist()}")
        payloads = [None] * n if payloads is None else list(payloads)
        dt = self._step(stamp)
        self._predict(dt)
        occluded = self._hidden(hidden)
        rows, cols = self._associate(points, measured, occluded, dt)
        self._correct(rows, points[cols])
        self._remember(rows, measured[cols])
        self.misses += 1
        self.misses[rows] = 0
        if occluded is not None:
            self.clear_misses = np.where(occluded, 0, self.clear_misses + 1)
        self.clear_misses[rows] = 0
        names: list[str | None] = [None] * n
        for t, d in zip(rows.tolist(), cols.tolist()):
            names[d] = self.names[t]
            self.payloads[t] = payloads[d]
        self._drop((self.misses <= self.config.max_gap)
                   & (self.clear_misses <= self.config.max_gap_clear))
        new = [d for d in range(n) if names[d] is None]
        for d in new:
            names[d] = self.new_name()
        self._add([names[d] for d in new], points[new], [payloads[d] for d in new],
                  measured[new])
        return [str(name) for name in names]

    # -- steps ---------------------------------------------------------------------------------
    def _step(self, stamp: float | None) -> float:
        """Seconds since the last frame."""
        default = 1.0 / self.config.rate
        if stamp is None or self.stamp is None:
            dt = default
        else:
            dt = float(stamp) - self.stamp
            if not math.isfinite(dt) or dt <= 0.0:
                # A repeated or reordered stamp: treat it as the next frame.
                dt = default
        if stamp is not None:
            self.stamp = float(stamp)
        return dt

    def _predict(self, dt: float) -> None:
        f, q = discrete_motion(dt, self.config.accel)
        # einsum, not @: tiny products, and @ may wake BLAS threads.
        self.state = np.einsum("ij,tj->ti", f, self.state)
        self.cov = np.einsum("ij,tjk,lk->til", f, self.cov, f) + q

    def _hidden(self, hidden: Hidden | None) -> np.ndarray | None:
        """(T,) bool, the tracks whose predicted position is hidden now; None: not known."""
        if hidden is None:
            return None
        out = np.asarray(hidden(self.state[:, :2].copy()), dtype=bool).reshape(-1)
        if len(out) != len(self.names):
            raise ValueError(f"tracker: hidden gave {len(out)} flags for {len(self.names)} "
                             f"tracks")
        return out

    def _associate(self, points: np.ndarray, measured: np.ndarray, occluded: np.ndarray | None,
                   dt: float) -> tuple[np.ndarray, np.ndarray]:
        """Track and detection index of each pair: the least total cost (see the module
        docstring) over pairs inside the gates, tracks unseen and detections new."""
        empty = np.zeros(0, dtype=np.intp)
        t, n = len(self.names), len(points)
        if not t or not n:
            return empty, empty
        cfg = self.config
        cost = position_cost(self.state, self.cov, points, cfg.noise)          # (T, N)
        cost += self._height_cost(measured)
        p_d = np.full(t, cfg.detect_prob)
        if occluded is not None:
            p_d[occluded] = cfg.detect_prob_hidden
        cost -= 2.0 * np.log(p_d)[:, None]
        gate = cfg.gate + self.misses * cfg.gate_growth * dt
        cost[floor_distance2(self.state, points) > (gate * gate)[:, None]] = _INFEASIBLE
        # The choices "unseen" (a track's row) and "new" (a detection's column) on the
        # diagonals of the blocks beside the pairs; off them, never.
        full = np.full((t + n, n + t), _INFEASIBLE)
        full[:t, :n] = cost
        full[np.arange(t), n + np.arange(t)] = -2.0 * np.log1p(-p_d)
        full[t + np.arange(n), np.arange(n)] = -2.0 * math.log(cfg.new_density)
        full[t:, n:] = 0.0
        rows, cols = linear_sum_assignment(full)
        ok = (rows < t) & (cols < n)
        rows, cols = rows[ok], cols[ok]
        ok = cost[rows, cols] < _INFEASIBLE
        return rows[ok], cols[ok]

    def _height_cost(self, measured: np.ndarray) -> np.ndarray | float:
        """(T, N) minus twice the log of how much likelier each detection's measured height
        is for each track than for anyone (0 where either is unknown).

        A reading is the track's height with spread ``height_sigma`` (plus the estimate's
        own uncertainty), or, a fraction ``height_outliers`` of the time, a wrong one drawn
        like anyone's height: uniform over ``sqrt(12) height_spread`` (the spread of
        people's heights), whose density is also that of a stranger's reading.
        """
        cfg = self.config
        if cfg.height_sigma <= 0.0 or not np.isfinite(measured).any():
            return 0.0
        mean, var = self.height_estimate()
        if not np.isfinite(mean).any():
            return 0.0
        var = var + cfg.height_sigma ** 2
        dh = measured[None, :] - mean[:, None]
        normal = np.exp(-0.5 * dh * dh / var[:, None]) / np.sqrt(2.0 * math.pi * var)[:, None]
        ratio = (1.0 - cfg.height_outliers) * normal * (math.sqrt(12.0) * cfg.height_spread) \
            + cfg.height_outliers
        return np.where(np.isfinite(ratio), -2.0 * np.log(ratio), 0.0)

    def _remember(self, rows: np.ndarray, measured: np.ndarray) -> None:
        """Add the matched tracks' new measured heights to their memories."""
        got = np.isfinite(measured)
        if not got.any():
            return
        rows = rows[got]
        self.heights[rows, :-1] = self.heights[rows, 1:]
        self.heights[rows, -1] = measured[got]

    def _correct(self, rows: np.ndarray, points: np.ndarray) -> None:
        """Kalman update of the matched tracks with their detections."""
        if not len(rows):
            return
        self.state[rows], self.cov[rows] = kalman_correct(
            self.state[rows], self.cov[rows], points, self.config.noise, self.config.max_speed)

    def _drop(self, keep: np.ndarray) -> None:
        if keep.all():
            return
        self.names = [n for n, k in zip(self.names, keep) if k]
        self.payloads = [p for p, k in zip(self.payloads, keep) if k]
        self.state, self.cov, self.misses = self.state[keep], self.cov[keep], self.misses[keep]
        self.clear_misses, self.heights = self.clear_misses[keep], self.heights[keep]

    def _add(self, names: list[str], points: np.ndarray, payloads: list[Any],
             heights: np.ndarray) -> None:
        k = len(names)
        if not k:
            return
        self.names += names
        self.payloads += payloads
        self.state = np.vstack([self.state, np.column_stack([points, np.zeros((k, 2))])])
        self.cov = np.concatenate([self.cov, np.broadcast_to(self._new_cov, (k, 4, 4))])
        self.misses = np.concatenate([self.misses, np.zeros(k, dtype=int)])
        self.clear_misses = np.concatenate([self.clear_misses, np.zeros(k, dtype=int)])
        memory = np.full((k, self.config.height_memory), np.nan)
        memory[:, -1] = heights
        self.heights = np.vstack([self.heights, memory])


def _row_medians(values: np.ndarray, finite: np.ndarray) -> np.ndarray:
    """Median of each row's finite values ((T, M) with NaN for none; ``finite`` the count per
    row); NaN for a row without any. np.nanmedian does the same through masked arrays, about
    50 times slower on these small arrays, and the tracker asks several times a frame."""
    ordered = np.sort(values, axis=1)         # NaN sort last
    rows = np.arange(len(values))
    low, high = np.maximum((finite - 1) // 2, 0), np.maximum(finite // 2, 0)
    out = 0.5 * (ordered[rows, low] + ordered[rows, high])
    out[finite == 0] = np.nan
    return out
