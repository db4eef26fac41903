"""Live fusion of a running PSN: the latest frame of every live unit, checked and fused.

ROS-free: the fusion node feeds it messages (already converted to core data, or a function
that converts them) and asks it for the fused set and for each unit's health. Times are
seconds (floats) on one clock, the fusion host's. A message is refused whole, for one reason
counted against the unit whose topic it came on: a publisher not allowed, a flood beyond
``max_rate``, a sensor or frame that is not that unit's, a bad or future stamp, a malformed
detection. Each unit's clock offset from the others is estimated from its stamps and their
arrival, reported, and (``correct_skew``) taken out of its stamps before anything uses them.
"""
from __future__ import annotations

import collections
import math
import re
import statistics
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping, Sequence, Union


from ..detections import Detection, FusedHuman, frame_problem
from ..fusion import Fuser
from ..config import ConfigError, parse_settings, setting, settings_keys
from ..layout import Layout

#: Reasons a unit's message is refused, as counted in diagnostics, in the order checked.
REASONS = ("publisher", "flood", "unknown_sensor", "wrong_topic", "frame_id", "stale", "bad_stamp",
           "future_stamp", "bad_detection", "duplicate_name")

#: Seconds of messages a unit may send at once beyond ``max_rate`` (the token bucket's size).
BURST_S = 1.0
#: (arrival - stamp) samples a unit needs before its clock can be called skewed.
MIN_SKEW_SAMPLES = 5
#: Most samples kept per unit (30 Hz over a 5 s window is 150).
MAX_SKEW_SAMPLES = 256
#: A unit is no longer called skewed once its offset is below this share of ``max_skew``:
#: the hysteresis keeps an offset near the limit from switching the correction on and off.
SKEW_RELEASE = 0.5
#: Largest stamp a message can carry (uint32 seconds).
MAX_STAMP = float(2 ** 32)
#: One ROS graph name of a node, ``{sensor}`` standing for each unit's id.
_NODE_NAME = re.compile(r"^/?[A-Za-z{][\w/{}]*$")

#: What ``accept`` takes as a frame's detections: them, or a function that converts the
#: message into them and raises ValueError (DetectionError) naming a malformed field.
Detections = Union[Sequence[Detection], Callable[[], Sequence[Detection]]]


def optical_frame(sensor: str) -> str:
    """The tf frame of a sensor's optical frame (x right, y down, z forward)."""
    return f"{sensor}_optical_frame"


def body_frame(sensor: str) -> str:
    """The tf frame of a sensor's body (x forward, y left, z up)."""
    return f"{sensor}_link"


def publisher_names(value: Any, key: str = "~allowed_publishers") -> tuple[str, ...]:
    """The ``allowed_publishers`` list as absolute node names (``unit`` -> ``/unit``);
    ConfigError naming the key and the entry unless a list of node names, each optionally
    with ``{sensor}`` (each unit's id)."""
    if value is None:
        return ()
    if not isinstance(value, (list, tuple)):
        raise ConfigError(f"{key}: must be a list of node names, got {value!r}")
    out = []
    for i, name in enumerate(value):
        if not isinstance(name, str) or not _NODE_NAME.match(name):
            raise ConfigError(f"{key}[{i}]: must be a node name such as /id1/where_unit or "
                              f"/{{sensor}}/where_unit, got {name!r}")
        try:
            name.format(sensor="id")
        except (KeyError, IndexError, ValueError) as err:
            raise ConfigError(f"{key}[{i}]: only {{sensor}} may be substituted, got "
                              f"{name!r} ({err})") from err
        out.append(name if name.startswith("/") else "/" + name)
    return tuple(out)


