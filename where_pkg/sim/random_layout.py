"""Random PSN layouts: wall-mounted sensors around a rectangular room, for evaluation.

A method tuned to the hand-made layouts can fail on poses nobody drew; suites include seeded
random layouts so that every result also holds "for some layout we did not choose".
"""
from __future__ import annotations

import math
from typing import Any, Mapping

import numpy as np

from ..config import ConfigError
from ..layout import Layout, layout_from_dict
from ..sensors import DEFAULT_FOV

#: Keys of a ``layout: {random: {...}}`` block, with their defaults.
RANDOM_LAYOUT_DEFAULTS = {
    "sensors": 4,              # how many
    "room": [6.0, 5.0],        # width (x) and depth (y) of the room, metres; origin at a corner
    "height": [2.0, 2.8],      # mounting height range, metres
    "pitch": [10.0, 25.0],     # downward tilt range, degrees
    "range": [0.5, 5.0],       # each sensor's depth range, metres
    "min_overlap": 0.5,        # least floor area (m^2) each sensor must share with another
}
#: Torso height at which views must overlap, metres.
OVERLAP_HEIGHT = 1.0
#: Floor grid step for the overlap test, metres.
OVERLAP_STEP = 0.1
#: Layouts tried before giving up.
ATTEMPTS = 200


def random_layout(spec: Any, seed: int, where: str = "layout.random") -> Layout:
    """A seeded random layout: sensors on the walls, each looking into the room at a random
    point of its middle half, every one sharing at least ``min_overlap`` m^2 of view with
    another (at torso height), so that every sensor takes part in fusion.

    Raises ConfigError naming the key for a bad ``spec``, or when no such layout was found.
    """
    params = _params(spec, where)
    rng = np.random.default_rng(np.random.SeedSequence([seed, 0x5eed]))
    width, depth = params["room"]
    for _ in range(ATTEMPTS):
        layout = _draw(params, rng)
        if _overlaps(layout, width, depth, params["min_overlap"]):
            return layout
    raise ConfigError(f"{where}: no layout of {params['sensors']} sensors in a {width} x "
                      f"{depth} m room with every view overlapping another by "
                      f"{params['min_overlap']} m^2 in {ATTEMPTS} tries (seed {seed})")


def random_layout_room(spec: Any, where: str = "layout.random") -> tuple[float, float]:
    """Width and depth of the room a random layout is drawn around, metres."""
    return _params(spec, where)["room"]


def _params(spec: Any, where: str) -> dict:
    if spec is None:
        spec = {}
    if not isinstance(spec, Mapping) or set(spec) - set(RANDOM_LAYOUT_DEFAULTS):
        raise ConfigError(f"{where}: need a mapping with keys from "
                          f"{sorted(RANDOM_LAYOUT_DEFAULTS)}, got {spec!r}")
    params = {**RANDOM_LAYOUT_DEFAULTS, **spec}
    n = params["sensors"]
    if not isinstance(n, int) or isinstance(n, bool) or not 2 <= n <= 16:
        raise ConfigError(f"{where}.sensors: need a whole number in [2, 16], got {n!r}")
    for key in ("room", "height", "pitch", "range"):
        value = params[key]
        ok = (isinstance(value, (list, tuple)) and len(value) == 2
              and all(isinstance(v, (int, float)) and math.isfinite(v) for v in value))
        if key == "room":
            if not ok or min(value) <= 0:
                raise ConfigError(f"{where}.room: need two positive numbers [width, depth] "
                                  f"(metres), got {value!r}")
        elif not ok or not 0 <= value[0] <= value[1]:
            raise ConfigError(f"{where}.{key}: need two numbers [low, high], 0 <= low <= high,"
                              f" got {value!r}")
        params[key] = tuple(float(v) for v in value)
    if not params["pitch"][1] < 80:
        raise ConfigError(f"{where}.pitch: must stay below 80 degrees, got {params['pitch']!r}")
    overlap = params["min_overlap"]
    if not isinstance(overlap, (int, float)) or not overlap >= 0:
        raise ConfigError(f"{where}.min_overlap: need a number >= 0, got {overlap!r}")
    return params


def _draw(params: Mapping, rng: np.random.Generator) -> Layout:
    """One candidate: positions uniform along the perimeter, aims into the middle half."""
    width, depth = params["room"]
    perimeter = 2 * (width + depth)
    sensors = {}
    for i in range(params["sensors"]):
        s = rng.uniform(0, perimeter)
        if s < width:
            x, y = s, 0.0
        elif s < width + depth:
            x, y = width, s - width
        elif s < 2 * width + depth:
            x, y = 2 * width + depth - s, depth
        else:
            x, y = 0.0, perimeter - s
        aim = rng.uniform((0.25 * width, 0.25 * depth), (0.75 * width, 0.75 * depth))
        yaw = math.degrees(math.atan2(aim[1] - y, aim[0] - x))
        height = float(rng.uniform(*params["height"]))
        sensors[f"r{i + 1}"] = {
            "position": [round(x, 3), round(y, 3), round(height, 3)],
            "orientation": [0.0, round(float(rng.uniform(*params["pitch"])), 2),
                            round(yaw, 2)],
            "fov": list(DEFAULT_FOV), "range": list(params["range"])}
    return layout_from_dict({"frame_id": "psn", "sensors": sensors,
                             "fusion": {"method": "where"}}, source="random layout")


def _overlaps(layout: Layout, width: float, depth: float, min_overlap: float) -> bool:
    """Every sensor sees at least ``min_overlap`` m^2 of the room that another also sees."""
    xs = np.arange(OVERLAP_STEP / 2, width, OVERLAP_STEP)
    ys = np.arange(OVERLAP_STEP / 2, depth, OVERLAP_STEP)
    gx, gy = np.meshgrid(xs, ys)
    points = np.stack([gx.ravel(), gy.ravel(), np.full(gx.size, OVERLAP_HEIGHT)], axis=1)
    seen = np.array([layout.sensors[sid].geometry().in_view(points)
                     for sid in layout.sensor_ids])
    shared = seen & (seen.sum(axis=0) >= 2)
    return bool(np.all(shared.sum(axis=1) * OVERLAP_STEP ** 2 >= min_overlap))
