"""The ``where_fuse`` JSON-lines formats: unit detections in, fused humans out."""
from __future__ import annotations

import json
import math
from typing import Any, Sequence

from .detections import Detection, FusedHuman, detection_problem


class FrameFormatError(ValueError):
    """An input line that is not a frame; the message names the field and the value."""


def parse_frame(line: str) -> tuple[float, list[Detection]]:
    """One input line -> (stamp, detections)."""
    try:
        data = json.loads(line)
    except json.JSONDecodeError as err:
        raise FrameFormatError(f"not valid JSON: {err.msg} at column {err.colno}") from err
    if not isinstance(data, dict):
        raise FrameFormatError(f"a frame must be a JSON object, got {type(data).__name__}")
    stamp = data.get("stamp")
    if not _is_number(stamp) or not math.isfinite(stamp):
        raise FrameFormatError(f"'stamp' must be a finite number of seconds, got {stamp!r}")
    raw = data.get("detections")
    if not isinstance(raw, list):
        raise FrameFormatError(f"'detections' must be a list, got {raw!r}")
    return float(stamp), [detection_from_record(item, f"detections[{i}]")
                          for i, item in enumerate(raw)]


def stamp_of(line: str) -> float | None:
    """The stamp of a line if it has a readable one, so an error frame keeps its time."""
    try:
        stamp = json.loads(line).get("stamp")
    except (json.JSONDecodeError, AttributeError):
        return None
    return float(stamp) if _is_number(stamp) and math.isfinite(stamp) else None


def detection_from_record(item: Any, where: str) -> Detection:
    """A Detection from its input-format object; FrameFormatError naming ``where``."""
    if not isinstance(item, dict):
        raise FrameFormatError(f"{where} must be an object, got {item!r}")
    for key in ("sensor", "name"):
        if not isinstance(item.get(key), str):
            raise FrameFormatError(f"{where}.{key} must be a string, got {item.get(key)!r}")
    position = _numbers(item.get("position"), 3, f"{where}.position")
    roi = _numbers(item.get("roi"), 4, f"{where}.roi")
    confidence = item.get("confidence", 1.0)
    if not _is_number(confidence):
        raise FrameFormatError(f"{where}.confidence must be a number, got {confidence!r}")
    det = Detection(item["sensor"], item["name"], position, roi, float(confidence))
    problem = detection_problem(det)     # what a unit's message is held to, live
    if problem:
        raise FrameFormatError(f"{where}.{problem}")
    return det


def _numbers(value: Any, count: int, where: str) -> tuple:
    if not isinstance(value, list) or len(value) != count or not all(map(_is_number, value)):
        raise FrameFormatError(f"{where} must be a list of {count} numbers, got {value!r}")
    return tuple(float(v) for v in value)


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


#: Decimals kept of positions written to JSON lines (micrometres).
POSITION_DECIMALS = 6


def detection_record(det: Detection) -> dict:
    """A detection as an input-format object (the simulator writes these)."""
    return {"sensor": det.sensor, "name": det.name,
            "position": [round(float(v), POSITION_DECIMALS) for v in det.position],
            "roi": [float(v) for v in det.roi], "confidence": det.confidence}


def _reference(det: Detection) -> dict:
    """Which report a detection was, in output objects: its unit, name and ROI."""
    return {"sensor": det.sensor, "name": det.name, "roi": list(det.roi)}


def human_record(human: FusedHuman) -> dict:
    """A fused human as an output object: kept detection, psn position, provenance."""
    kept = human.kept
    return {"name": kept.name, "sensor": kept.sensor,
            "position": [round(v, POSITION_DECIMALS) for v in human.position],
            "roi": list(kept.roi),
            "merged": [_reference(d) for d in human.merged]}


def format_output(stamp: float | None, humans: Sequence[FusedHuman],
                  error: str | None = None, rejected: Sequence[Detection] = ()) -> str:
    """One output line for one input frame; ``rejected``: the reports the rule judged
    false (listed, so that nothing is lost; absent when there are none)."""
    record: dict[str, Any] = {"stamp": stamp, "humans": [human_record(h) for h in humans]}
    if rejected:
        record["rejected"] = [_reference(d) for d in rejected]
    if error is not None:
        record["error"] = error
    return json.dumps(record, separators=(",", ":"))


def parse_output(line: str) -> tuple[float | None, list[FusedHuman]]:
    """One ``where_fuse`` output line back to (stamp, fused humans), for scoring files.

    The kept and merged detections carry sensor, name and ROI; their ``position`` is the
    psn position of the person (the output holds no optical-frame positions).
    """
    data = json.loads(line)
    humans = []
    for i, item in enumerate(data.get("humans", [])):
        where = f"humans[{i}]"
        position = _numbers(item.get("position"), 3, f"{where}.position")
        kept = Detection(item["sensor"], item["name"], position,
                         _numbers(item.get("roi"), 4, f"{where}.roi"))
        merged = tuple(Detection(m["sensor"], m["name"], position,
                                 _numbers(m.get("roi"), 4, f"{where}.merged.roi"))
                       for m in item.get("merged", []))
        humans.append(FusedHuman(kept, position, merged))
    return data.get("stamp"), humans
