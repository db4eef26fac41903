"""The built-in gesture evaluators: raise_hand, wave, dwell and approach.

Each turns a per-frame condition on the person's track into one event per occurrence
(:class:`~where_pkg.gestures.core.Occurrences`). Heights are psn z (floor at 0); the depth
detector's ``head`` joint is the top of the head; hands are reported only when they are away
from the body, so a hand that is absent is taken as down.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from ..config import ConfigError, parse_settings, setting, settings_to_dict
from .core import GestureEvaluator, GestureEvent, Occurrences, PersonTrack

#: Torso centre over stature (the simulator's bodies: 0.55 to 0.6), for a person whose head
#: is not seen.
TORSO_RATIO = 0.575
#: Shoulder joints over stature (Drillis & Contini, as the simulator's bodies).
SHOULDER_RATIO = 0.818
HANDS = ("left_hand", "right_hand")


# -- settings -------------------------------------------------------------------------------
def _point(value: Any, where: str) -> tuple[float, float]:
    """A floor point [x, y] (a third number, a height, is allowed and dropped)."""
    if (not isinstance(value, (list, tuple)) or len(value) not in (2, 3)
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool)
                       and math.isfinite(v) for v in value)):
        raise ConfigError(f"{where}: need a point [x, y] in psn metres, got {value!r}")
    return float(value[0]), float(value[1])


def _corners(value: Any, where: str) -> tuple[tuple[float, float], ...]:
    if not isinstance(value, (list, tuple)) or len(value) < 3:
        raise ConfigError(f"{where}: need 3 or more corners [[x, y], ...], got {value!r}")
    return tuple(_point(c, f"{where}[{i}]") for i, c in enumerate(value))


def _hands(value: Any, where: str) -> tuple[str, ...]:
    if (not isinstance(value, (list, tuple)) or not value
            or not all(isinstance(v, str) and v for v in value)):
        raise ConfigError(f"{where}: need a list of joint names, got {value!r}")
    return tuple(value)


def _settings(cls, given: Mapping[str, Any]):
    """An evaluator's settings block; its messages name the setting, and the registry
    puts the evaluator's name in front."""
    return parse_settings(cls, given, "")


@dataclass(frozen=True, kw_only=True)
class OccurrenceSettings:
    """What every built-in takes: seconds the gesture must last before its event, and
    seconds without it that end it (:class:`~where_pkg.gestures.core.Occurrences`)."""

    hold: float = setting(0.0, minimum=0.0, unit="s")
    release: float = setting(0.5, minimum=0.0, unit="s")


@dataclass(frozen=True, kw_only=True)
class RaiseHandSettings(OccurrenceSettings):
    """:class:`RaiseHand`'s settings."""

    margin: float = setting(0.05, minimum=-1.0, unit="m")
    hold: float = setting(0.3, minimum=0.0, unit="s")
    torso_ratio: float = setting(TORSO_RATIO, above=0.0, maximum=1.0)
    hands: tuple[str, ...] = setting(HANDS, parse=_hands)


@dataclass(frozen=True, kw_only=True)
class WaveSettings(OccurrenceSettings):
    """:class:`Wave`'s settings."""

    window: float = setting(1.5, above=0.0, unit="s")
    min_reversals: int = setting(2, minimum=1)
    amplitude: float = setting(0.1, above=0.0, unit="m")
    shoulder_ratio: float = setting(SHOULDER_RATIO, above=0.0, maximum=1.0)
    torso_ratio: float = setting(TORSO_RATIO, above=0.0, maximum=1.0)
    hands: tuple[str, ...] = setting(HANDS, parse=_hands)


@dataclass(frozen=True, kw_only=True)
class ZoneSettings:
    """A :class:`Zone`: ``center`` and ``radius``, or ``polygon``."""

    center: tuple[float, float] | None = setting(None, parse=_point)
    radius: float | None = setting(None, above=0.0, unit="m")
    polygon: tuple[tuple[float, float], ...] | None = setting(None, parse=_corners)

    def validate(self, where: str) -> None:
        """A circle or a polygon, not both, not half a circle."""
        given = (self.center is not None, self.radius is not None, self.polygon is not None)
        if given not in ((True, True, False), (False, False, True)):
            raise ConfigError(f"{where}: need {{center: [x, y], radius: r}} or {{polygon: "
                              f"[[x, y], ...]}} in psn metres, got {settings_to_dict(self)!r}")


@dataclass(frozen=True, kw_only=True)
class DwellSettings:
    """:class:`Dwell`'s settings."""

    zone: ZoneSettings = setting()
    seconds: float = setting(3.0, above=0.0, unit="s")
    max_speed: float = setting(0.25, above=0.0, unit="m/s")
    release: float = setting(0.5, minimum=0.0, unit="s")


