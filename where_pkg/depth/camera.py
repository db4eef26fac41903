"""The pinhole model of a depth image: intrinsics, back-projection of depth pixels to points.

Intrinsics follow :class:`~where_pkg.geometry.SensorGeometry`: the principal point is the
image centre, the focal lengths come from the field of view. A depth value is the distance
along the optical axis (z), as OpenNI reports it, in millimetres; 0 means "no reading".
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import Sequence

import numpy as np

from ..geometry import SensorGeometry


@dataclass(frozen=True)
class Intrinsics:
    """Size and pinhole parameters of one depth image, pixels."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    def __post_init__(self):
        if self.width <= 0 or self.height <= 0:
            raise ValueError(f"image size must be positive, got {self.width}x{self.height}")
        if not (self.fx > 0 and self.fy > 0):
            raise ValueError(f"focal lengths must be positive, got fx {self.fx}, fy {self.fy}")

    @classmethod
    def from_fov(cls, fov_deg: Sequence[float], size: Sequence[int]) -> "Intrinsics":
        """From horizontal and vertical field of view (degrees) and (width, height)."""
        width, height = int(size[0]), int(size[1])
        fx = (width / 2.0) / math.tan(math.radians(fov_deg[0]) / 2.0)
        fy = (height / 2.0) / math.tan(math.radians(fov_deg[1]) / 2.0)
        return cls(width, height, fx, fy, width / 2.0, height / 2.0)

    @classmethod
    def from_geometry(cls, geometry: SensorGeometry,
                      size: Sequence[int] | None = None) -> "Intrinsics":
        """A sensor's image (its calibrated fov); ``size`` another resolution of it."""
        return cls.from_fov(geometry.fov, geometry.image_size if size is None else size)

    @property
    def size(self) -> tuple[int, int]:
        """(width, height)."""
        return self.width, self.height

    @property
    def fov(self) -> tuple[float, float]:
        """Horizontal and vertical field of view, degrees."""
        return (math.degrees(2.0 * math.atan(self.width / 2.0 / self.fx)),
                math.degrees(2.0 * math.atan(self.height / 2.0 / self.fy)))

    def scaled(self, size: Sequence[int]) -> "Intrinsics":
        """The same view at another resolution (a camera's other depth mode)."""
        sx, sy = size[0] / self.width, size[1] / self.height
        return Intrinsics(int(size[0]), int(size[1]), self.fx * sx, self.fy * sy,
                          self.cx * sx, self.cy * sy)

    @cached_property
    def ray_x(self) -> np.ndarray:
        """(width,) x/z of the ray through each pixel column's centre."""
        return ((np.arange(self.width) + 0.5 - self.cx) / self.fx).astype(np.float32)

    @cached_property
    def ray_y(self) -> np.ndarray:
        """(height,) y/z of the ray through each pixel row's centre."""
        return ((np.arange(self.height) + 0.5 - self.cy) / self.fy).astype(np.float32)

    def project(self, points_optical: np.ndarray) -> np.ndarray:
        """Pixel coordinates (u, v) of optical-frame points (..., 3) with z > 0."""
        p = np.asarray(points_optical, dtype=float)
        z = p[..., 2]
        return np.stack([self.fx * p[..., 0] / z + self.cx, self.fy * p[..., 1] / z + self.cy], -1)
