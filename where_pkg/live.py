"""Live fusion of a running PSN: the latest frame of every live unit, checked and fused.

ROS-free: the fusion node feeds it messages already converted to core data and asks it for
the fused set and for each unit's health. Times are seconds (floats) on one clock.
"""
from __future__ import annotations

import collections
import logging
import math
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from .detections import Detection, DetectionError, FusedHuman, validate_detection
from .fusion import Fuser
from .geometry import SensorGeometry
from .layout import ConfigError, Layout

log = logging.getLogger(__name__)

#: Reasons a unit's message is refused, as counted in diagnostics.
REASONS = ("unknown_sensor", "wrong_topic", "frame_id", "future_stamp", "bad_stamp",
           "bad_detection", "duplicate_name")


def optical_frame(sensor: str) -> str:
    """The tf frame of a sensor's optical frame (x right, y down, z forward)."""
    return f"{sensor}_optical_frame"


def body_frame(sensor: str) -> str:
    """The tf frame of a sensor's body (x forward, y left, z up)."""
    return f"{sensor}_link"


@dataclass(frozen=True)
class LiveConfig:
    """How the live fusion treats time: a silent unit's age limit, the future tolerance."""

    max_age: float = 0.5        # s: a unit whose last frame is older is left out (stale)
    max_future: float = 0.5     # s: a stamp this far ahead of now is refused
    rate_window: float = 2.0    # s: the span over which a unit's rate is measured

    @classmethod
    def from_params(cls, params: dict, where: str = "~") -> "LiveConfig":
        values = {}
        for key, default in (("max_age", cls.max_age), ("max_future", cls.max_future),
                             ("rate_window", cls.rate_window)):
            value = params.get(key, default)
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value) or value <= 0:
                raise ConfigError(f"{where}{key}: must be a positive number of seconds, "
                                  f"got {value!r}")
            values[key] = float(value)
        return cls(**values)


@dataclass
class UnitState:
    """What the fusion knows of one unit."""

    sensor: str
    detections: tuple[Detection, ...] = ()
    stamp: float | None = None        # capture time of the latest accepted frame
    arrival: float | None = None      # when it arrived
    received: int = 0
    dropped: collections.Counter = field(default_factory=collections.Counter)
    arrivals: collections.deque = field(default_factory=collections.deque)

    def rate(self, now: float, window: float) -> float:
        while self.arrivals and now - self.arrivals[0] > window:
            self.arrivals.popleft()
        return len(self.arrivals) / window

    def age(self, now: float) -> float | None:
        return None if self.arrival is None else now - self.arrival


@dataclass(frozen=True)
class UnitHealth:
    """A unit's state as diagnostics report it."""

    sensor: str
    live: bool
    rate: float
    age: float | None
    received: int
    dropped: dict


class LiveFusion:
    """The latest accepted frame per unit; fused on demand from the live ones."""

    def __init__(self, layout: Layout, config: LiveConfig | None = None):
        self.layout = layout
        self.config = config or LiveConfig()
        self.fuser = Fuser(layout)
        self.units = {sid: UnitState(sid) for sid in layout.sensor_ids}

    def refuse(self, unit: str, sensor: str, frame_id: str, stamp: float,
               detections: Sequence[Detection], now: float) -> str | None:
        """Why a message that came on ``unit``'s topic and names ``sensor`` cannot be used
        (a REASONS entry, a colon, the detail), or None."""
        if sensor not in self.units:
            return f"unknown_sensor: {sensor!r} is not in the calibration"
        if sensor != unit:
            return f"wrong_topic: {sensor!r} published on {unit!r}'s topic"
        if frame_id != optical_frame(sensor):
            return (f"frame_id: {frame_id!r} does not match sensor {sensor!r} "
                    f"(expected {optical_frame(sensor)!r})")
        if not math.isfinite(stamp) or stamp <= 0:
            return f"bad_stamp: {stamp!r}"
        if stamp - now > self.config.max_future:
            return f"future_stamp: {stamp - now:.3f} s ahead of now"
        names = set()
        for det in detections:
            if det.sensor != sensor:
                return f"bad_detection: human names sensor {det.sensor!r} in {sensor!r}'s frame"
            if det.name in names:
                return f"duplicate_name: {det.name!r} twice in one frame"
            names.add(det.name)
            try:
                validate_detection(det, self.layout)
            except DetectionError as err:
                return f"bad_detection: {err}"
        return None

    def accept(self, unit_id: str, sensor: str, frame_id: str, stamp: float,
               detections: Sequence[Detection], now: float) -> str | None:
        """Take a frame that came on ``unit_id``'s topic; returns the refusal (counted
        against that unit) or None when taken."""
        unit = self.units[unit_id]
        reason = self.refuse(unit_id, sensor, frame_id, stamp, detections, now)
        if reason is not None:
            unit.dropped[reason.split(":", 1)[0]] += 1
            return reason
        unit.detections = tuple(detections)
        unit.stamp, unit.arrival = stamp, now
        unit.received += 1
        unit.arrivals.append(now)
        return None

    def live_units(self, now: float) -> list[UnitState]:
        return [u for u in self.units.values()
                if u.arrival is not None and now - u.arrival <= self.config.max_age]

    def fuse(self, now: float) -> tuple[float | None, list[FusedHuman], list[str]]:
        """(stamp of the newest frame used, fused humans, ids of the units used)."""
        live = self.live_units(now)
        detections = [d for u in live for d in u.detections]
        stamp = max((u.stamp for u in live), default=None)
        return stamp, self.fuser.fuse(detections), [u.sensor for u in live]

    def health(self, now: float) -> list[UnitHealth]:
        out = []
        for unit in self.units.values():
            age = unit.age(now)
            out.append(UnitHealth(unit.sensor, age is not None and age <= self.config.max_age,
                                  unit.rate(now, self.config.rate_window), age, unit.received,
                                  dict(unit.dropped)))
        return out


def floor_distances(detections: Sequence[Detection], geometry: SensorGeometry,
                    spots) -> np.ndarray:
    """(detections, spots) floor-plane distances, metres, from a unit's detections (optical
    frame, mapped to psn with ``geometry``, its calibration) to psn floor points ``spots``
    ((x, y) each): how the ground truth of a live run decides whom a detection reports."""
    optical = np.array([d.position for d in detections], dtype=float).reshape(-1, 3)
    points = geometry.to_psn(optical)[:, :2]
    spots = np.asarray(spots, dtype=float).reshape(-1, 2)
    return np.linalg.norm(points[:, None, :] - spots[None, :, :], axis=-1)


def seen_count(unit_frames, truth, layout: Layout, match_m: float = 0.6) -> int | None:
    """How many true people at least one unit reported: the ground-truth count of a fusion.

    ``unit_frames``: (sensor, capture stamp, detections in its optical frame) per unit;
    ``truth``: capture stamp -> {person id: (x, y) floor point in psn}. A detection, mapped
    to psn with the calibration, reports the nearest person within ``match_m`` on the floor.
    None when the truth of a unit's stamp is not known.
    """
    seen = set()
    for sensor, stamp, detections in unit_frames:
        people = truth.get(stamp)
        if people is None:
            return None
        if not people or not detections:
            continue
        ids = list(people)
        dist = floor_distances(detections, layout.geometry(sensor), [people[i] for i in ids])
        nearest = dist.argmin(axis=1)
        seen.update(ids[k] for k, row in zip(nearest, dist) if row[k] < match_m)
    return len(seen)
