"""What a fusion rule is: its result, the protocol every rule follows, and how the registry
builds one. Rules take a layout, but only as a type here: this module and the rules import
no layout at run time, so that the layout can parse its fusion block through the registry."""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Callable, Mapping, Protocol, runtime_checkable

import numpy as np

from ..config import parse_settings

if TYPE_CHECKING:
    from ..detections import DetectionBatch
    from ..layout import Layout


@dataclass(frozen=True)
class FusionResult:
    """What a rule decides for a frame: the owner of each detection (the index of the kept
    detection it belongs to; owner[i] == i when i is kept; -1 when the rule judges it no
    person at all, a false detection) and, optionally, the rule's
    position estimate (N, 3, psn) of each kept detection's person (None: its own position).
    """

    owner: np.ndarray
    position: np.ndarray | None = None


@runtime_checkable
class FusionRule(Protocol):
    """A fusion rule: one frame's detections in, who is whom out. Rules that use the stream
    keep state between frames; ``reset`` forgets it. ``report`` says what the rule learnt
    of each unit, by sensor id (empty for rules that learn nothing). ``settle`` does the
    learning a rule may put off until its frame's output is out (``fuse`` does it first
    if no one has): a live fusion calls it after publishing."""

    def fuse(self, batch: DetectionBatch) -> FusionResult: ...

    def settle(self) -> None: ...

    def reset(self) -> None: ...

    def report(self) -> dict[str, dict]: ...


@dataclass(frozen=True)
class RuleSpec:
    """A rule the registry lists: its name in a layout's ``fusion.method``, its class
    (built from a layout and its options), the settings dataclass of its option block
    (``fusion.<name>``), and a line for ``--help`` and the docs."""

    name: str
    rule: Callable[["Layout", Any], FusionRule]
    options: type
    summary: str

    def parse_options(self, raw: Mapping, where: str) -> Any:
        """The rule's options from its block; ConfigError naming a bad key or value."""
        return parse_settings(self.options, raw, where)

    def build(self, layout: "Layout", options: Any | None = None) -> FusionRule:
        return self.rule(layout, self.options() if options is None else options)
