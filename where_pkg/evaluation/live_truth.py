"""Ground truth of a recorded or live ROS run: a TruthFrame for each /where message.

ROS-free: the ROS side (where_pkg.ros.eval_live) converts /sim/people, every unit's
``detector`` and /where to core data and hands them here as time series.

A /where message is judged against the simulated people at its stamp (the capture time of
the newest unit frame it fused), and against what the fusion held then: the unit frames the
message says it fused (its ``units`` and ``unit_stamps``), or, for a message that does not
say (recorded before it did), each unit's last frame received by the time the /where was,
stamped at or before it, unless received more than the fusion's ``max_age`` earlier (the
fusion left such a unit out as stale). A
detection reports the true person it is matched to, one to one, within ``match_m`` on the
floor plane, against the people at the detection's own capture stamp (where they were when
the unit saw them).
"""
from __future__ import annotations

import bisect
import collections
import dataclasses
import math
from typing import Mapping, NamedTuple, Sequence

import numpy as np

from ..detections import Detection
from ..geometry import SensorGeometry
from ..layout import Layout
from ..live.admission import LiveConfig
from .scoring import gated_matches
from ..records import TruthFrame, TruthPerson

#: Farthest (floor plane, metres) a unit's detection may be from a true person to report them;
#: the rostests' figure (test/psn_checks.py).
MATCH_M = 0.6

#: How far a unit frame's stamp named on /where may be from the frame's own (it went through
#: a float and back to a ROS time), s.
SAME_STAMP_S = 1e-6

#: Why a /where message got no truth (keys of the skipped counter of ``truth_frames``).
SKIP_WARMUP = "warm-up"           # within max_age of the first unit frame: earlier ones unknown
SKIP_NO_PEOPLE = "no /sim/people"  # no world frame within half a period of a needed stamp


def floor_distances(detections: Sequence[Detection], geometry: SensorGeometry,
                    spots) -> np.ndarray:
    """(detections, spots) floor-plane distances, metres, from a unit's detections (optical
    frame, mapped to psn with ``geometry``, its calibration) to psn floor points ``spots``
    ((x, y) each)."""
    optical = np.array([d.position for d in detections], dtype=float).reshape(-1, 3)
    points = geometry.to_psn(optical)[:, :2]
    spots = np.asarray(spots, dtype=float).reshape(-1, 2)
    return np.linalg.norm(points[:, None, :] - spots[None, :, :], axis=-1)


def match_people(detections: Sequence[Detection], people: Sequence[TruthPerson],
                 geometry: SensorGeometry, match_m: float = MATCH_M) -> list[str | None]:
    """The true person each of a unit's detections reports (None: nobody within ``match_m``).

    One to one (Hungarian on floor-plane distance, gated): a unit frame shows each person
    once, so two detections near one person report at most that person and, if close
    enough, a neighbour, rather than both the same one.
    """
    out: list[str | None] = [None] * len(detections)
    if not detections or not people:
        return out
    dist = floor_distances(detections, geometry, [p.floor[:2] for p in people])
    for r, c in zip(*gated_matches(dist, match_m, inclusive=False)):
        out[r] = people[c].id
    return out


def seen_count(unit_frames, truth: Mapping[float, Mapping[str, tuple[float, float]]],
               layout: Layout, match_m: float = MATCH_M) -> int | None:
    """How many true people at least one unit reported now: the count a live fusion should
    give (the rostests' truth), judged as ``truth_frames`` judges a recorded run.

    ``unit_frames``: (sensor, capture stamp, detections in its optical frame), each unit's
    latest; ``truth``: capture stamp -> {person id: (x, y) floor point in psn}. Each
    detection reports the person ``match_people`` gives it. None when the truth of a unit's
    stamp is not known.
    """
    seen = set()
    for sensor, stamp, detections in unit_frames:
        people = truth.get(stamp)
        if people is None:
            return None
        spots = [TruthPerson(pid, (x, y, 0.0), (x, y, 0.0)) for pid, (x, y) in people.items()]
        seen.update(pid for pid in match_people(detections, spots, layout.geometry(sensor),
                                                match_m) if pid is not None)
    return len(seen)


class UnitFrame(NamedTuple):
    """One unit ``detector`` message as the truth needs it."""

    stamp: float                        # capture stamp, s
    detections: Sequence[Detection]     # in the unit's optical frame
    received: float | None = None       # when the recorder got it, s; None: at its stamp


