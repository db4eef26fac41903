"""Simulated Kinect v1 depth images: a room, its furniture and articulated people, with the
sensor's noise, disparity quantisation, projector shadows and dropouts.

The static scene (floor, walls, ceiling, furniture boxes) is ray-cast once per renderer;
each frame only the people's body-part ellipsoids are drawn into a copy of it, each within
the pixel box of its outline. With rays ``d = (x, y, 1)`` (x = x/z, y = y/z through the pixel
centres) the ray / ellipsoid equation ``a t^2 + 2 b t + c = 0`` has ``a`` quadratic and ``b``
linear in (x, y) and ``c`` constant; its near root ``t`` is directly the depth z along the
optical axis, and ``1 / t = -b / c + sqrt((b^2 - a c) / c^2)``. Both terms are polynomials
of degree two in (x, y): over a part's box they are two small matrix products, (rows' powers
of y) (coefficients) (columns' powers of x). The frame is a buffer of inverse depth (largest
= nearest, a z-buffer without a division per pixel), which is also the Kinect's disparity
up to the factor f b.

Error model (Khoshelham & Elberink 2012, "Accuracy and resolution of Kinect depth data"):
the Kinect measures disparity ``d = f b / z`` against its projector's pattern; the random
error of z grows as ``noise * z^2``, which is a constant error in disparity, and the depth
is computed from disparity in steps of 1/8 pixel (so its resolution also falls as z^2).
Surfaces the camera sees but the projector, 7.5 cm to the camera's right, does not, give no
reading (the shadow band beside every near object), as do some pixels at depth jumps, a few
random ones, and anything nearer or farther than the sensor's range.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any, Mapping, Sequence

import numpy as np

from ..geometry import SensorGeometry
from ..config import ConfigError, parse_settings
from .body import BodyPose
from .people import Walls
from ..depth.camera import Intrinsics

#: A body part is drawn only if all of it is this far in front of the camera (metres):
#: nothing nearer than the Kinect's 0.5 m minimum range can be read anyway.
NEAR_PLANE = 0.05
#: Shadows narrower than this (disparity pixels) are not drawn: the Kinect's matching window
#: fills them in, and it keeps smooth surfaces free of one-pixel speckle.
SHADOW_TOLERANCE = 0.5
#: Corners of the unit cube, for the pixel boxes of furniture.
_CORNERS = np.array([[sx, sy, sz] for sx in (-1.0, 1.0) for sy in (-1.0, 1.0)
                     for sz in (-1.0, 1.0)])


def _inverse_depth_polynomials(axes: np.ndarray, radii: np.ndarray, centres: np.ndarray
                               ) -> tuple[np.ndarray, np.ndarray]:
    """Per ellipsoid (optical frame: unit ``axes`` as columns, semi-axes ``radii``, centre
    ``centres``, wholly in front of the camera), the ray polynomials of its inverse depth,
    and its outline's extent.

    With ``M = axes diag(radii^-2) axes^T`` the points t (x, y, 1) of the ray through image
    point (x, y) on the ellipsoid solve ``a t^2 + 2 b t + c = 0``: ``a = d^T M d``,
    ``b = -d^T M centre``, ``c = centre^T M centre - 1`` (> 0: the camera is outside). The
    near root is ``t = c / (-b + sqrt(b^2 - a c))``, so ``1 / t = -b / c + sqrt((b^2 - a c)
    / c^2)``: two polynomials in the ray, divided by c once here. The ray meets the
    ellipsoid where ``b^2 - a c = d^T S d >= 0``, ``S = M centre centre^T M - c M``: the
    outline is the conic S, and its tangents x = x0 (y = y0) solve ``l^T S^-1 l = 0`` for
    l = (1, 0, -x0).

    Returns
    -------
    coef : (N, 2, 3, 3) float32, the coefficients of ``(b^2 - a c) / c^2`` ([:, 0]) and of
        ``-b / c`` ([:, 1]), entry [i, j] of each multiplying ``y**i x**j``.
    extent : (N, 4) x_min, x_max, y_min, y_max of the outline, ray units x/z, y/z.
    """
    m = (axes / radii[:, None, :] ** 2) @ axes.transpose(0, 2, 1)
    mc = (m @ centres[:, :, None])[:, :, 0]
    c = np.sum(centres * mc, axis=1) - 1.0
    conic = mc[:, :, None] * mc[:, None, :] - c[:, None, None] * m
    s00, s01, s02 = conic[:, 0, 0], conic[:, 0, 1], conic[:, 0, 2]
    s11, s12, s22 = conic[:, 1, 1], conic[:, 1, 2], conic[:, 2, 2]
    # Entries of S^-1 up to a common factor (the adjugate): enough for l^T S^-1 l = 0.
    dual_22 = s00 * s11 - s01 ** 2
    extent = np.empty((len(centres), 4))
    for axis, (d_aa, d_a2) in enumerate(((s11 * s22 - s12 ** 2, s01 * s12 - s02 * s11),
                                         (s00 * s22 - s02 ** 2, s01 * s02 - s00 * s12))):
        mid = d_a2 / dual_22
        half = np.sqrt(np.maximum(mid ** 2 - d_aa / dual_22, 0.0))
        extent[:, 2 * axis] = mid - half
        extent[:, 2 * axis + 1] = mid + half
    coef = np.zeros((len(centres), 2, 3, 3))
    disc = conic / (c ** 2)[:, None, None]
    coef[:, 0, 0, 0] = disc[:, 2, 2]
    coef[:, 0, 0, 1] = 2.0 * disc[:, 0, 2]
    coef[:, 0, 0, 2] = disc[:, 0, 0]
    coef[:, 0, 1, 0] = 2.0 * disc[:, 1, 2]
    coef[:, 0, 2, 0] = disc[:, 1, 1]
    coef[:, 0, 1, 1] = 2.0 * disc[:, 0, 1]
    near = mc / c[:, None]
    coef[:, 1, 0, 0] = near[:, 2]
    coef[:, 1, 0, 1] = near[:, 0]
    coef[:, 1, 1, 0] = near[:, 1]
    return coef.astype(np.float32), extent


def _reach(disparity: np.ndarray) -> int:
    """Widest shadow an image's disparities can make, pixels: the largest minus the least."""
    return int(math.ceil(float(disparity.max() - disparity.min())))


