"""Side-by-side pairs straddling one unit's view border, drawn from the seed for any layout.

Paper Fig. 7: two people a few decimetres apart near the border of a unit's view, one just
inside it and one just outside, are each seen by one unit only in that pair of units, so a
distance rule fuses them while an angle rule keeps two. ``people: {straddling: {pairs: 2,
spacing: [0.3, 0.5]}}`` puts such pairs into any layout: each pair walks up and down a
stretch of one unit's side border (a vertical plane of its horizontal view, met at torso
height), one person on each side of it, and some other unit sees both all along it (in its
view and side by side, so that it can tell them apart; occlusion and misses still apply).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np

from ..geometry import SensorGeometry
from ..config import ConfigError, require, setting, span_setting
from .people import BodyModel, MotionModel, Room, ScriptedPerson

#: Spacing of the pair, centre to centre on the floor, metres, unless stated; and the most.
DEFAULT_SPACING, MAX_SPACING = (0.3, 0.5), 2.0
#: Step of the samples along a border, metres.
BORDER_STEP = 0.1
#: Shortest stretch of border a pair walks along, metres.
MIN_STRETCH = 1.0
#: How far inside another unit's horizontal view and depth range both must be for it to
#: see (most of) their bodies, metres.
WITNESS_MARGIN = 0.15
#: Least angle between another unit's line of sight and the line through the pair for it to
#: see them side by side rather than one behind the other, degrees.
WITNESS_ANGLE = 40.0


@dataclass(frozen=True)
class StraddlingPair:
    """Two people walking side by side along ``sensor``'s ``side`` view border
    (+1: right of the image, -1: left), ``spacing`` metres apart: ``inside`` in its view,
    ``outside`` just out of it; ``witnesses`` are the other units that see both somewhere on
    the way."""

    sensor: str
    side: int
    spacing: float
    inside: ScriptedPerson
    outside: ScriptedPerson
    witnesses: tuple[str, ...]


@dataclass(frozen=True)
class Straddling:
    """The scenario's ``people.straddling`` block: ``pairs`` pairs, each ``spacing`` metres
    apart (drawn per pair from [min, max])."""

    pairs: int = setting(minimum=0)
    spacing: tuple[float, float] = span_setting(DEFAULT_SPACING, positive=True)

    def validate(self, where: str) -> None:
        """A pair more than :data:`MAX_SPACING` apart is no longer side by side."""
        require(self.spacing[1] <= MAX_SPACING, where, "spacing", list(self.spacing),
                f"must be at most {MAX_SPACING:g} m apart")


def straddling_pairs(count: int, spacing: tuple[float, float],
                     geometries: Mapping[str, SensorGeometry], room: Room, body: BodyModel,
                     motion: MotionModel, duration: float, rng: np.random.Generator,
                     source: str) -> tuple[StraddlingPair, ...]:
    """``count`` pairs on distinct borders, each at least ``motion.min_spacing`` from the
    others' paths; ConfigError naming ``source`` when the layout has no border left.

    ``geometries`` are the units' true poses (the borders the units really have). The pair's
    bodies are the body model's mean, so the torso height the borders are met at is theirs.
    """
    radius = float(np.mean(body.radius))
    height = float(np.mean(body.height))
    torso = height * float(np.mean(body.torso))
    ids = sorted(geometries)
    pairs: list[StraddlingPair] = []
    taken: list[np.ndarray] = []          # floor points of the paths already given
    used: set[tuple[str, int]] = set()
    for k in range(count):
        gap = float(rng.uniform(*spacing))
        options = []
        for sid in ids:
            for side in (-1, 1):
                if (sid, side) in used:
                    continue
                found = _stretch(sid, side, gap, geometries, room, radius, torso)
                if found is not None and _clear_of(found[0], taken, motion.min_spacing):
                    options.append((sid, side, *found))
        if not options:
            raise ConfigError(f"{source}: people.straddling: found no view border for pair "
                              f"{k + 1} of {count} ({gap:.2f} m apart, inside the room, seen "
                              f"whole by another unit along {MIN_STRETCH} m, clear of the "
                              f"other pairs); ask for fewer pairs or a bigger room")
        sid, side, points, witnesses = options[int(rng.integers(len(options)))]
        used.add((sid, side))
        taken.append(points.reshape(-1, 2))
        inside, outside = _walks(points, float(rng.uniform(*motion.speed)), duration, rng)
        pairs.append(StraddlingPair(
            sid, side, gap, ScriptedPerson(inside, radius=radius, height=height),
            ScriptedPerson(outside, radius=radius, height=height), witnesses))
    return tuple(pairs)


def border_line(geo: SensorGeometry, side: int, height: float
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Where a unit's side border meets the horizontal plane at ``height``: a floor point on
    it (nearest the sensor), its unit direction, and the unit floor normal pointing out of
    the view (all (2,))."""
    tan = geo.tan_half_fov[0]
    normal = geo.optical_to_psn @ np.array([float(side), 0.0, -tan])   # > 0 outside
    flat = normal[:2]
    size = float(np.hypot(*flat))
    if size < 1e-9:
        raise ValueError("border_line: the border plane is horizontal")
    out = flat / size
    point = geo.position[:2] - out * normal[2] * (height - geo.position[2]) / size
    return point, np.array([-out[1], out[0]]), out


