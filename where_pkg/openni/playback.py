"""One playback clock for a recorded PSN: every unit plays its recording on the recordings'
own timestamps against a common start, so that at wall time T each unit shows the frame
recorded at the same instant, however loaded the machine is (a frame a unit cannot keep up
with is skipped, not shown late). ROS-free: where_units plans the clock from the files'
headers, each where_unit paces its frames by it."""
from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass
from typing import Any, Iterator, Mapping, Sequence

from ..config import ConfigError
from .oni_file import OniHeader

#: A frame due more than this many frame periods ago is skipped rather than shown late.
LATE_PERIODS = 1.0
#: Recordings whose first frames are further apart than this, seconds, were not stamped on
#: one clock (each device counts from its own start): they are aligned at their first
#: frames instead.
SHARED_CLOCK_SPREAD_S = 2.0


@dataclass(frozen=True)
class PlaybackClock:
    """Recording time ``origin`` (seconds, the recordings' own clock) plays at wall time
    ``start``, and the rest at ``speed`` times the recorded pace. A looping recording plays
    its pass ``k`` ``k * length`` seconds of recording time later."""

    start: float
    origin: float = 0.0
    speed: float = 1.0
    length: float | None = None

    def __post_init__(self):
        for name in ("start", "origin", "speed"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"{name}: must be finite, got {getattr(self, name)!r}")
        if self.speed <= 0.0:
            raise ValueError(f"speed: must be > 0, got {self.speed!r}")
        if self.length is not None and not self.length > 0.0:
            raise ValueError(f"length: must be > 0 s, got {self.length!r}")

    def due(self, recorded: float, loop: int = 0) -> float | None:
        """The wall time at which the frame recorded at ``recorded`` (in pass ``loop``)
        plays; None for a frame before the start (``origin``), which is not played."""
        t = recorded + loop * (self.length or 0.0)
        if t < self.origin - 1e-9:
            return None
        return self.start + (t - self.origin) / self.speed

    def to_param(self, loop: bool) -> dict[str, Any]:
        """The clock as a parameter-server value (where_units' ``~playback_clock``), with
        whether the recordings loop; :func:`clock_from_param` reads it back."""
        return {"start": self.start, "origin": self.origin, "speed": self.speed,
                "length": self.length, "loop": bool(loop)}


def clock_from_param(value: Any, where: str) -> tuple[PlaybackClock, bool]:
    """The clock and loop flag of a :meth:`PlaybackClock.to_param` value; ConfigError
    naming ``where`` and the value if it is not one."""
    if not isinstance(value, Mapping) or not {"start", "origin", "speed"} <= set(value):
        raise ConfigError(f"{where}: need a playback clock {{start, origin, speed, length, "
                          f"loop}} (where_units sets it), got {value!r}")
    try:
        length = value.get("length")
        clock = PlaybackClock(float(value["start"]), float(value["origin"]),
                              float(value["speed"]), None if length is None else float(length))
    except (TypeError, ValueError) as err:
        raise ConfigError(f"{where}: {err}") from err
    return clock, bool(value.get("loop", False))


def schedule(stamps: Sequence[float], clock: PlaybackClock, loop: bool = False
             ) -> Iterator[tuple[int, float]]:
    """(index, wall time due) of frames recorded at ``stamps`` (ascending, seconds on the
    recordings' clock) in the order they play: those from the clock's origin on, then,
    when ``loop`` (and the clock has a length), every frame again each pass."""
    passes = itertools.count() if loop and clock.length else range(1)
    for k in passes:
        for index, stamp in enumerate(stamps):
            due = clock.due(stamp, k)
            if due is not None:
                yield index, due


def playback_clock(headers: Sequence[OniHeader], start: float, offset: float = 0.0,
                   speed: float = 1.0) -> PlaybackClock:
    """The clock of recordings made together (``where_record_oni`` writes one time base):
    their earliest frame, plus ``offset`` seconds, plays at ``start``; a loop lasts from
    their earliest frame to one frame after their latest. ConfigError naming the offset if
    it is beyond the recordings. (Recordings on clocks of their own: ``origins``.)"""
    if not headers:
        raise ConfigError("playback: no recording to play")
    first = min(h.first_timestamp_us for h in headers) / 1e6
    if shared_clock(headers):       # from the earliest frame to one after the latest
        length = (max(h.last_timestamp_us for h in headers) / 1e6 - first
                  + 1.0 / max(max(h.fps for h in headers), 1))
    else:                           # each on its own clock: the longest pass
        length = max(_span(h) for h in headers)
    if not 0.0 <= offset < length:
        raise ConfigError(f"start_offset: must be in [0, {length:.3f}) s (the recordings' "
                          f"length), got {offset!r}")
    return PlaybackClock(start, first + offset, speed, length)


def shared_clock(headers: Sequence[OniHeader]) -> bool:
    """Whether the recordings' first frames lie within SHARED_CLOCK_SPREAD_S of each other:
    stamped on one clock (made together), not each on its device's own."""
    firsts = [h.first_timestamp_us / 1e6 for h in headers]
    return not firsts or max(firsts) - min(firsts) <= SHARED_CLOCK_SPREAD_S


def origins(headers: Sequence[OniHeader], offset: float = 0.0) -> list[float]:
    """Each recording's time that plays at the common start: on a shared clock the earliest
    first frame (plus ``offset``) for all; else each recording's own first frame (plus
    ``offset``), so that they start together."""
    if not headers:
        return []
    if shared_clock(headers):
        first = min(h.first_timestamp_us for h in headers) / 1e6
        return [first + offset] * len(headers)
    return [h.first_timestamp_us / 1e6 + offset for h in headers]


def _span(header: OniHeader) -> float:
    """One pass of a recording: its first frame to one frame after its last, seconds."""
    return ((header.last_timestamp_us - header.first_timestamp_us) / 1e6
            + 1.0 / max(header.fps, 1))


def pace(due: float, now: float, period: float) -> float | None:
    """How long to wait before showing a frame due at ``due`` (0: now), or None to skip it:
    it is due more than LATE_PERIODS frame ``period``s ago."""
    if now > due + LATE_PERIODS * period:
        return None
    return max(due - now, 0.0)


def wait_until_due(due: float, period: float) -> bool:
    """Sleep until a frame due at wall time ``due`` is to be shown, and True; False at once
    when it is too late for (:func:`pace`): it is skipped, not shown late."""
    wait = pace(due, time.time(), period)
    if wait is None:
        return False
    if wait > 0.0:
        time.sleep(wait)
    return True