@dataclass(frozen=True)
class KinectModel:
    """The depth errors of a Kinect v1 (defaults realistic; every one can be changed).

    Attributes
    ----------
    min_range, max_range : depths (m) outside which a pixel reads 0 (no reading).
    noise : sigma of the depth error is ``noise * z**2`` metres (Khoshelham & Elberink 2012:
        1.425e-3, i.e. 1.3 cm at 3 m); drawn in disparity, where it is constant.
    disparity_step : depth is computed from disparity in steps of this many pixels (1/8 on
        the Kinect, which gives depth steps of 2.9 mm at 1 m and 4.6 cm at 4 m at 640x480);
        0: none.
    focal_baseline : focal length times the projector-camera baseline, pixels * metres, of
        an image ``reference_width`` wide (580 px * 0.075 m); images of another width scale
        it with their width (a 320x240 image has half the focal length).
    reference_width : image width, pixels, at which ``focal_baseline`` holds.
    projector_right : the projector sits to the camera's right (+x of the optical frame), so
        shadows fall to the left of near objects, as on the Kinect; False: mirrored.
    shadows : surfaces the projector does not light give no reading.
    edge_dropout : probability that a pixel on the far side of a depth jump reads 0 (the
        Kinect's matching window straddles the jump there).
    edge_jump : a jump is a depth step between neighbouring pixels of more than this
        fraction of the depth.
    dropout : probability that any pixel reads 0 (speckle, dark or glossy spots).
    """

    min_range: float = 0.5
    max_range: float = 8.0
    noise: float = 1.425e-3
    disparity_step: float = 1.0 / 8.0
    focal_baseline: float = 580.0 * 0.075
    reference_width: int = 640
    projector_right: bool = True
    shadows: bool = True
    edge_dropout: float = 0.5
    edge_jump: float = 0.04
    dropout: float = 0.002

    def __post_init__(self):
        def need(ok: bool, name: str, what: str) -> None:
            if not ok:
                raise ConfigError(f"kinect.{name}: {what}, got {getattr(self, name)!r}")

        for f in fields(self):
            value = getattr(self, f.name)
            if f.type == "bool":
                need(isinstance(value, bool), f.name, "must be true or false")
            else:
                need(not isinstance(value, bool) and isinstance(value, (int, float))
                     and math.isfinite(value), f.name, "must be a finite number")
        need(self.min_range >= 0.0, "min_range", "must be >= 0")
        need(self.max_range > self.min_range, "max_range", "must be > min_range")
        need(self.noise >= 0.0, "noise", "must be >= 0")
        need(self.disparity_step >= 0.0, "disparity_step", "must be >= 0")
        need(self.focal_baseline > 0.0, "focal_baseline", "must be > 0")
        need(self.reference_width > 0, "reference_width", "must be > 0")
        need(self.edge_jump > 0.0, "edge_jump", "must be > 0")
        for name in ("edge_dropout", "dropout"):
            need(0.0 <= getattr(self, name) <= 1.0, name, "must be a probability in [0, 1]")

    @classmethod
    def from_dict(cls, values: Mapping[str, Any]) -> "KinectModel":
        """A model from a mapping of some of its fields (e.g. ROS parameters); ConfigError
        naming an unknown key or a bad value (``__post_init__`` checks the ranges)."""
        return parse_settings(cls, values, "kinect")

    def focal_baseline_at(self, width: int) -> float:
        """``focal_baseline`` of an image ``width`` pixels wide."""
        return self.focal_baseline * width / self.reference_width


