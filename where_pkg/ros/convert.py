"""Conversions between the core's plain data and where_pkg's messages, in one place.

No master is needed: these are pure functions over message objects.
"""
from __future__ import annotations

import struct
from dataclasses import replace
from typing import Mapping, Sequence

import genpy
import numpy as np
import rospy
from geometry_msgs.msg import Point, Vector3
from sensor_msgs.msg import CameraInfo, Image, RegionOfInterest

from where_pkg.depth.camera import Intrinsics
from where_pkg.detections import (Detection, DetectionError, FusedHuman, detection_problem,
                                  name_problem)
from where_pkg.gestures import GestureEvent, PersonRecord
from where_pkg.msg import (DetectionArray, FusedHuman as FusedHumanMsg, Gesture, Human,
                           WhereArray)
from where_pkg.records import TruthPerson
from where_pkg.sim.single import people_from_detections


def _message(cls, **fields):
    """A message of type ``cls`` with every one of its fields given.

    Built without genpy's generic ``__init__``, which takes a third of the time of a fusion
    step in building /where (a few messages per person, hundreds of /where a second): a
    TypeError names a field left out (the message could not be serialized), an
    AttributeError an unknown one.
    """
    msg = cls.__new__(cls)
    for key, value in fields.items():
        setattr(msg, key, value)
    if len(fields) != len(cls.__slots__):
        missing = sorted(set(cls.__slots__) - set(fields))
        raise TypeError(f"{cls.__name__}: fields {missing} not given")
    return msg


def _point(values) -> Point:
    x, y, z = values
    return _message(Point, x=float(x), y=float(y), z=float(z))


def roi_to_msg(roi: Sequence[float]) -> RegionOfInterest:
    """(x, y, w, h) pixels to RegionOfInterest, clipped at 0 (the message is unsigned)."""
    x, y, w, h = (max(0, int(round(v))) for v in roi)
    return _message(RegionOfInterest, x_offset=x, y_offset=y, height=h, width=w,
                    do_rectify=False)


def human_to_msg(det: Detection, position=None, joints=None) -> Human:
    """A detection as a Human; ``position`` and ``joints`` override its own (e.g. the psn
    ones on /where)."""
    return _message(Human, name=det.name, sensor=det.sensor,
                    position=_point(det.position if position is None else position),
                    roi=roi_to_msg(det.roi), confidence=float(det.confidence),
                    joints=[_point(j) for j in (det.joints if joints is None else joints)],
                    joint_names=list(det.joint_names))


def human_from_msg(msg: Human, sensor: str | None = None) -> Detection:
    """A Human as a detection of ``sensor`` (default: the one it names)."""
    p, r = msg.position, msg.roi
    return Detection(sensor or msg.sensor, msg.name, (p.x, p.y, p.z),
                     (float(r.x_offset), float(r.y_offset), float(r.width), float(r.height)),
                     float(msg.confidence), tuple((j.x, j.y, j.z) for j in msg.joints),
                     tuple(msg.joint_names))


def detections_to_msg(sensor: str, frame_id: str, stamp, detections: Sequence[Detection]
                      ) -> DetectionArray:
    """One unit's frame as the DetectionArray it publishes on ``detector``."""
    msg = DetectionArray(sensor=sensor, humans=[human_to_msg(d) for d in detections])
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    return msg


#: Most humans one DetectionArray may hold: more is a corrupt or hostile message, not a crowd.
MAX_HUMANS = 1000
#: A serialised DetectionArray starts with its header's seq, stamp secs and nsecs (uint32),
#: then frame_id and sensor, each a uint32 length and UTF-8 bytes.
_HEADER_START = struct.Struct("<3I")
_LENGTH = struct.Struct("<I")


def frame_of(buff: bytes) -> tuple[float, str, str]:
    """(stamp, s; frame_id; sensor) of a serialised DetectionArray, read off its first bytes
    without decoding its humans: what admission checks before anything is decoded (a flood
    or a message of another unit costs no more). DetectionError if they are no
    DetectionArray's."""
    try:
        _, secs, nsecs = _HEADER_START.unpack_from(buff, 0)
        frame_id, at = _string_at(buff, _HEADER_START.size)
        sensor, _ = _string_at(buff, at)
    except (struct.error, ValueError) as err:
        raise DetectionError(f"not a DetectionArray ({len(buff)} bytes): {err}") from err
    # As genpy's Time.to_sec(), so that a stamp reads the same decoded either way.
    return float(secs) + float(nsecs) / 1e9, frame_id, sensor


