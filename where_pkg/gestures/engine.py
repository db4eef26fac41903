"""The gesture engine: per-person windows of /where frames fed to the gesture evaluators."""
from __future__ import annotations

import logging
import math
from typing import Any, Iterable, Sequence

import numpy as np

from ..detections import FusedHuman
from .core import GestureEvent, PersonRecord, PersonTrack, event_problem

LOG = logging.getLogger(__name__)

#: Seconds of positions the velocity of a person without one is estimated over.
VELOCITY_SPAN = 0.5
#: A stamp this much older than a person's last one restarts their track (a new run or loop
#: of the source); smaller steps back, and repeats, are dropped.
RESTART_S = 0.5


class _Window:
    """A person's samples in growable arrays; the window is rows ``start:n`` (views, no
    copies, so an evaluator call costs no allocation of the history).

    Stamp, position, velocity and ROI share one (capacity, 11) array, so that a sample is
    one row write (the engine runs on every /where message, for everyone).
    """

    def __init__(self, capacity: int = 64):
        self.n = self.start = 0
        self.reference = 0         # the row velocities are estimated from
        self.data = np.empty((capacity, 11))
        self.joints: dict[str, np.ndarray] = {}

    def _make_room(self) -> None:
        """Move the window to the front of the arrays, growing them if it fills half."""
        capacity = len(self.data)
        count = self.n - self.start
        if count > capacity // 2:
            capacity *= 2
        keep = slice(self.start, self.n)
        data = np.empty((capacity, 11))
        data[:count] = self.data[keep]
        for name, was in self.joints.items():
            array = self.joints[name] = np.full((capacity, 3), np.nan)
            array[:count] = was[keep]
        self.reference = max(self.reference - self.start, 0)
        self.data, self.n, self.start = data, count, 0

    @property
    def last_stamp(self) -> float:
        return float(self.data[self.n - 1, 0]) if self.n > self.start else -math.inf

    def append(self, stamp: float, record: PersonRecord, history: float) -> None:
        """Add a sample and drop those older than ``history`` seconds before it."""
        if self.n == len(self.data):
            self._make_room()
        i, data = self.n, self.data
        x, y, z = record.position
        velocity = record.velocity
        if velocity is None:
            velocity = self._velocity(i, stamp, x, y, z)
        data[i] = (stamp, x, y, z, *velocity, *record.roi)
        joints = record.joints
        for name, array in self.joints.items():
            point = joints.get(name)
            array[i] = _NAN if point is None else point
        if len(joints) > len(self.joints) or not joints.keys() <= self.joints.keys():
            for name in joints.keys() - self.joints.keys():
                array = self.joints[name] = np.full((len(data), 3), np.nan)
                array[i] = joints[name]
        self.n += 1
        # Samples arrive in time order: usually one falls out per sample.
        cutoff = stamp - history
        while data[self.start, 0] < cutoff:
            self.start += 1
        self.reference = max(self.reference, self.start)

    def _velocity(self, i: int, stamp: float, x: float, y: float, z: float) -> tuple:
        """Mean velocity over the last :data:`VELOCITY_SPAN` s (zero for a first sample)."""
        if i == self.start:
            return 0.0, 0.0, 0.0
        data, cutoff = self.data, stamp - VELOCITY_SPAN
        j = max(self.reference, self.start)
        while j < i - 1 and data[j, 0] < cutoff:
            j += 1
        self.reference = j
        t0, x0, y0, z0 = data[j, :4].tolist()
        dt = stamp - t0
        return (x - x0) / dt, (y - y0) / dt, (z - z0) / dt

    def track(self, name: str) -> PersonTrack:
        rows = slice(self.start, self.n)
        data = self.data[rows]
        return PersonTrack(name, data[:, 0], data[:, 1:4], data[:, 4:7], data[:, 7:11],
                           {k: v[rows] for k, v in self.joints.items()})


_NAN = (math.nan, math.nan, math.nan)


def record_of(human: FusedHuman | PersonRecord) -> PersonRecord:
    """The engine's record of a core fused human (its psn joints by the kept detection's
    joint names), or the record itself."""
    if isinstance(human, PersonRecord):
        return human
    joints = dict(zip(human.kept.joint_names, human.joints)) if human.joints else {}
    return PersonRecord(human.name, tuple(human.position), tuple(human.velocity),
                        tuple(human.kept.roi), joints)


