"""Misbehaving gesture evaluators, for tests that a broken plug-in is disabled, not fatal."""
from __future__ import annotations

from typing import Any

from .core import GestureEvaluator, GestureEvent, PersonTrack


class Raises(GestureEvaluator):
    """Raises on the ``after``-th track it is given (1: the first)."""

    name = "raises"

    def __init__(self, after: int = 1):
        self.after, self.calls = int(after), 0

    def update(self, track: PersonTrack) -> list[GestureEvent]:
        self.calls += 1
        if self.calls >= self.after:
            raise RuntimeError(f"broken on purpose (call {self.calls})")
        return []


class ReturnsGarbage(GestureEvaluator):
    """Returns ``what`` for every track: ``text`` (not a list), ``items`` (a list of
    non-events) or ``nan`` (an event with a NaN confidence)."""

    name = "garbage"

    def __init__(self, what: str = "text"):
        self.what = what

    def update(self, track: PersonTrack) -> Any:
        if self.what == "text":
            return "not a list"
        if self.what == "items":
            return [{"person": track.name}]
        stamp = float(track.stamps[-1])
        return [GestureEvent(track.name, self.name, float("nan"), stamp, stamp)]
