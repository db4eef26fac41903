"""Gesture plug-in types: a person's track over a window, gesture events, the evaluator base."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np

from ..config import ConfigError


@dataclass(frozen=True)
class PersonRecord:
    """One person in one /where frame, as the engine takes it (the core's plain form).

    ``velocity`` None: not known (the engine estimates it from the positions); ``joints`` by
    name (head, left_hand, ...), psn metres, only those seen in this frame.
    """

    name: str
    position: tuple[float, float, float]
    velocity: tuple[float, float, float] | None = None
    roi: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    joints: Mapping[str, Sequence[float]] = field(default_factory=dict)


@dataclass(eq=False)
class PersonTrack:
    """One named person over the engine's time window, oldest sample first, psn frame.

    Attributes
    ----------
    name : the person's global name on /where.
    stamps : (T,) capture times, seconds, increasing.
    positions : (T, 3) torso centres, metres.
    velocities : (T, 3) m/s (the global tracker's, or estimated from the positions).
    rois : (T, 4) the kept detection's box (x, y, w, h) in its unit's image, pixels.
    joints : name -> (T, 3) metres, NaN in the frames where that joint was not reported
        (the depth detector reports hands only when they are away from the body).

    The arrays are views into the engine's buffers, valid during the ``update`` call: an
    evaluator that keeps samples must copy them.
    """

    name: str
    stamps: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    rois: np.ndarray
    joints: Mapping[str, np.ndarray]

    def __len__(self) -> int:
        return len(self.stamps)

    def joint(self, name: str) -> np.ndarray | None:
        """(T, 3) of joint ``name``, None if it was never reported in the window."""
        return self.joints.get(name)


@dataclass(frozen=True)
class GestureEvent:
    """One occurrence of a gesture by one person: start and end (latest evidence), seconds."""

    person: str
    gesture: str
    confidence: float
    start: float
    end: float


def event_problem(event: Any, person: str) -> str:
    """Why ``event`` cannot be an event of ``person`` ('' if it can): the engine's check of
    what an evaluator returns, so that a buggy plug-in is caught before it is published."""
    if not isinstance(event, GestureEvent):
        return f"an item of type {type(event).__name__}, not a GestureEvent"
    if event.person != person:
        return f"an event for {event.person!r} from the track of {person!r}"
    if not isinstance(event.gesture, str) or not event.gesture:
        return f"an event with gesture name {event.gesture!r}"
    numbers = (event.confidence, event.start, event.end)
    if not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
               for v in numbers):
        return f"an event with non-finite or non-numeric times/confidence {numbers!r}"
    if not 0.0 <= event.confidence <= 1.0:
        return f"an event with confidence {event.confidence!r} outside [0, 1]"
    if event.start > event.end:
        return f"an event starting ({event.start}) after it ends ({event.end})"
    return ""


class GestureEvaluator:
    """The plug-in interface (subclassing it is optional; the engine only duck-types).

    An evaluator is built with its YAML settings as keyword arguments, gets every named
    person's track once per /where frame in which that person has a new sample, and returns
    the gesture events decided on that frame (usually none). ``name`` is set by
    :func:`~where_pkg.gestures.registry.load_evaluators` to the evaluator's key in the
    configuration; events should carry it as their ``gesture``. ``window`` is the history,
    seconds, that ``update`` needs in its tracks (the engine keeps at least that much).

    A class may define ``from_settings(settings, layout)`` (a classmethod) to resolve
    settings that need the PSN layout (e.g. a sensor id); otherwise ``cls(**settings)``.
    """

    name: str = ""
    window: float = 0.0

    def __init__(self, **settings: Any):
        if settings:
            raise ConfigError(f"unknown setting(s) {sorted(settings)} (this evaluator takes "
                              f"none)")

    def update(self, track: PersonTrack) -> list[GestureEvent]:
        """The events decided on the track's newest sample."""
        raise NotImplementedError

    def forget(self, name: str) -> None:
        """Drop what is kept about person ``name`` (they left, or their track restarted)."""


class Occurrences:
    """Per person, a per-frame condition made into one event per occurrence.

    An occurrence starts on the first frame the condition holds (or at the ``since`` time the
    evaluator gives) and is reported once, when it has lasted ``hold`` seconds; it ends when
    the condition has not held for more than ``release`` seconds, so a missed frame or two
    neither ends it nor starts a new one. Confidence: the fraction of frames since the start
    on which the condition held.
    """

    def __init__(self, hold: float, release: float):
        self.hold, self.release = float(hold), float(release)
        # name -> [start, last time it held, frames, frames held, reported]
        self._state: dict[str, list] = {}

    def step(self, name: str, stamp: float, active: bool,
             since: float | None = None) -> tuple[float, float, float] | None:
        """Feed one frame; (start, end, confidence) when the occurrence is to be reported."""
        state = self._state.get(name)
        if state is not None and stamp - state[1] > self.release:
            del self._state[name]
            state = None
        if not active:
            if state is not None:
                state[2] += 1
            return None
        if state is None:
            start = stamp if since is None else min(float(since), stamp)
            state = self._state[name] = [start, stamp, 0, 0, False]
        state[1] = stamp
        state[2] += 1
        state[3] += 1
        if state[4] or stamp - state[0] < self.hold:
            return None
        state[4] = True
        return state[0], stamp, state[3] / state[2]

    def forget(self, name: str) -> None:
        """Drop person ``name``'s occurrence, if any."""
        self._state.pop(name, None)