class GestureEngine:
    """Keeps every named person's recent samples and runs the evaluators on them.

    People are keyed by their global name on /where; unnamed people (name "", e.g. before
    the global tracker has confirmed them) are not evaluated. An evaluator that raises, or
    returns anything but a list of well-formed events for the person it was given, is
    disabled, logged once (``logging``, error level) and listed in :attr:`disabled`; the
    others keep running.

    Parameters
    ----------
    evaluators : the evaluators (:func:`~where_pkg.gestures.registry.load_evaluators`).
    window : seconds of history kept per person (at least what every evaluator needs).
    forget_after : a person unseen this long (s) is dropped and forgotten by the evaluators.
    """

    def __init__(self, evaluators: Sequence[Any], window: float = 3.0,
                 forget_after: float = 2.0):
        if not (math.isfinite(window) and window > 0.0):
            raise ValueError(f"window: must be > 0 seconds, got {window!r}")
        if not (math.isfinite(forget_after) and forget_after > 0.0):
            raise ValueError(f"forget_after: must be > 0 seconds, got {forget_after!r}")
        self.evaluators = list(evaluators)
        needs = [float(getattr(e, "window", 0.0) or 0.0) for e in self.evaluators]
        #: Seconds of history kept: ``window``, or more if an evaluator needs more.
        self.window = max([float(window)] + needs)
        self.forget_after = float(forget_after)
        #: Evaluator name -> why it was disabled.
        self.disabled: dict[str, str] = {}
        #: People seen without a name, and samples dropped for a stamp not after the last.
        self.unnamed = self.dropped = 0
        self._windows: dict[str, _Window] = {}

    @property
    def active(self) -> list[str]:
        """Names of the evaluators still running."""
        return [e.name for e in self.evaluators]

    @property
    def people(self) -> list[str]:
        """Names of the people with a track."""
        return list(self._windows)

    def update(self, stamp: float,
               humans: Iterable[FusedHuman | PersonRecord]) -> list[GestureEvent]:
        """One /where frame (capture time ``stamp``, seconds): the gesture events decided."""
        stamp = float(stamp)
        events: list[GestureEvent] = []
        seen = set()
        for human in humans:
            record = record_of(human)
            name = record.name
            if not name:
                self.unnamed += 1
                continue
            if name in seen:
                self.dropped += 1
                continue
            seen.add(name)
            window = self._windows.get(name)
            if window is not None and stamp <= window.last_stamp:
                if stamp >= window.last_stamp - RESTART_S:
                    self.dropped += 1
                    continue
                self._forget(name)
                window = None
            if window is None:
                window = self._windows[name] = _Window()
            window.append(stamp, record, self.window)
            events += self._evaluate(window.track(name))
        for name in [n for n, w in self._windows.items()
                     if n not in seen and abs(stamp - w.last_stamp) > self.forget_after]:
            self._forget(name)
        return events

    def _evaluate(self, track: PersonTrack) -> list[GestureEvent]:
        out = []
        for evaluator in tuple(self.evaluators):
            try:
                found = evaluator.update(track)
            except Exception as err:     # a plug-in may fail in any way: isolate it
                self._disable(evaluator, f"raised {type(err).__name__}: {err}", err)
                continue
            if found.__class__ is list and not found:
                continue                 # the usual answer: nothing on this frame
            if not isinstance(found, (list, tuple)):
                self._disable(evaluator, f"returned {type(found).__name__} {found!r}, not a "
                                         f"list of GestureEvent")
                continue
            problems = [p for p in (event_problem(e, track.name) for e in found) if p]
            if problems:
                self._disable(evaluator, f"returned {problems[0]}")
                continue
            out += found
        return out

    def _forget(self, name: str) -> None:
        del self._windows[name]
        for evaluator in list(self.evaluators):
            forget = getattr(evaluator, "forget", None)
            if forget is None:
                continue
            try:
                forget(name)
            except Exception as err:     # as in update: isolate a failing plug-in
                self._disable(evaluator, f"raised {type(err).__name__} in forget: {err}", err)

    def _disable(self, evaluator: Any, reason: str, err: BaseException | None = None) -> None:
        self.evaluators.remove(evaluator)
        name = getattr(evaluator, "name", repr(evaluator))
        self.disabled[name] = reason
        LOG.error("gesture evaluator %r %s; disabled (the others keep running)", name, reason,
                  exc_info=err)