@dataclass(frozen=True, kw_only=True)
class ApproachSettings(OccurrenceSettings):
    """:class:`Approach`'s settings (``target`` a point; a sensor id is resolved before)."""

    target: tuple[float, float] = setting(parse=_point)
    min_speed: float = setting(0.3, above=0.0, unit="m/s")
    min_alignment: float = setting(0.7, minimum=-1.0, maximum=1.0)
    window: float = setting(1.2, above=0.0, unit="s")
    within: float | None = setting(None, above=0.0, unit="m")


def stature(track: PersonTrack, torso_ratio: float = TORSO_RATIO) -> np.ndarray:
    """(T,) the person's height per sample: the top of the head where the head joint was
    reported, else the torso centre's height over ``torso_ratio``."""
    estimate = track.positions[:, 2] / torso_ratio
    head = track.joint("head")
    if head is None:
        return estimate
    return np.where(np.isfinite(head[:, 2]), head[:, 2], estimate)


class _Occurring(GestureEvaluator):
    """An evaluator whose gesture is a per-frame condition lasting ``hold`` seconds."""

    def __init__(self, hold: float, release: float):
        self.occurrences = Occurrences(hold, release)

    def condition(self, track: PersonTrack) -> tuple[bool, float | None]:
        """Whether the gesture is going on at the newest sample, and since when (None:
        since this frame)."""
        raise NotImplementedError

    def update(self, track: PersonTrack) -> list[GestureEvent]:
        active, since = self.condition(track)
        found = self.occurrences.step(track.name, float(track.stamps[-1]), active, since)
        if found is None:
            return []
        start, end, confidence = found
        return [GestureEvent(track.name, self.name, confidence, start, end)]

    def forget(self, name: str) -> None:
        self.occurrences.forget(name)


# -- raise_hand -----------------------------------------------------------------------------
class RaiseHand(_Occurring):
    """A hand above the head: a hand joint higher than the head joint (the top of the head)
    plus ``margin``, or, without a head joint, than the stature estimated from the torso.

    Settings: ``margin`` (m, 0.05), ``hold`` (s the hand must stay up before the event, 0.3),
    ``release`` (s without it that end the raise, 0.5), ``torso_ratio`` (0.575),
    ``hands`` (joint names, [left_hand, right_hand]).
    """

    name = "raise_hand"

    def __init__(self, **settings: Any):
        s = _settings(RaiseHandSettings, settings)
        super().__init__(s.hold, s.release)
        self.margin, self.torso_ratio, self.hands = s.margin, s.torso_ratio, s.hands

    def condition(self, track: PersonTrack) -> tuple[bool, float | None]:
        hands = [h for h in (track.joint(n) for n in self.hands) if h is not None]
        if not hands:
            return False, None
        head = track.joint("head")
        top = float(head[-1, 2]) if head is not None else math.nan
        if not math.isfinite(top):
            top = float(track.positions[-1, 2]) / self.torso_ratio
        level = top + self.margin
        return any(float(h[-1, 2]) > level for h in hands), None   # NaN compares False


# -- wave -----------------------------------------------------------------------------------
def reversals(signal: list[float], amplitude: float) -> int:
    """Direction reversals of a 1-D signal, each counted once the signal has come back by
    ``amplitude`` from its last extreme (hysteresis: noise smaller than that is ignored, and
    a reversal means a swing of at least ``amplitude`` peak to peak)."""
    if not signal:
        return 0
    low = high = extreme = signal[0]
    direction, count = 0, 0
    for v in signal:
        if direction == 0:
            low, high = min(low, v), max(high, v)
            if v - low >= amplitude:
                direction, extreme = 1, v
            elif high - v >= amplitude:
                direction, extreme = -1, v
        elif direction > 0:
            if v > extreme:
                extreme = v
            elif extreme - v >= amplitude:
                direction, extreme, count = -1, v, count + 1
        else:
            if v < extreme:
                extreme = v
            elif v - extreme >= amplitude:
                direction, extreme, count = 1, v, count + 1
    return count


#: How far below the shoulder a hand must be seen for a wave's stretch to end, metres (a
#: hand's reported height errs by a few centimetres; a lowered arm is half a metre lower).
HAND_DOWN_M = 0.1
#: Longest a waving hand may go unreported and still be taken as up, s.
HAND_GAP_S = 0.5