class _Nearest:
    """World frames sorted by stamp, for nearest-stamp look-ups."""

    def __init__(self, people: Mapping[float, Sequence[TruthPerson]]):
        self.stamps = sorted(people)
        self.people = [people[s] for s in self.stamps]

    def at(self, stamp: float, tolerance: float) -> Sequence[TruthPerson] | None:
        """The people of the frame stamped nearest ``stamp``; None if none is within
        ``tolerance``."""
        k = bisect.bisect_left(self.stamps, stamp)
        near = [j for j in (k - 1, k) if 0 <= j < len(self.stamps)]
        if not near:
            return None
        best = min(near, key=lambda j: abs(self.stamps[j] - stamp))
        return self.people[best] if abs(self.stamps[best] - stamp) <= tolerance else None


class _Latest:
    """One unit's frames in receive order: the one the fusion held at a given moment."""

    def __init__(self, frames: Sequence[UnitFrame]):
        frames = [UnitFrame(*f) for f in frames]
        keyed = sorted(((f.stamp if f.received is None else f.received, f.stamp, f)
                        for f in frames), key=lambda item: item[:2])
        self.received = [r for r, _, _ in keyed]
        self.frames = [f for _, _, f in keyed]
        self.by_stamp = sorted(self.frames, key=lambda f: f.stamp)   # stable: last received last
        self.stamps = [f.stamp for f in self.by_stamp]

    def first(self) -> float:
        return self.received[0] if self.received else math.inf

    def stamped(self, stamp: float) -> UnitFrame | None:
        """The frame stamped ``stamp`` (the last received of those, should a unit send one
        stamp twice), or None."""
        k = bisect.bisect_right(self.stamps, stamp + SAME_STAMP_S)
        if k and abs(self.stamps[k - 1] - stamp) <= SAME_STAMP_S:
            return self.by_stamp[k - 1]
        return None

    def at(self, received: float, stamp: float) -> tuple[float, UnitFrame] | None:
        """(received, frame) of the last frame received by ``received`` and stamped at or
        before ``stamp`` (the fusion keeps a unit's last frame; one stamped after the /where
        cannot be in it), or None."""
        k = bisect.bisect_right(self.received, received)
        while k and self.frames[k - 1].stamp > stamp:
            k -= 1
        return (self.received[k - 1], self.frames[k - 1]) if k else None


def _fused_frame(series: "_Latest", sid: str, fused: Mapping[str, float] | None,
                 received: float, stamp: float, max_age: float) -> UnitFrame | None:
    """Unit ``sid``'s frame a /where fused: the one stamped as ``fused`` says, if it says
    and this recorder has it; else the last received by ``received`` and stamped at or before
    ``stamp``, unless stale. None: the fusion held no frame of it."""
    if fused is not None:
        if sid not in fused:
            return None
        frame = series.stamped(fused[sid])
        if frame is not None:
            return frame
    latest = series.at(received, stamp)
    if latest is None or received - latest[0] > max_age:
        return None
    return latest[1]


#: How much farther than WALK_MOST allows a true person may move between two of their world
#: frames before they count as someone new, m: a looping world (where_sim_world) puts
#: everyone back at their start, same ids, farther than anyone walks in 1/30 s.
JUMP_M = 1.0
#: The fastest anyone walks, m/s (a recorder that missed frames sees people move farther).
WALK_MOST = 3.0


def split_at_jumps(people: Mapping[float, Sequence[TruthPerson]], jump_m: float = JUMP_M
                   ) -> dict[float, tuple[TruthPerson, ...]]:
    """The world frames (stamp -> people) with each person who jumped (moved more than
    ``jump_m`` beyond a WALK_MOST walk since their previous frame) given a new id from then
    on (``h02`` -> ``h02~1``, ``h02~2``, ...). The units rightly see a new person there and
    the fusion names them anew: scored under the old id, every loop of a demo counted as an
    ID switch per person."""
    last: dict[str, tuple[float, tuple[float, float]]] = {}
    jumps: collections.Counter = collections.Counter()
    out = {}
    for stamp in sorted(people):
        frame = []
        for person in people[stamp]:
            spot = (person.floor[0], person.floor[1])
            before = last.get(person.id)
            if (before is not None and math.dist(before[1], spot)
                    > jump_m + WALK_MOST * (stamp - before[0])):
                jumps[person.id] += 1
            last[person.id] = (stamp, spot)
            if jumps[person.id]:
                person = dataclasses.replace(person, id=f"{person.id}~{jumps[person.id]}")
            frame.append(person)
        out[stamp] = tuple(frame)
    return out


def frame_period(stamps: Sequence[float]) -> float:
    """The median spacing of distinct stamps, seconds; 0 with fewer than two (exact look-ups)."""
    distinct = np.unique(np.asarray(stamps, dtype=float))
    return float(np.median(np.diff(distinct))) if len(distinct) > 1 else 0.0


