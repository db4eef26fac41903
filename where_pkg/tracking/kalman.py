"""The Kalman filter of both trackers: constant-velocity floor tracks, (M, 4) states x, y,
vx, vy with (M, 4, 4) covariances, corrected by floor positions.

Two motion models: a unit runs at its sensor's fixed rate and steps with piecewise-constant
white acceleration (``discrete_motion``); the global tracker fuses at any rate and uses
continuous white acceleration (``continuous_motion``), so that predicting over ``dt`` in
one step or in many gives the same uncertainty.
"""
from __future__ import annotations

import functools
import math

import numpy as np

#: ``2 ln(2 pi)``: the constant of minus twice the log of a 2-D normal density.
_LOG_2PI2 = 2.0 * math.log(2.0 * math.pi)


@functools.lru_cache(maxsize=64)
def discrete_motion(dt: float, accel: float) -> tuple[np.ndarray, np.ndarray]:
    """Constant-velocity transition over ``dt`` and the covariance that a white
    acceleration of sigma ``accel``, constant over the step, adds."""
    f = np.eye(4)
    f[0, 2] = f[1, 3] = dt
    a2 = accel ** 2
    q = np.zeros((4, 4))
    for p, v in ((0, 2), (1, 3)):
        q[p, p], q[p, v], q[v, v] = a2 * dt ** 4 / 4.0, a2 * dt ** 3 / 2.0, a2 * dt ** 2
        q[v, p] = q[p, v]
    return f, q


def continuous_motion(dt: float, accel: float) -> tuple[np.ndarray, np.ndarray]:
    """Constant-velocity transition over ``dt`` and the covariance that continuous white
    acceleration of spectral density ``accel**2`` adds.

    Continuous, not piecewise-constant, noise: frames come at any rate (30 to 120 a second,
    irregularly), and predicting over ``dt`` in one step or in many must give the same
    uncertainty; the per-step model of ``discrete_motion`` would make a track's uncertainty
    depend on how often the fusion runs.
    """
    f = np.eye(4)
    f[0, 2] = f[1, 3] = dt
    a2 = accel ** 2
    q = np.zeros((4, 4))
    for p, v in ((0, 2), (1, 3)):
        q[p, p], q[p, v], q[v, v] = a2 * dt ** 3 / 3.0, a2 * dt ** 2 / 2.0, a2 * dt
        q[v, p] = q[p, v]
    return f, q


def predict_continuous(state: np.ndarray, cov: np.ndarray, dt: float, accel: float
                       ) -> tuple[np.ndarray, np.ndarray]:
    """Tracks ((T, 4) state, (T, 4, 4) covariance) predicted ``dt`` ahead: ``F x`` and
    ``F P F^T + Q`` of :func:`continuous_motion`.

    F is the identity plus ``dt`` from velocity to position, so the products are two row
    and two column updates: the fusion node predicts on every fusion (hundreds a second),
    where a general three-operand einsum cost more than the rest of the prediction.
    """
    _, q = continuous_motion(dt, accel)
    state = state.copy()
    state[:, :2] += dt * state[:, 2:]
    cov = cov.copy()
    cov[:, :2, :] += dt * cov[:, 2:, :]          # F P
    cov[:, :, :2] += dt * cov[:, :, 2:]          # (F P) F^T
    return state, cov + q


def innovation(cov: np.ndarray, noise2: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The (2x2, symmetric) covariance of a detection about tracks' predictions: xx, xy, yy."""
    return cov[:, 0, 0] + noise2, cov[:, 0, 1], cov[:, 1, 1] + noise2


def position_cost(state: np.ndarray, cov: np.ndarray, points: np.ndarray,
                  noise: float) -> np.ndarray:
    """(T, N) minus twice the log-likelihood of floor ``points`` (N, 2) measured with
    ``noise`` (m, one sigma) about tracks' predictions (``state`` (T, 4), ``cov`` (T, 4, 4)):
    the Mahalanobis distance plus ``ln |S| + 2 ln 2 pi``."""
    sxx, sxy, syy = innovation(cov, noise ** 2)
    sxx, sxy, syy = sxx[:, None], sxy[:, None], syy[:, None]
    dx = points[None, :, 0] - state[:, None, 0]
    dy = points[None, :, 1] - state[:, None, 1]
    det = sxx * syy - sxy * sxy
    return (syy * dx * dx - 2.0 * sxy * dx * dy + sxx * dy * dy) / det + np.log(det) + _LOG_2PI2


def floor_distance2(state: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(T, N) squared floor distance of each of ``points`` (N, 2) from each track's
    position (``state`` (T, 4)): the trackers' metric gates."""
    return np.sum((points[None, :, :] - state[:, None, :2]) ** 2, axis=-1)


def kalman_correct(state: np.ndarray, cov: np.ndarray, points: np.ndarray, noise: float,
                   max_speed: float) -> tuple[np.ndarray, np.ndarray]:
    """Kalman update of tracks with one (M, 2) position each, measured with ``noise`` (m,
    one sigma); speeds clipped to ``max_speed`` so one bad association cannot fling a
    track."""
    sxx, sxy, syy = innovation(cov, noise ** 2)
    det = sxx * syy - sxy * sxy
    inv = np.empty((len(state), 2, 2))
    inv[:, 0, 0], inv[:, 1, 1] = syy / det, sxx / det
    inv[:, 0, 1] = inv[:, 1, 0] = -sxy / det
    gain = np.einsum("mij,mjk->mik", cov[:, :, :2], inv)               # (M, 4, 2)
    state = state + np.einsum("mij,mj->mi", gain, points - state[:, :2])
    speed = np.hypot(state[:, 2], state[:, 3])
    fast = speed > max_speed
    state[fast, 2:] *= (max_speed / speed[fast])[:, None]
    return state, cov - np.einsum("mij,mjk->mik", gain, cov[:, :2, :])
