"""Which lone detections are false, and which are a known person's report gone astray
(docs/method.md, "False reports and jumps").

- **Witnesses.** Each unit's detection rate ``d`` is learnt from the stream: how often it
  reports a person known to be real who stands well inside its view (the torso centre half
  a body inside the frustum, vertically too) with no nearer report of its own hiding them.
  A person is known to be real when two other units see them, or one other unit whose
  track of them was confirmed by another unit before (false reports are not confirmed).
  Only a unit whose rate is measured so is a witness: from independent snapshots where no
  place is seen by three units, a miss and a false report cannot be told apart, and
  nothing is judged.
- **Misses come in runs.** A unit that missed a real person often misses them again in the
  next frame (a lost skeleton, an occluder no unit reports), and a body tracker takes a
  while to lock on to someone new. How often, ``r`` (again, after a miss) and ``a`` (in a
  new person's first frame), is learnt per unit from the same people and from lone tracks
  another unit joins later, so a run of absences is evidence only as far as the unit's
  misses are independent.
- **Evidence.** A lone report (no other unit's report joined it) of a real person means
  every witness k that saw the place missed it: ``1 - c_k (1 - m_k)``, ``m_k`` being
  ``1 - d_k`` the first frame (``a_k`` while no other unit has confirmed the track) and
  ``r_k`` each frame after, ``c_k`` the chance k sees the place well inside its view
  (counted from WITNESS_VIEW) with nobody it or another unit saw, now or lately, nearer.
  A false report is lone whatever the witnesses do. A track's evidence adds up over the
  frames it stays lone; a frame in which another unit joins it clears it.
- **Decision.** A report is false when that likelihood ratio outweighs the prior odds that
  a report is false: FALSE_PRIOR, or for a lone newcomer of a unit whose lone tracks die
  young more often than its others, the share of false reports that says (lifetimes.py).

- **One person kept apart.** Two groups with no unit in common that could be one person
  whose reports fell beyond the gate are merged when two people would mean that the units
  of each missed the other's person, which is less likely than the distance between them
  (``_merge_unseen``). Here every unit counts from the first frame, at the prior detection
  rate until its own is measured: before the error model has learnt a unit noisier than
  its prior, one person kept twice is the commonest error, and the prior rate is the
  best guess there is.

A unit is no witness of an absence when it reports someone who could be the same person
(within the gate) in a group that already holds a report of the lone one's unit, or has a
lone report of its own nearby: one person whose reports fell apart is two lone reports,
not two false ones. A lone report whose track jumped away from the group it has been
fused with lately is that person's report gone astray (a skeleton jump, a wrong box): it
is held in that group, not made a second person, and stays held while it stays away and
lone, as long as the association memory still pairs it with that group.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from ..common import close_pairs, group_maxima, units_in_groups
from . import kernels
from .heights import Heights
from .lifetimes import Lifetimes
from .visibility import BODY_WIDTH, SensorViews

#: Well inside a view: the centre (at torso height) this far inside the frustum, metres.
INSIDE = -0.5 * BODY_WIDTH
#: A unit's report hides what lies this much farther, metres, as far as their bodies overlap
#: in its image (centres within a body width of each other across the line of sight) ...
HIDING_DEPTH = 0.1
#: ... wholly from this share of the body covered on; less covered, the more of it shows,
#: the surer the unit would report it (visible_share).
HIDDEN_SHARE = 0.5
#: View probability above which a unit surely sees a place (the learning takes only these).
CLEAR_VIEW = 0.9
#: Least chance of seeing a place, well inside, for a unit's absence to count: evidence adds
#: up over frames, and a place a unit barely sees is barely seen frame after frame (the
#: frames are not independent trials).
WITNESS_VIEW = 0.5
#: Prior of the detection rate, and its weight in people looked at.
DETECTION_PRIOR = 0.9
PRIOR_WEIGHT = 30.0
#: People seen by two other units a unit must have had in clear view to be a witness.
MIN_LOOKED = 20.0
#: Prior of the chance that a unit misses a real person again the frame after a miss, and
#: its weight in such repeats: until measured, misses are taken to come in runs.
REPEAT_PRIOR = 0.8
REPEAT_WEIGHT = 10.0
#: Prior of the chance that a unit misses someone new in the scene in their first frame
#: (a body tracker takes a while to lock on), and its weight in new people.
ACQUIRE_PRIOR = 0.5
ACQUIRE_WEIGHT = 10.0
#: Prior share of reports that are false: one in 200.
FALSE_PRIOR = 0.005
#: A lone detection of another unit this close explains a unit's absence, metres.
SPLIT_RADIUS = 1.0
#: Frames a confirmed track that vanished is still taken to hide others: who stopped being
#: reported (too close to a unit to be seen whole, say) may still stand there.
GONE_FRAMES = 30
#: Up to this many units every unit is tested for every point; above, only those in reach,
#: by every point-to-unit distance up to this many of them, by a k-d tree beyond.
DENSE_UNITS = 16
DENSE_PAIRS = 2_000_000
#: View probability above which a person may hide others from a unit.
NEAR_VIEW = 0.01
#: A track that moved farther than this since its last frame is taken as a new one, metres.
TRACK_STEP = 0.5
#: A track that moved this far in one frame jumped (a person walks 5-10 cm a frame at
#: 15-30 Hz; a skeleton jump or a wrong box moves its report decimetres), metres.
JUMP_STEP = 0.3
#: Strength (association memory, 0-1) of a remembered partner that holds a jumped report.
HOLD_STRENGTH = 0.5


@dataclass
class Track:
    """What the model keeps of a unit's track from its last frame."""

    evidence: float        # ln likelihood ratio person : false report, while lone
    confirmed: bool        # another unit's report joined it at least once
    position: np.ndarray   # its point (psn)
    run: np.ndarray | None  # (S,) frames each witness's absence counted against it while
    #                         lone (None: none since another unit last joined it)
    born_seen: np.ndarray | None   # (S,) the witnesses that saw it in its first frame, and
    born_missed: np.ndarray | None  # which of them missed it (None once counted)