@dataclass(frozen=True)
class LiveConfig:
    """How the live fusion treats time and admission: a silent unit's age limit, the future
    tolerance, the rate limit, the clock-skew limit and who may publish."""

    #: s: a unit whose last frame arrived longer ago is left out
    max_age: float = setting(0.5, above=0.0, unit="s")
    #: s: a (skew-corrected) stamp this far ahead of now is refused
    max_future: float = setting(0.5, above=0.0, unit="s")
    #: s: the span over which a unit's rate is measured
    rate_window: float = setting(2.0, above=0.0, unit="s")
    #: Hz per unit: messages beyond it are dropped (0: no limit)
    max_rate: float = setting(120.0, minimum=0.0, unit="Hz (0: no limit)")
    #: s: a unit whose clock is further off the others' is skewed
    max_skew: float = setting(0.05, above=0.0, unit="s")
    #: s: the (arrival - stamp) samples behind the skew estimate
    skew_window: float = setting(5.0, above=0.0, unit="s")
    correct_skew: bool = True   # take a skewed unit's offset out of its stamps
    #: s: the longest a fusion waits, after a set's first new frame, for every live unit's
    max_wait: float = setting(0.05, above=0.0, unit="s")
    #: node names allowed to publish on the units' topics ({sensor}: the unit); () = anyone
    allowed_publishers: tuple[str, ...] = setting((), parse=publisher_names)

    @classmethod
    def from_params(cls, params: Mapping, where: str = "~") -> "LiveConfig":
        """The config from the node's parameters (its own keys; missing keys: defaults);
        ConfigError naming the key and the value."""
        keys = settings_keys(cls)
        return parse_settings(cls, {k: v for k, v in params.items() if k in keys}, where)


class StampDelay:
    """A unit's running (arrival - stamp): the median over the last ``window`` seconds.

    The median, not the mean: a message held up in the network or a stamp gone wrong once
    moves it by one sample's rank, not by its size; a lost message is simply not a sample.
    """

    def __init__(self, window: float):
        self.window = window
        self.arrivals: collections.deque = collections.deque(maxlen=MAX_SKEW_SAMPLES)
        self.delays: collections.deque = collections.deque(maxlen=MAX_SKEW_SAMPLES)
        self.value: float | None = None

    def add(self, arrival: float, stamp: float) -> None:
        self.arrivals.append(arrival)
        self.delays.append(arrival - stamp)
        while self.arrivals[0] < arrival - self.window:
            self.arrivals.popleft()
            self.delays.popleft()
        self.value = statistics.median(self.delays)

    def current(self, now: float) -> float | None:
        """The estimate, None without a sample in the last window."""
        if not self.arrivals or now - self.arrivals[-1] > self.window:
            return None
        return self.value

    def __len__(self) -> int:
        return len(self.delays)


def consensus_delay(delays: Sequence[float]) -> float | None:
    """The (arrival - stamp) of a unit whose clock agrees with the PSN's: the lower median
    of the units' delays, at least 0.

    A median, so that one unit's clock, ahead or behind, does not move it (of two units, the
    smaller delay is taken: a slower path only adds delay); at least 0, since no frame
    arrives before it was captured: units whose stamps are all ahead of the fusion host are
    ahead of it. A slow network delays every unit alike and moves only this, not the skews.
    """
    if not delays:
        return None
    return max(statistics.median_low(delays), 0.0)


@dataclass
class UnitState:
    """What the fusion knows of one unit."""

    sensor: str
    skew_window: float = LiveConfig.skew_window
    detections: tuple[Detection, ...] = ()
    stamp: float | None = None        # capture time of the latest accepted frame, corrected
    raw_stamp: float | None = None    # the same as the unit stamped it
    arrival: float | None = None      # when it arrived
    received: int = 0
    dropped: collections.Counter = field(default_factory=collections.Counter)
    arrivals: collections.deque = field(default_factory=collections.deque)   # accepted
    incoming: collections.deque = field(default_factory=collections.deque)   # admitted
    tokens: float | None = None       # the rate limit's bucket (None: full)
    token_time: float | None = None
    last_flood: float | None = None   # when a message was last dropped as a flood
    delay: StampDelay = field(init=False)
    skew: float = 0.0                 # s its clock is ahead of the others' (estimate)
    skewed: bool = False              # |skew| beyond max_skew (with hysteresis)
    late_since: float | None = None   # first arrival of the unbroken run of stale frames

    def __post_init__(self):
        self.delay = StampDelay(self.skew_window)

    def rate(self, now: float, window: float) -> float:
        """Accepted frames per second over the last ``window`` s."""
        _trim(self.arrivals, now, window)
        return len(self.arrivals) / window

    def incoming_rate(self, now: float, window: float) -> float:
        """Messages per second from allowed publishers, dropped or not."""
        _trim(self.incoming, now, window)
        return len(self.incoming) / window

    def age(self, now: float) -> float | None:
        return None if self.arrival is None else now - self.arrival

    def correction(self, correct: bool) -> float:
        """Seconds to add to this unit's stamps: minus its skew while it is skewed."""
        return -self.skew if correct and self.skewed else 0.0


