"""One PSN unit as the layout states it: the id, the pose of its body frame in psn, its
sensor model (field of view, range, image size) and what it measures; and the words for how
two units' views relate. Validated from the ``sensors`` block of a layout; every error
names the key and the value."""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from typing import Any, Mapping

from .config import ConfigError, refuse_unknown
from .geometry import SensorGeometry

#: A sensor id: a letter, then letters, digits and _. It names the unit's ROS namespace,
#: its topics and TF frames, so an id ROS refuses (``cam-1``) is refused here, once for
#: every tool.
SENSOR_ID = re.compile(r"[A-Za-z][A-Za-z0-9_]*")

#: Kinect v1 defaults, used where a sensor entry leaves them out.
DEFAULT_FOV = (57.0, 43.0)
DEFAULT_RANGE = (0.5, 4.5)
DEFAULT_IMAGE_SIZE = (640, 480)

PARALLEL = "parallel"
FACING = "facing"
PAIR_CONFIGURATIONS = (PARALLEL, FACING)
#: Pairs whose floor-plane headings differ by at most this are parallel, the rest facing.
PARALLEL_MAX_HEADING_DIFF_DEG = 45.0

_SENSOR_KEYS = {"position", "orientation", "fov", "range", "image_size", "measurement", "device",
                "oni", "rate"}
_MEASUREMENT_KEYS = {"point", "offset", "noise"}

#: What a unit's reported position is: the body's centre, or the near surface it sees.
CENTRE = "centre"
SURFACE = "surface"
MEASURED_POINTS = (CENTRE, SURFACE)
#: How far a near-surface report lies in front of the body centre, unless stated, metres.
DEFAULT_SURFACE_OFFSET = 0.10


@dataclass(frozen=True)
class Measurement:
    """What a unit reports: which point of a person, and (where known) how noisily.

    ``point`` is ``centre`` (skeleton trackers, this package's depth detector, floor points
    under a box) or ``surface`` (a detector that reports the near surface it sees, ``offset``
    metres in front of the centre along the ray). ``noise`` is the sigma of a report on the
    floor plane, metres; None leaves it to the fusion's prior. Both are priors: ``where``
    learns each unit's real bias and noise from the stream. ``declared`` is False for a
    sensor whose entry has no ``measurement``: the centre is then only a guess, and the
    fusion holds its bias less tightly.
    """

    point: str = CENTRE
    offset: float = 0.0
    noise: float | None = None
    declared: bool = False

    @property
    def surface_offset(self) -> float:
        """How far in front of the body centre a report lies, metres (0 for ``centre``)."""
        return self.offset if self.point == SURFACE else 0.0

    def to_dict(self) -> dict:
        out: dict = {"point": self.point}
        if self.point == SURFACE:
            out["offset"] = self.offset
        if self.noise is not None:
            out["noise"] = self.noise
        return out


@dataclass(frozen=True)
class SensorConfig:
    """One PSN unit's calibration (psn pose of its body frame) and sensor model."""

    id: str
    position: tuple[float, float, float]
    orientation: tuple[float, float, float]
    fov: tuple[float, float] = DEFAULT_FOV
    range: tuple[float, float] = DEFAULT_RANGE
    image_size: tuple[int, int] = DEFAULT_IMAGE_SIZE
    extra: Mapping[str, Any] = field(default_factory=dict)
    measurement: Measurement = field(default_factory=Measurement)

    def geometry(self) -> SensorGeometry:
        return SensorGeometry(self.position, self.orientation, self.fov, self.range,
                              self.image_size)

    def to_dict(self) -> dict:
        out = {"position": list(self.position), "orientation": list(self.orientation),
               "fov": list(self.fov), "range": list(self.range),
               "image_size": list(self.image_size)}
        if self.measurement != Measurement():
            out["measurement"] = self.measurement.to_dict()
        out.update(self.extra)
        return out


