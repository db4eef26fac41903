"""Global names (w01, w02, ...) and velocities for the fused humans of the PSN, frame to frame.

The fusion rule says who is one person *within* a frame; this tracker says who is the same
person *across* frames, whichever units see them, so someone walking from one sensor's view
into another's keeps one name although the units name them independently.

Each person is a constant-velocity Kalman track on the floor plane (x, y), predicted to each
frame's stamp (frames come irregularly: the fusion node fuses on every unit message). A
frame's fused humans are assigned to the predicted tracks by the Hungarian method on minus
twice the log-likelihood of each choice (as the per-unit tracker, where_pkg.tracking.unit_tracker):

- track t takes human h (within a metric gate of t's prediction): the Mahalanobis distance
  of h from the prediction, plus ``ln |S|`` (a coasting track, less sure of where it is,
  must not win only because its covariance is wide), minus ``2 ln detect_prob``, minus the
  provenance term below;
- t goes unseen this frame: ``-2 ln(1 - detect_prob)``;
- h is someone not tracked yet: ``-2 ln new_density``.

Provenance: a fused human lists the unit detections it stands for, each (sensor, unit name),
and units track well locally. If h contains a unit name that t was last given by that unit,
that is strong evidence h is t: a unit passes one person's name to another with probability
``unit_swap``, so the likelihood ratio of "same person" is ``(1 - unit_swap) / unit_swap``
for the kept detection's unit name (the human *is* the kept detection: its position, ROI
and joints); for a merged detection's, ``(1 - unit_swap) / (unit_swap + merge_error)``, as
the fusion rule may have merged someone else's detection (two people close together). Units
are independent trackers, so the ratios of several shared names multiply. A unit name
belongs to one track: the last that was given it; it is forgotten once no human has carried
it for ``death_s`` (the unit lost that person long ago, and a unit that reuses names would
give it to someone new). A track that is unseen this frame keeps
its unit names (when a fusion merges two people into one human, the one whose detection
was not kept coasts and must find its unit names again when the two part), so one person
occluded in one view while another view still sees them keeps their name, and so do two
people whose paths cross.

Height: with ``heights`` (the default), a track's known torso height enters each pair's cost
as minus twice the log-likelihood ratio of the human's height being that track's rather than
anyone's (where_pkg.tracking.heights learns each unit's height offset, the spread of one
report and the spread among people from the stream). Position and motion fail when someone
turns or pauses unseen; two people's heights still differ.

Look-ahead: each frame decides at once, so when two named tracks hardly chose (two people
passing close, or one back where another was while the other is unseen: the frame's
assignment less than ``2 ln 1000`` cheaper than the two swapped) the tracker keeps the other
hypothesis open until ``lag`` seconds after they were last that close. Once they are apart,
the mean height of each one's humans since is weighed against each track's height as it
was before (later reports may be the other person's), each mean erring by how far a short
run of one person's reports strays (learnt: where_pkg.tracking.heights). When that favours
the swap by the odds the frame had against it times 1000, the two swap their names and ids
(a *revision*, counted in ``revisions``), their heights go back to what they were, and their
unit names follow. The name given is always the current best, positions are never delayed,
and a revision changes names from its frame on.

Confirmed (named) tracks are associated first, then tentative ones with the humans left,
then the rest start tentative tracks. A tentative track is named after ``birth_frames``
hits. Unseen, it is dropped, unless it has been unseen for no more than ``birth_gap`` with
nobody of the frame within its gate: a person missed in one of their first frames keeps
their track, a false or split-off detection dies young. A named track ends ``death_s``
seconds after it was last seen. Names are never reused.
"""
from __future__ import annotations

import collections
import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Iterable, Sequence

import numpy as np
from scipy.optimize import linear_sum_assignment

from .heights import HeightModel
from .kalman import floor_distance2, kalman_correct, position_cost, predict_continuous
from ..detections import FusedHuman
from ..config import parse_settings, require