def _trim(times: collections.deque, now: float, window: float) -> None:
    while times and now - times[0] > window:
        times.popleft()


@dataclass(frozen=True)
class UnitHealth:
    """A unit's state as diagnostics report it."""

    sensor: str
    live: bool
    rate: float
    age: float | None
    received: int
    dropped: dict
    incoming_rate: float = 0.0        # Hz of messages from allowed publishers
    flooding: bool = False            # a message was dropped as a flood within rate_window
    skew: float | None = None         # s its clock is ahead of the others' (None: unknown)
    skewed: bool = False
    delay: float | None = None        # s, median arrival - stamp


class LiveFusion:
    """The latest accepted frame per unit; fused on demand from the live ones."""

    def __init__(self, layout: Layout, config: LiveConfig | None = None):
        self.layout = layout
        self.config = config or LiveConfig()
        self.fuser = Fuser(layout)
        self.units = {sid: UnitState(sid, self.config.skew_window) for sid in layout.sensor_ids}
        self.allowed = {sid: frozenset(n.format(sensor=sid)
                                       for n in self.config.allowed_publishers)
                        for sid in layout.sensor_ids}
        #: The set of new frames: the units with one since the last fusion, and when the
        #: first of them arrived; the newest stamp fused so far.
        self.pending: set[str] = set()
        self.pending_since: float | None = None
        self.last_stamp: float | None = None
        self.not_newer = 0     # sets with nothing later than the last one (not fused)

    # -- checks --------------------------------------------------------------------------
    def _refuse_publisher(self, unit: UnitState, publisher: str | None, now: float
                          ) -> str | None:
        """The allow-list, then the rate limit (a token bucket of BURST_S x max_rate
        messages, refilled at max_rate): a flood costs a check, never a conversion."""
        allowed = self.allowed[unit.sensor]
        if allowed and publisher not in allowed:
            return (f"publisher: {publisher!r} is not allowed on {unit.sensor!r}'s topic "
                    f"(allowed_publishers: {sorted(allowed)})")
        unit.incoming.append(now)
        _trim(unit.incoming, now, self.config.rate_window)
        rate = self.config.max_rate
        if rate <= 0:
            return None
        if unit.tokens is None:
            unit.tokens, unit.token_time = rate * BURST_S, now
        unit.tokens = min(rate * BURST_S,
                          unit.tokens + max(now - unit.token_time, 0.0) * rate)
        unit.token_time = now
        if unit.tokens < 1.0:
            unit.last_flood = now
            return f"flood: more than {rate:g} messages/s"
        unit.tokens -= 1.0
        return None

    def _refuse_source(self, unit: str, sensor: str, frame_id: str, stamp: float
                       ) -> str | None:
        if sensor not in self.units:
            return f"unknown_sensor: {sensor!r} is not in the calibration"
        if sensor != unit:
            return f"wrong_topic: {sensor!r} published on {unit!r}'s topic"
        if frame_id != optical_frame(sensor):
            return (f"frame_id: {frame_id!r} does not match sensor {sensor!r} "
                    f"(expected {optical_frame(sensor)!r})")
        if not isinstance(stamp, (int, float)) or not 0 < stamp < MAX_STAMP:
            return f"bad_stamp: {stamp!r}"
        return None

    def _refuse_backlog(self, unit: UnitState, stamp: float, now: float) -> str | None:
        """``stale`` for a frame that arrives more than ``max_age`` later than this unit's
        frames usually do (its median arrival - stamp): a backlog delivered after an outage
        (frames queued while a link was cut), refused and counted, and no clock sample, so
        that it cannot pass for a skewed clock. Frames late for longer than ``skew_window``
        on end are no backlog but a clock that stepped: the unit's delay is learnt again."""
        if not (math.isfinite(stamp) and stamp > 0.0) or len(unit.delay) < MIN_SKEW_SAMPLES:
            unit.late_since = None
            return None
        late = (now - stamp) - unit.delay.value
        if not late > self.config.max_age:
            unit.late_since = None
            return None
        if unit.late_since is None:
            unit.late_since = now
        elif now - unit.late_since > self.config.skew_window:
            unit.delay = StampDelay(self.config.skew_window)
            unit.skew, unit.skewed, unit.late_since = 0.0, False, None
            return None
        return (f"stale: {late:.3f} s later than this unit's frames arrive (a backlog; "
                f"~max_age {self.config.max_age:g} s)")

    def _refuse_time(self, unit: UnitState, stamp: float, now: float) -> str | None:
        corrected = stamp + unit.correction(self.config.correct_skew)
        if corrected <= 0:
            return f"bad_stamp: {stamp!r} corrected for clock skew is {corrected!r}"
        if corrected - now > self.config.max_future:
            skew = f" (corrected by {corrected - stamp:+.3f} s)" if corrected != stamp else ""
            return f"future_stamp: {corrected - now:.3f} s ahead of now{skew}"
        return None

    def refuse(self, unit: str, sensor: str, frame_id: str, stamp: float,
               detections: Sequence[Detection], now: float) -> str | None:
        """Why a message that came on ``unit``'s topic and names ``sensor`` cannot be used
        (a REASONS entry, a colon, the detail), or None. Changes nothing (no rate limit, no
        skew sample): ``accept`` is what the node calls."""
        reason = self._refuse_source(unit, sensor, frame_id, stamp)
        return reason or self._refuse_time(self.units[unit], stamp, now) or \
            frame_problem(sensor, detections, self.layout)

    # -- taking frames -------------------------------------------------------------------
    def accept(self, unit_id: str, sensor: str, frame_id: str, stamp: float,
               detections: Detections, now: float, publisher: str | None = None
               ) -> str | None:
        """Take a frame that came on ``unit_id``'s topic at ``now``; returns the refusal
        (counted against that unit) or None when taken.

        ``detections`` may be a function converting the message (raising ValueError naming
        the bad field): it is only called for a message from an allowed publisher, within
        the rate, of the right sensor and frame with a usable stamp. ``publisher`` (the
        node that sent it) is checked against ``allowed_publishers``. A message of the right
        sensor and frame with a usable stamp is a clock sample even if refused later.
        """
        unit = self.units[unit_id]
        reason = self._refuse_publisher(unit, publisher, now) or \
            self._refuse_source(unit_id, sensor, frame_id, stamp) or \
            self._refuse_backlog(unit, stamp, now)
        if reason is None:
            self._clock_sample(unit, stamp, now)
            reason = self._refuse_time(unit, stamp, now)
        if reason is None and callable(detections):
            try:
                detections = detections()
            except ValueError as err:
                reason = f"bad_detection: {err}"
        if reason is None:
            reason = frame_problem(sensor, detections, self.layout)
        if reason is not None:
            return self.drop(unit_id, reason)
        unit.detections = tuple(detections)
        unit.raw_stamp, unit.arrival = stamp, now
        unit.stamp = stamp + unit.correction(self.config.correct_skew)
        unit.received += 1
        unit.arrivals.append(now)
        _trim(unit.arrivals, now, self.config.rate_window)
        if not self.pending:
            self.pending_since = now
        self.pending.add(unit_id)
        return None

    def drop(self, unit_id: str, reason: str) -> str:
        """Count a refusal (``reason``: a REASONS entry, a colon, the detail) against
        ``unit_id``; returns it."""
        self.units[unit_id].dropped[reason.split(":", 1)[0]] += 1
        return reason

    # -- sets of frames ------------------------------------------------------------------
    def due(self, now: float) -> bool:
        """Whether the set of new frames is complete: every live unit has delivered one since
        the last fusion, or ``max_wait`` has passed since the first of them (a slow or
        silent unit is not waited for longer). A flooding unit alone completes no set
        while another unit is live: its frames are fused with theirs."""
        if not self.pending:
            return False
        live = {u.sensor for u in self.live_units(now)}
        return live <= self.pending or now - self.pending_since >= self.config.max_wait

    def wait_left(self, now: float) -> float | None:
        """Seconds until the set is due by ``max_wait``; None with no new frame."""
        if not self.pending:
            return None
        return max(self.pending_since + self.config.max_wait - now, 0.0)

    def take_set(self, now: float):
        """``frames(now)`` for the set, which starts a new one; None when its newest stamp is
        not later than the last set's (nothing newer to fuse: /where's stamps only grow)."""
        self.pending.clear()
        self.pending_since = None
        taken = self.frames(now)
        stamp = taken[0]
        if stamp is None or (self.last_stamp is not None and stamp <= self.last_stamp):
            self.not_newer += 1
            return None
        self.last_stamp = stamp
        return taken

    # -- clocks --------------------------------------------------------------------------
    def _clock_sample(self, unit: UnitState, stamp: float, now: float) -> None:
        unit.delay.add(now, stamp)
        reference = self.stamp_delay(now)
        unit.skew = 0.0 if reference is None else reference - unit.delay.value
        limit = self.config.max_skew
        if unit.skewed:
            unit.skewed = abs(unit.skew) >= SKEW_RELEASE * limit
        else:
            unit.skewed = abs(unit.skew) > limit and len(unit.delay) >= MIN_SKEW_SAMPLES

    def stamp_delay(self, now: float) -> float | None:
        """The PSN's (arrival - stamp) now (consensus_delay of the units heard from within
        ``skew_window``): network and processing latency, if the clocks agree."""
        delays = [d for d in (u.delay.current(now) for u in self.units.values())
                  if d is not None]
        return consensus_delay(delays)

    # -- fusing --------------------------------------------------------------------------
    def live_units(self, now: float) -> list[UnitState]:
        return [u for u in self.units.values()
                if u.arrival is not None and now - u.arrival <= self.config.max_age]

    def frames(self, now: float
               ) -> tuple[float | None, list[Detection], list[str], list[float]]:
        """(newest corrected stamp, detections, ids, each one's frame stamp as the unit
        stamped it) of the live units' latest frames: what ``fuse`` fuses, taken apart so
        that a caller can fuse outside its lock (and say on /where which frames it fused)."""
        live = self.live_units(now)
        stamp = max((u.stamp for u in live), default=None)
        return (stamp, [d for u in live for d in u.detections], [u.sensor for u in live],
                [u.raw_stamp for u in live])

    def fuse(self, now: float) -> tuple[float | None, list[FusedHuman], list[str]]:
        """(stamp of the newest frame used, fused humans, ids of the units used)."""
        stamp, detections, used, _ = self.frames(now)
        return stamp, self.fuser.fuse(detections, used, stamp), used

    def health(self, now: float) -> list[UnitHealth]:
        out = []
        window = self.config.rate_window
        for unit in self.units.values():
            age = unit.age(now)
            delay = unit.delay.current(now)
            flooding = unit.last_flood is not None and now - unit.last_flood <= window
            out.append(UnitHealth(unit.sensor, age is not None and age <= self.config.max_age,
                                  unit.rate(now, window), age, unit.received,
                                  dict(unit.dropped), unit.incoming_rate(now, window),
                                  flooding, None if delay is None else unit.skew,
                                  unit.skewed and delay is not None, delay))
        return out