def truth_frames(where_stamps: Sequence[float],
                 people: Mapping[float, Sequence[TruthPerson]],
                 units: Mapping[str, Sequence[UnitFrame]], layout: Layout,
                 match_m: float = MATCH_M, max_age: float = LiveConfig.max_age,
                 period: float | None = None, where_received: Sequence[float] | None = None,
                 where_frames: Sequence[Mapping[str, float] | None] | None = None
                 ) -> tuple[list[TruthFrame | None], collections.Counter]:
    """The ground truth of each /where message of a run, and why some have none.

    Parameters
    ----------
    where_stamps : header stamp of each /where message, s, in the order to score them.
    people : world frame stamp -> the simulated people then (``floor``, ``torso``; their
        ``seen_by`` is ignored and rebuilt here), from /sim/people.
    units : sensor id -> its ``detector`` frames (UnitFrame or (stamp, detections[,
        received]) tuples, any order); a sensor not in ``layout`` is an error.
    layout : the calibration the run used: maps each unit's detections to psn.
    match_m : farthest floor distance at which a detection reports a person, m.
    max_age : a unit frame received this long before the /where is stale, s: the fusion
        node (``~max_age``) left it out, so it reports nobody.
    period : world frame period, s; default the median spacing of the ``people`` stamps.
        A stamp's people are those of the world frame within half a period of it.
    where_received : when each /where message was received, on the clock of the units'
        ``received``; None: at its stamp. The fusion fuses whenever a unit frame arrives,
        so a /where holds each unit's last frame *received* by then: judging it by a frame
        that came later would blame the fusion for news it had not had yet.
    where_frames : for each /where message, the stamp of each unit's frame it fused, by
        unit id, as the message says (None: it does not say). The frames are then the ones
        the fusion held, whenever this recorder got them: on a loaded machine the recorder's
        own receive times lag and reorder, and judged by them a /where seemed to miss or
        invent people at the edges of the views. A unit not in it was not live then; a frame
        the recorder never got is looked up by receive time.

    Returns
    -------
    One TruthFrame (stamp: the /where stamp) or None (skipped) per /where stamp, and a
    counter of skip reasons (SKIP_WARMUP, SKIP_NO_PEOPLE). The first ``max_age`` seconds
    after the first unit frame are warm-up: the fusion may still hold unit frames from
    before the recording began, whose detections nobody can judge.
    """
    unknown = sorted(set(units) - set(layout.sensor_ids))
    if unknown:
        raise ValueError(f"units {unknown} are not in the layout {layout.source} "
                         f"(sensors: {list(layout.sensor_ids)}): wrong layout for this run?")
    for name, given in (("where_received", where_received), ("where_frames", where_frames)):
        if given is not None and len(given) != len(where_stamps):
            raise ValueError(f"{name}: {len(given)} entries for {len(where_stamps)} /where "
                             f"stamps")
    world = _Nearest(people)
    tolerance = (frame_period(world.stamps) if period is None else period) / 2.0 + 1e-6
    series = {sid: _Latest(units.get(sid, ())) for sid in layout.sensor_ids}
    first = min(s.first() for s in series.values()) if series else math.inf
    skipped: collections.Counter = collections.Counter()
    out: list[TruthFrame | None] = []
    for k, stamp in enumerate(where_stamps):
        received = float(stamp if where_received is None else where_received[k])
        fused = None if where_frames is None else where_frames[k]
        frame, reason = _truth_at(float(stamp), received, fused, world, series, layout,
                                  match_m, max_age, tolerance, first)
        if reason is not None:
            skipped[reason] += 1
        out.append(frame)
    return out, skipped


def _truth_at(stamp: float, received: float, fused: Mapping[str, float] | None,
              world: _Nearest, series: Mapping[str, _Latest], layout: Layout, match_m: float,
              max_age: float, tolerance: float, first: float
              ) -> tuple[TruthFrame | None, str | None]:
    """One /where message's TruthFrame, or None and the reason it has none; ``fused``: the
    stamps of the unit frames it says it fused."""
    if received < first + max_age:
        return None, SKIP_WARMUP
    now = world.at(stamp, tolerance)
    if now is None:
        return None, SKIP_NO_PEOPLE
    seen_by: dict[str, list[str]] = collections.defaultdict(list)
    sources: dict[tuple[str, str], str | None] = {}
    for sid in layout.sensor_ids:
        unit = _fused_frame(series[sid], sid, fused, received, stamp, max_age)
        if unit is None:
            continue
        then = world.at(unit.stamp, tolerance)
        if then is None:
            return None, SKIP_NO_PEOPLE
        owners = match_people(unit.detections, then, layout.geometry(sid), match_m)
        for det, owner in zip(unit.detections, owners):
            sources[(sid, det.name)] = owner
            if owner is not None:
                seen_by[owner].append(sid)
    people = tuple(TruthPerson(p.id, p.floor, p.torso, tuple(seen_by.get(p.id, ())))
                   for p in now)
    return TruthFrame(stamp, people, sources), None