class ExistenceModel:
    """Per-unit detection and repeat-miss rates (with a forgetting window), per-track
    evidence."""

    def __init__(self, views: SensorViews, window: int):
        n = len(views.sensor_xy)
        self.views = views
        self.sensor_tree = cKDTree(views.sensor_xy)
        self.keep = 1.0 - 1.0 / max(window, 1)
        self.looked = np.zeros(n)           # real people in the unit's clear view
        self.reported = np.zeros(n)         # ... whom the unit reported
        self.again = np.zeros(n)            # real people it missed and still saw clearly
        self.missed_again = np.zeros(n)     # ... whom it missed again
        self.new = np.zeros(n)              # real people new in the scene it saw clearly
        self.missed_new = np.zeros(n)       # ... whom it missed in their first frame
        self.rejected = np.zeros(n, dtype=np.int64)   # reports judged false, all time
        self.held = np.zeros(n, dtype=np.int64)       # jumps held in their group, all time
        self.missed: set[tuple] = set()     # (member key, unit): last frame's misses
        self.tracks: dict[tuple, Track] = {}
        self.jumped: set[tuple] = set()     # the tracks held as jumps last frame
        #: (sensor, name) -> (frame, floor point) of the confirmed tracks that vanished lately.
        self.gone: dict[tuple, tuple[int, np.ndarray]] = {}
        self.frame = 0
        self.lifetimes = Lifetimes(n, self.keep, FALSE_PRIOR)
        self.heights = Heights(n)

    @property
    def detection_rate(self) -> np.ndarray:
        """(S,) each unit's chance of reporting a person well inside its view."""
        return _rate(self.reported, self.looked, DETECTION_PRIOR, PRIOR_WEIGHT)

    @property
    def repeat_miss_rate(self) -> np.ndarray:
        """(S,) each unit's chance of missing a real person again the frame after a miss."""
        return _rate(self.missed_again, self.again, REPEAT_PRIOR, REPEAT_WEIGHT)

    @property
    def acquire_miss_rate(self) -> np.ndarray:
        """(S,) each unit's chance of missing a real person in their first frame."""
        return _rate(self.missed_new, self.new, ACQUIRE_PRIOR, ACQUIRE_WEIGHT)

    @property
    def witness(self) -> np.ndarray:
        """(S,) the units whose detection rate is measured: only their absence counts."""
        return self.looked >= MIN_LOOKED

    def miss_cost(self, clear: np.ndarray) -> np.ndarray:
        """(..., S) -2 ln(1 - c d): what each unit's absence, seeing a place with chance
        ``clear`` (..., S), costs the reading that a person stands there, ``d`` its
        detection rate (the prior's until it is a witness)."""
        seen = np.minimum(clear * self.detection_rate, 1.0 - 1e-6)
        return -2.0 * np.log1p(-seen)

    def _within_reach(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(point index, unit) pairs with the point within the unit's far range on the
        floor: all pairs for a few units, found with a k-d tree for many."""
        m, s = len(points), len(self.views.sensor_xy)
        if s <= DENSE_UNITS:
            return np.repeat(np.arange(m), s), np.tile(np.arange(s), m)
        reach = self.views.depth_max.max() + 1.0
        fast = kernels.compiled()
        if fast is not None:
            return fast.within_reach(points, self.views.sensor_xy, reach)
        if m * s <= DENSE_PAIRS:
            # Every distance at once: cheaper than the tree's lists of a large frame.
            gap = points[:, None, :2] - self.views.sensor_xy[None]
            return np.nonzero(np.sqrt(gap[..., 0] ** 2 + gap[..., 1] ** 2) <= reach)
        lists = self.sensor_tree.query_ball_point(points[:, :2], reach)
        counts = np.fromiter((len(x) for x in lists), dtype=np.intp, count=m)
        units = (np.fromiter((u for x in lists for u in x), dtype=np.intp,
                             count=int(counts.sum())))
        return np.repeat(np.arange(m), counts), units

    def clear_view(self, points: np.ndarray, sigma: np.ndarray, hiding: np.ndarray
                   ) -> np.ndarray:
        """(M, S) chance that each unit sees each point well inside its view (counted from
        WITNESS_VIEW, else 0), times how much of a body there the nearest of ``hiding``
        (psn points anyone reported) nearer in that unit's view leaves it to see."""
        seen = np.zeros((len(points), len(self.views.sensor_xy)))
        at, units = self._within_reach(points)
        p = self.views.probability(points[at], units, sigma[at], INSIDE, vertical=True)
        keep = p >= WITNESS_VIEW
        at, units, p = at[keep], units[keep], p[keep]
        if len(at) and len(hiding):
            # Who may hide what from a unit: the people in (or near) its view, each unit a
            # table of its own, so the work grows with the views' crowds, not the frame's.
            h_at, h_units = self._within_reach(hiding)
            near = self.views.probability(hiding[h_at], h_units,
                                          np.zeros(len(h_at))) > NEAR_VIEW
            clear = self.views.clearance(points[at], units, hiding[h_at[near], :2],
                                         h_units[near], HIDING_DEPTH)
            p *= visible_share(clear)
        seen[at, units] = p
        return seen

    def judge(self, labels: np.ndarray, sensor: np.ndarray, position: np.ndarray,
              sigma: np.ndarray, keys: list[tuple], candidates: tuple[np.ndarray, np.ndarray],
              remembered: dict[tuple[int, int], float], learn: bool = True,
              present: np.ndarray | None = None, apart: tuple | None = None,
              gate: float = 0.0, sides: tuple[np.ndarray, np.ndarray] | None = None
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """One frame's groups (labels) judged: learn from them (with ``learn``), then
        (labels, false, held, into): the groups with those that are one person unseen
        merged, the reports judged false, and the jumped reports held in the group of
        ``into``. ``candidates`` (i, j): the pairs within the gate; ``remembered``: the
        association memory's pairs of this frame; ``present`` (S,): the units whose frame
        this is (default: those with a report); ``apart`` (a, b, cost): pairs of groups that
        could be one person beyond the ``gate``, and what merging them costs (the rule's
        ``_groups_apart``); ``sides`` (low, high) (N,): whether a report's height may count
        as too low, too high (SensorViews.height_sides; default: both).
        A unit without a frame (silent, cut off, late) neither witnesses nor learns."""
        n_units = len(self.views.sensor_xy)
        if present is None:
            present = np.bincount(sensor, minlength=n_units) > 0
        if apart is None:
            apart = (np.zeros(0, dtype=np.intp),) * 2 + (np.zeros(0),)
        xy = position[:, :2]
        previous = self._previous(keys, xy)
        size = np.bincount(labels)[labels]          # reports in each report's group
        # Where each unit clearly sees: for every report when learning, else only for the
        # lone ones, new tracks and the groups that may be one person (the others need no
        # judging).
        rows = np.arange(len(sensor))
        if not learn:
            maybe_one = np.isin(labels, np.concatenate(apart[:2]))
            rows = np.flatnonzero((size == 1) | maybe_one
                                  | np.array([t is None for t in previous]))
        seen = np.zeros((len(sensor), n_units))
        if len(rows) and present.any():             # (a unit without a frame sees nothing)
            # Anyone a unit saw, now or lately, may hide a place from a unit that misses
            # them.
            hiding = np.concatenate([position, np.array([p for _, p in self.gone.values()])
                                     .reshape(-1, 3)])
            seen[rows] = self.clear_view(position[rows], sigma[rows], hiding)
        seen *= present[None]
        if learn:
            self._learn(labels, sensor, keys, previous, seen)
        seen[np.arange(len(sensor)), sensor] = 0.0   # no unit witnesses its own report
        labels = self._merge_unseen(labels, sensor, seen, candidates, present, apart, gate,
                                    keys)
        size = np.bincount(labels)[labels]
        group_units = units_in_groups(labels, sensor, labels.max() + 1, n_units)
        low, high = (np.ones(len(sensor), dtype=bool),) * 2 if sides is None else sides
        height = position[:, 2]
        if learn:
            whole = low & high & (size > 1)
            self.heights.learn(sensor[whole], height[whole])
        odds, newcomer = self.lifetimes.update(keys, sensor, size > 1)
        # A newcomer's height (a person who has lived in a unit's view may since have sat
        # down or fallen).
        new = np.flatnonzero(newcomer)
        odds[new] += self.heights.log_ratio(sensor[new], height[new], low[new], high[new])
        held, into = self._held_jumps(labels, sensor, xy, keys, remembered, size == 1)
        false = np.setdiff1d(self._false(labels, sensor, position, keys, previous, seen,
                                         candidates, size, group_units, odds), held)
        np.add.at(self.rejected, sensor[false], 1)
        return labels, false, held, into

    def _merge_unseen(self, labels: np.ndarray, sensor: np.ndarray, seen: np.ndarray,
                      candidates: tuple[np.ndarray, np.ndarray], present: np.ndarray,
                      apart: tuple, gate: float, keys: list[tuple]) -> np.ndarray:
        """Labels with the pairs of groups in ``apart`` merged that are more likely one
        person whose reports fell beyond the gate than two people each missed by the
        other's units.

        Two people at a and at b mean that each of a's units, seeing b's place clearly,
        missed b's person (chance 1 - c d), and each of b's units missed a's:
        -2 ln of the product is what the two-people reading costs over the gate, on top
        of what the gate already says of two people. A unit with another report that
        could be the other group's person (within the gate of one of its reports) missed
        nobody, and a place hidden from it by someone nearer is no miss."""
        a, b, cost = apart
        if not len(a) or not present.any():
            return labels
        groups = labels.max() + 1
        n_units = len(self.views.sensor_xy)
        units = units_in_groups(labels, sensor, groups, n_units)
        # The clearest view each unit has of each group's place.
        clear = group_maxima(labels, seen, groups)
        # links[g, k]: k's reports within the gate of one of group g's, and the groups
        # they are in.
        links: dict[tuple[int, int], set[int]] = {}
        for i, j in (candidates, candidates[::-1]):
            for g, k, own in zip(labels[j].tolist(), sensor[i].tolist(), labels[i].tolist()):
                links.setdefault((g, k), set()).add(own)
        miss = self.miss_cost(clear)            # only present units are summed below
        margin = []
        for g, h, c in zip(a.tolist(), b.tolist(), cost.tolist()):
            two = 0.0
            for mine, other in ((g, h), (h, g)):
                for k in np.flatnonzero(units[mine] & present).tolist():
                    if links.get((other, k), set()) - {mine}:
                        continue
                    two += miss[other, k]
            margin.append(c - gate - two)
        # Equal margins (one group as near two that look alike) are taken in the order of
        # the groups' least (unit, name), not of the detections' arrival.
        least: dict[int, tuple] = {}
        for label, key in zip(labels.tolist(), keys):
            least[label] = min(least.get(label, key), key)
        merged = labels.copy()
        taken: set[int] = set()
        pair = [sorted((least[g], least[h])) for g, h in zip(a.tolist(), b.tolist())]
        for index in sorted(range(len(margin)), key=lambda k: (margin[k], pair[k])):
            g, h = int(a[index]), int(b[index])
            if margin[index] >= 0.0:
                break
            if g in taken or h in taken:
                continue
            taken.update((g, h))
            merged[labels == h] = g
        return merged

    def _previous(self, keys: list[tuple], xy: np.ndarray) -> list[Track | None]:
        """Each detection's track from the last frame, or None (a new track, or a name
        reused by someone elsewhere)."""
        out = []
        for key, point in zip(keys, xy):
            track = self.tracks.get(key)
            out.append(track if track is not None
                       and math.hypot(*(point - track.position[:2])) < TRACK_STEP else None)
        return out

    def _learn(self, labels: np.ndarray, sensor: np.ndarray, keys: list[tuple],
               previous: list[Track | None], seen: np.ndarray) -> None:
        """Count one frame's groups: who, of the people known to be real and in clear view
        (``seen``, per report), each unit reported, and who it missed again."""
        for counts in (self.looked, self.reported, self.again, self.missed_again, self.new,
                       self.missed_new):
            counts *= self.keep
        missed: set[tuple] = set()
        if len(labels):
            n_units = len(self.views.sensor_xy)
            groups, group_of = np.unique(labels, return_inverse=True)
            units = units_in_groups(group_of, sensor, len(groups), n_units)
            confirmed = np.array([track is not None and track.confirmed for track in previous])
            vouched = np.zeros((len(groups), n_units), dtype=bool)
            vouched[group_of[confirmed], sensor[confirmed]] = True
            others = units.sum(1)[:, None] - units
            real = (others >= 2) | ((others == 1) & (vouched.sum(1)[:, None] - vouched >= 1))
            if real.any():
                # A group's place as each unit sees it: the clearest of its reports.
                clear = group_maxima(group_of, seen, len(groups))
                looked = real & (clear > CLEAR_VIEW)
                self.looked += looked.sum(0)
                self.reported += (looked & units).sum(0)
                members: dict[int, list[tuple]] = {}
                for index, g in enumerate(group_of.tolist()):
                    members.setdefault(g, []).append(keys[index])
                for g, k in zip(*np.nonzero(looked & ~units)):
                    missed.update((key, int(k)) for key in members[int(g)])
                for g, k in zip(*np.nonzero(looked)):
                    if any((key, int(k)) in self.missed for key in members[int(g)]):
                        self.again[k] += 1
                        self.missed_again[k] += not units[g, k]
        self.missed = missed

    def _learn_run(self, run: np.ndarray, confirming: np.ndarray) -> None:
        """A lone track another unit has just joined: each witness that missed it ``run``
        frames in a row and reports it now missed it again run - 1 times of run."""
        ended = (run > 0) & confirming
        self.again[ended] += run[ended]
        self.missed_again[ended] += run[ended] - 1

    def _held_jumps(self, labels: np.ndarray, sensor: np.ndarray, xy: np.ndarray,
                    keys: list[tuple], remembered: dict[tuple[int, int], float],
                    lone: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Lone reports whose track jumped this frame (or was held so last frame), away
        from the group it has been fused with lately: (index, a member of that group)
        pairs. The jump is the same person's report gone astray, not a second person, when
        that group has no report of the jumped one's unit. ``lone`` (N,): the reports no
        other unit's joined."""
        best: dict[int, tuple[float, int]] = {}
        for (a, b), strength in remembered.items():
            if strength < HOLD_STRENGTH:
                continue
            for i, j in ((a, b), (b, a)):
                if lone[i] and strength > best.get(i, (0.0, -1))[0]:
                    best[i] = (strength, j)
        held, into = [], []
        for i, (_, j) in best.items():
            track = self.tracks.get(keys[i])
            if (track is None or (math.hypot(*(xy[i] - track.position[:2])) < JUMP_STEP
                                  and keys[i] not in self.jumped)
                    or (sensor[labels == labels[j]] == sensor[i]).any()):
                continue
            held.append(i)
            into.append(j)
        # A skeleton that jumped onto something else often stays there a few frames: held
        # until it rejoins or the association memory lets go of it.
        self.jumped = {keys[i] for i in held}
        held = np.array(held, dtype=np.intp)
        np.add.at(self.held, sensor[held], 1)
        return held, np.array(into, dtype=np.intp)

    def _false(self, labels: np.ndarray, sensor: np.ndarray, position: np.ndarray,
               keys: list[tuple], previous: list[Track | None], seen: np.ndarray,
               candidates: tuple[np.ndarray, np.ndarray], size: np.ndarray,
               group_units: np.ndarray, odds: np.ndarray) -> np.ndarray:
        """Indices of the lone reports judged false; updates the tracks' evidence. ``size``:
        the reports in each report's group; ``group_units``: the units in each group;
        ``odds``: each report's ln prior odds person : false (Lifetimes)."""
        self.frame += 1
        xy = position[:, :2]
        n_units = len(self.views.sensor_xy)
        lone = np.flatnonzero(size == 1)
        ratio = np.zeros(len(labels))
        counted = np.zeros((len(labels), n_units), dtype=bool)
        witness = self.witness
        seen_by_witness = seen * witness[None]     # clear_view left 0 below WITNESS_VIEW
        if len(lone) and witness.any():
            clear = seen_by_witness[lone]
            # A unit with a lone detection of its own nearby is no witness of absence.
            a, b, apart = close_pairs(xy[lone], SPLIT_RADIUS)
            near = (apart < SPLIT_RADIUS) & (sensor[lone[a]] != sensor[lone[b]])
            a, b = a[near], b[near]
            clear[a, sensor[lone[b]]] = 0.0
            clear[b, sensor[lone[a]]] = 0.0
            # A unit whose report within the gate joined a group that has one of this
            # unit's reports could have seen this person, not another: no witness either.
            # (Had that group none, this report could have joined it and did not: a jump
            # or a false report, and the unit a witness.)
            row = np.full(len(labels), -1)
            row[lone] = np.arange(len(lone))
            for i, j in (candidates, candidates[::-1]):
                hit = (row[i] >= 0) & group_units[labels[j], sensor[i]]
                clear[row[i[hit]], sensor[j[hit]]] = 0.0
            # First absence: the unit's miss rate (its acquisition miss rate for someone no
            # other unit has confirmed yet); each absence after: its repeat-miss rate.
            run = np.zeros((len(lone), n_units), dtype=bool)
            unconfirmed = np.ones(len(lone), dtype=bool)
            for row_index, i in enumerate(lone.tolist()):
                if previous[i] is not None:
                    unconfirmed[row_index] = not previous[i].confirmed
                    if previous[i].run is not None:
                        run[row_index] = previous[i].run > 0
            first = np.where(unconfirmed[:, None], self.acquire_miss_rate[None],
                             1.0 - self.detection_rate[None])
            miss = np.where(run, 1.0 - clear * (1.0 - self.repeat_miss_rate[None]),
                            1.0 - clear * (1.0 - first))
            ratio[lone] = np.log(np.maximum(np.prod(miss, axis=1), 1e-12))
            counted[lone] = clear > 0.0
        seen_at_birth = seen_by_witness > 0.0
        tracks = {}
        for k, (key, track) in enumerate(zip(keys, previous)):
            if track is None:
                born_seen = seen_at_birth[k]
                born_missed = born_seen & ~group_units[labels[k]]
            else:
                born_seen, born_missed = track.born_seen, track.born_missed
            joined = size[k] > 1
            confirmed = joined or (track is not None and track.confirmed)
            if confirmed and born_seen is not None:
                # A new person now known to be real: who of the witnesses that saw their
                # first frame missed it.
                self.new += born_seen
                self.missed_new += born_missed
                born_seen = born_missed = None
            if joined:
                # Joined by another unit: its run of absences ends.
                if track is not None and track.run is not None:
                    self._learn_run(track.run, group_units[labels[k]])
                tracks[key] = Track(0.0, True, position[k], None, None, None)
                continue
            # A run of absences goes on through frames the witness did not see the place
            # (a miss, a gap, a miss is a repeat).
            if track is None:
                evidence, run = ratio[k], counted[k].astype(np.int64)
            else:
                evidence = track.evidence + ratio[k]
                run = counted[k] + (0 if track.run is None else track.run)
            tracks[key] = Track(evidence, confirmed, position[k], run, born_seen,
                                born_missed)
        for key, track in self.tracks.items():
            if key not in tracks and track.confirmed:
                self.gone[key] = (self.frame, track.position)
        for key in keys:
            self.gone.pop(key, None)
        self.gone = {key: v for key, v in self.gone.items()
                     if self.frame - v[0] <= GONE_FRAMES}
        self.tracks = tracks
        return np.flatnonzero([tracks[key].evidence + prior < 0.0
                               for key, prior in zip(keys, odds.tolist())])


def visible_share(clearance: np.ndarray) -> np.ndarray:
    """(N,) how surely a unit would report a person whom a nearer one stands
    ``clearance`` from across its line of sight (their centres, metres): not at all with
    HIDDEN_SHARE or more of the body covered in its image, surely with none of it."""
    return np.clip((clearance / BODY_WIDTH - HIDDEN_SHARE) / (1.0 - HIDDEN_SHARE), 0.0, 1.0)


def _rate(hits: np.ndarray, trials: np.ndarray, prior: float, weight: float) -> np.ndarray:
    """hits / trials with ``weight`` trials of ``prior`` added."""
    return (hits + prior * weight) / (trials + weight)


__all__ = ["ExistenceModel", "Track"]