class Wave(_Occurring):
    """A hand above the shoulder swinging side to side: over the trailing stretch (at most
    ``window`` s) in which the hand was not seen clearly below shoulder level (by
    HAND_DOWN_M), its horizontal offset from the torso, along the direction it varies most
    (the person's facing is not known), reverses direction at least ``min_reversals`` times
    by ``amplitude`` or more. Frames without the hand are left out.

    Shoulder level: the shoulder joint on that side when reported, else ``shoulder_ratio``
    of the stature (:func:`stature`). The torso is subtracted, so walking is no swing.

    Settings: ``window`` (s, 1.5), ``min_reversals`` (2), ``amplitude`` (m, peak to peak,
    0.1), ``shoulder_ratio`` (0.818), ``torso_ratio`` (0.575), ``hold`` (s, 0),
    ``release`` (s, 0.5), ``hands``.
    """

    name = "wave"

    def __init__(self, **settings: Any):
        s = _settings(WaveSettings, settings)
        super().__init__(s.hold, s.release)
        self.window, self.min_reversals = s.window, float(s.min_reversals)
        self.amplitude, self.hands = s.amplitude, s.hands
        self.shoulder_ratio, self.torso_ratio = s.shoulder_ratio, s.torso_ratio

    def _shoulder(self, track: PersonTrack, hand: str, rows: slice) -> np.ndarray:
        """(rows,) shoulder level on the side of joint ``hand``."""
        shoulder = track.joint(hand.replace("hand", "shoulder"))
        level = self.shoulder_ratio * stature(track, self.torso_ratio)[rows]
        if shoulder is None:
            return level
        z = shoulder[rows, 2]
        return np.where(np.isfinite(z), z, level)

    def _last_shoulder(self, track: PersonTrack, hand: str) -> float:
        """The newest sample's shoulder level, with scalars (called for everyone)."""
        shoulder = track.joint(hand.replace("hand", "shoulder"))
        if shoulder is not None and math.isfinite(z := float(shoulder[-1, 2])):
            return z
        head = track.joint("head")
        if head is not None and math.isfinite(z := float(head[-1, 2])):
            return self.shoulder_ratio * z
        return self.shoulder_ratio * float(track.positions[-1, 2]) / self.torso_ratio

    def _hand_up(self, hand: np.ndarray, stamps: np.ndarray, track: PersonTrack,
                 name: str) -> bool:
        """Whether the hand is up: above the shoulder in the newest frame, or its newest
        report within HAND_GAP_S above the shoulder less HAND_DOWN_M (a hand lost for a few
        frames, or a few centimetres low at the bottom of a swing, is still up)."""
        shoulder = self._last_shoulder(track, name)
        if float(hand[-1, 2]) > shoulder:
            return True
        if math.isfinite(float(hand[-1, 2])):
            return float(hand[-1, 2]) > shoulder - HAND_DOWN_M
        first = int(np.searchsorted(stamps, stamps[-1] - HAND_GAP_S))
        seen = np.flatnonzero(np.isfinite(hand[first:, 2]))
        return bool(len(seen)) and float(hand[first + seen[-1], 2]) > shoulder - HAND_DOWN_M

    def condition(self, track: PersonTrack) -> tuple[bool, float | None]:
        stamps = track.stamps
        for name in self.hands:
            hand = track.joint(name)
            if hand is None or not self._hand_up(hand, stamps, track, name):
                continue            # the cheap test first: most people's hands are down
            first = int(np.searchsorted(stamps, stamps[-1] - self.window))
            rows = slice(first, len(stamps))
            # A frame without the hand (hidden, or not told from the body for a frame) does
            # not end the stretch, nor a hand a few centimetres low at the bottom of a swing:
            # only the hand seen clearly below the shoulder does.
            seen = np.isfinite(hand[rows, 2])
            low = self._shoulder(track, name, rows) - HAND_DOWN_M
            down = np.flatnonzero(seen & ~(hand[rows, 2] > low))
            begin = first + (int(down[-1]) + 1 if len(down) else 0)
            kept = begin + np.flatnonzero(np.isfinite(hand[begin:, 2]))
            if len(kept) < 3:
                continue
            offset = hand[kept, :2] - track.positions[kept, :2]
            offset = offset - offset.mean(axis=0)
            cxx, cyy = float(offset[:, 0] @ offset[:, 0]), float(offset[:, 1] @ offset[:, 1])
            cxy = float(offset[:, 0] @ offset[:, 1])
            angle = 0.5 * math.atan2(2.0 * cxy, cxx - cyy)
            lateral = offset @ np.array([math.cos(angle), math.sin(angle)])
            if reversals(lateral.tolist(), self.amplitude) >= self.min_reversals:
                return True, float(stamps[begin])
        return False, None