def _string_at(buff: bytes, at: int) -> tuple[str, int]:
    (length,) = _LENGTH.unpack_from(buff, at)
    start = at + _LENGTH.size
    if start + length > len(buff):
        raise ValueError(f"a string of {length} bytes at byte {at} runs past the end")
    # genpy's decoding ('rosmsg' replaces what is not UTF-8), as the full decode gives.
    return bytes(buff[start:start + length]).decode("utf-8", "rosmsg"), start + length


def detection_array_from_bytes(buff: bytes) -> DetectionArray:
    """A serialised DetectionArray decoded; DetectionError if it is none."""
    try:
        return DetectionArray().deserialize(buff)
    except (genpy.DeserializationError, struct.error, ValueError) as err:
        raise DetectionError(f"not a DetectionArray ({len(buff)} bytes): {err}") from err


def detections_from_msg(msg: DetectionArray) -> list[Detection]:
    """The detections of a DetectionArray, each of the sensor it names (the array's when it
    names none: a human of another sensor is kept so, for the fusion to refuse);
    DetectionError naming the human, the field and its value for a message that cannot
    describe people (a NaN or huge coordinate, a confidence outside 0..1, joints without
    names, an empty name, too many humans)."""
    if len(msg.humans) > MAX_HUMANS:
        raise DetectionError(f"humans: {len(msg.humans)} entries, at most {MAX_HUMANS}")
    out = [human_from_msg(human, human.sensor or msg.sensor) for human in msg.humans]
    for i, det in enumerate(out):
        problem = detection_problem(det)
        if problem:
            named = f" ({det.name!r})" if name_problem(det.name) is None else ""
            raise DetectionError(f"humans[{i}]{named}.{problem}")
    return out


def where_to_msg(humans: Sequence[FusedHuman], stamp, method: str, frame_id: str = "psn",
                 received: Mapping[tuple[str, str], Human] | None = None,
                 fused_frames: Mapping[str, float] | None = None) -> WhereArray:
    """The fused set as /where: each person's global name and velocity, the kept detection
    with its psn position and joints, the merged detections as they were received
    (``received`` by (sensor, name), when known), and the units' frames fused
    (``fused_frames``: unit id -> the frame's own stamp, s)."""
    received = received or {}
    fused_frames = fused_frames or {}
    out = WhereArray(method=method, units=list(fused_frames),
                     unit_stamps=[rospy.Time.from_sec(s) for s in fused_frames.values()])
    out.header.stamp = stamp
    out.header.frame_id = frame_id
    for human in humans:
        merged = [received.get((d.sensor, d.name)) or human_to_msg(d) for d in human.merged]
        kept = human.kept
        if kept.joints and not human.joints:     # none in psn: none rather than optical ones
            kept = replace(kept, joints=(), joint_names=())
        vx, vy, vz = human.velocity
        out.humans.append(_message(FusedHumanMsg, name=human.name, track=human.track,
                                   velocity=_message(Vector3, x=float(vx), y=float(vy),
                                                     z=float(vz)),
                                   human=human_to_msg(kept, human.position,
                                                      human.joints or None),
                                   merged=merged))
    return out


#: sensor_msgs/Image encoding of a depth image in millimetres (REP 118's alternative to 32FC1).
DEPTH_ENCODING = "16UC1"


def depth_to_image_msg(depth_mm: np.ndarray, stamp, frame_id: str) -> Image:
    """A uint16 depth frame (millimetres, 0 = no reading) as a ``16UC1`` Image."""
    depth = np.ascontiguousarray(depth_mm, dtype="<u2")
    height, width = depth.shape
    msg = Image(height=height, width=width, encoding=DEPTH_ENCODING, is_bigendian=0,
                step=2 * width, data=depth.tobytes())
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    return msg


def depth_from_image_msg(msg: Image) -> np.ndarray:
    """The (height, width) uint16 millimetres of a ``16UC1`` Image; ValueError if it is
    another encoding or its size does not match its data."""
    if msg.encoding != DEPTH_ENCODING:
        raise ValueError(f"depth image: encoding {msg.encoding!r}, expected {DEPTH_ENCODING!r}")
    if msg.step != 2 * msg.width or len(msg.data) != msg.step * msg.height:
        raise ValueError(f"depth image: {len(msg.data)} bytes for {msg.width}x{msg.height} "
                         f"with step {msg.step}")
    dtype = ">u2" if msg.is_bigendian else "<u2"
    return np.frombuffer(msg.data, dtype).reshape(msg.height, msg.width).astype(np.uint16)


