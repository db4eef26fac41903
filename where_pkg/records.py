"""Simulated frames and ground truth, and their JSON-lines form (detections and truth files).

Detections file, the ``where_fuse`` input, one frame per line::

    {"stamp": 0.0, "detections": [{"sensor": "id1", "name": "p01",
                                   "position": [x, y, z], "roi": [x, y, w, h]}]}

Truth file, one frame per line; ``sources`` says whose each detection is (``person`` null
for a false positive)::

    {"stamp": 0.0, "people": [{"id": "h01", "floor": [x, y, 0], "torso": [x, y, z],
                               "seen_by": ["id1"]}],
     "sources": [{"sensor": "id1", "name": "p01", "person": "h01"}]}
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from typing import IO, Any, Iterable, Iterator, Mapping, Optional, Tuple

from .detections import Detection, Frame
from .jsonl import POSITION_DECIMALS, FrameFormatError, detection_from_record, detection_record


class RecordError(ValueError):
    """A line of a detections or truth file that cannot be read; names the line and field."""


#: (sensor id, unit's track name) -> true person id, None for a false positive.
Sources = Mapping[Tuple[str, str], Optional[str]]


@dataclass(frozen=True)
class TruthPerson:
    """One simulated person in one frame, psn metres."""

    id: str
    floor: tuple[float, float, float]
    torso: tuple[float, float, float]
    seen_by: tuple[str, ...] = ()
    #: Top of the head over the floor, metres, where the file gives it (where_record_oni
    #: does: a played recording's truth is published with a head, as the world's people).
    height: float | None = None


@dataclass(frozen=True)
class TruthFrame:
    """Ground truth of one frame: everyone present and whose each detection is."""

    stamp: float
    people: tuple[TruthPerson, ...]
    sources: Sources = field(default_factory=dict)

    def seen(self) -> tuple[TruthPerson, ...]:
        """The people at least one unit reported this frame."""
        return tuple(p for p in self.people if p.seen_by)


@dataclass(frozen=True)
class SimFrame(TruthFrame):
    """One simulated frame: the ground truth and the units' detections."""

    detections: tuple[Detection, ...] = ()

    def frame(self) -> Frame:
        """The detections as a fusion input frame."""
        return Frame(self.stamp, self.detections)


def _point(values: Iterable[float]) -> list[float]:
    return [round(float(v), POSITION_DECIMALS) for v in values]


def truth_to_json(frame: TruthFrame) -> dict:
    """The JSON object of one frame's ground truth."""
    return {"stamp": frame.stamp,
            "people": [_person_json(p) for p in frame.people],
            "sources": [{"sensor": s, "name": n, "person": person}
                        for (s, n), person in frame.sources.items()]}


def _person_json(person: TruthPerson) -> dict:
    out = {"id": person.id, "floor": _point(person.floor), "torso": _point(person.torso),
           "seen_by": list(person.seen_by)}
    if person.height is not None:
        out["height"] = round(float(person.height), POSITION_DECIMALS)
    return out


def truth_from_json(obj: Any, where: str) -> TruthFrame:
    """A TruthFrame from its JSON object; RecordError naming ``where`` and the bad field."""
    _require_keys(obj, ("stamp", "people"), where)
    people = []
    for i, p in enumerate(_list(obj["people"], f"{where}.people")):
        at = f"{where}.people[{i}]"
        _require_keys(p, ("id", "floor", "torso"), at)
        height = p.get("height")
        people.append(TruthPerson(str(p["id"]), _numbers(p["floor"], 3, f"{at}.floor"),
                                  _numbers(p["torso"], 3, f"{at}.torso"),
                                  tuple(str(s) for s in _list(p.get("seen_by", []),
                                                              f"{at}.seen_by")),
                                  None if height is None else _number(height, f"{at}.height")))
    sources = {}
    for i, src in enumerate(_list(obj.get("sources", []), f"{where}.sources")):
        _require_keys(src, ("sensor", "name", "person"), f"{where}.sources[{i}]")
        person = src["person"]
        sources[(str(src["sensor"]), str(src["name"]))] = None if person is None else str(person)
    return TruthFrame(_number(obj["stamp"], f"{where}.stamp"), tuple(people), sources)


def detections_to_json(frame: Frame | SimFrame) -> dict:
    """The JSON object of one frame's detections (a ``where_fuse`` input line)."""
    return {"stamp": frame.stamp, "detections": [detection_record(d) for d in frame.detections]}


def write_detections(frames: Iterable[Frame | SimFrame], stream: IO[str]) -> int:
    """Write frames (anything with ``stamp`` and ``detections``) as JSON lines; the count."""
    count = 0
    for frame in frames:
        stream.write(json.dumps(detections_to_json(frame)) + "\n")
        count += 1
    return count


def write_truth(frames: Iterable[TruthFrame], stream: IO[str]) -> int:
    """Write ground-truth frames as JSON lines; the count."""
    count = 0
    for frame in frames:
        stream.write(json.dumps(truth_to_json(frame)) + "\n")
        count += 1
    return count


def read_detections(stream: IO[str], source: str = "<detections>") -> Iterator[Frame]:
    """Frames of a detections JSON-lines file; RecordError naming the line on a bad one."""
    for where, obj in _lines(stream, source):
        _require_keys(obj, ("stamp", "detections"), where)
        try:
            dets = tuple(detection_from_record(d, f"{where}.detections[{i}]")
                         for i, d in enumerate(_list(obj["detections"], f"{where}.detections")))
        except FrameFormatError as err:
            raise RecordError(str(err)) from err
        yield Frame(_number(obj["stamp"], f"{where}.stamp"), dets)


def read_truth(stream: IO[str], source: str = "<truth>") -> Iterator[TruthFrame]:
    """Frames of a truth JSON-lines file; RecordError naming the line on a bad one."""
    for where, obj in _lines(stream, source):
        yield truth_from_json(obj, where)


def _lines(stream: IO[str], source: str) -> Iterator[tuple[str, Any]]:
    for number, text in enumerate(stream, start=1):
        if not text.strip():
            continue
        where = f"{source}:{number}"
        try:
            yield where, json.loads(text)
        except json.JSONDecodeError as err:
            raise RecordError(f"{where}: not valid JSON: {err.msg}") from err


def _require_keys(obj: Any, keys: Iterable[str], where: str) -> None:
    if not isinstance(obj, Mapping):
        raise RecordError(f"{where}: must be an object, got {obj!r}")
    for key in keys:
        if key not in obj:
            raise RecordError(f"{where}: missing key '{key}'")


def _list(value: Any, where: str) -> list:
    if not isinstance(value, list):
        raise RecordError(f"{where}: must be a list, got {value!r}")
    return value


def _number(value: Any, where: str) -> float:
    if (isinstance(value, bool) or not isinstance(value, (int, float))
            or not math.isfinite(value)):
        raise RecordError(f"{where}: must be a finite number, got {value!r}")
    return float(value)


def _numbers(value: Any, count: int, where: str) -> tuple[float, ...]:
    if not isinstance(value, list) or len(value) != count:
        raise RecordError(f"{where}: need a list of {count} numbers, got {value!r}")
    return tuple(_number(v, where) for v in value)