#: Cost of a track-human pair outside the gate (never chosen over a feasible one).
_INFEASIBLE = 1e9
#: Minus twice the log of 1000: two named tracks whose swapped assignment costs less than
#: this more are ambiguous; a revision needs the evidence after to favour the swap by this
#: much beyond that margin.
_DECISIVE = 2.0 * math.log(1000.0)
#: Hits after which a named track's misses teach the measurement noise (its filter has
#: settled); how many misses the configured noise weighs as; how many are averaged.
_STEADY_HITS = 10
_NOISE_PRIOR = 100
_NOISE_WINDOW = 1000

UnitKey = tuple[str, str]   # (sensor, the unit's name for the person)


@dataclass(frozen=True)
class GlobalTrackerConfig:
    """Settings of :class:`GlobalTracker`.

    Attributes
    ----------
    gate : farthest a fused human may lie from a track's predicted position, metres. Wider
        than a unit's: the fused position hops between units' detections (calibration
        error) as the kept detection changes.
    gate_growth : m/s by which the gate widens with the time a track has gone unseen (a
        walker may turn or change pace while no unit sees them).
    birth_frames : frames a new person must be seen before being named (until then their
        name is ""): a one-frame false detection gets no name.
    birth_gap : seconds a tentative track may go unseen and still be the same person (a
        miss among their first frames), if no human of the frame is within its gate (one
        that is went to another track: the tentative one was split off it).
    death_s : seconds a named track is kept unseen before it ends (a walk through a blind
        spot between views, everyone in front of them at once).
    accel : process noise: the walker's random acceleration, as the one-sigma change of
        velocity it makes in one second, m/s (white acceleration of spectral density
        ``accel**2``: an unseen track's velocity is ``accel * sqrt(t)`` less sure after t s).
    noise : measurement noise, the one-sigma error of a fused floor position, metres
        (detector noise and the calibration error between units): the least; the tracker
        learns a larger one from how far its predictions miss (``GlobalTracker.noise``).
    max_speed : fastest walk believed, m/s; velocity estimates are clipped to it.
    detect_prob : chance that a tracked person is in a frame's fused set.
    new_density : how likely a fused human is someone not tracked yet, per square metre;
        with ``detect_prob`` and ``noise`` it sets how far from a prediction a human is
        rather someone new (about 0.3 m for a track seen every frame with the defaults;
        farther, up to its gate, for a coasting one).
    unit_swap : chance that a unit name a track was given now belongs to someone else (the
        unit swapped names); sets the weight of a shared unit name (see the module).
    merge_error : chance that a detection the fusion rule merged into a human is someone
        else's (two people close together, seen by different units): a shared unit name of
        a merged detection weighs less than that of the kept one, which the human *is*.
    heights : whether a person's height (their torso's, learnt per track, each unit's
        offset removed: where_pkg.tracking.heights) is evidence of who they are.
    lag : seconds after two named tracks were last ambiguous during which their later
        heights may still revise who is who (see the module); 0: never revise.
    """

    gate: float = 0.8
    gate_growth: float = 1.0
    birth_frames: int = 3
    birth_gap: float = 0.2
    death_s: float = 3.0
    accel: float = 1.0
    noise: float = 0.05
    max_speed: float = 2.5
    detect_prob: float = 0.9
    new_density: float = 1e-3
    unit_swap: float = 0.01
    merge_error: float = 0.1
    heights: bool = True
    lag: float = 2.0

    def validate(self, where: str) -> None:
        """ConfigError naming the key and value of a setting out of range."""
        for key in ("gate", "death_s", "accel", "noise", "max_speed", "new_density"):
            value = getattr(self, key)
            require(value > 0, where, key, value, "must be > 0")
        require(self.gate_growth >= 0, where, "gate_growth", self.gate_growth, "must be >= 0")
        require(self.lag >= 0, where, "lag", self.lag, "must be >= 0 s")
        require(self.birth_gap >= 0, where, "birth_gap", self.birth_gap, "must be >= 0 s")
        require(self.birth_frames >= 1, where, "birth_frames", self.birth_frames,
                "must be >= 1 frame")
        for key in ("detect_prob", "unit_swap", "merge_error"):
            value = getattr(self, key)
            require(0 < value < 1, where, key, value, "must be in (0, 1)")


