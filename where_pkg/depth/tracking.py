"""One unit's track names (p01, p02, ...) for the people its depth detector finds, frame to frame.

Each person is a constant-velocity Kalman track on the floor plane. A frame's detections are
assigned to the predicted tracks by the Hungarian method on the Mahalanobis distance, inside
a gate in metres; a track that finds no detection coasts on its prediction for up to
``max_gap`` frames (a person hidden for a moment by someone crossing in front keeps their
name), then it is dropped. A detection no track takes is someone new and gets a new name;
names are never reused.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np
from scipy.optimize import linear_sum_assignment

from ..fusion.common import options_from_mapping, require
from ..layout import ConfigError

#: Cost given to a track-detection pair outside the gate (never chosen over a feasible one).
_INFEASIBLE = 1e9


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
    """

    rate: float = 30.0
    gate: float = 0.5
    gate_growth: float = 1.0
    max_gap: int = 15
    max_speed: float = 2.5
    accel: float = 2.0
    noise: float = 0.05

    def validate(self, where: str) -> None:
        """ConfigError naming the key and value of a setting out of range."""
        for key in ("rate", "gate", "gate_growth", "max_speed", "accel", "noise"):
            value = getattr(self, key)
            require(value > 0, where, key, value, "must be > 0")
        require(self.max_gap >= 0, where, "max_gap", self.max_gap, "must be >= 0 frames")


def tracker_config(raw: Any, where: str = "tracker") -> TrackerConfig:
    """A validated TrackerConfig from a mapping (ROS parameters); ConfigError naming the key."""
    return options_from_mapping(TrackerConfig, settings_mapping(raw, where), where)


def settings_mapping(raw: Any, where: str) -> Mapping[str, Any]:
    """``raw`` as a mapping of settings (None: no settings); ConfigError if it is not one."""
    if raw is None:
        return {}
    if not isinstance(raw, Mapping):
        raise ConfigError(f"{where}: must be a mapping of settings, got {raw!r}")
    return raw


