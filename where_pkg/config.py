"""Reading settings: the error every bad file or value raises, YAML read strictly, files
looked up in folders, unknown keys refused with the closest known one named, and settings
blocks parsed into frozen dataclasses from their declared types and bounds. The bottom
layer: it imports nothing of where_pkg, and every module that reads settings imports it."""
from __future__ import annotations

import dataclasses
import difflib
import functools
import math
import os
import sys
import types
import typing
from typing import Any, Callable, Literal, Mapping

import yaml


class ConfigError(ValueError):
    """A layout file or parameter set that cannot be used; the message names key and value."""


class _UniqueKeyLoader(yaml.SafeLoader):
    """A safe loader that refuses a key given twice in one mapping (plain YAML keeps the
    last silently: a sensor id written twice would lose a sensor)."""

    def construct_mapping(self, node, deep=False):
        seen = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f"duplicate key {key!r}", key_node.start_mark)
            seen.add(key)
        return super().construct_mapping(node, deep)


def read_yaml(path, what: str) -> Any:
    """The parsed YAML of a file; ConfigError naming the file if unreadable or invalid."""
    try:
        with open(path, encoding="utf-8") as handle:
            return yaml.load(handle, Loader=_UniqueKeyLoader)  # noqa: S506 (a SafeLoader)
    except OSError as err:
        raise ConfigError(f"{path}: cannot read {what} file: {err.strerror}") from err
    except yaml.YAMLError as err:
        raise ConfigError(f"{path}: not valid YAML: {err}") from err


def find_file(value: str, folders, where: str, what: str = "") -> str:
    """``value`` if absolute, else the first existing ``folder/value`` (a name with no
    extension also as ``value.yaml``); ConfigError naming ``where`` and the folders looked
    in when there is none."""
    names = [value] + ([value + ".yaml"] if not os.path.splitext(value)[1] else [])
    candidates = (names if os.path.isabs(value)
                  else [os.path.join(d, n) for d in folders for n in names])
    for path in candidates:
        if os.path.isfile(path):
            return path
    folders_seen = list(dict.fromkeys(os.path.dirname(os.path.abspath(p)) for p in candidates))
    raise ConfigError(f"{where}: no {what + ' ' if what else ''}file {value!r} (looked in: "
                      f"{folders_seen})")


def refuse_unknown(mapping: Mapping, known, where: str) -> None:
    """ConfigError naming the keys of ``mapping`` that are not ``known``, and for a likely
    typo the known key it is closest to."""
    unknown = set(mapping) - set(known)
    if unknown:
        raise ConfigError(_at(where, f"unknown key(s) {sorted(unknown, key=str)} "
                                     f"(known: {sorted(known)}){_closest(unknown, known)}"))


def _at(where: str, problem: str) -> str:
    """``where: problem``; only ``problem`` for a block read without a name (whoever reads
    it names it, as the gesture registry names an evaluator)."""
    return f"{where}: {problem}" if where else problem


def _closest(unknown, known) -> str:
    hints = {}
    for key in sorted(unknown, key=str):
        match = difflib.get_close_matches(str(key), [str(k) for k in known], n=1, cutoff=0.6)
        if match:
            hints[key] = match[0]
    if len(unknown) == 1 and hints:
        return f"; did you mean {next(iter(hints.values()))!r}?"
    named = ", ".join(f"{match!r} for {key!r}" for key, match in hints.items())
    return f"; did you mean {named}?" if hints else ""


def setting(default: Any = dataclasses.MISSING, *, default_factory: Any = dataclasses.MISSING,
            minimum: float | None = None, maximum: float | None = None,
            above: float | None = None, below: float | None = None, unit: str = "",
            parse: Callable[[Any, str], Any] | None = None):
    """A settings dataclass field, for ``parse_settings``: a number held to bounds
    (``minimum`` / ``maximum`` inclusive, ``above`` / ``below`` exclusive; ``unit`` for the
    message), or a value read by its own ``parse(value, where)`` (ConfigError naming
    ``where``). No default: the key is required."""
    metadata = {"bounds": {"minimum": minimum, "maximum": maximum, "above": above,
                           "below": below, "unit": unit}, "parse": parse}
    return dataclasses.field(default=default, default_factory=default_factory,
                             metadata=metadata)


def span_setting(default: Any = dataclasses.MISSING, *, positive: bool = False,
                 strict: bool = False):
    """A ``[min, max]`` settings field, read by :func:`parse_span`."""
    return setting(default, parse=functools.partial(parse_span, positive=positive,
                                                    strict=strict))


