"""Gesture evaluators by name: built-ins, entry points (group ``where_pkg.gestures``), or a
dotted path, built from the YAML configuration.

Configuration (``config/gestures/default.yaml``)::

    evaluators:
      raise_hand: {}                        # a built-in, by its name, default settings
      wave: {amplitude: 0.12}
      dwell_desk:                           # any name; ``type`` picks the evaluator
        type: dwell
        zone: {center: [2.5, 0.0], radius: 0.6}
        seconds: 3
      approach: {target: id1}               # a sensor id of the layout, or [x, y]
      clap: {type: "my_pkg.gestures:Clap"}  # a plug-in: package.module:Class or
                                            # package.module.Class, or an entry point name

The key is the gesture name on /where/gestures; ``type`` defaults to it.
"""
from __future__ import annotations

import importlib
import importlib.metadata
from pathlib import Path
from typing import Any, Mapping

from ..config import ConfigError, read_yaml
from ..paths import CONFIG_DIR
from .builtin import BUILTINS

#: The entry point group of plug-in evaluators.
ENTRY_POINT_GROUP = "where_pkg.gestures"
#: The configuration used when none is given.
DEFAULT_CONFIG = Path(CONFIG_DIR) / "gestures" / "default.yaml"


def _entry_points() -> dict[str, Any]:
    """Entry points of :data:`ENTRY_POINT_GROUP` by name."""
    found = importlib.metadata.entry_points()
    if hasattr(found, "select"):
        found = found.select(group=ENTRY_POINT_GROUP)
    else:                                               # Python < 3.10: a dict of groups
        found = found.get(ENTRY_POINT_GROUP, [])
    return {ep.name: ep for ep in found}


def resolve_evaluator(kind: str) -> type:
    """The evaluator class called ``kind``: a built-in short name, an entry point name, or a
    dotted path ``package.module:Class`` / ``package.module.Class``; ConfigError naming it
    and the cause otherwise."""
    if not isinstance(kind, str) or not kind:
        raise ConfigError(f"type: need an evaluator name or dotted path, got {kind!r}")
    if kind in BUILTINS:
        return BUILTINS[kind]
    entry_points = _entry_points()
    if kind in entry_points:
        try:
            found = entry_points[kind].load()
        except Exception as err:        # a plug-in's import can fail in any way
            raise ConfigError(f"type: entry point {kind!r} ({ENTRY_POINT_GROUP}) does not "
                              f"load: {type(err).__name__}: {err}") from err
        return _check_class(found, kind)
    module, sep, attr = kind.partition(":") if ":" in kind else kind.rpartition(".")
    if not sep or not module or not attr:
        raise ConfigError(f"type: no evaluator {kind!r}: not a built-in "
                          f"({sorted(BUILTINS)}), not an entry point of {ENTRY_POINT_GROUP} "
                          f"({sorted(entry_points)}), not package.module:Class")
    try:
        found = importlib.import_module(module)
    except Exception as err:            # a plug-in's import can fail in any way
        raise ConfigError(f"type: {kind!r}: cannot import module {module!r}: "
                          f"{type(err).__name__}: {err}") from err
    for part in attr.split("."):
        if not hasattr(found, part):
            raise ConfigError(f"type: {kind!r}: module {module!r} has no {attr!r}")
        found = getattr(found, part)
    return _check_class(found, kind)


def _check_class(found: Any, kind: str) -> type:
    if not callable(found) or not callable(getattr(found, "update", None)):
        raise ConfigError(f"type: {kind!r} is {found!r}, not an evaluator class (a class "
                          f"with update(track))")
    return found


def build_evaluator(name: str, settings: Any, layout=None) -> Any:
    """One evaluator, ``name`` being its key in the configuration (and its gesture name)."""
    if settings is None:
        settings = {}
    if not isinstance(settings, Mapping):
        raise ConfigError(f"need a mapping of settings, got {settings!r}")
    settings = dict(settings)
    cls = resolve_evaluator(settings.pop("type", name))
    try:
        factory = getattr(cls, "from_settings", None)
        evaluator = (factory(settings, layout) if callable(factory) else cls(**settings))
    except ConfigError:
        raise
    except (TypeError, ValueError) as err:       # e.g. an unknown keyword of a plug-in
        raise ConfigError(f"bad settings {settings!r}: {err}") from err
    try:
        evaluator.name = name
    except AttributeError as err:
        raise ConfigError(f"{cls!r} does not let its name be set: {err}") from err
    return evaluator


def load_evaluators(config: Any, layout=None, source: str = "gestures") -> list[Any]:
    """The evaluators of a configuration mapping ``{name: settings, ...}`` (the file's
    ``evaluators``), in order; ``layout`` resolves sensor ids (approach targets).
    ConfigError naming ``source``, the evaluator and the bad setting."""
    if not isinstance(config, Mapping) or not config:
        raise ConfigError(f"{source}: evaluators: need a mapping of evaluator name -> "
                          f"settings, got {config!r}")
    out = []
    for name, settings in config.items():
        if not isinstance(name, str) or not name:
            raise ConfigError(f"{source}: evaluators: a name must be text, got {name!r}")
        try:
            out.append(build_evaluator(name, settings, layout))
        except ConfigError as err:
            raise ConfigError(f"{source}: evaluators.{name}: {err}") from err
    return out


def read_gesture_config(path: str | Path | None = None) -> Mapping[str, Any]:
    """The ``evaluators`` mapping of a gesture configuration file (default: the package's
    config/gestures/default.yaml); ConfigError naming the file if it is not one."""
    path = Path(path or DEFAULT_CONFIG)
    data = read_yaml(path, "gesture configuration")
    if not isinstance(data, Mapping) or set(data) != {"evaluators"}:
        raise ConfigError(f"{path}: need a mapping with the one key 'evaluators', got "
                          f"{data!r}")
    return data["evaluators"]