def parse_sensors(raw: Any, source: str) -> dict[str, SensorConfig]:
    if isinstance(raw, list):
        # A list of entries with 'id' is accepted too; ids must still be unique.
        entries = []
        for i, item in enumerate(raw):
            if not isinstance(item, Mapping) or "id" not in item:
                raise ConfigError(f"{source}: sensors[{i}] must be a mapping with an 'id', "
                                  f"got {item!r}")
            entries.append((item["id"], {k: v for k, v in item.items() if k != "id"}))
    elif isinstance(raw, Mapping):
        entries = list(raw.items())
    else:
        raise ConfigError(f"{source}: sensors must be a mapping of sensor id to settings, "
                          f"got {type(raw).__name__}")
    if not entries:
        raise ConfigError(f"{source}: sensors is empty; a PSN needs at least one sensor")
    sensors: dict[str, SensorConfig] = {}
    for sid, body in entries:
        if not isinstance(sid, str) or not SENSOR_ID.fullmatch(sid):
            raise ConfigError(f"{source}: sensor id {sid!r}: must be a letter, then letters, "
                              f"digits or _ (it names the unit's ROS namespace, topics and "
                              f"TF frames)")
        if sid in sensors:
            raise ConfigError(f"{source}: duplicate sensor id {sid!r}")
        sensors[sid] = _parse_sensor(sid, body, f"{source}: sensors.{sid}")
    return sensors


def _parse_sensor(sid: str, body: Any, where: str) -> SensorConfig:
    if not isinstance(body, Mapping):
        raise ConfigError(f"{where}: must be a mapping, got {body!r}")
    refuse_unknown(body, _SENSOR_KEYS, where)
    for key in ("position", "orientation"):
        if key not in body:
            raise ConfigError(f"{where}: missing key '{key}'")
    position = _numbers(body["position"], 3, f"{where}.position")
    orientation = _numbers(body["orientation"], 3, f"{where}.orientation")
    fov = _numbers(body.get("fov", DEFAULT_FOV), 2, f"{where}.fov")
    if not all(0.0 < f < 180.0 for f in fov):
        raise ConfigError(f"{where}.fov: each angle must be in (0, 180) degrees, got {list(fov)}")
    depth_range = _numbers(body.get("range", DEFAULT_RANGE), 2, f"{where}.range")
    if depth_range[0] < 0.0 or depth_range[0] >= depth_range[1]:
        raise ConfigError(f"{where}.range: need 0 <= min < max metres, got {list(depth_range)}")
    size = _numbers(body.get("image_size", DEFAULT_IMAGE_SIZE), 2, f"{where}.image_size")
    if not all(s >= 1 and float(s).is_integer() for s in size):
        raise ConfigError(f"{where}.image_size: need two positive whole pixel counts, "
                          f"got {list(size)}")
    measurement = (parse_measurement(body["measurement"], f"{where}.measurement")
                   if "measurement" in body else Measurement())
    extra = {k: body[k] for k in body if k not in ("position", "orientation", "fov", "range",
                                                   "image_size", "measurement")}
    return SensorConfig(sid, position, orientation, fov, depth_range,
                        (int(size[0]), int(size[1])), extra, measurement)


def parse_measurement(raw: Any, where: str) -> Measurement:
    """A sensor's ``measurement`` block: ``{point: centre|surface, offset: m, noise: m}``."""
    if not isinstance(raw, Mapping):
        raise ConfigError(f"{where}: must be a mapping {{point: centre|surface, offset: m, "
                          f"noise: m}}, got {raw!r}")
    refuse_unknown(raw, _MEASUREMENT_KEYS, where)
    point = raw.get("point", CENTRE)
    if point not in MEASURED_POINTS:
        raise ConfigError(f"{where}.point: must be one of {list(MEASURED_POINTS)}, got {point!r}")
    if "offset" in raw and point != SURFACE:
        raise ConfigError(f"{where}.offset: only a 'surface' report has an offset "
                          f"(point is {point!r}), got {raw['offset']!r}")
    offset = _metres(raw.get("offset", DEFAULT_SURFACE_OFFSET if point == SURFACE else 0.0),
                     f"{where}.offset", upper=1.0)
    noise = raw.get("noise")
    if noise is not None:
        noise = _metres(noise, f"{where}.noise", upper=5.0)
        if noise <= 0.0:
            raise ConfigError(f"{where}.noise: must be > 0 m (or left out), got {noise!r}")
    return Measurement(point, offset, noise, declared=True)


def _metres(value: Any, where: str, upper: float) -> float:
    if (isinstance(value, bool) or not isinstance(value, (int, float))
            or not math.isfinite(value) or not 0.0 <= value <= upper):
        raise ConfigError(f"{where}: must be a number of metres in [0, {upper}], got {value!r}")
    return float(value)


def _numbers(value: Any, count: int, where: str) -> tuple:
    if (not isinstance(value, (list, tuple)) or len(value) != count
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)):
        raise ConfigError(f"{where}: need a list of {count} numbers, got {value!r}")
    if not all(math.isfinite(v) for v in value):
        raise ConfigError(f"{where}: values must be finite, got {list(value)}")
    return tuple(float(v) for v in value)
