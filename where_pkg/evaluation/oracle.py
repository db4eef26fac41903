"""``where_oracle``: the ``where`` rule told a simulated scenario's true error model.

An evaluation-only method, the ceiling of what ``where`` could do if every prior were
right: each sensor's ``measurement`` states the point its units really report
(:func:`~where_pkg.sim.scenario.true_measurement`) and its real floor-plane noise
(:func:`sensor_noise`), and the ``fusion.where`` block the real calibration error (floor
translation and yaw) and depth noise (:func:`depth_noise`). It needs the scenario, so it
exists only for ``where_eval run``.

What ``where`` has no words for stays untold: a sensor's height and roll error, a depth
unit's pitch error, outliers, and the offset of a camera's box foot from the feet.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..geometry import SensorGeometry
from ..layout import Layout
from ..sim import Scenario
from ..sim.observe import CAMERA
from ..sim.scenario import true_measurement, with_measurements

#: The method's name in suites.
ORACLE = "where_oracle"
#: Methods ``where_eval run`` knows besides the fusion rules.
EVAL_METHODS = (ORACLE,)
#: Grid step of the room points a sensor's typical range is taken over, metres.
RANGE_STEP = 0.25
#: Largest noise a layout's measurement block takes, metres.
MAX_NOISE = 5.0


def oracle_layout(scenario: Scenario) -> Layout:
    """The scenario's layout (as written) with the true error model stated, fusing with
    ``where``; ConfigError naming the key if the ``where`` rule no longer takes one of
    ``calibration_error`` or ``depth_noise``."""
    layout = scenario.written_layout
    point = true_measurement(scenario.observation, scenario.body)
    measurements = {}
    for sid in layout.sensor_ids:
        noise = sensor_noise(scenario, layout.geometry(sid))
        measurements[sid] = dataclasses.replace(
            point, noise=min(noise, MAX_NOISE) if noise > 0.0 else None)
    cal = scenario.calibration
    where = {"calibration_error": {"translation": cal.translation, "rotation": cal.rotation},
             "depth_noise": depth_noise(scenario)}
    return with_measurements(layout, measurements, where).with_fusion("where")


def depth_noise(scenario: Scenario) -> float:
    """The ``where`` rule's ``depth_noise`` that is true for the scenario's units: sigma of
    the error along the ray per squared metre of range.

    A depth unit's is the scenario's ``depth_noise``. A camera's floor point errs along the
    ray by what an angle error delta of its foot ray makes of it, delta (h^2 + d^2) / h,
    about delta d^2 / h far out (h its height, d the floor distance): delta from the pixel
    noise (pixel_noise / fy) and the pitch calibration error, so its ``depth_noise`` is
    sqrt((pixel_noise / fy)^2 + pitch^2) / h, averaged over the cameras.
    """
    m = scenario.observation
    if m.unit_kind != CAMERA:
        return m.depth_noise
    pitch = math.radians(scenario.calibration.pitch)
    return float(np.mean([math.hypot(m.pixel_noise / geo.fy, pitch)
                          / max(float(geo.position[2]), 1e-6)
                          for geo in scenario.written_layout.geometries]))


def sensor_noise(scenario: Scenario, geo: SensorGeometry) -> float:
    """One floor-plane sigma for a sensor's reports, metres: the root mean square over the
    room points it sees (at the mean torso height) of

    - a depth unit: sqrt(position_noise^2 + lateral_noise^2 + (depth_noise * z^2)^2), z the
      point's optical depth;
    - a camera unit: sqrt(position_noise^2 + across^2 + along^2), the floor-plane errors of
      pixel_noise across the ray (pixel_noise / fx * range) and along it (pixel_noise / fy *
      (h^2 + d^2) / h, h the camera's height, d the floor distance).

    Outliers are left out (they are not Gaussian). 0 when the sensor sees none of the room.
    """
    m, body, room = scenario.observation, scenario.body, scenario.room
    torso = float(np.mean(body.height) * np.mean(body.torso))
    xs = np.arange(room.x[0], room.x[1] + RANGE_STEP / 2, RANGE_STEP)
    ys = np.arange(room.y[0], room.y[1] + RANGE_STEP / 2, RANGE_STEP)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    points = np.stack([gx.ravel(), gy.ravel(), np.full(gx.size, torso)], axis=-1)
    points = points[geo.in_view(points, vertical=False)]
    if not len(points):
        return 0.0
    if m.unit_kind == CAMERA:
        height = float(geo.position[2])
        floor = np.hypot(points[:, 0] - geo.position[0], points[:, 1] - geo.position[1])
        across = m.pixel_noise / geo.fx * np.hypot(floor, height)
        along = m.pixel_noise / geo.fy * (height ** 2 + floor ** 2) / max(height, 1e-6)
        variance = m.position_noise ** 2 + across ** 2 + along ** 2
    else:
        depth = geo.to_optical(points)[:, 2]
        variance = (m.position_noise ** 2 + m.lateral_noise ** 2
                    + (m.depth_noise * depth ** 2) ** 2)
    return float(math.sqrt(np.mean(variance)))