def global_tracker_config(raw: Any, where: str = "tracking") -> GlobalTrackerConfig:
    """A validated GlobalTrackerConfig from a mapping (None: defaults); ConfigError naming
    the key and the value."""
    return parse_settings(GlobalTrackerConfig, raw, where)


@dataclass(frozen=True)
class GlobalTrack:
    """One person as the tracker holds them now: ``name`` ("" while tentative), floor
    ``position`` (2,) m and ``velocity`` (2,) m/s, ``last_seen`` stamp, s, ``hits`` frames
    seen, the unit names (sensor, name) it owns."""

    name: str
    position: np.ndarray
    velocity: np.ndarray
    last_seen: float
    hits: int
    units: tuple[UnitKey, ...]


@dataclass
class _Ambiguity:
    """Two named tracks that passed close (see the module's look-ahead): each one's height
    row as it was then, the margin of the assignment that made it (minus twice the log
    odds against the swap), and when they were last close."""

    rows: tuple[tuple[float, int], tuple[float, int]]
    margin: float
    last: float
    #: Per track of the two, the sum of its humans' corrected heights since, and how many.
    sums: list[list[float]] = dataclasses.field(default_factory=lambda: [[0.0, 0], [0.0, 0]])


class GlobalTracker:
    """Gives fused humans stable global names and velocities (see the module docstring).

    Tracks live in arrays (state (T, 4), covariance (T, 4, 4)) so a frame costs a few
    vectorised steps whatever the number of people.
    """

    def __init__(self, config: GlobalTrackerConfig = GlobalTrackerConfig()):
        self.config = config
        self.count = 0
        self.stamp: float | None = None
        self.ids: list[int] = []          # never-reused track ids, for unit-name ownership
        self.names: list[str] = []
        self.state = np.zeros((0, 4))
        self.cov = np.zeros((0, 4, 4))
        self.last_seen = np.zeros(0)
        self.hits = np.zeros(0, dtype=int)
        #: unit name -> id of the track that owns it.
        self.owner: dict[UnitKey, int] = {}
        #: unit name -> stamp of the last frame a human carried it. Units rename people
        #: all the time (twenty new names a second in a 16-unit hall): without forgetting, the
        #: names of long-lived tracks would pile up for as long as the tracker runs.
        self.key_seen: dict[UnitKey, float] = {}
        self._next_forget = -math.inf
        self._next_id = 0
        noise = config.noise ** 2
        speed = (0.5 * config.max_speed) ** 2   # a new track's velocity: up to walking speed
        self._new_cov = np.diag([noise, noise, speed, speed])
        self.heights = HeightModel()
        #: (id, id) of two named tracks, the smaller first -> their open ambiguity.
        self.ambiguities: dict[tuple[int, int], _Ambiguity] = {}
        #: Names revised by the look-ahead since the start.
        self.revisions = 0
        #: The error of a fused position, m: learnt from the misses of steady tracks.
        self.noise = config.noise
        self._noise_count = _NOISE_PRIOR
        self._kept_bonus = 2.0 * math.log((1.0 - config.unit_swap) / config.unit_swap)
        self._merged_bonus = 2.0 * math.log((1.0 - config.unit_swap)
                                            / (config.unit_swap + config.merge_error))

    @property
    def tracks(self) -> list[GlobalTrack]:
        """The tracks kept now (named and tentative)."""
        units: dict[int, list[UnitKey]] = collections.defaultdict(list)
        for key, tid in self.owner.items():
            units[tid].append(key)
        return [GlobalTrack(n, s[:2].copy(), s[2:].copy(), float(t), int(h),
                            tuple(sorted(units[i])))
                for i, n, s, t, h in zip(self.ids, self.names, self.state,
                                         self.last_seen.tolist(), self.hits.tolist())]

    @property
    def active_names(self) -> set[str]:
        """Names of the named tracks not ended yet."""
        return {n for n in self.names if n}

    def update(self, stamp: float, humans: Sequence[FusedHuman]) -> list[FusedHuman]:
        """The same humans, in the same order, with ``name`` and ``velocity`` set.

        Parameters
        ----------
        stamp : capture time of the fused set, seconds. Stamps may come irregularly, repeat
            or go slightly back (units' frames fused out of order): tracks are not predicted
            backwards, only from the newest stamp seen.
        humans : this frame's fused humans (psn positions).

        Returns
        -------
        One FusedHuman per input: name "" while its track is tentative; ``track`` its
        track's id (from 1, never reused: the same while tentative and once named); velocity
        (vx, vy, 0) m/s on the floor.
        """
        stamp = float(stamp)
        if not math.isfinite(stamp):
            raise ValueError(f"global tracker: stamp must be finite, got {stamp!r}")
        n = len(humans)
        points = np.array([h.position[:2] for h in humans], dtype=float).reshape(n, 2)
        if not np.all(np.isfinite(points)):
            raise ValueError(f"global tracker: positions must be finite, got {points.tolist()}")
        dt = 0.0 if self.stamp is None else max(stamp - self.stamp, 0.0)
        now = stamp if self.stamp is None else max(stamp, self.stamp)
        self.stamp = now
        if dt > 0.0 and len(self.names):
            self.state, self.cov = predict_continuous(self.state, self.cov, dt, self.config.accel)
        self._drop(now - self.last_seen <= self.config.death_s)
        keys = [_unit_keys(h) for h in humans]
        units = [tuple(dict.fromkeys(s for s, _ in k)) for k in keys]
        raw = np.array([h.position[2] for h in humans], dtype=float).reshape(n)
        heights = self.heights.corrected(raw, units)
        named = np.array([bool(name) for name in self.names], dtype=bool)
        track_of = np.full(n, -1, dtype=np.intp)
        confirmed, tentative = np.flatnonzero(named), np.flatnonzero(~named)
        rows, cols, cost = self._associate(confirmed, np.arange(n), points, keys, heights, now)
        track_of[cols] = confirmed[rows]
        if self.config.heights and self.config.lag > 0:
            self._look_back(confirmed, rows, cols, cost, heights, now)
        free = np.flatnonzero(track_of < 0)
        rows, cols, _ = self._associate(tentative, free, points, keys, heights, now)
        track_of[free[cols]] = tentative[rows]
        matched = track_of[track_of >= 0]
        self._learn_noise(matched, points[track_of >= 0], named)
        self._correct(matched, points[track_of >= 0])
        if self.config.heights:
            got = np.flatnonzero(track_of >= 0)
            self.heights.learn(matched, heights[got], raw[got], [units[k] for k in got])
        self.last_seen[matched] = now
        self.hits[matched] += 1
        seen = np.zeros(len(self.names), dtype=bool)
        seen[matched] = True
        for t in matched.tolist():
            if not self.names[t] and self.hits[t] >= self.config.birth_frames:
                self.names[t] = self._new_name()
        new = np.flatnonzero(track_of < 0)
        track_of[new] = len(self.names) + np.arange(len(new))
        self._add(points[new], now)
        self.heights.add(heights[new])
        self._own(keys, track_of, np.concatenate([seen, np.ones(len(new), dtype=bool)]), now)
        keep = np.concatenate([seen | named | self._missed_at_birth(seen, named, points, now),
                               np.ones(len(new), dtype=bool)])
        out = []
        for human, t in zip(humans, track_of.tolist()):
            vx, vy = self.state[t, 2:].tolist()
            out.append(dataclasses.replace(human, name=self.names[t], velocity=(vx, vy, 0.0),
                                           track=self.ids[t] + 1))
        self._drop(keep)
        return out

    # -- steps ---------------------------------------------------------------------------------
    def _new_name(self) -> str:
        self.count += 1
        return f"w{self.count:02d}"

    def _associate(self, tracks: np.ndarray, humans: np.ndarray, points: np.ndarray,
                   keys: list[tuple[UnitKey, ...]], heights: np.ndarray, now: float
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Positions in ``tracks`` and ``humans`` of the pairs: the least total cost (see the
        module docstring) over pairs inside the gates, tracks unseen and humans new; and the
        (T, N) cost of every pair (``_INFEASIBLE`` outside the gates)."""
        empty = np.zeros(0, dtype=np.intp)
        t, n = len(tracks), len(humans)
        if not t or not n:
            return empty, empty, np.zeros((t, n))
        cfg = self.config
        state, pts = self.state[tracks], points[humans]
        cost = position_cost(state, self.cov[tracks], pts, self.noise)      # (T, N)
        cost -= 2.0 * math.log(cfg.detect_prob)
        if cfg.heights:
            cost += self.heights.cost(tracks, heights[humans])
        row = {self.ids[k]: r for r, k in enumerate(tracks.tolist())}
        for c, h in enumerate(humans.tolist()):
            for k, key in enumerate(keys[h]):
                r = row.get(self.owner.get(key, -1))
                if r is not None:
                    cost[r, c] -= self._kept_bonus if k == 0 else self._merged_bonus
        gate = cfg.gate + cfg.gate_growth * (now - self.last_seen[tracks])
        outside = floor_distance2(state, pts) > (gate * gate)[:, None]
        cost[outside] = _INFEASIBLE
        # The choices "unseen" (a track's row) and "new" (a human's column) on the diagonals
        # of the blocks beside the pairs; off them, never.
        full = np.full((t + n, n + t), _INFEASIBLE)
        full[:t, :n] = cost
        full[np.arange(t), n + np.arange(t)] = -2.0 * math.log1p(-cfg.detect_prob)
        full[t + np.arange(n), np.arange(n)] = -2.0 * math.log(cfg.new_density)
        full[t:, n:] = 0.0
        rows, cols = linear_sum_assignment(full)
        ok = (rows < t) & (cols < n)
        rows, cols = rows[ok], cols[ok]
        ok = ~outside[rows, cols]
        return rows[ok], cols[ok], cost

    def _look_back(self, slots: np.ndarray, rows: np.ndarray, humans: np.ndarray,
                   cost: np.ndarray, heights: np.ndarray, now: float) -> None:
        """The look-ahead (see the module) over this frame's named tracks ``slots``: track
        ``slots[rows[k]]`` took human ``humans[k]``; ``cost[r, h]``: ``slots[r]`` taking h.
        Opens an ambiguity for each two tracks that hardly chose (the two swapped, or the
        human given to an unseen track instead), weighs the heights of the open ones, and
        swaps the names of those the heights decide are the other way round."""
        chosen = cost[rows, humans]
        close = {}
        pairs = cost[:, humans]
        swapped = pairs[rows]
        swapped = swapped + swapped.T - chosen[:, None] - chosen[None, :]
        unseen = np.ones(len(slots), dtype=bool)
        unseen[rows] = False
        unseen = np.flatnonzero(unseen)
        instead = pairs[unseen] - chosen[None, :]
        for j, k in zip(*np.nonzero(np.triu(swapped < _DECISIVE, 1))):
            self._note_close(close, slots[rows[j]], slots[rows[k]], float(swapped[j, k]))
        for u, k in zip(*np.nonzero(instead < _DECISIVE)):
            self._note_close(close, slots[unseen[u]], slots[rows[k]], float(instead[u, k]))
        if not close and not self.ambiguities:
            return
        slot_of = {self.ids[t]: (t, None) for t in slots.tolist()}
        slot_of.update({self.ids[slots[r]]: (slots[r], float(heights[h]))
                        for r, h in zip(rows.tolist(), humans.tolist())})
        revised: set[int] = set()
        for pair, ambiguity in list(self.ambiguities.items()):
            if pair not in self.ambiguities:
                continue            # dropped by a revision this frame
            if pair in close:
                ambiguity.last = now
            elif now - ambiguity.last > self.config.lag:
                del self.ambiguities[pair]
                continue
            (ta, ha), (tb, hb) = slot_of[pair[0]], slot_of[pair[1]]
            for side, height in zip(ambiguity.sums, (ha, hb)):
                if height is not None:
                    side[0] += height
                    side[1] += 1
            if pair in close:
                continue            # still close: the next frames may swap them back
            evidence = self.heights.swap_evidence(
                (ambiguity.rows[0][0], ambiguity.rows[1][0]),
                (ambiguity.rows[0][1], ambiguity.rows[1][1]),
                tuple(tuple(side) for side in ambiguity.sums)) - ambiguity.margin
            if evidence > _DECISIVE:
                self._revise(ta, tb, ambiguity)
                revised.update(pair)
        for (a, b), margin in close.items():
            if (a, b) not in self.ambiguities and not revised & {a, b}:
                rows_then = (self.heights.row(slot_of[a][0]), self.heights.row(slot_of[b][0]))
                self.ambiguities[(a, b)] = _Ambiguity(rows_then, margin, now)

    def _note_close(self, close: dict, ta: int, tb: int, margin: float) -> None:
        """Keep the least ``margin`` of tracks (slots) ``ta`` and ``tb`` in ``close``, by
        their ids, the smaller first."""
        a, b = sorted((self.ids[ta], self.ids[tb]))
        close[(a, b)] = min(margin, close.get((a, b), math.inf))

    def _revise(self, ta: int, tb: int, ambiguity: _Ambiguity) -> None:
        """Tracks ``ta`` and ``tb`` (slots) are each other's person: swap their names, ids
        and unit names; each gets the other's height as it was before the ambiguity."""
        a, b = self.ids[ta], self.ids[tb]
        self.names[ta], self.names[tb] = self.names[tb], self.names[ta]
        self.ids[ta], self.ids[tb] = b, a
        self.heights.set_row(ta, ambiguity.rows[1])
        self.heights.set_row(tb, ambiguity.rows[0])
        swap = {a: b, b: a}
        self.owner = {key: swap.get(tid, tid) for key, tid in self.owner.items()}
        self.ambiguities = {pair: amb for pair, amb in self.ambiguities.items()
                            if a not in pair and b not in pair}
        self.revisions += 1

    def _learn_noise(self, rows: np.ndarray, points: np.ndarray, named: np.ndarray) -> None:
        """Learn the error of a fused position from the named tracks matched this frame
        (``rows``, their humans' ``points``): the square of how far each prediction missed,
        less the track's own uncertainty, is twice the measurement's variance per axis. A
        running mean of ``_NOISE_WINDOW`` misses, never below the configured ``noise``: fused
        positions err more than that with noisy units, boxes or long range, and a tracker
        that believes them sharper swaps people who pass close."""
        steady = named[rows] & (self.hits[rows] >= _STEADY_HITS)
        if not steady.any():
            return
        rows = rows[steady]
        missed2 = np.sum((points[steady] - self.state[rows, :2]) ** 2, axis=1)
        samples = (missed2 - self.cov[rows, 0, 0] - self.cov[rows, 1, 1]) / 2.0
        noise2 = self.noise ** 2
        for sample in samples.tolist():
            self._noise_count += 1
            noise2 += (sample - noise2) / min(self._noise_count, _NOISE_WINDOW)
        self.noise = math.sqrt(max(noise2, self.config.noise ** 2))

    def _correct(self, rows: np.ndarray, points: np.ndarray) -> None:
        """Kalman update of the matched tracks with their humans' floor positions."""
        if not len(rows):
            return
        self.state[rows], self.cov[rows] = kalman_correct(
            self.state[rows], self.cov[rows], points, self.noise, self.config.max_speed)

    def _own(self, keys: list[tuple[UnitKey, ...]], track_of: np.ndarray,
             seen: np.ndarray, now: float) -> None:
        """Give each human's unit names to its track, but leave those of a track unseen this
        frame with it (its detection was merged into someone else's human); forget the
        names no human carried for ``death_s`` (checked once every ``death_s``)."""
        index = {tid: k for k, tid in enumerate(self.ids)}
        for human_keys, t in zip(keys, track_of.tolist()):
            tid = self.ids[t]
            for key in human_keys:
                self.key_seen[key] = now
                current = self.owner.get(key)
                if current is not None and current != tid and not seen[index[current]]:
                    continue
                self.owner[key] = tid
        if now >= self._next_forget:
            self._next_forget = now + self.config.death_s
            stale = [key for key, t in self.key_seen.items() if now - t > self.config.death_s]
            for key in stale:
                del self.key_seen[key]
                self.owner.pop(key, None)

    def _missed_at_birth(self, seen: np.ndarray, named: np.ndarray, points: np.ndarray,
                         now: float) -> np.ndarray:
        """Which tentative tracks unseen this frame to keep: those unseen for no more than
        ``birth_gap`` with no human of this frame within the gate. A human near one was
        given to another track, and the tentative one was most likely a split or false
        detection; unseen longer, so was one with nobody near."""
        t = len(seen)
        young = ~seen & ~named & (now - self.last_seen[:t] <= self.config.birth_gap)
        if young.any() and len(points):
            near = floor_distance2(self.state[:t][young], points).min(axis=1)
            young[np.flatnonzero(young)[near <= self.config.gate ** 2]] = False
        return young

    def _add(self, points: np.ndarray, now: float) -> None:
        k = len(points)
        if not k:
            return
        ids = list(range(self._next_id, self._next_id + k))
        self._next_id += k
        self.ids += ids
        self.names += [""] * k
        self.state = np.vstack([self.state, np.column_stack([points, np.zeros((k, 2))])])
        self.cov = np.concatenate([self.cov, np.broadcast_to(self._new_cov, (k, 4, 4))])
        self.last_seen = np.concatenate([self.last_seen, np.full(k, now)])
        self.hits = np.concatenate([self.hits, np.ones(k, dtype=int)])
        if self.config.birth_frames <= 1:
            for t in range(len(self.names) - k, len(self.names)):
                self.names[t] = self._new_name()

    def _drop(self, keep: np.ndarray) -> None:
        if keep.all():
            return
        gone = {tid for tid, k in zip(self.ids, keep.tolist()) if not k}
        self.owner = {key: tid for key, tid in self.owner.items() if tid not in gone}
        self.ambiguities = {pair: amb for pair, amb in self.ambiguities.items()
                            if pair[0] not in gone and pair[1] not in gone}
        self.ids = [i for i, k in zip(self.ids, keep) if k]
        self.names = [n for n, k in zip(self.names, keep) if k]
        self.state, self.cov = self.state[keep], self.cov[keep]
        self.last_seen, self.hits = self.last_seen[keep], self.hits[keep]
        self.heights.keep(keep)


def _unit_keys(human: FusedHuman) -> tuple[UnitKey, ...]:
    """The (sensor, unit name) of every detection a fused human stands for."""
    return ((human.kept.sensor, human.kept.name),
            *((d.sensor, d.name) for d in human.merged))


class Trails:
    """Each named person's recent floor positions (for /where/markers), ``span_s`` long,
    one point per ``step_s`` at most (and the latest position).

    The fusion node fuses on every unit message, hundreds of times a second under load; a
    point per fusion made the trail markers (one message point per trail point, built 10
    times a second) cost more than the fusion itself, and grow with the fusion rate.
    """

    def __init__(self, span_s: float = 3.0, step_s: float = 0.05):
        self.span_s = span_s
        self.step_s = step_s
        self.points: dict[str, collections.deque] = {}

    def update(self, stamp: float, humans: Iterable[FusedHuman],
               alive: Iterable[str]) -> list[str]:
        """Add this frame's named humans; forget what is older than ``span_s`` and the names
        not in ``alive`` (ended tracks). Returns the names forgotten.

        A point less than ``step_s`` after the one before the latest replaces the latest:
        the trail ends at the newest position, its older points ``step_s`` apart or so.
        """
        for human in humans:
            if human.name:
                trail = self.points.setdefault(human.name, collections.deque())
                if trail and stamp < trail[-1][0]:
                    continue          # an older frame fused late: keep the trail in time order
                point = (stamp, human.position[0], human.position[1])
                if len(trail) >= 2 and stamp - trail[-2][0] < self.step_s:
                    trail[-1] = point
                else:
                    trail.append(point)
        alive = set(alive)
        ended = [name for name in self.points if name not in alive]
        for name in ended:
            del self.points[name]
        for trail in self.points.values():
            while trail and trail[0][0] < stamp - self.span_s:
                trail.popleft()
        return ended

    def __getitem__(self, name: str) -> list[tuple[float, float]]:
        """The trail of ``name``: floor points (x, y), oldest first."""
        return [(x, y) for _, x, y in self.points.get(name, ())]


def name_number(name: str) -> int | None:
    """The number of a global name (``w07`` -> 7); None for "" or a name without one."""
    digits = name.lstrip("w")
    return int(digits) if digits.isdigit() else None
