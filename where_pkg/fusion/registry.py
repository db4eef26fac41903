"""The one registry of fusion rules: a rule is picked by its name from the layout's ``fusion``."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Mapping


@dataclass(frozen=True)
class RuleSpec:
    """How to build a rule: its factory and the parser of its option block."""

    name: str
    factory: Callable[..., Any]            # factory(layout, options) -> rule object
    parse_options: Callable[[Mapping, str], Any]  # parse_options(mapping, where) -> options
    summary: str


RULES: dict[str, RuleSpec] = {}


def register(spec: RuleSpec) -> None:
    RULES[spec.name] = spec


def parse_rule_options(name: str, raw: Mapping, where: str) -> Any:
    _load_builtin_rules()
    return RULES[name].parse_options(raw, where)


def _load_builtin_rules() -> None:
    # The rule modules register themselves on import.
    from . import distance, paper, where  # noqa: F401


_load_builtin_rules()