def parse_span(value: Any, where: str, positive: bool = False,
               strict: bool = False) -> tuple[float, float]:
    """A ``[min, max]`` range of finite numbers, min <= max (``strict``: min < max; a
    single number is min = max, so never strict); both > 0 if ``positive``, else (unless
    ``strict``, where negatives are fine) >= 0. ConfigError naming ``where``."""
    lo, hi = (_setting(tuple[float, float], value, where, None)
              if isinstance(value, (list, tuple)) else (_setting(float, value, where, None),) * 2)
    order = "min < max" if strict else "min <= max"
    if not (lo < hi if strict else lo <= hi):
        raise ConfigError(f"{where}: need [min, max] with {order}, got {value!r}")
    if positive and lo <= 0.0:
        raise ConfigError(f"{where}: must be > 0, got {value!r}")
    if not positive and not strict and lo < 0.0:
        raise ConfigError(f"{where}: must be >= 0, got {value!r}")
    return lo, hi


def key_path(where: str, key: str) -> str:
    """How an error names ``key`` inside ``where``: ``layout: fusion.where`` + ``gate`` is
    ``layout: fusion.where.gate``; a node's private namespace ``~`` + ``rate`` is ``~rate``;
    a file's top level ``suite.yaml:`` + ``gate`` is ``suite.yaml: gate``."""
    if where.endswith(":"):
        return f"{where} {key}"
    return f"{where}{key}" if not where or where.endswith(("~", "/")) else f"{where}.{key}"


def settings_keys(cls) -> frozenset:
    """The keys a settings dataclass reads."""
    return frozenset(f.name for f in dataclasses.fields(cls) if f.init)


def parse_settings(cls, raw: Any, where: str):
    """A frozen settings dataclass ``cls`` from a mapping, checked against the fields'
    declared types: bool, int (whole numbers), float (finite), str, ``Literal`` choices,
    tuples (of numbers, or of blocks named by index), ``dict`` (any mapping), ``X | None``
    and nested settings dataclasses (from nested mappings); numbers against their
    ``setting`` bounds. Unknown keys are refused with the closest known one; omitted keys
    keep their defaults (None, an empty YAML block, is all defaults);
    ``cls.validate(where)``, if any, checks what spans several fields. ConfigError names
    the key and the value."""
    if raw is None:
        raw = {}
    block = where.removesuffix(":")
    if not isinstance(raw, Mapping):
        raise ConfigError(_at(block, f"must be a mapping, got {raw!r}"))
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    refuse_unknown(raw, fields, block)
    for name, f in fields.items():
        if (name not in raw and f.default is dataclasses.MISSING
                and f.default_factory is dataclasses.MISSING):
            if where.endswith(("~", "/")):       # a node's parameter
                raise ConfigError(f"{key_path(where, name)}: required, not set")
            raise ConfigError(_at(block, f"missing key {name!r}"))
    hints = typing.get_type_hints(cls)
    values = {}
    for key, value in raw.items():
        path, parse = key_path(where, key), fields[key].metadata.get("parse")
        values[key] = (parse(value, path) if parse is not None
                       else _setting(hints[key], value, path, fields[key].metadata.get("bounds")))
    settings = cls(**values)
    validate = getattr(settings, "validate", None)
    if validate is not None:
        validate(where)
    return settings


def settings_to_dict(settings) -> dict:
    """The mapping ``parse_settings`` reads back into ``settings`` (whose fields all have
    defaults): the fields that differ from them (nested settings likewise, tuples as
    lists)."""
    out = {}
    defaults = type(settings)()
    for f in dataclasses.fields(settings):
        value, default = getattr(settings, f.name), getattr(defaults, f.name)
        if not f.init or value == default:
            continue
        if dataclasses.is_dataclass(value):
            out[f.name] = settings_to_dict(value)
        else:
            out[f.name] = list(value) if isinstance(value, tuple) else value
    return out


def setting_value(kind: Any, value: Any, where: str, bounds: Mapping | None = None) -> Any:
    """One value read as a field of type ``kind`` would be (for a field's own ``parse``
    that checks more after); ConfigError naming ``where``."""
    return _setting(kind, value, where, bounds)