@dataclass(frozen=True)
class Box:
    """A solid box standing in the room: ``centre`` (3,) psn, ``size`` (3,) full extents
    along its own axes, turned by ``yaw_deg`` about z."""

    centre: tuple[float, float, float]
    size: tuple[float, float, float]
    yaw_deg: float = 0.0


@dataclass(frozen=True)
class StaticScene:
    """What does not move: the room's walls (floor z = 0, ceiling at ``walls.height``) and
    furniture made of boxes."""

    walls: Walls
    boxes: tuple[Box, ...] = ()

    @classmethod
    def from_scenario(cls, scenario) -> "StaticScene":
        """The walls and furniture of a :class:`~where_pkg.sim.scenario.Scenario` (a chair or
        a table is several boxes); an empty room if it has no furniture."""
        boxes = tuple(Box(tuple(centre), tuple(size), piece.yaw)
                      for piece in scenario.furniture for centre, size in piece.boxes())
        return cls(scenario.walls, boxes)


class DepthRenderer:
    """Depth images of one sensor: the static scene once, people per frame, Kinect errors.

    Parameters
    ----------
    geometry : the pose the image is taken from (in the simulator, the sensor's true pose).
    intrinsics : the image (resolution and pinhole); e.g. 640x480 or 320x240 of the view.
    scene : the room and its furniture; the sensor must be inside the walls.
    model : the depth errors.
    rng : the noise's random stream; None: a fixed seed (0), so renders are reproducible.
        Each frame draws a few numbers from it (where to read the pre-drawn noise fields),
        so the same stream gives the same frames.
    """

    def __init__(self, geometry: SensorGeometry, intrinsics: Intrinsics, scene: StaticScene,
                 model: KinectModel = KinectModel(), rng: np.random.Generator | None = None):
        self.geometry = geometry
        self.intrinsics = intrinsics
        self.scene = scene
        self.model = model
        self.rng = np.random.default_rng(0) if rng is None else rng
        self.shape = (intrinsics.height, intrinsics.width)
        walls = scene.walls
        p = geometry.position
        if not (walls.x[0] < p[0] < walls.x[1] and walls.y[0] < p[1] < walls.y[1]
                and 0.0 < p[2] < walls.height):
            raise ValueError(f"renderer: the sensor at {p.tolist()} is outside the walls "
                             f"{walls.to_dict()}")
        self._rotation = geometry.optical_to_psn
        self._rx64 = intrinsics.ray_x.astype(float)
        self._ry64 = intrinsics.ray_y.astype(float)
        # (H, 3) rows [1, y, y^2] and (3, W) columns [1, x, x^2] of the rays x/z, y/z.
        self._powers_y = np.vander(self._ry64, 3, increasing=True).astype(np.float32)
        self._powers_x = np.ascontiguousarray(
            np.vander(self._rx64, 3, increasing=True).T.astype(np.float32))
        self._fb = np.float32(model.focal_baseline_at(intrinsics.width))
        #: (H, W) float32 ideal depth z of the static scene, metres (np.inf: nothing).
        self.background = self._static_depth()
        self.background.setflags(write=False)
        self._inverse_background = np.divide(np.float32(1.0), self.background)
        background_d = self._inverse_background * self._fb
        self._static_edges = self._edges(background_d)
        self._static_shadow = self._shadow_span(self._view(background_d), 0, self.shape[1],
                                                _reach(background_d))
        # Pre-drawn noise, read through a random window each frame (drawing 2 x 300k
        # numbers per frame would take longer than the rest of the frame).
        height, width = self.shape
        sigma = np.float32(model.noise * self._fb)
        self._noise = self.rng.standard_normal((2 * height, 2 * width), dtype=np.float32)
        self._noise *= sigma
        uniform = self.rng.random((2, 2 * height, 2 * width), dtype=np.float32)
        self._edge_drops = uniform[0] < model.edge_dropout
        self._drops = uniform[1] < model.dropout

    # -- ideal depth --------------------------------------------------------------------
    def ideal(self, bodies: Sequence[BodyPose]) -> tuple[np.ndarray, np.ndarray]:
        """Ideal depth of a frame: (H, W) float32 z metres (np.inf: nothing) and (H, W)
        int16 labels (-1 static scene, i body ``bodies[i]``)."""
        inverse, label, _ = self._draw(bodies, labels=True)
        with np.errstate(divide="ignore"):
            return np.divide(np.float32(1.0), inverse, out=inverse), label

    def _draw(self, bodies: Sequence[BodyPose], labels: bool
              ) -> tuple[np.ndarray, np.ndarray | None, tuple[int, int, int, int] | None]:
        """The inverse-depth buffer 1/z of a frame (0: nothing; the nearest surface has the
        largest), its labels (if asked) and the pixel box (r0, r1, c0, c1) holding every
        body pixel (None without bodies)."""
        inverse = self._inverse_background.copy()
        label = np.full(self.shape, -1, dtype=np.int16) if labels else None
        if not bodies:
            return inverse, label, None
        centres = np.concatenate([b.centres for b in bodies])
        axes = np.concatenate([b.axes for b in bodies])
        radii = np.concatenate([b.radii for b in bodies])
        owner = np.repeat(np.arange(len(bodies), dtype=np.int16),
                          [len(b.centres) for b in bodies])
        rot = self._rotation
        c_opt = (centres - self.geometry.position) @ rot
        axes_opt = np.einsum("ji,njk->nik", rot, axes)          # part axes, optical frame
        nearest = c_opt[:, 2] - np.sqrt(np.einsum("nj,nj->n", axes_opt[:, 2, :] ** 2,
                                                  radii ** 2))
        front = nearest > NEAR_PLANE
        if not front.any():
            return inverse, label, None
        coef, extent = _inverse_depth_polynomials(axes_opt[front], radii[front], c_opt[front])
        owner = owner[front]
        # Pixels whose ray lies within the outline's extent (and one more on each side, in
        # case rounding moved the outline), for the parts whose outline is in the image.
        height, width = self.shape
        c0, c1 = (np.searchsorted(self._rx64, extent[:, 0]),
                  np.searchsorted(self._rx64, extent[:, 1], "right"))
        r0, r1 = (np.searchsorted(self._ry64, extent[:, 2]),
                  np.searchsorted(self._ry64, extent[:, 3], "right"))
        drawn = np.flatnonzero((c1 > c0) & (r1 > r0)).tolist()
        c0, r0 = np.maximum(c0 - 1, 0), np.maximum(r0 - 1, 0)
        c1, r1 = np.minimum(c1 + 1, width), np.minimum(r1 + 1, height)
        if not drawn:
            return inverse, label, None
        powers_x, powers_y = self._powers_x, self._powers_y
        r0, r1, c0, c1 = r0.tolist(), r1.tolist(), c0.tolist(), c1.tolist()
        with np.errstate(invalid="ignore"):
            for k in drawn:
                rows, cols = slice(r0[k], r1[k]), slice(c0[k], c1[k])
                # (b^2 - a c) / c^2 and -b / c over the part's box, polynomials in the ray
                # (x/z, y/z) evaluated as (rows' powers) (coefficients) (columns' powers).
                disc, near = (powers_y[rows] @ coef[k]) @ powers_x[:, cols]
                np.sqrt(disc, out=disc)                          # NaN off the ellipsoid
                disc += near                                     # 1 / z of the near side
                zone = inverse[rows, cols]
                if label is None:
                    np.fmax(zone, disc, out=zone)
                else:
                    hit = disc > zone
                    np.copyto(zone, disc, where=hit)
                    np.copyto(label[rows, cols], owner[k], where=hit)
        return inverse, label, (min(r0[k] for k in drawn), max(r1[k] for k in drawn),
                                min(c0[k] for k in drawn), max(c1[k] for k in drawn))

    def _boxes(self, centres: np.ndarray, half_axes: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray]:
        """Pixel boxes (N, 4) rows r0:r1, columns c0:c1 whose centres the projections of the
        boxes ``centres`` + ``half_axes`` @ (+-1, +-1, +-1) (optical frame) may cover (the
        projected corners' extent), and whether each is in front of the camera and in the
        image."""
        corners = centres[:, None, :] + np.einsum("nij,sj->nsi", half_axes, _CORNERS)
        depth = corners[..., 2]
        front = depth.min(axis=1) > NEAR_PLANE
        depth = np.where(front[:, None], depth, 1.0)
        intr = self.intrinsics
        u = intr.fx * corners[..., 0] / depth + intr.cx
        v = intr.fy * corners[..., 1] / depth + intr.cy
        height, width = self.shape
        # Pixel i's centre is at i + 0.5: the first and last centres inside [min, max].
        c0 = np.clip(np.ceil(u.min(axis=1) - 0.5), 0, width)
        c1 = np.clip(np.floor(u.max(axis=1) - 0.5) + 1, 0, width)
        r0 = np.clip(np.ceil(v.min(axis=1) - 0.5), 0, height)
        r1 = np.clip(np.floor(v.max(axis=1) - 0.5) + 1, 0, height)
        boxes = np.column_stack([r0, r1, c0, c1]).astype(int)
        return boxes, front & (c1 > c0) & (r1 > r0)

    def _static_depth(self) -> np.ndarray:
        """Ray-cast the room's inside and the boxes over all pixels (once), float64 -> 32."""
        rot, origin = self._rotation, self.geometry.position
        height, width = self.shape
        rays = np.empty((height, width, 3))
        for i in range(3):
            rays[..., i] = (rot[i, 0] * self._rx64[None, :] + rot[i, 1] * self._ry64[:, None]
                            + rot[i, 2])
        walls = self.scene.walls
        lo = np.array([walls.x[0], walls.y[0], 0.0])
        hi = np.array([walls.x[1], walls.y[1], walls.height])
        with np.errstate(divide="ignore", invalid="ignore"):
            # Inside the room a ray leaves through one wall, floor or ceiling: the nearest
            # exit over the three axes is the depth (the ray's optical z is 1).
            exits = np.where(rays > 0.0, (hi - origin) / rays,
                             np.where(rays < 0.0, (lo - origin) / rays, np.inf))
            z = exits.min(axis=-1)
            for box in self.scene.boxes:
                self._cast_box(box, rays, z)
        return z.astype(np.float32)

    def _cast_box(self, box: Box, rays: np.ndarray, z: np.ndarray) -> None:
        """Lower ``z`` where the rays hit ``box`` (slab test within its projected box)."""
        yaw = math.radians(box.yaw_deg)
        turn = np.array([[math.cos(yaw), -math.sin(yaw), 0.0],
                         [math.sin(yaw), math.cos(yaw), 0.0], [0.0, 0.0, 1.0]])
        half = np.asarray(box.size, dtype=float) / 2.0
        centre_opt = (np.asarray(box.centre, dtype=float) - self.geometry.position) @ \
            self._rotation
        half_axes = (self._rotation.T @ turn) * half[None, :]
        (bounds,), (front,) = self._boxes(centre_opt[None], half_axes[None])
        if front:
            r0, r1, c0, c1 = bounds
        elif np.einsum("sj,ij->si", _CORNERS, half_axes)[:, 2].max() + centre_opt[2] > 0.0:
            r0, r1, c0, c1 = 0, self.shape[0], 0, self.shape[1]  # straddles the camera plane
        else:
            return
        local_rays = rays[r0:r1, c0:c1] @ turn                   # into the box's axes
        origin = turn.T @ (self.geometry.position - np.asarray(box.centre, dtype=float))
        t1 = (-half - origin) / local_rays
        t2 = (half - origin) / local_rays
        t_in = np.fmax.reduce(np.fmin(t1, t2), axis=-1)
        t_out = np.fmin.reduce(np.fmax(t1, t2), axis=-1)
        hit = (t_in <= t_out) & (t_in > 0.0)
        zone = z[r0:r1, c0:c1]
        np.copyto(zone, np.minimum(zone, t_in), where=hit)

    # -- the Kinect's errors ------------------------------------------------------------
    def render(self, bodies: Sequence[BodyPose]) -> np.ndarray:
        """A depth frame as a Kinect v1 reports it: (H, W) uint16 millimetres, 0 = none."""
        model = self.model
        inverse, _, region = self._draw(bodies, labels=False)
        d = np.multiply(inverse, self._fb, out=inverse)         # disparity, pixels
        drop = self._shadows(d, region) if model.shadows else np.zeros(self.shape, bool)
        edges = self._static_edges.copy()
        if region is not None:
            self._edges_in(d, edges, *region)
        height, width = self.shape
        oy, ox, uy, ux, vy, vx = self.rng.integers(0, [height, width] * 3, endpoint=True)
        d += self._noise[oy:oy + height, ox:ox + width]
        if model.disparity_step > 0.0:
            d *= np.float32(1.0 / model.disparity_step)
            np.rint(d, out=d)
            d *= np.float32(model.disparity_step)
        with np.errstate(divide="ignore"):
            depth = np.divide(self._fb * np.float32(1000.0), d, out=d)   # mm; <= 0, inf: out
        drop |= edges & self._edge_drops[uy:uy + height, ux:ux + width]
        drop |= self._drops[vy:vy + height, vx:vx + width]
        drop |= depth < np.float32(1000.0 * model.min_range)
        drop |= depth > np.float32(1000.0 * model.max_range)
        np.rint(depth, out=depth)
        depth[drop] = 0.0
        return depth.astype(np.uint16)

    def _edges(self, d: np.ndarray) -> np.ndarray:
        """Pixels on the far side of a depth jump (4-neighbourhood), from disparity."""
        edges = np.zeros(self.shape, dtype=bool)
        self._edges_in(d, edges, 0, self.shape[0], 0, self.shape[1], pad=0)
        return edges

    def _edges_in(self, d: np.ndarray, edges: np.ndarray, r0: int, r1: int, c0: int, c1: int,
                  pad: int = 1) -> None:
        """Recompute ``edges`` on rows r0:r1, columns c0:c1 grown by ``pad`` pixels (enough
        to catch the jumps at the bodies' outlines), looking one pixel further still."""
        height, width = self.shape
        w0, w1 = max(r0 - pad - 1, 0), min(r1 + pad + 1, height)
        v0, v1 = max(c0 - pad - 1, 0), min(c1 + pad + 1, width)
        win = d[w0:w1, v0:v1]
        # Far side of a jump: a disparity below (1 - edge_jump) times its neighbour's.
        lower = win * np.float32(1.0 - self.model.edge_jump)
        out = np.zeros(win.shape, dtype=bool)
        out[:, :-1] |= win[:, :-1] < lower[:, 1:]
        out[:, 1:] |= win[:, 1:] < lower[:, :-1]
        out[:-1] |= win[:-1] < lower[1:]
        out[1:] |= win[1:] < lower[:-1]
        # Only the grown box is written: its outer ring saw both neighbours in the window.
        a0, a1 = max(r0 - pad, 0), min(r1 + pad, height)
        b0, b1 = max(c0 - pad, 0), min(c1 + pad, width)
        edges[a0:a1, b0:b1] = out[a0 - w0:a1 - w0, b0 - v0:b1 - v0]

    def _view(self, image: np.ndarray) -> np.ndarray:
        """``image`` with the projector on the right: mirrored if it is on the left."""
        return image if self.model.projector_right else image[:, ::-1]

    def _shadow_span(self, d: np.ndarray, c0: int, c1: int, reach: int) -> np.ndarray:
        """Projector shadows (projector to the right) of the columns c0:c1 of the rows ``d``.

        A pixel at column u and disparity d(u) lies at column q(u) = u - d(u) of the
        projector's image; along a row the lit points' q increase, so a pixel is hidden from
        the projector when a pixel to its right has a smaller q. Only pixels up to
        ``reach`` >= max d - min d to the right can: the least q over (u, u + reach] is read
        from a table of minima over runs of 2^j pixels (two overlapping runs cover it).
        """
        width = d.shape[1]
        if reach < 1:
            return np.zeros((d.shape[0], c1 - c0), dtype=bool)
        end = min(c1 + reach, width)
        rows, length = d.shape[0], end - c0 + reach
        # q of each row, then +inf for `reach` columns: runs never cross into the next row,
        # so the table is built on the flat buffer (contiguous, fast).
        q = np.full((rows, length), np.inf, dtype=np.float32)
        np.subtract(np.arange(c0, end, dtype=np.float32), d[:, c0:end], out=q[:, :end - c0])
        least, spare = q.reshape(-1).copy(), np.empty(rows * length, dtype=np.float32)
        run = 1
        while 2 * run <= reach:
            np.minimum(least[:-run], least[run:], out=spare[:-run])
            least, spare = spare, least
            run *= 2
        n = c1 - c0
        table = least.reshape(rows, length)
        # Least q over (u, u + reach]: runs starting at u + 1 and at u + reach - run + 1.
        right = np.minimum(table[:, 1:n + 1], table[:, reach - run + 1:reach - run + 1 + n])
        right += np.float32(SHADOW_TOLERANCE)
        return q[:, :n] > right

    def _shadows(self, d: np.ndarray, region: tuple[int, int, int, int] | None) -> np.ndarray:
        """Projector shadows of a frame: the static ones, redone where people may cast or
        receive them (their rows, from the bodies' far edge to as far as a shadow reaches)."""
        shadow = self._static_shadow.copy()
        if region is not None:
            width = self.shape[1]
            r0, r1, c0, c1 = region
            if not self.model.projector_right:
                c0, c1 = width - c1, width - c0
            rows = self._view(d)[r0:r1]
            reach = _reach(rows)
            start = max(c0 - reach, 0)
            shadow[r0:r1, start:c1] = self._shadow_span(rows, start, c1, reach)
        return self._view(shadow)
