"""Frames and sensor geometry: psn <-> sensor optical frame, pinhole projection, view tests.

Conventions (REP 103): the global ``psn`` frame has z up and the floor at z = 0. A sensor's
body frame has x forward, y left, z up; its optical frame has x right, y down, z forward, as
a depth camera reports points. The body orientation is R = Rz(yaw) Ry(pitch) Rx(roll), so a
positive pitch looks down.
"""
from __future__ import annotations

import math

import numpy as np

#: Columns are the optical axes (x right, y down, z forward) written in the body frame.
OPTICAL_TO_BODY = np.array([[0.0, 0.0, 1.0],
                            [-1.0, 0.0, 0.0],
                            [0.0, -1.0, 0.0]])


def rotation_rpy(roll_deg: float, pitch_deg: float, yaw_deg: float) -> np.ndarray:
    """Body-to-psn rotation R = Rz(yaw) Ry(pitch) Rx(roll), angles in degrees."""
    r, p, y = np.radians([roll_deg, pitch_deg, yaw_deg])
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    return rz @ ry @ rx


def rpy_from_rotation(rot: np.ndarray) -> tuple[float, float, float]:
    """Roll, pitch, yaw (degrees) of a body-to-psn rotation, so that
    ``rotation_rpy(*rpy)`` gives it back (R = Rz(yaw) Ry(pitch) Rx(roll)).

    A body looking straight up or down has only yaw -/+ roll defined; it is all put in yaw.
    """
    rot = np.asarray(rot, dtype=float)
    pitch = math.asin(float(np.clip(-rot[2, 0], -1.0, 1.0)))
    if abs(rot[2, 0]) < 1.0 - 1e-9:
        roll = math.atan2(rot[2, 1], rot[2, 2])
        yaw = math.atan2(rot[1, 0], rot[0, 0])
    else:
        roll, yaw = 0.0, math.atan2(-rot[0, 1], rot[1, 1])
    return math.degrees(roll), math.degrees(pitch), math.degrees(yaw)


def rotation_to_quaternion(rot: np.ndarray) -> tuple[float, float, float, float]:
    """Quaternion (x, y, z, w) of a rotation matrix, for tf."""
    m = rot
    trace = m[0, 0] + m[1, 1] + m[2, 2]
    if trace > 0.0:
        s = 2.0 * np.sqrt(trace + 1.0)
        w, x = 0.25 * s, (m[2, 1] - m[1, 2]) / s
        y, z = (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s
    else:
        i = int(np.argmax(np.diag(m)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(1.0 + m[i, i] - m[j, j] - m[k, k])
        q = np.empty(3)
        q[i] = 0.25 * s
        q[j] = (m[j, i] + m[i, j]) / s
        q[k] = (m[k, i] + m[i, k]) / s
        w = (m[k, j] - m[j, k]) / s
        x, y, z = q
    return float(x), float(y), float(z), float(w)


class SensorGeometry:
    """Pose, field of view and pinhole model of one depth sensor.

    Parameters
    ----------
    position : (3,) sensor body origin in psn, metres.
    orientation : (3,) roll, pitch, yaw of the body frame, degrees.
    fov : (2,) horizontal and vertical field of view, degrees.
    depth_range : (2,) nearest and farthest depth along the optical axis, metres.
    image_size : (2,) width and height, pixels.
    """

    def __init__(self, position, orientation, fov, depth_range, image_size):
        self.position = np.asarray(position, dtype=float).reshape(3)
        self.orientation = np.asarray(orientation, dtype=float).reshape(3)
        self.fov = np.asarray(fov, dtype=float).reshape(2)
        self.depth_range = np.asarray(depth_range, dtype=float).reshape(2)
        self.image_size = np.asarray(image_size, dtype=int).reshape(2)
        self.body_to_psn = rotation_rpy(*self.orientation)
        self.optical_to_psn = self.body_to_psn @ OPTICAL_TO_BODY
        self.half_fov = np.radians(self.fov) / 2.0
        self.tan_half_fov = np.tan(self.half_fov)
        width, height = self.image_size
        self.fx = (width / 2.0) / self.tan_half_fov[0]
        self.fy = (height / 2.0) / self.tan_half_fov[1]
        self.cx, self.cy = width / 2.0, height / 2.0
        forward = self.body_to_psn[:, 0]
        # Heading of the optical axis on the floor plane, for the paper's top-view angles.
        self.heading = float(np.arctan2(forward[1], forward[0]))

    def to_psn(self, points_optical: np.ndarray) -> np.ndarray:
        """Optical-frame points (..., 3) to psn."""
        return np.asarray(points_optical, dtype=float) @ self.optical_to_psn.T + self.position

    def to_optical(self, points_psn: np.ndarray) -> np.ndarray:
        """psn points (..., 3) to this sensor's optical frame."""
        return (np.asarray(points_psn, dtype=float) - self.position) @ self.optical_to_psn

    def project(self, points_optical: np.ndarray) -> np.ndarray:
        """Pixel coordinates (u, v) of optical-frame points (..., 3) with z > 0."""
        p = np.asarray(points_optical, dtype=float)
        z = p[..., 2]
        return np.stack([self.fx * p[..., 0] / z + self.cx, self.fy * p[..., 1] / z + self.cy], -1)

    def in_view(self, points_psn: np.ndarray, margin_m=0.0, vertical: bool = True) -> np.ndarray:
        """Whether psn points lie in the view frustum (angles and depth range).

        ``margin_m`` widens the frustum by that many metres sideways at the point's depth
        (scalar or one value per point), so a point that far outside still counts as in view.
        ``vertical=False`` ignores the vertical angle: people are tall, their centre may be
        off the vertical view while most of the body is in it.
        """
        p = self.to_optical(points_psn)
        z = p[..., 2]
        margin = np.asarray(margin_m, dtype=float)
        zpos = np.maximum(z, 1e-9)
        inside = (z >= self.depth_range[0] - margin) & (z <= self.depth_range[1] + margin)
        inside &= np.abs(p[..., 0]) <= self.tan_half_fov[0] * zpos + margin
        if vertical:
            inside &= np.abs(p[..., 1]) <= self.tan_half_fov[1] * zpos + margin
        return inside & (z > 0.0)

    def top_view_angle(self, points_psn: np.ndarray) -> np.ndarray:
        """Unsigned angle on the floor plane between the optical axis and the ray to each point.

        This is the general form of the paper's eq. for theta_i^n: measured from the sensor
        origin on the top view, whatever the layout.
        """
        p = np.asarray(points_psn, dtype=float)
        bearing = np.arctan2(p[..., 1] - self.position[1], p[..., 0] - self.position[0])
        return np.abs((bearing - self.heading + np.pi) % (2.0 * np.pi) - np.pi)