def camera_info_to_msg(intrinsics: Intrinsics, stamp, frame_id: str) -> CameraInfo:
    """The pinhole model of a depth image (no distortion) as CameraInfo.

    ROS (as OpenCV) puts pixel centres at whole coordinates; Intrinsics puts pixel i's centre
    at i + 0.5, so the principal point moves by half a pixel.
    """
    i = intrinsics
    cx, cy = i.cx - 0.5, i.cy - 0.5
    msg = CameraInfo(height=i.height, width=i.width, distortion_model="plumb_bob",
                     D=[0.0] * 5, K=[i.fx, 0.0, cx, 0.0, i.fy, cy, 0.0, 0.0, 1.0],
                     R=[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
                     P=[i.fx, 0.0, cx, 0.0, 0.0, i.fy, cy, 0.0, 0.0, 0.0, 1.0, 0.0])
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    return msg


def records_from_where_msg(msg: WhereArray) -> list[PersonRecord]:
    """The people of a /where message as the gesture engine's records: global name, psn
    position and velocity, the kept detection's ROI and its psn joints by name."""
    out = []
    for fused in msg.humans:
        human = fused.human
        p, v, r = human.position, fused.velocity, human.roi
        joints = {name: (j.x, j.y, j.z) for name, j in zip(human.joint_names, human.joints)}
        out.append(PersonRecord(fused.name, (p.x, p.y, p.z), (v.x, v.y, v.z),
                                (float(r.x_offset), float(r.y_offset), float(r.width),
                                 float(r.height)), joints))
    return out


def gesture_to_msg(event: GestureEvent, stamp, frame_id: str = "psn") -> Gesture:
    """A gesture event as where_pkg/Gesture, stamped with the /where message it was decided
    on; start and end become ROS times."""
    msg = Gesture(person=event.person, gesture=event.gesture,
                  confidence=float(event.confidence), start=rospy.Time.from_sec(event.start),
                  end=rospy.Time.from_sec(event.end))
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    return msg


def gesture_from_msg(msg: Gesture) -> GestureEvent:
    """A where_pkg/Gesture as the core's event."""
    return GestureEvent(msg.person, msg.gesture, float(msg.confidence), msg.start.to_sec(),
                        msg.end.to_sec())


def fused_from_msg(msg: WhereArray) -> list[FusedHuman]:
    """The fused set of a /where message, for scoring: each person's psn position, global
    name, track (0 in a bag recorded before /where had it), velocity and psn joints;
    ``kept`` and ``merged`` as the detections they name (their (sensor, name) is the
    provenance). The kept detection's optical position is not on /where: its ``position``
    here is the psn one, like the message's."""
    out = []
    for fused in msg.humans:
        kept = human_from_msg(fused.human)
        v = fused.velocity
        out.append(FusedHuman(kept, kept.position, tuple(human_from_msg(d) for d in fused.merged),
                              kept.joints, fused.name, (v.x, v.y, v.z),
                              getattr(fused, "track", 0)))
    return out


def fused_frames_from_msg(msg: WhereArray) -> dict[str, float] | None:
    """{unit id: stamp of its frame} that a /where message fused; None when it names none:
    recorded before /where said so (no ``units`` field), an idle /where (no unit live), or
    one built without them. ValueError when the two lists differ in length."""
    units = getattr(msg, "units", None)
    if not units:
        return None
    stamps = list(getattr(msg, "unit_stamps", ()))
    if len(stamps) != len(units):
        raise ValueError(f"/where: {len(units)} units but {len(stamps)} unit_stamps")
    return {sid: stamp.to_sec() for sid, stamp in zip(units, stamps)}


def truth_people_from_msg(msg: DetectionArray) -> tuple[TruthPerson, ...]:
    """The simulated people of a /sim/people message (where_sim_world) as ground truth: id,
    floor point (the position) and torso centre (the ``torso`` joint); ``seen_by`` empty.
    ValueError naming the person for one that does not describe a person."""
    people = detections_from_msg(msg)
    ids, torso, _ = people_from_detections(people)
    return tuple(TruthPerson(pid, (det.position[0], det.position[1], 0.0), tuple(t))
                 for pid, det, t in zip(ids, people, torso.tolist()))
