"""Simulated people: a room, their bodies, random-waypoint walkers and scripted paths."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..layout import ConfigError


@dataclass(frozen=True)
class Room:
    """An axis-aligned floor rectangle of the psn frame, metres."""

    x: tuple[float, float]
    y: tuple[float, float]

    def inset(self, margin: float) -> "Room":
        """The room shrunk by ``margin`` on every side (where a body centre may go)."""
        return Room((self.x[0] + margin, self.x[1] - margin),
                    (self.y[0] + margin, self.y[1] - margin))

    @property
    def area(self) -> float:
        """Floor area, square metres (0 if empty)."""
        return max(self.x[1] - self.x[0], 0.0) * max(self.y[1] - self.y[0], 0.0)

    def sample(self, rng: np.random.Generator) -> np.ndarray:
        """One uniform random floor point (2,)."""
        return np.array([rng.uniform(*self.x), rng.uniform(*self.y)])

    def to_dict(self) -> dict:
        """The scenario-file form ``{x: [min, max], y: [min, max]}``."""
        return {"x": list(self.x), "y": list(self.y)}


@dataclass(frozen=True)
class BodyModel:
    """Ranges the bodies of random people are drawn from (uniform), metres.

    A body is a vertical cylinder of ``radius`` and ``height`` standing on the floor; its
    torso centre is at ``torso`` times the height.
    """

    radius: tuple[float, float] = (0.2, 0.25)
    height: tuple[float, float] = (1.55, 1.95)
    torso: tuple[float, float] = (0.55, 0.6)


@dataclass(frozen=True)
class MotionModel:
    """How random walkers move: speed (m/s) and pause at each waypoint (s), both uniform.

    ``min_spacing`` is the least centre-to-centre floor distance a walker keeps to anyone.
    """

    speed: tuple[float, float] = (0.5, 1.4)
    pause: tuple[float, float] = (0.0, 2.0)
    min_spacing: float = 0.45


@dataclass(frozen=True)
class ScriptedPerson:
    """A person on a fixed path: floor points ``(t, x, y)`` with increasing t, linear between.

    Before the first time the person stands at the first point, after the last at the last;
    one point means standing still. ``radius`` and ``height`` of None are drawn at random.
    """

    path: tuple[tuple[float, float, float], ...]
    radius: float | None = None
    height: float | None = None

    def __post_init__(self):
        path = np.asarray(self.path, dtype=float).reshape(-1, 3)
        object.__setattr__(self, "_times", path[:, 0])
        object.__setattr__(self, "_xy", path[:, 1:])

    def position(self, t: float) -> np.ndarray:
        """Floor point (2,) at time ``t``."""
        times, xy = self._times, self._xy
        return np.array([np.interp(t, times, xy[:, 0]), np.interp(t, times, xy[:, 1])])


class Crowd:
    """Everyone in the room: scripted people first, then random walkers.

    Walkers follow the random-waypoint model. A walker never takes a step that ends closer
    than ``min_spacing`` to someone unless it moves away from them (so a scripted person may
    walk into a walker, and the walker can still escape); a blocked walker stays put this
    step and picks a new waypoint. Walkers are placed ``min_spacing`` apart at the start, so
    walkers keep the spacing among themselves at every step.

    Parameters
    ----------
    room : where walkers walk; their whole body stays inside.
    walkers : number of random walkers.
    scripted : people on fixed paths.
    body, motion : the models random bodies and walks are drawn from.
    rng : the only randomness used.
    """

    #: Placement attempts per walker before the room is declared too full.
    PLACEMENT_TRIES = 2000

    def __init__(self, room: Room, walkers: int, scripted: tuple[ScriptedPerson, ...],
                 body: BodyModel, motion: MotionModel, rng: np.random.Generator):
        self.rng = rng
        self.motion = motion
        self.scripted = scripted
        n_script = len(scripted)
        n = n_script + walkers
        self.n_scripted = n_script
        self.radius = rng.uniform(*body.radius, size=n)
        self.height = rng.uniform(*body.height, size=n)
        self.torso_height = rng.uniform(*body.torso, size=n) * self.height
        for i, person in enumerate(scripted):
            if person.radius is not None:
                self.radius[i] = person.radius
            if person.height is not None:
                self.height[i] = person.height
                self.torso_height[i] = person.height * np.mean(body.torso)
        self.areas = [room.inset(float(r)) for r in self.radius[n_script:]]
        self.floor = np.zeros((n, 2))
        for i, person in enumerate(scripted):
            self.floor[i] = person.position(0.0)
        for k, area in enumerate(self.areas):
            self.floor[n_script + k] = self._place(area, n_script + k)
        self.target = np.array([a.sample(rng) for a in self.areas]).reshape(walkers, 2)
        self.speed = rng.uniform(*motion.speed, size=walkers)
        self.pause = np.zeros(walkers)

    def __len__(self) -> int:
        return len(self.radius)

    def _place(self, area: Room, index: int) -> np.ndarray:
        spacing = self.motion.min_spacing
        for _ in range(self.PLACEMENT_TRIES):
            point = area.sample(self.rng)
            if index == 0 or np.min(np.hypot(*(self.floor[:index] - point).T)) >= spacing:
                return point
        raise ConfigError(f"people: cannot place {len(self) - self.n_scripted} walkers "
                          f"{spacing} m apart in room x {list(area.x)}, y {list(area.y)} "
                          f"(inset by the body radius); use fewer people or a bigger room")

    def step(self, t: float, dt: float) -> None:
        """Move everyone to time ``t``; walkers advance by ``dt`` seconds."""
        for i, person in enumerate(self.scripted):
            self.floor[i] = person.position(t)
        for k in range(len(self.areas)):
            self._step_walker(k, dt)

    def _step_walker(self, k: int, dt: float) -> None:
        motion, rng = self.motion, self.rng
        if self.pause[k] > 0.0:
            self.pause[k] -= dt
            return
        i = self.n_scripted + k
        here = self.floor[i]
        offset = self.target[k] - here
        dist = math.hypot(offset[0], offset[1])
        reach = self.speed[k] * dt
        arrived = dist <= reach
        proposal = self.target[k].copy() if arrived else here + offset * (reach / dist)
        if self._blocked(i, here, proposal):
            self._new_waypoint(k)
            return
        self.floor[i] = proposal
        if arrived:
            self._new_waypoint(k)
            self.pause[k] = rng.uniform(*motion.pause)

    def _blocked(self, i: int, here: np.ndarray, proposal: np.ndarray) -> bool:
        new = np.hypot(*(self.floor - proposal).T)
        old = np.hypot(*(self.floor - here).T)
        closer = (new < self.motion.min_spacing) & (new < old)
        closer[i] = False
        return bool(closer.any())

    def _new_waypoint(self, k: int) -> None:
        self.target[k] = self.areas[k].sample(self.rng)
        self.speed[k] = self.rng.uniform(*self.motion.speed)

    def torso(self) -> np.ndarray:
        """(n, 3) psn torso centres now."""
        return np.column_stack([self.floor, self.torso_height])
