"""One PSN unit as the layout states it: the id, the pose of its body frame in psn, its
sensor model (field of view, range, image size) and what it measures; and the words for how
two units' views relate. Validated from the ``sensors`` block of a layout; every error
names the key and the value."""
from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Any, Literal, Mapping

from .config import ConfigError, parse_settings, setting, setting_value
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
PairConfiguration = Literal["parallel", "facing"]
#: Pairs whose floor-plane headings differ by at most this are parallel, the rest facing.
PARALLEL_MAX_HEADING_DIFF_DEG = 45.0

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


def _sensor_range(value: Any, key: str) -> tuple[float, float]:
    low, high = setting_value(tuple[float, float], value, key)
    if low < 0.0 or low >= high:
        raise ConfigError(f"{key}: need 0 <= min < max metres, got {list(value)}")
    return low, high


@dataclass(frozen=True)
class _SensorEntry:
    """A ``sensors`` entry as written: the pose of the body frame (metres, degrees roll,
    pitch, yaw) is required; the sensor model defaults to a Kinect v1; ``device``, ``oni``,
    ``rate`` and ``background_oni`` (a recording of the empty room) are the openni2 unit's,
    checked when it opens them."""

    position: tuple[float, float, float] = setting()
    orientation: tuple[float, float, float] = setting()
    fov: tuple[float, float] = setting(DEFAULT_FOV, above=0.0, below=180.0, unit="degrees")
    range: tuple[float, float] = setting(DEFAULT_RANGE, parse=_sensor_range)
    image_size: tuple[int, int] = setting(DEFAULT_IMAGE_SIZE, minimum=1, unit="pixels")
    measurement: Any = None
    device: Any = None
    oni: Any = None
    rate: Any = None
    background_oni: Any = None


#: The keys of an entry kept as given, for the unit that reads them.
_UNIT_KEYS = ("device", "oni", "rate", "background_oni")


def _parse_sensor(sid: str, body: Any, where: str) -> SensorConfig:
    entry = parse_settings(_SensorEntry, body, where)
    measurement = (parse_measurement(entry.measurement, f"{where}.measurement")
                   if entry.measurement is not None else Measurement())
    extra = {k: body[k] for k in _UNIT_KEYS if k in body}
    return SensorConfig(sid, entry.position, entry.orientation, entry.fov, entry.range,
                        entry.image_size, extra, measurement)


@dataclass(frozen=True)
class _MeasurementEntry:
    """A ``measurement`` block as written; ``offset`` only for a ``surface`` report."""

    point: Literal["centre", "surface"] = CENTRE
    offset: float | None = setting(None, minimum=0.0, maximum=1.0, unit="m")
    noise: float | None = setting(None, above=0.0, maximum=5.0, unit="m (or left out)")

    def validate(self, where: str) -> None:
        if self.offset is not None and self.point != SURFACE:
            raise ConfigError(f"{where}.offset: only a 'surface' report has an offset "
                              f"(point is {self.point!r}), got {self.offset!r}")


def parse_measurement(raw: Any, where: str) -> Measurement:
    """A sensor's ``measurement`` block: ``{point: centre|surface, offset: m, noise: m}``."""
    entry = parse_settings(_MeasurementEntry, raw, where)
    offset = entry.offset if entry.offset is not None else (
        DEFAULT_SURFACE_OFFSET if entry.point == SURFACE else 0.0)
    return Measurement(entry.point, offset, entry.noise, declared=True)