def _setting(kind: Any, value: Any, where: str, bounds: Mapping | None) -> Any:
    origin, args = typing.get_origin(kind), typing.get_args(kind)
    if origin in (typing.Union, types.UnionType) and types.NoneType in args:
        if value is None:
            return None
        kind = next(a for a in args if a not in (types.NoneType,))
        origin, args = typing.get_origin(kind), typing.get_args(kind)
    if dataclasses.is_dataclass(kind):
        return parse_settings(kind, value, where)
    if origin is Literal:
        if value not in args:
            raise ConfigError(f"{where}: must be one of {list(args)}, got {value!r}")
        return value
    if origin is tuple:
        any_length = args[-1:] == (Ellipsis,)
        if not isinstance(value, (list, tuple)) or (not any_length and len(value) != len(args)):
            count = "" if any_length else f"{len(args)} "
            what = ("numbers" if all(a in (int, float, Ellipsis) for a in args)
                    else "mappings" if dataclasses.is_dataclass(args[0]) else "values")
            raise ConfigError(f"{where}: need a list of {count}{what}, got {value!r}")
        items = args[:1] * len(value) if any_length else args
        # An item that is a list or a mapping is named by its index (path[2].x).
        return tuple(_setting(k, v, where if k in (int, float) else f"{where}[{i}]", bounds)
                     for i, (k, v) in enumerate(zip(items, value)))
    if kind is dict or origin is dict:
        if not isinstance(value, Mapping):
            raise ConfigError(f"{where}: must be a mapping, got {value!r}")
        return dict(value)
    if kind is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{where}: must be true or false, got {value!r}")
        return value
    if kind is str:
        if not isinstance(value, str):
            raise ConfigError(f"{where}: must be a string, got {value!r}")
        return value
    if kind in (int, float):
        if (isinstance(value, bool) or not isinstance(value, (int, float))
                or not math.isfinite(value)):
            raise ConfigError(f"{where}: must be a finite number, got {value!r}")
        whole = _whole_number(bounds) if kind is int else None
        if whole is not None and not float(value).is_integer():
            raise ConfigError(f"{where}: must be {whole}, got {value!r}")
        number = int(value) if kind is int else float(value)
        if bounds:
            _check_bounds(number, where, whole=whole, **bounds)
        return number
    return value


def _whole_number(bounds: Mapping | None) -> str:
    """How an int setting is described: with only a lower bound, ``a whole number >= N``
    (for a fraction and for a number below it alike)."""
    if bounds and bounds.get("minimum") is not None and not any(
            bounds.get(k) is not None for k in ("maximum", "above", "below")):
        return f"a whole number >= {bounds['minimum']:g}"
    return "a whole number"


def _check_bounds(value: float, where: str, minimum=None, maximum=None, above=None,
                  below=None, unit: str = "", whole: str | None = None) -> None:
    low = (f"[{minimum:g}" if minimum is not None else f"({above:g}" if above is not None
           else None)
    high = (f"{maximum:g}]" if maximum is not None else f"{below:g})" if below is not None
            else None)
    inside = ((minimum is None or value >= minimum) and (above is None or value > above)
              and (maximum is None or value <= maximum) and (below is None or value < below))
    if inside:
        return
    if whole is not None and whole != "a whole number":
        raise ConfigError(f"{where}: must be {whole}{' ' + unit if unit else ''}, got {value!r}")
    if low and high:
        expectation = f"must be in {low}, {high}"
    elif low:
        expectation = f"must be {'>=' if minimum is not None else '>'} {low[1:]}"
    else:
        expectation = f"must be {'<=' if maximum is not None else '<'} {high[:-1]}"
    raise ConfigError(f"{where}: {expectation}{' ' + unit if unit else ''}, got {value!r}")


def require(condition: bool, where: str, key: str, value: Any, expectation: str) -> None:
    """Raise ConfigError naming key and value unless ``condition`` (the checks of a
    ``validate`` that span several fields)."""
    if not condition:
        raise ConfigError(f"{key_path(where, key)}: {expectation}, got {value!r}")


#: The exit status of a program or node that refuses its settings or files.
REFUSED_EXIT = 2


def refused(program: str, problem: Any, fatal: Callable[[str], Any] | None = None) -> int:
    """The one error exit of the mains: ``program: problem`` on stderr (and to ``fatal``, a
    node's rospy.logfatal, for its log), and the exit status 2 of settings or files
    refused."""
    message = f"{program}: {problem}"
    if fatal is not None:
        fatal(message)
    print(message, file=sys.stderr)
    return REFUSED_EXIT


__all__ = ["ConfigError", "find_file", "key_path", "parse_settings", "read_yaml",
           "refuse_unknown", "refused", "require", "setting", "setting_value", "settings_keys",
           "settings_to_dict"]
