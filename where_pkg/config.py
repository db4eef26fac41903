"""Reading settings: the error every bad file or value raises, YAML read strictly, files
looked up in folders, unknown keys refused. The bottom layer: it imports nothing of
where_pkg, and every module that reads settings imports it."""
from __future__ import annotations

import os
import sys
from typing import Any, Callable, Mapping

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
    """ConfigError naming the keys of ``mapping`` that are not ``known``."""
    unknown = set(mapping) - set(known)
    if unknown:
        raise ConfigError(f"{where}: unknown key(s) {sorted(unknown)} (known: {sorted(known)})")


def refused(program: str, problem: Any, fatal: Callable[[str], Any] | None = None) -> int:
    """The one error exit of the mains: ``program: problem`` on stderr (and to ``fatal``, a
    node's rospy.logfatal, for its log), and the exit status 2 of settings or files
    refused."""
    message = f"{program}: {problem}"
    if fatal is not None:
        fatal(message)
    print(message, file=sys.stderr)
    return 2


__all__ = ["ConfigError", "find_file", "read_yaml", "refuse_unknown", "refused"]
