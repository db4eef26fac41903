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

from .config import ConfigError, find_file, parse_settings, read_yaml, setting
from .fusion.settings import FusionConfig, parse_fusion
from .geometry import SensorGeometry
#: The package's config/ folder (checkout or install space), where layout file names are
#: also looked up.
from .paths import CONFIG_DIR
from .sensors import (FACING, PARALLEL, PARALLEL_MAX_HEADING_DIFF_DEG, PairConfiguration,
                      SensorConfig, parse_sensors)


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


@dataclass(frozen=True)
class PairBlock:
    """A ``pairs`` item: how two units are mounted to each other, stated."""

    sensors: tuple[str, str] = setting()
    configuration: PairConfiguration = setting()


def _frame_id(value: Any, where: str) -> str:
    if not isinstance(value, str) or not value:
        raise ConfigError(f"{where}: must be a non-empty string, got {value!r}")
    return value


@dataclass(frozen=True)
class LayoutFile:
    """The keys of a layout mapping; ``sensors`` and ``fusion`` are read by their own
    modules' parsers (sensors.py, fusion/settings.py)."""

    sensors: Any = setting()
    frame_id: str = setting("psn", parse=_frame_id)
    pairs: tuple[PairBlock, ...] | None = None
    fusion: Any = None


def layout_from_dict(data: Any, source: str = "<layout>") -> Layout:
    """Validate a layout mapping (from YAML or the parameter server)."""
    if not isinstance(data, Mapping):
        raise ConfigError(f"{source}: a layout must be a mapping with a 'sensors' key, "
                          f"got {type(data).__name__}")
    top = parse_settings(LayoutFile, data, f"{source}:")
    sensors = parse_sensors(top.sensors, source)
    pairs = _pairs(top.pairs or (), sensors, source)
    fusion = parse_fusion(top.fusion or {}, source)
    return Layout(sensors, fusion, top.frame_id, pairs, source)


def _pairs(blocks: tuple[PairBlock, ...], sensors: Mapping[str, SensorConfig],
           source: str) -> dict:
    """The stated configurations by pair; each pair of two known, different units, once."""
    pairs: dict[frozenset, str] = {}
    for i, block in enumerate(blocks):
        where = f"{source}: pairs[{i}]"
        ids = list(block.sensors)
        if ids[0] == ids[1]:
            raise ConfigError(f"{where}.sensors: need two different sensor ids, got {ids!r}")
        for sid in ids:
            if sid not in sensors:
                raise ConfigError(f"{where}.sensors: unknown sensor {sid!r} "
                                  f"(known: {sorted(sensors)})")
        key = frozenset(ids)
        if key in pairs:
            raise ConfigError(f"{where}: pair {ids} stated twice")
        pairs[key] = block.configuration
    return pairs
