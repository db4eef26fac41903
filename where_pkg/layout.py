"""The PSN layout: its units (sensors.py), how pairs of them are configured, and the fusion
settings (fusion/settings.py), loaded and validated from YAML.

The same mapping is read by ``where_fuse`` from a file and by the ROS nodes from the
parameter server, so validation lives here once. Every error names the key and the value.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

from .config import ConfigError, find_file, read_yaml, refuse_unknown
from .fusion.settings import FusionConfig, parse_fusion
from .geometry import SensorGeometry
#: The package's config/ folder (checkout or install space), where layout file names are
#: also looked up.
from .paths import CONFIG_DIR
from .sensors import (FACING, PAIR_CONFIGURATIONS, PARALLEL, PARALLEL_MAX_HEADING_DIFF_DEG,
                      SensorConfig, parse_sensors)

_TOP_KEYS = {"frame_id", "sensors", "pairs", "fusion"}


@dataclass
class Layout:
    """A whole PSN: frame, sensors by id, stated pair configurations, fusion settings."""

    sensors: dict[str, SensorConfig]
    fusion: FusionConfig = field(default_factory=FusionConfig)
    frame_id: str = "psn"
    pairs: dict[frozenset, str] = field(default_factory=dict)
    source: str = "<layout>"

    def __post_init__(self):
        self.sensor_ids = sorted(self.sensors)
        self.index = {sid: i for i, sid in enumerate(self.sensor_ids)}
        self.geometries = [self.sensors[sid].geometry() for sid in self.sensor_ids]
        # Stacked per-sensor pose, indexed like sensor_ids, for vectorised transforms.
        self.stacked_rotation = np.stack([g.optical_to_psn for g in self.geometries])
        self.stacked_position = np.stack([g.position for g in self.geometries])

    def geometry(self, sensor_id: str) -> SensorGeometry:
        return self.geometries[self.index[sensor_id]]

    def pair_configuration(self, a: str, b: str) -> str:
        """``parallel`` or ``facing``: as stated under ``pairs:``, else from the headings."""
        stated = self.pairs.get(frozenset((a, b)))
        if stated:
            return stated
        diff = abs((self.geometry(a).heading - self.geometry(b).heading + math.pi)
                   % (2 * math.pi) - math.pi)
        return PARALLEL if math.degrees(diff) <= PARALLEL_MAX_HEADING_DIFF_DEG else FACING

    def with_fusion(self, method: str | None = None,
                    distance_threshold: float | None = None) -> "Layout":
        """A copy with the method and/or Td replaced (command-line overrides), validated."""
        fusion = self.fusion.replaced(method, distance_threshold, self.source)
        return Layout(dict(self.sensors), fusion, self.frame_id, dict(self.pairs), self.source)

    def to_dict(self) -> dict:
        """The YAML/parameter-server form of this layout."""
        return {"frame_id": self.frame_id,
                "sensors": {sid: s.to_dict() for sid, s in self.sensors.items()},
                "pairs": [{"sensors": sorted(k), "configuration": v}
                          for k, v in self.pairs.items()],
                "fusion": self.fusion.to_dict()}


def load_layout(path: str) -> Layout:
    """Read and validate a layout YAML file."""
    return layout_from_dict(read_yaml(path, "layout"), source=str(path))


def resolve_layout(value: Any, base_dir, where: str) -> Layout:
    """A layout given inline, or as a file name: absolute, beside the file that names it
    (``base_dir``), or in the package's ``config/`` folder."""
    if isinstance(value, Mapping):
        return layout_from_dict(value, source=f"{where}: layout")
    if not isinstance(value, str) or not value:
        raise ConfigError(f"{where}: layout: must be a layout file name or a mapping, "
                          f"got {value!r}")
    folders = ([base_dir] if base_dir is not None else []) + [CONFIG_DIR]
    return load_layout(find_file(value, folders, f"{where}: layout"))


def named_layout(value: str, where: str) -> Layout:
    """The layout a command line names: a file path as given (absolute, or relative to the
    working directory), else, for a bare name not found there, a file of the package's
    ``config/`` (``paper.yaml``)."""
    if isinstance(value, str) and (os.path.isfile(value) or os.sep in value):
        return load_layout(value)
    return resolve_layout(value, None, where)


def layout_from_dict(data: Any, source: str = "<layout>") -> Layout:
    """Validate a layout mapping (from YAML or the parameter server)."""
    if not isinstance(data, Mapping):
        raise ConfigError(f"{source}: a layout must be a mapping with a 'sensors' key, "
                          f"got {type(data).__name__}")
    refuse_unknown(data, _TOP_KEYS, source)
    frame_id = data.get("frame_id", "psn")
    if not isinstance(frame_id, str) or not frame_id:
        raise ConfigError(f"{source}: frame_id must be a non-empty string, got {frame_id!r}")
    raw_sensors = data.get("sensors")
    if raw_sensors is None:
        raise ConfigError(f"{source}: missing key 'sensors'")
    sensors = parse_sensors(raw_sensors, source)
    pairs = _parse_pairs(data.get("pairs") or [], sensors, source)
    fusion = parse_fusion(data.get("fusion") or {}, source)
    return Layout(sensors, fusion, frame_id, pairs, source)


def _parse_pairs(raw: Any, sensors: Mapping[str, SensorConfig], source: str) -> dict:
    if not isinstance(raw, list):
        raise ConfigError(f"{source}: pairs must be a list of "
                          f"{{sensors: [a, b], configuration: parallel|facing}}, got {raw!r}")
    pairs: dict[frozenset, str] = {}
    for i, item in enumerate(raw):
        where = f"{source}: pairs[{i}]"
        if not isinstance(item, Mapping) or set(item) != {"sensors", "configuration"}:
            raise ConfigError(f"{where}: need exactly the keys 'sensors' and 'configuration', "
                              f"got {item!r}")
        ids = item["sensors"]
        if (not isinstance(ids, list) or len(ids) != 2 or ids[0] == ids[1]
                or not all(isinstance(s, str) for s in ids)):
            raise ConfigError(f"{where}.sensors: need two different sensor ids, got {ids!r}")
        for sid in ids:
            if sid not in sensors:
                raise ConfigError(f"{where}.sensors: unknown sensor {sid!r} "
                                  f"(known: {sorted(sensors)})")
        conf = item["configuration"]
        if conf not in PAIR_CONFIGURATIONS:
            raise ConfigError(f"{where}.configuration: must be one of {list(PAIR_CONFIGURATIONS)}, "
                              f"got {conf!r}")
        key = frozenset(ids)
        if key in pairs:
            raise ConfigError(f"{where}: pair {ids} stated twice")
        pairs[key] = conf
    return pairs
