"""The ``fusion`` block of a layout, parsed once into types: which rule fuses, its distance
threshold Td, and the option blocks of the rules it names, each parsed by its rule's
settings class. The layout keeps the result; the rules are built from it."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Mapping

from ..config import ConfigError, settings_to_dict
from .registry import RULES

#: The keys of the block that are not a rule's option block.
_SCALAR_KEYS = ("method", "distance_threshold")


@dataclass(frozen=True)
class FusionConfig:
    """Which rule fuses, its distance threshold Td (metres), and the parsed option blocks
    the layout states, by rule name (a rule whose block is left out takes its defaults)."""

    method: str = "where"
    distance_threshold: float = 0.5
    options: Mapping[str, Any] = field(default_factory=dict)

    def rule_options(self, name: str | None = None) -> Any:
        """The options of rule ``name`` (default: the method): as stated, else defaults."""
        name = name or self.method
        stated = self.options.get(name)
        return stated if stated is not None else RULES[name].options()

    def replaced(self, method: str | None = None, distance_threshold: float | None = None,
                 source: str = "<layout>") -> "FusionConfig":
        """This block with the method and/or Td replaced (command-line overrides),
        validated as the file's would be."""
        method = self.method if method is None else method
        threshold = self.distance_threshold if distance_threshold is None else distance_threshold
        _check_scalars(method, threshold, f"{source}: fusion")
        return FusionConfig(method, float(threshold), self.options)

    def to_dict(self) -> dict:
        """The YAML/parameter-server form: each stated block with what differs from its
        rule's defaults (parsing it again gives this block back)."""
        out: dict = {"method": self.method, "distance_threshold": self.distance_threshold}
        out.update({name: settings_to_dict(options) for name, options in self.options.items()})
        return out


def parse_fusion(raw: Any, source: str) -> FusionConfig:
    """The ``fusion`` block of layout ``source``; ConfigError naming a bad key or value."""
    where = f"{source}: fusion"
    if not isinstance(raw, Mapping):
        raise ConfigError(f"{where}: must be a mapping, got {raw!r}")
    method = raw.get("method", "where")
    threshold = raw.get("distance_threshold", 0.5)
    _check_scalars(method, threshold, where)
    options = {}
    for key, value in raw.items():
        if key in _SCALAR_KEYS:
            continue
        if key not in RULES:
            raise ConfigError(f"{where}: unknown key {key!r} (known: method, distance_threshold, "
                              f"or an option block named after a method: {sorted(RULES)})")
        if not isinstance(value, Mapping):
            raise ConfigError(f"{where}.{key}: option block must be a mapping, got {value!r}")
        options[key] = RULES[key].parse_options(value, f"{where}.{key}")
    return FusionConfig(method, float(threshold), options)


def _check_scalars(method: Any, threshold: Any, where: str) -> None:
    if not isinstance(method, str) or method not in RULES:
        raise ConfigError(f"{where}.method: unknown method {method!r} (known: {sorted(RULES)})")
    if (isinstance(threshold, bool) or not isinstance(threshold, (int, float))
            or not math.isfinite(threshold) or threshold <= 0.0):
        raise ConfigError(f"{where}.distance_threshold: must be a positive number of metres, "
                          f"got {threshold!r}")