@dataclass(frozen=True)
class Track:
    """One person followed by a unit, as the tracker holds them now.

    ``state`` is (x, y, vx, vy) on the floor plane (metres, m/s); ``misses`` the frames since
    they were last seen; ``payload`` whatever the caller gave with that last detection.
    """

    name: str
    state: np.ndarray
    misses: int
    payload: Any = None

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

    The tracks live in arrays (state (T, 4), covariance (T, 4, 4)) so that a frame costs
    a few vectorised steps whatever the number of people.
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
        return [Track(n, s.copy(), int(m), p)
                for n, s, m, p in zip(self.names, self.state, self.misses, self.payloads)]

    def coasting(self) -> list[Track]:
        """Tracks not seen in the last frame but still kept."""
        return [t for t in self.tracks if t.misses > 0]

    def update(self, points: np.ndarray, stamp: float | None = None,
               payloads: Sequence[Any] | None = None) -> list[str]:
        """Names of this frame's detections.

        Parameters
        ----------
        points : (N, 2) floor positions of the detections, metres, in one fixed frame.
        stamp : capture time, seconds; None: one frame after the last (``1 / rate``).
        payloads : one object per detection, kept on its track (None: nothing).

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
        payloads = [None] * n if payloads is None else list(payloads)
        dt = self._step(stamp)
        self._predict(dt)
        rows, cols = self._associate(points, dt)
        self._correct(rows, points[cols])
        self.misses += 1
        self.misses[rows] = 0
        names: list[str | None] = [None] * n
        for t, d in zip(rows.tolist(), cols.tolist()):
            names[d] = self.names[t]
            self.payloads[t] = payloads[d]
        self._drop(self.misses <= self.config.max_gap)
        new = [d for d in range(n) if names[d] is None]
        for d in new:
            names[d] = self.new_name()
        self._add([names[d] for d in new], points[new], [payloads[d] for d in new])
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
        f, q = _motion(dt, self.config.accel)
        # einsum, not @: tiny products, and @ may wake BLAS threads.
        self.state = np.einsum("ij,tj->ti", f, self.state)
        self.cov = np.einsum("ij,tjk,lk->til", f, self.cov, f) + q

    def _associate(self, points: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """Track and detection index of each pair: least total Mahalanobis distance inside
        the gates."""
        empty = np.zeros(0, dtype=np.intp)
        if not len(self.names) or not len(points):
            return empty, empty
        cfg = self.config
        sxx, sxy, syy = _innovation(self.cov, self.config.noise ** 2)
        dx = points[None, :, 0] - self.state[:, None, 0]                   # (T, N)
        dy = points[None, :, 1] - self.state[:, None, 1]
        det = (sxx * syy - sxy * sxy)[:, None]
        cost = (syy[:, None] * dx * dx - 2.0 * sxy[:, None] * dx * dy
                + sxx[:, None] * dy * dy) / det
        gate = cfg.gate + self.misses * cfg.gate_growth * dt
        cost[dx * dx + dy * dy > (gate * gate)[:, None]] = _INFEASIBLE
        if cost.shape == (1, 1):
            rows = cols = np.zeros(1, dtype=np.intp)
        else:
            rows, cols = linear_sum_assignment(cost)
        ok = cost[rows, cols] < _INFEASIBLE
        return rows[ok], cols[ok]

    def _correct(self, rows: np.ndarray, points: np.ndarray) -> None:
        """Kalman update of the matched tracks with their detections."""
        if not len(rows):
            return
        cov = self.cov[rows]
        sxx, sxy, syy = _innovation(cov, self.config.noise ** 2)
        det = sxx * syy - sxy * sxy
        inv = np.empty((len(rows), 2, 2))
        inv[:, 0, 0], inv[:, 1, 1] = syy / det, sxx / det
        inv[:, 0, 1] = inv[:, 1, 0] = -sxy / det
        gain = np.einsum("mij,mjk->mik", cov[:, :, :2], inv)               # (M, 4, 2)
        state = self.state[rows]
        state += np.einsum("mij,mj->mi", gain, points - state[:, :2])
        speed = np.hypot(state[:, 2], state[:, 3])
        fast = speed > self.config.max_speed
        state[fast, 2:] *= (self.config.max_speed / speed[fast])[:, None]
        self.state[rows] = state
        self.cov[rows] = cov - np.einsum("mij,mjk->mik", gain, cov[:, :2, :])

    def _drop(self, keep: np.ndarray) -> None:
        if keep.all():
            return
        self.names = [n for n, k in zip(self.names, keep) if k]
        self.payloads = [p for p, k in zip(self.payloads, keep) if k]
        self.state, self.cov, self.misses = self.state[keep], self.cov[keep], self.misses[keep]

    def _add(self, names: list[str], points: np.ndarray, payloads: list[Any]) -> None:
        k = len(names)
        if not k:
            return
        self.names += names
        self.payloads += payloads
        self.state = np.vstack([self.state, np.column_stack([points, np.zeros((k, 2))])])
        self.cov = np.concatenate([self.cov, np.broadcast_to(self._new_cov, (k, 4, 4))])
        self.misses = np.concatenate([self.misses, np.zeros(k, dtype=int)])


def _innovation(cov: np.ndarray, noise2: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The (2x2, symmetric) covariance of a detection about tracks' predictions: xx, xy, yy."""
    return cov[:, 0, 0] + noise2, cov[:, 0, 1], cov[:, 1, 1] + noise2


@functools.lru_cache(maxsize=64)
def _motion(dt: float, accel: float) -> tuple[np.ndarray, np.ndarray]:
    """Constant-velocity transition over ``dt`` and the covariance white acceleration adds."""
    f = np.eye(4)
    f[0, 2] = f[1, 3] = dt
    a2 = accel ** 2
    q = np.zeros((4, 4))
    for p, v in ((0, 2), (1, 3)):
        q[p, p], q[p, v], q[v, v] = a2 * dt ** 4 / 4.0, a2 * dt ** 3 / 2.0, a2 * dt ** 2
        q[v, p] = q[p, v]
    return f, q