def _stretch(sid: str, side: int, gap: float, geometries: Mapping[str, SensorGeometry],
             room: Room, radius: float, torso: float
             ) -> tuple[np.ndarray, tuple[str, ...]] | None:
    """The longest run of border samples where the pair straddles ``sid``'s border and
    another unit sees both: (k, 2, 2) floor points (inside, outside) and the witnesses."""
    geo = geometries[sid]
    point, along, out = border_line(geo, side, torso)
    reach = float(geo.depth_range[1]) * 2.0
    t = np.arange(-reach, reach + BORDER_STEP / 2, BORDER_STEP)
    middle = point + t[:, None] * along
    floor = np.stack([middle - 0.5 * gap * out, middle + 0.5 * gap * out], axis=1)   # (k, 2, 2)
    lifted = np.concatenate([floor, np.full(floor.shape[:2] + (1,), torso)], -1)
    ok = geo.in_view(lifted[:, 0]) & ~geo.in_view(lifted[:, 1], vertical=False)
    depth = geo.to_optical(lifted[:, 1])[:, 2]
    ok &= (depth >= geo.depth_range[0]) & (depth <= geo.depth_range[1])
    inner = room.inset(radius)
    flat = floor.reshape(-1, 2)
    ok &= inner.contains(floor).all(axis=1)
    if room.furniture:
        ok &= np.array([room.clear(p, radius) for p in flat]).reshape(-1, 2).all(axis=1)
    seen = {other: _witnessed(geometries[other], lifted, middle, out)
            for other in sorted(geometries) if other != sid}
    ok &= np.any(list(seen.values()), axis=0) if seen else False
    start, length = _longest_run(ok)
    if length * BORDER_STEP < MIN_STRETCH:
        return None
    run = slice(start, start + length)
    return floor[run], tuple(o for o, s in seen.items() if s[run].any())


def _witnessed(geo: SensorGeometry, lifted: np.ndarray, middle: np.ndarray,
               out: np.ndarray) -> np.ndarray:
    """(k,) whether a unit sees both people of each sample, whole and side by side."""
    whole = geo.in_view(lifted.reshape(-1, 3), margin_m=-WITNESS_MARGIN,
                        vertical=False).reshape(-1, 2)
    sight = middle - geo.position[:2]
    cos = np.abs(sight @ out) / np.maximum(np.hypot(sight[:, 0], sight[:, 1]), 1e-12)
    return whole.all(axis=1) & (cos <= math.cos(math.radians(WITNESS_ANGLE)))


def _longest_run(ok: np.ndarray) -> tuple[int, int]:
    """Start and length of the longest run of True (0, 0 if none)."""
    best_start, best_length, start = 0, 0, None
    for i, flag in enumerate(list(ok) + [False]):
        if flag and start is None:
            start = i
        elif not flag and start is not None:
            if i - start > best_length:
                best_start, best_length = start, i - start
            start = None
    return best_start, best_length


def _clear_of(points: np.ndarray, taken: Sequence[np.ndarray], spacing: float) -> bool:
    """Whether every floor point of a path is ``spacing`` from every point of the others."""
    flat = points.reshape(-1, 2)
    return all(np.min(np.hypot(*(flat[:, None, :] - other[None, :, :]).transpose(2, 0, 1)))
               >= spacing for other in taken)


def _walks(points: np.ndarray, speed: float, duration: float, rng: np.random.Generator
           ) -> tuple[tuple[tuple[float, float, float], ...], ...]:
    """Two scripted paths (t, x, y): up and down the stretch side by side for ``duration``,
    from a random point of it in a random direction."""
    ends = points[[0, -1]]                          # (2 ends, 2 people, 2)
    length = float(np.hypot(*(ends[1, 0] - ends[0, 0])))
    at = float(rng.uniform(0.0, length))            # distance from end 0
    heading = int(rng.integers(2))                  # 1: towards end 1
    if at == (length if heading else 0.0):
        heading = 1 - heading
    times, where = [0.0], [at]
    while times[-1] < duration:
        goal = float(length if heading else 0.0)
        times.append(times[-1] + abs(goal - where[-1]) / speed)
        where.append(goal)
        heading = 1 - heading
    fraction = np.array(where) / max(length, 1e-12)
    paths = ends[0][None] + fraction[:, None, None] * (ends[1] - ends[0])[None]
    return tuple(tuple((t, float(p[person, 0]), float(p[person, 1]))
                       for t, p in zip(times, paths)) for person in (0, 1))
