"""Constructed scenes: people placed by hand and the sensors that saw them, as one frame.

The paper gives no positions for its figures; its scenes are rebuilt as files of this kind
(``test/scenarios/``), shared by the tests, the demo and the docs. A scene file holds a
layout, the people (floor point, height, which sensors detected them), a per-sensor
calibration offset (how far off that sensor's detections land in psn), and the counts each
method is expected to keep.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

from ..detections import Detection
from ..geometry import SensorGeometry
from ..config import ConfigError, read_yaml
from ..layout import Layout, layout_from_dict, resolve_layout

#: Torso centre height as a fraction of body height; body width for ROIs, metres.
TORSO_HEIGHT_FRACTION = 0.6
BODY_WIDTH = 0.45
#: How far in front of a person's centre (towards the sensor, along the floor) the units
#: of a scene report them, unless the scene file says (``surface_offset``): 0, as the
#: paper's skeleton-tracking units report the body centre; a depth detector that sees the
#: near surface would be ~0.1 m. The scene's sensors declare it (``measurement``).
SURFACE_OFFSET = 0.0


@dataclass(frozen=True)
class PlacedPerson:
    """A person standing at ``floor`` (psn x, y), detected by the units in ``seen_by``."""

    id: str
    floor: tuple[float, float]
    height: float = 1.75
    seen_by: tuple[str, ...] = ()
    names: Mapping[str, str] = field(default_factory=dict)


@dataclass
class Scene:
    """One constructed frame: its layout, people, the detections they give, expectations."""

    description: str
    layout: Layout
    people: list[PlacedPerson]
    detections: list[Detection]
    source_of: dict[tuple[str, str], str]      # (sensor, name) -> person id
    expected_count: dict[str, int]             # method -> number of humans kept
    expected_kept: dict[str, str]              # person id -> sensor whose detection is kept


def person_box(geometry: SensorGeometry, floor_xy, height: float) -> np.ndarray:
    """Corners (4, 3) of a person's upright box, facing the sensor, in its optical frame."""
    foot = np.array([floor_xy[0], floor_xy[1], 0.0])
    ray = foot[:2] - geometry.position[:2]
    across = np.array([-ray[1], ray[0], 0.0]) / max(np.linalg.norm(ray), 1e-9)
    half = across * BODY_WIDTH / 2.0
    up = np.array([0.0, 0.0, height])
    corners = np.stack([foot - half, foot + half, foot - half + up, foot + half + up])
    return geometry.to_optical(corners)


def roi_of(geometry: SensorGeometry, floor_xy, height: float) -> tuple | None:
    """Pinhole ROI (x, y, w, h) of a person, clipped to the image; None when not in it."""
    corners = person_box(geometry, floor_xy, height)
    if np.any(corners[:, 2] <= 0.05):
        return None
    uv = geometry.project(corners)
    width, img_h = geometry.image_size
    x0, y0 = np.clip(uv.min(axis=0), 0, [width, img_h])
    x1, y1 = np.clip(uv.max(axis=0), 0, [width, img_h])
    if x1 - x0 < 1.0 or y1 - y0 < 1.0:
        return None
    return (float(np.floor(x0)), float(np.floor(y0)), float(np.ceil(x1 - x0)),
            float(np.ceil(y1 - y0)))


def load_scene(path: str) -> Scene:
    """Read a constructed scene file; errors name the file, the key and the value."""
    data = read_yaml(path, "scene")
    if not isinstance(data, Mapping):
        raise ConfigError(f"{path}: a scene must be a mapping")
    layout = resolve_layout(data.get("layout"), os.path.dirname(os.path.abspath(path)), path)
    offsets = {}
    for sid, value in (data.get("sensor_offsets") or {}).items():
        if sid not in layout.index:
            raise ConfigError(f"{path}: sensor_offsets: unknown sensor {sid!r}")
        vec = np.zeros(3)
        vec[:len(value)] = value
        offsets[sid] = vec
    people = [_parse_person(item, i, layout, path) for i, item in
              enumerate(data.get("people") or [])]
    surface = data.get("surface_offset", SURFACE_OFFSET)
    if isinstance(surface, bool) or not isinstance(surface, (int, float)) or surface < 0:
        raise ConfigError(f"{path}: surface_offset must be a number >= 0 metres, got {surface!r}")
    data_layout = layout.to_dict()
    for body in data_layout["sensors"].values():
        body.setdefault("measurement", {"point": "surface", "offset": float(surface)}
                        if surface > 0 else {"point": "centre"})
    layout = layout_from_dict(data_layout, source=layout.source)
    detections, source_of = scene_detections(layout, people, offsets, path, float(surface))
    return Scene(str(data.get("description", "")), layout, people, detections, source_of,
                 {str(k): int(v) for k, v in (data.get("expected") or {}).items()},
                 {str(k): str(v) for k, v in (data.get("expected_kept") or {}).items()})


def _parse_person(item: Any, i: int, layout: Layout, path: str) -> PlacedPerson:
    where = f"{path}: people[{i}]"
    if not isinstance(item, Mapping) or "id" not in item or "floor" not in item:
        raise ConfigError(f"{where}: need at least 'id' and 'floor', got {item!r}")
    seen_by = tuple(item.get("seen_by") or ())
    for sid in seen_by:
        if sid not in layout.index:
            raise ConfigError(f"{where}.seen_by: unknown sensor {sid!r}")
    return PlacedPerson(str(item["id"]), tuple(float(v) for v in item["floor"]),
                        float(item.get("height", 1.75)), seen_by, dict(item.get("names") or {}))


def scene_detections(layout: Layout, people: list[PlacedPerson], offsets: Mapping,
                     where: str = "<scene>", surface_offset: float = SURFACE_OFFSET
                     ) -> tuple[list[Detection], dict]:
    """The detection each sensor makes of each person it saw, in its optical frame.

    A sensor's detection lands at the person's torso, moved ``surface_offset`` towards the
    sensor (the near surface a depth detector sees), plus that sensor's calibration offset
    (in psn); units name their people p01, p02, ... in the order of the file.
    """
    counters = {sid: 0 for sid in layout.sensor_ids}
    detections, source_of = [], {}
    for person in people:
        for sid in person.seen_by:
            geo = layout.geometry(sid)
            roi = roi_of(geo, person.floor, person.height)
            if roi is None:
                raise ConfigError(f"{where}: person {person.id} is not in the image of {sid}")
            counters[sid] += 1
            name = person.names.get(sid, f"p{counters[sid]:02d}")
            torso = np.array([person.floor[0], person.floor[1],
                              TORSO_HEIGHT_FRACTION * person.height])
            ray = torso[:2] - geo.position[:2]
            torso[:2] -= surface_offset * ray / max(float(np.linalg.norm(ray)), 1e-9)
            torso = torso + offsets.get(sid, np.zeros(3))
            optical = geo.to_optical(torso)
            detections.append(Detection(sid, name, tuple(float(v) for v in optical), roi))
            source_of[(sid, name)] = person.id
    return detections, source_of
