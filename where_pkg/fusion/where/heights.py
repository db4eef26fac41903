"""The heights a unit reports its real people at: a lone report far off them is likely false.

A unit reports the same point of every body (a depth detector the torso centre, a skeleton
tracker its spine joint, a camera the floor under the feet), so the heights of its real
people's reports lie in a narrow band, the same for every person within their build and
pose. A false report (a blob of background, a reflection, a wrong box) has no body and can
lie at any height in the unit's view. Per unit, the band is learnt from its reports that
other units' reports joined (real people, nearly all), robustly (median and MAD), and a lone
report's height well outside it counts against it as a person. A height inside the band is
no evidence either way: a false report may be of a person's height too. A report whose box
the image's top cuts shows a body without its head, centred lower: only too high counts
(the bottom, too low); one cut at both, not at all.
"""
from __future__ import annotations

import numpy as np
from scipy.special import gammaln

#: Joined reports' heights kept per unit (the latest), and how many before the band counts.
HEIGHT_SAMPLES = 600
LEAST_HEIGHTS = 60
#: New heights between two computations of a unit's band (it moves slowly).
REFRESH = 20
#: Least spread of the band, metres (one sigma): people differ in build and pose more than
#: a calibrated unit's noise says, and a unit whose reports all lie on the floor has none.
LEAST_SPREAD = 0.05
#: Degrees of freedom of the band's Student t: a heavy tail for the person bent, sitting or
#: half hidden whom the joined reports seldom show.
TAIL_DOF = 4.0
#: Span of heights a false report may have (uniform), metres: about floor to head height.
FALSE_SPAN = 2.0


class Heights:
    """Per unit, the latest heights of its joined reports (a ring) and their band (median,
    spread), refreshed every REFRESH new heights."""

    def __init__(self, n_units: int):
        self.ring = np.zeros((n_units, HEIGHT_SAMPLES))
        self.added = np.zeros(n_units, dtype=np.int64)     # heights added, all time
        self.fresh = np.zeros(n_units, dtype=np.int64)     # ... when its band was computed
        self.centre = np.zeros(n_units)
        self.spread = np.full(n_units, np.inf)             # inf: not learnt yet

    def learn(self, sensor: np.ndarray, height: np.ndarray) -> None:
        """Add joined reports' heights (psn z, metres) of the ``sensor`` units."""
        for unit in np.unique(sensor).tolist():
            new = height[sensor == unit][-HEIGHT_SAMPLES:]
            slots = (self.added[unit] + np.arange(len(new))) % HEIGHT_SAMPLES
            self.ring[unit, slots] = new
            self.added[unit] += len(new)
            count = min(int(self.added[unit]), HEIGHT_SAMPLES)
            if count >= LEAST_HEIGHTS and self.added[unit] - self.fresh[unit] >= REFRESH:
                kept = self.ring[unit, :count]
                centre = float(np.median(kept))
                self.centre[unit] = centre
                self.spread[unit] = max(1.4826 * float(np.median(np.abs(kept - centre))),
                                        LEAST_SPREAD)
                self.fresh[unit] = self.added[unit]

    def log_ratio(self, sensor: np.ndarray, height: np.ndarray, low: np.ndarray,
                  high: np.ndarray) -> np.ndarray:
        """(N,) ln likelihood ratio person : false report of each report's height, never
        above 0 (a usual height is no evidence for), 0 for a unit not learnt yet, and 0 for
        a height below the band unless ``low`` (N,) says it counts, above unless ``high``."""
        spread = self.spread[sensor]
        out = np.zeros(len(sensor))
        x = (height - self.centre[sensor]) / np.where(np.isfinite(spread), spread, 1.0)
        counts = np.isfinite(spread) & np.where(x < 0.0, low, high)
        if counts.any():
            x, nu = x[counts], TAIL_DOF
            log_t = (gammaln(0.5 * (nu + 1.0)) - gammaln(0.5 * nu) - 0.5 * np.log(nu * np.pi)
                     - 0.5 * (nu + 1.0) * np.log1p(x * x / nu))
            out[counts] = np.minimum(log_t - np.log(spread[counts])
                                     + np.log(FALSE_SPAN), 0.0)
        return out

    def band(self, unit: int) -> tuple[float, float] | None:
        """(centre, spread) of a unit's band, metres; None before it is learnt."""
        if not np.isfinite(self.spread[unit]):
            return None
        return float(self.centre[unit]), float(self.spread[unit])


__all__ = ["Heights"]
