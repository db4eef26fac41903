"""The floor plane a depth unit stands on, in its optical frame: from the calibration, refined
on the background's level surfaces; it gives every point its height and floor position."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..geometry import SensorGeometry

#: Sampled points kept when fitting the floor plane (enough for a well-determined fit).
FLOOR_FIT_POINTS = 20000
#: Floor points are where the background's surface normal is within 20 degrees of vertical.
FLOOR_LEVEL_COS = math.cos(math.radians(20.0))


@dataclass(frozen=True, eq=False)
class FloorPlane:
    """The floor in a sensor's optical frame: height over it is ``normal . p + offset``.

    ``across`` and ``along`` are unit vectors on the plane (the optical x axis and the
    forward direction, projected), so that (across . p, along . p) are floor coordinates
    with the sensor above the origin.
    """

    normal: np.ndarray
    offset: float
    across: np.ndarray = field(init=False, repr=False)
    along: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        normal = np.asarray(self.normal, dtype=float) / np.linalg.norm(self.normal)
        across = np.array([1.0, 0.0, 0.0]) - normal[0] * normal
        across /= np.linalg.norm(across)
        object.__setattr__(self, "normal", normal)
        object.__setattr__(self, "offset", float(self.offset))
        object.__setattr__(self, "across", across)
        object.__setattr__(self, "along", np.cross(normal, across))

    @classmethod
    def from_geometry(cls, geometry: SensorGeometry) -> "FloorPlane":
        """The floor z = 0 of the psn frame, seen from a sensor's (calibrated) pose."""
        return cls(geometry.optical_to_psn[2, :].copy(), float(geometry.position[2]))

    def height(self, points: np.ndarray) -> np.ndarray:
        """Height over the floor of optical points (..., 3)."""
        return np.asarray(points) @ self.normal + self.offset

    def point(self, across: float, along: float, height: float) -> np.ndarray:
        """The optical point (3,) at floor coordinates (across, along) and ``height``."""
        return across * self.across + along * self.along + (height - self.offset) * self.normal

    def angle_to(self, other: "FloorPlane") -> float:
        """Angle between the two planes' normals, degrees."""
        return math.degrees(math.acos(float(np.clip(self.normal @ other.normal, -1.0, 1.0))))

    def fit(self, points: np.ndarray, search: float, max_tilt: float, max_shift: float,
            min_points: int = 200) -> "FloorPlane | None":
        """The floor refined on optical points (N, 3) of the static scene, starting from this
        plane; None if too few points lie near it or the fit strays too far from it.

        Points within ``search`` of the plane are fitted (least squares, orthogonal), then
        the band shrinks round the new plane, twice, so that wall feet and furniture legs
        drop out.
        """
        plane: FloorPlane = self
        for band in (search, 0.4 * search, 0.2 * search):
            near = points[np.abs(plane.height(points)) < band]
            if len(near) < min_points:
                return None
            centre = near.mean(axis=0)
            normal = np.linalg.svd(near - centre, full_matrices=False)[2][2]
            if normal @ self.normal < 0.0:
                normal = -normal
            plane = FloorPlane(normal, float(-normal @ centre))
        if plane.angle_to(self) > max_tilt or abs(plane.offset - self.offset) > max_shift:
            return None
        return plane
