"""The static scene a depth unit sees, pixel by pixel: what is nearer than it is foreground."""
from __future__ import annotations

import warnings
from typing import TYPE_CHECKING, NamedTuple, Sequence

import numpy as np

if TYPE_CHECKING:
    from .detector_config import DetectorConfig


class PixelClasses(NamedTuple):
    """How each working pixel's reading relates to the background (boolean masks)."""

    valid: np.ndarray      # a reading (depth > 0)
    near: np.ndarray       # nearer than the background: foreground
    far: np.ndarray        # farther than the background: what was there has gone
    match: np.ndarray      # the background itself
    unknown: np.ndarray    # a reading where the background is not known yet: foreground


class BackgroundModel:
    """Per-pixel depth of the static scene (metres; 0: not known), kept up to date.

    Rules (zero readings change nothing):

    - a reading within the tolerance of the background refines it (running mean);
    - a farther reading repeated ``stable_frames`` times replaces it: a person is always in
      front of the background, so whatever stood there has left (this is how a model begun
      with people in view clears);
    - a first reading of an unknown pixel repeated ``stable_frames`` times becomes it;
    - a nearer reading repeated ``absorb_frames`` times in a row becomes it (furniture
      moved), except where people are (``protect``): there the count starts over, so a
      person standing still for minutes stays foreground.
    """

    def __init__(self, shape: tuple[int, int], config: DetectorConfig):
        self.config = config
        self.depth = np.zeros(shape, dtype=np.float32)
        self.candidate = np.zeros(shape, dtype=np.float32)
        self.count = np.zeros(shape, dtype=np.int32)
        self.ready = False

    def tolerance(self, z: np.ndarray) -> np.ndarray:
        """Largest difference (m) from the background that is still noise, at depth z."""
        c = self.config
        return np.float32(c.bg_tolerance) + np.float32(c.bg_tolerance_z2) * z * z

    def learn(self, frames: Sequence[np.ndarray]) -> None:
        """Start from the per-pixel median of frames (metres) of the scene without people."""
        stack = np.stack([np.asarray(f, dtype=np.float32) for f in frames])
        seen = stack > 0
        stack[~seen] = np.nan
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)    # pixels never read: NaN
            median = np.nanmedian(stack, axis=0)
        self.depth = np.where(seen.any(axis=0), median, 0.0).astype(np.float32)
        self.count[:] = 0
        self.ready = True

    def initialise(self, z: np.ndarray) -> None:
        """Start from one frame (metres) as it is (people in it clear when they move)."""
        self.depth = np.array(z, dtype=np.float32)
        self.count[:] = 0
        self.ready = True

    def classify(self, z: np.ndarray) -> PixelClasses:
        """Each pixel of a frame (metres) against the background."""
        bg = self.depth
        tol = self.tolerance(bg)
        valid = z > 0
        known = bg > 0
        near = valid & known & (z < bg - tol)
        far = valid & known & (z > bg + tol)
        match = valid & known & ~near & ~far
        return PixelClasses(valid, near, far, match, valid & ~known)

    def foreground(self, classes: PixelClasses) -> np.ndarray:
        """Pixels that may be people: nearer than the background, or unknown."""
        return classes.near | classes.unknown

    def update(self, z: np.ndarray, classes: PixelClasses, protect: np.ndarray) -> None:
        """Learn from a frame (metres) after detection; ``protect`` marks people's pixels.

        Only the running mean touches every pixel; the counts are kept on the few pixels
        whose reading differs from the background (numpy's masked ``where=`` paths are many
        times slower than this gathering).
        """
        c = self.config
        bg, cand, count = self.depth.ravel(), self.candidate.ravel(), self.count.ravel()
        self.depth += np.float32(c.bg_alpha) * (z - self.depth) * classes.match
        free = ~protect
        near = classes.near & free
        pending = classes.far | near
        pending |= classes.unknown & free
        # Counts of pixels no longer pending start over where the background is seen or a
        # person stands (so absorbing needs an unbroken run of frames).
        counting = np.flatnonzero(count)
        seen = (classes.match | (classes.valid & protect)).ravel()[counting]
        count[counting[seen & ~pending.ravel()[counting]]] = 0
        idx = np.flatnonzero(pending)
        zp, cp, n = z.ravel()[idx], cand[idx], count[idx]
        same = (n > 0) & (np.abs(zp - cp) <= self.tolerance(zp))
        n = np.where(same, n + 1, 1)
        # A running mean of the repeated reading: the background it becomes is less noisy.
        cp = np.where(same, cp + (zp - cp) / n, zp)
        adopt = n >= np.where(near.ravel()[idx], c.absorb_frames, c.stable_frames)
        bg[idx[adopt]] = cp[adopt]
        n[adopt] = 0
        cand[idx] = cp
        count[idx] = n
