"""Gesture plug-ins on /where: person tracks, evaluators by name, and the engine that runs them.

Example::

    engine = GestureEngine(load_evaluators(read_gesture_config(), layout))
    for stamp, humans in frames:              # humans: FusedHuman or PersonRecord
        for event in engine.update(stamp, humans):
            print(event.person, event.gesture, event.start)
"""
from .builtin import BUILTINS, Approach, Dwell, RaiseHand, Wave, Zone
from .core import GestureEvaluator, GestureEvent, Occurrences, PersonRecord, PersonTrack
from .engine import GestureEngine, record_of
from .registry import (DEFAULT_CONFIG, ENTRY_POINT_GROUP, build_evaluator, load_evaluators,
                       read_gesture_config, resolve_evaluator)

__all__ = ["BUILTINS", "DEFAULT_CONFIG", "ENTRY_POINT_GROUP", "Approach", "Dwell",
           "GestureEngine", "GestureEvaluator", "GestureEvent", "Occurrences", "PersonRecord",
           "PersonTrack", "RaiseHand", "Wave", "Zone", "build_evaluator", "load_evaluators",
           "read_gesture_config", "record_of", "resolve_evaluator"]