# -- dwell ----------------------------------------------------------------------------------
class Zone:
    """A floor region of the psn frame: a circle ``{center: [x, y], radius: r}`` or a
    polygon ``{polygon: [[x, y], ...]}`` (three or more corners, in order)."""

    def __init__(self, spec: Any, where: str = "zone"):
        zone = spec if isinstance(spec, ZoneSettings) else parse_settings(ZoneSettings, spec,
                                                                          where)
        self.center, self.radius = zone.center, zone.radius
        self.polygon: list[tuple[float, float]] | None = (
            None if zone.polygon is None else list(zone.polygon))

    def contains(self, x: float, y: float) -> bool:
        """Whether the floor point (x, y) is inside (even-odd rule for a polygon)."""
        if self.polygon is None:
            return math.hypot(x - self.center[0], y - self.center[1]) <= self.radius
        inside = False
        corners = self.polygon
        x0, y0 = corners[-1]
        for x1, y1 in corners:
            if (y1 > y) != (y0 > y) and x < x0 + (y - y0) * (x1 - x0) / (y1 - y0):
                inside = not inside
            x0, y0 = x1, y1
        return inside


class Dwell(_Occurring):
    """Standing still in a zone: inside ``zone``, floor speed below ``max_speed``, for
    ``seconds``; the event comes when that time is up, once per stay.

    Settings: ``zone`` (required; see :class:`Zone`), ``seconds`` (3), ``max_speed``
    (m/s, 0.25: above a standing person's tracker jitter, below a slow walk), ``release``
    (s, 0.5).
    """

    name = "dwell"

    def __init__(self, **settings: Any):
        s = _settings(DwellSettings, settings)
        super().__init__(s.seconds, s.release)
        self.zone, self.max_speed = Zone(s.zone), s.max_speed

    def condition(self, track: PersonTrack) -> tuple[bool, float | None]:
        x, y = track.positions[-1, :2].tolist()
        vx, vy = track.velocities[-1, :2].tolist()
        return math.hypot(vx, vy) < self.max_speed and self.zone.contains(x, y), None


# -- approach -------------------------------------------------------------------------------
class Approach(_Occurring):
    """Walking towards a target, over the last ``window`` seconds: the distance to
    ``target`` fell by at least ``min_speed`` per second, and the floor velocity fitted to
    the window's positions closes on the target at ``min_speed`` or more, heading within
    about 45 degrees of it (``min_alignment`` of its speed).

    The heading is the window's fitted velocity, not the newest one: a tracker's velocity
    swings for a moment where a walker turns, and one frame of it pointing at the target is
    not a walk towards it.

    Settings: ``target`` (required: [x, y] psn metres, or a sensor id of the layout),
    ``min_speed`` (m/s, 0.3), ``min_alignment`` (0.7), ``window`` (s, 1.2), ``within``
    (m: only nearer than this to the target; null: anywhere), ``hold`` (s, 0),
    ``release`` (s, 0.5).
    """

    name = "approach"

    @classmethod
    def from_settings(cls, settings: Mapping[str, Any], layout) -> "Approach":
        """Resolve a sensor id ``target`` to its floor point in ``layout``."""
        target = settings.get("target")
        if isinstance(target, str):
            if layout is None:
                raise ConfigError(f"target: sensor {target!r} needs the PSN layout, and none "
                                  f"was given")
            if target not in layout.sensors:
                raise ConfigError(f"target: {target!r} is not a sensor of the layout "
                                  f"(sensors: {layout.sensor_ids})")
            x, y = (float(v) for v in layout.geometry(target).position[:2])
            settings = {**settings, "target": [x, y]}
        return cls(**settings)

    def __init__(self, **settings: Any):
        s = _settings(ApproachSettings, settings)
        super().__init__(s.hold, s.release)
        self.target, self.min_speed, self.min_alignment = s.target, s.min_speed, s.min_alignment
        self.window = s.window
        self.within = math.inf if s.within is None else s.within

    def _distance(self, track: PersonTrack, row: int) -> float:
        return math.hypot(float(track.positions[row, 0]) - self.target[0],
                          float(track.positions[row, 1]) - self.target[1])

    def condition(self, track: PersonTrack) -> tuple[bool, float | None]:
        stamps = track.stamps
        now = float(stamps[-1])
        dist = self._distance(track, -1)
        if dist > self.within or dist < 1e-6:
            return False, None
        first = int(np.searchsorted(stamps, now - self.window))
        span = now - float(stamps[first])
        if span < 0.75 * self.window:
            return False, None          # too little history to tell
        if (self._distance(track, first) - dist) / span < self.min_speed:
            return False, None          # the cheap test first: most people are not closing
        times = stamps[first:] - stamps[first:].mean()
        floor = track.positions[first:, :2]
        centre = floor.mean(axis=0)
        velocity = times @ (floor - centre) / float(times @ times)
        towards = np.asarray(self.target) - centre
        closing = float(velocity @ towards) / max(float(np.hypot(*towards)), 1e-6)
        speed = float(np.hypot(*velocity))
        if closing < self.min_speed or closing < self.min_alignment * speed:
            return False, None
        return True, float(stamps[first])


#: The built-ins by short name.
BUILTINS: dict[str, type] = {cls.name: cls for cls in (RaiseHand, Wave, Dwell, Approach)}
