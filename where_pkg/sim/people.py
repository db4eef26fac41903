"""Simulated people: a room and its furniture, bodies, random-waypoint walkers, scripted paths."""
from __future__ import annotations

import math
import typing
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from ..config import ConfigError, span_setting
from .body import BodyPose, body_joints, stride_length

#: Furniture kinds and their default size (width along the local x, depth, height), metres.
#: A chair's size is fixed: seat 0.45 x 0.45 at 0.45 m, backrest up to 0.9 m.
FURNITURE_SIZES = {"chair": (0.45, 0.45, 0.9), "table": (1.2, 0.8, 0.75), "box": (0.4, 0.4, 0.4)}
FurnitureKind = Literal["box", "chair", "table"]
#: Seat height, seat and backrest thickness, leg side of a chair, metres.
CHAIR_SEAT, CHAIR_BOARD, CHAIR_LEG = 0.45, 0.05, 0.04
#: Top thickness and leg side of a table, metres.
TABLE_TOP, TABLE_LEG = 0.04, 0.05
#: Seconds an arm takes to go up (and down) in a gesture.
GESTURE_RAMP = 0.5
#: Gesture kinds: an arm raised straight up, or raised sideways with the forearm waving.
GestureKind = Literal["raise", "wave"]
GESTURE_KINDS = typing.get_args(GestureKind)
#: Waving: forearm swings per second, and its swing either side of vertical (radians).
WAVE_HZ = 2.0
WAVE_SWING = math.radians(30.0)
#: Time constant of the walking speed that drives the gait, seconds: a walker who stops
#: brings the legs together over about this time rather than in one frame.
GAIT_SMOOTHING = 0.3
#: Gait phase offset between consecutive people, radians (the golden angle: nobody in step).
PHASE_SPREAD = math.pi * (3.0 - math.sqrt(5.0))
#: Directions a walker tries, in turn, to step aside from a scripted person: straight
#: away from them, then turned by these degrees (never back towards them).
ASIDE_TURNS = (0.0, 45.0, -45.0, 90.0, -90.0)


@dataclass(frozen=True)
class Furniture:
    """A piece of furniture standing on the floor: a chair, a table or a box.

    ``at`` is the floor point under its centre (psn metres), ``yaw`` its turn about z
    (degrees; a chair faces its local +x, the backrest behind), ``size`` its width along the
    local x, depth along the local y and height, metres (None: the kind's default size,
    :data:`FURNITURE_SIZES`).
    """

    kind: str
    at: tuple[float, float]
    yaw: float = 0.0
    size: tuple[float, float, float] | None = None

    def __post_init__(self):
        if self.kind not in FURNITURE_SIZES:
            raise ValueError(f"furniture: kind must be one of {sorted(FURNITURE_SIZES)}, got "
                             f"{self.kind!r}")
        if self.size is None:
            object.__setattr__(self, "size", FURNITURE_SIZES[self.kind])

    def boxes(self) -> list[tuple[tuple[float, float, float], tuple[float, float, float]]]:
        """The solid parts as (centre psn, full size in the local axes); all share ``yaw``."""
        w, d, h = self.size
        if self.kind == "chair":
            leg_h = CHAIR_SEAT - CHAIR_BOARD
            parts = [((0.0, 0.0, CHAIR_SEAT - CHAIR_BOARD / 2), (w, d, CHAIR_BOARD)),
                     ((-(w - CHAIR_BOARD) / 2, 0.0, (CHAIR_SEAT + h) / 2),
                      (CHAIR_BOARD, d, h - CHAIR_SEAT))]
            parts += [((sx * (w - CHAIR_LEG) / 2, sy * (d - CHAIR_LEG) / 2, leg_h / 2),
                       (CHAIR_LEG, CHAIR_LEG, leg_h)) for sx in (-1, 1) for sy in (-1, 1)]
        elif self.kind == "table":
            leg_h = h - TABLE_TOP
            parts = [((0.0, 0.0, h - TABLE_TOP / 2), (w, d, TABLE_TOP))]
            parts += [((sx * (w / 2 - TABLE_LEG), sy * (d / 2 - TABLE_LEG), leg_h / 2),
                       (TABLE_LEG, TABLE_LEG, leg_h)) for sx in (-1, 1) for sy in (-1, 1)]
        else:
            parts = [((0.0, 0.0, h / 2), (w, d, h))]
        c, s = math.cos(math.radians(self.yaw)), math.sin(math.radians(self.yaw))
        return [((self.at[0] + c * x - s * y, self.at[1] + s * x + c * y, z), size)
                for (x, y, z), size in parts]

    def clearance(self, points: np.ndarray) -> np.ndarray:
        """Floor distance (n,) from points (n, 2) to the footprint rectangle, 0 inside."""
        p = np.asarray(points, dtype=float).reshape(-1, 2) - self.at
        c, s = math.cos(math.radians(self.yaw)), math.sin(math.radians(self.yaw))
        local = np.abs(np.column_stack([c * p[:, 0] + s * p[:, 1], -s * p[:, 0] + c * p[:, 1]]))
        out = np.maximum(local - np.array(self.size[:2]) / 2.0, 0.0)
        return np.hypot(out[:, 0], out[:, 1])

    def to_dict(self) -> dict:
        """The scenario-file form."""
        out = {"kind": self.kind, "at": list(self.at), "yaw": self.yaw}
        if self.kind != "chair":
            out["size"] = list(self.size)
        return out


@dataclass(frozen=True)
class Walls:
    """The room's walls: an axis-aligned box from the floor to the ceiling, psn metres."""

    x: tuple[float, float]
    y: tuple[float, float]
    height: float = 2.8

    def to_dict(self) -> dict:
        """The scenario-file form ``{x: [min, max], y: [min, max], height: h}``."""
        return {"x": list(self.x), "y": list(self.y), "height": self.height}


@dataclass(frozen=True)
class Gesture:
    """An arm (``left`` or ``right``, the person's own) raised from ``start`` to ``end``, s.

    ``kind`` ``raise``: the arm goes straight up above the head; ``wave``: the upper arm goes
    out sideways and the forearm, pointing up, swings side to side (:data:`WAVE_HZ`,
    :data:`WAVE_SWING`; see :func:`~where_pkg.sim.body.body_joints`).
    """

    arm: str
    start: float
    end: float
    kind: str = "raise"

    def __post_init__(self):
        if self.kind not in GESTURE_KINDS:
            raise ValueError(f"gesture: kind must be one of {list(GESTURE_KINDS)}, got "
                             f"{self.kind!r}")

    def swing_at(self, t: float) -> float:
        """The waving forearm's angle from vertical at time ``t``, radians (+: towards the
        body); 0 for a raise. It starts at 0 at ``start`` and swings at :data:`WAVE_HZ`."""
        if self.kind != "wave":
            return 0.0
        return WAVE_SWING * math.sin(2.0 * math.pi * WAVE_HZ * (t - self.start))

    def raise_at(self, t: float) -> float:
        """How far the arm is up at time ``t``, 0..1: rising over the first
        :data:`GESTURE_RAMP` seconds, falling over the last (over half the gesture each if
        it is shorter), smoothly."""
        ramp = min(GESTURE_RAMP, (self.end - self.start) / 2.0)
        x = min(max(min(t - self.start, self.end - t) / ramp, 0.0), 1.0)
        return x * x * (3.0 - 2.0 * x)


@dataclass(frozen=True)
class Room:
    """An axis-aligned floor rectangle of the psn frame, metres, and the furniture in it.

    Walkers keep out of the furniture's footprints (by their body radius).
    """

    x: tuple[float, float]
    y: tuple[float, float]
    furniture: tuple[Furniture, ...] = ()

    def inset(self, margin: float) -> "Room":
        """The room shrunk by ``margin`` on every side (where a body centre may go)."""
        return Room((self.x[0] + margin, self.x[1] - margin),
                    (self.y[0] + margin, self.y[1] - margin), self.furniture)

    def contains(self, points: np.ndarray) -> np.ndarray:
        """Whether each floor point (..., 2) lies in the rectangle, edges included."""
        points = np.asarray(points, dtype=float)
        x, y = points[..., 0], points[..., 1]
        return (x >= self.x[0]) & (x <= self.x[1]) & (y >= self.y[0]) & (y <= self.y[1])

    def clear(self, point: np.ndarray, margin: float) -> bool:
        """Whether a body of radius ``margin`` at floor ``point`` keeps out of the furniture."""
        return all(float(f.clearance(point)[0]) >= margin for f in self.furniture)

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

    radius: tuple[float, float] = span_setting((0.2, 0.25), positive=True)
    height: tuple[float, float] = span_setting((1.55, 1.95), positive=True)
    # Not a scenario key: where on the body a depth unit's torso centre is.
    torso: tuple[float, float] = field(default=(0.55, 0.6), init=False)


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
    ``heading`` (degrees) is where they face before they first move; None: along their path,
    or towards the room's centre if they never move. ``gestures`` raise or wave their arms.
    """

    path: tuple[tuple[float, float, float], ...]
    radius: float | None = None
    height: float | None = None
    heading: float | None = None
    gestures: tuple[Gesture, ...] = ()

    def __post_init__(self):
        path = np.asarray(self.path, dtype=float).reshape(-1, 3)
        object.__setattr__(self, "_times", path[:, 0])
        object.__setattr__(self, "_xy", path[:, 1:])

    def position(self, t: float) -> np.ndarray:
        """Floor point (2,) at time ``t``."""
        times, xy = self._times, self._xy
        return np.array([np.interp(t, times, xy[:, 0]), np.interp(t, times, xy[:, 1])])

    def arm_raise(self, t: float) -> tuple[float, float]:
        """(left, right) arm raise (``raise`` gestures) at time ``t``, 0..1."""
        up = {"left": 0.0, "right": 0.0}
        for gesture in self.gestures:
            if gesture.kind == "raise":
                up[gesture.arm] = max(up[gesture.arm], gesture.raise_at(t))
        return up["left"], up["right"]

    def arm_wave(self, t: float) -> tuple[tuple[float, float], tuple[float, float]]:
        """(left, right) waving at time ``t``, 0..1 (how far the arm is in the waving pose),
        and (left, right) forearm swing, radians (of the strongest wave of each arm)."""
        amount, swing = {"left": 0.0, "right": 0.0}, {"left": 0.0, "right": 0.0}
        for gesture in self.gestures:
            if gesture.kind == "wave" and gesture.raise_at(t) > amount[gesture.arm]:
                amount[gesture.arm] = gesture.raise_at(t)
                swing[gesture.arm] = gesture.swing_at(t)
        return (amount["left"], amount["right"]), (swing["left"], swing["right"])

    def first_heading(self, room: Room) -> float:
        """Radians faced at the start: ``heading``, else towards the first point of the path
        that differs from the start, else towards the room's centre (+x from the centre)."""
        if self.heading is not None:
            return math.radians(self.heading)
        start = self._xy[0]
        away = self._xy[np.hypot(*(self._xy - start).T) > 1e-9]
        target = away[0] if len(away) else np.array([np.mean(room.x), np.mean(room.y)])
        offset = target - start
        return float(math.atan2(offset[1], offset[0])) if np.any(offset) else 0.0


class Crowd:
    """Everyone in the room: scripted people first, then random walkers.

    Walkers follow the random-waypoint model. A walker never takes a step that ends closer
    than ``min_spacing`` to someone unless it moves away from them; a blocked walker stays put
    this step and picks a new waypoint. A scripted person does not look where they go, so a
    walker they come within ``min_spacing`` of steps aside (even from a pause), as fast as
    a walker can: two bodies never stand in one place, where no sensor could tell them
    apart. Walkers are placed ``min_spacing`` apart at the start, so walkers keep the
    spacing among themselves at every step. Nor do walkers start, aim or
    step where their body would overlap the room's furniture (scripted people go where their
    path says).

    Besides positions the crowd keeps what their bodies need (:meth:`poses`): each person's
    heading (the direction of their last move), gait phase (advanced by the distance walked
    over the stride length), walking speed and arm raise (scripted gestures). None of it
    draws random numbers, so the walks are the same with or without bodies.

    Parameters
    ----------
    room : where walkers walk; their whole body stays inside, out of its furniture.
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
        self.target = np.array([self._waypoint(k) for k in range(walkers)]).reshape(walkers, 2)
        self.speed = rng.uniform(*motion.speed, size=walkers)
        self.pause = np.zeros(walkers)
        #: Radians each person faces (direction of their last move).
        self.heading = np.array([p.first_heading(room) for p in scripted] + [
            math.atan2(*(self.target[k] - self.floor[n_script + k])[::-1])
            for k in range(walkers)]).reshape(n)
        #: Gait phase, radians; walking speed driving the gait (smoothed), m/s.
        self.phase = PHASE_SPREAD * np.arange(n)
        self.gait_speed = np.zeros(n)
        #: (n, 2) left and right arm raise, 0..1; waving pose 0..1 and forearm swing, rad.
        self.arm_raise = np.zeros((n, 2))
        self.arm_wave = np.zeros((n, 2))
        self.wave_swing = np.zeros((n, 2))
        self._raise_arms(0.0)

    def __len__(self) -> int:
        return len(self.radius)

    def _clear(self, k: int, point: np.ndarray) -> bool:
        """Whether walker ``k`` at ``point`` keeps out of the furniture."""
        area = self.areas[k]
        return not area.furniture or area.clear(point, float(self.radius[self.n_scripted + k]))

    def _place(self, area: Room, index: int) -> np.ndarray:
        spacing = self.motion.min_spacing
        k = index - self.n_scripted
        for _ in range(self.PLACEMENT_TRIES):
            point = area.sample(self.rng)
            if ((index == 0 or np.min(np.hypot(*(self.floor[:index] - point).T)) >= spacing)
                    and self._clear(k, point)):
                return point
        raise ConfigError(f"people: cannot place {len(self) - self.n_scripted} walkers "
                          f"{spacing} m apart in room x {list(area.x)}, y {list(area.y)} "
                          f"(inset by the body radius, out of {len(area.furniture)} pieces of "
                          f"furniture); use fewer people or a bigger room")

    def _waypoint(self, k: int) -> np.ndarray:
        """A random waypoint of walker ``k`` clear of the furniture (one draw without any)."""
        area = self.areas[k]
        for _ in range(self.PLACEMENT_TRIES):
            point = area.sample(self.rng)
            if self._clear(k, point):
                return point
        raise ConfigError(f"furniture: covers all of room x {list(area.x)}, y {list(area.y)}; "
                          f"walkers have nowhere to go")

    def step(self, t: float, dt: float) -> None:
        """Move everyone to time ``t``; walkers advance by ``dt`` seconds."""
        before = self.floor.copy()
        for i, person in enumerate(self.scripted):
            self.floor[i] = person.position(t)
        for k in range(len(self.areas)):
            self._step_walker(k, dt)
        self._advance_gait(before, dt)
        self._raise_arms(t)

    def scatter(self, t: float) -> None:
        """Everyone somewhere new, as if minutes had passed (a snapshot frame): scripted
        people where their path is at time ``t``, every walker placed afresh at random, as at
        the start (``min_spacing`` apart, inside the room, out of the furniture)."""
        for i, person in enumerate(self.scripted):
            self.floor[i] = person.position(t)
        for k, area in enumerate(self.areas):
            self.floor[self.n_scripted + k] = self._place(area, self.n_scripted + k)
        self._raise_arms(t)

    def _advance_gait(self, before: np.ndarray, dt: float) -> None:
        moved = self.floor - before
        dist = np.hypot(moved[:, 0], moved[:, 1])
        going = dist > 1e-9
        self.heading[going] = np.arctan2(moved[going, 1], moved[going, 0])
        speed = dist / dt
        self.gait_speed += (speed - self.gait_speed) * min(1.0, dt / GAIT_SMOOTHING)
        strides = np.array([stride_length(h, v) for h, v in zip(self.height, speed)])
        self.phase = (self.phase + 2.0 * math.pi * dist / strides) % (2.0 * math.pi)

    def _raise_arms(self, t: float) -> None:
        for i, person in enumerate(self.scripted):
            if person.gestures:
                self.arm_raise[i] = person.arm_raise(t)
                self.arm_wave[i], self.wave_swing[i] = person.arm_wave(t)

    def _step_walker(self, k: int, dt: float) -> None:
        motion, rng = self.motion, self.rng
        if self.n_scripted and self._step_aside(k, dt):
            self.pause[k] = max(self.pause[k] - dt, 0.0)
            return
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
        if self._blocked(i, here, proposal) or not self._clear(k, proposal):
            self._new_waypoint(k)
            return
        self.floor[i] = proposal
        if arrived:
            self._new_waypoint(k)
            self.pause[k] = rng.uniform(*motion.pause)

    def _step_aside(self, k: int, dt: float) -> bool:
        """Walker ``k`` steps away from the nearest scripted person within ``min_spacing``,
        straight away or as near that as the room, the furniture and the others allow;
        False when nobody scripted is that near. Draws no random numbers."""
        i = self.n_scripted + k
        here = self.floor[i]
        gaps = np.hypot(*(self.floor[:self.n_scripted] - here).T)
        nearest = int(np.argmin(gaps))
        if gaps[nearest] >= self.motion.min_spacing:
            return False
        away = here - self.floor[nearest]
        angle = math.atan2(away[1], away[0]) if gaps[nearest] > 1e-9 else self.heading[i]
        reach = self.motion.speed[1] * dt
        area = self.areas[k]
        for turn in ASIDE_TURNS:
            a = angle + math.radians(turn)
            proposal = here + reach * np.array([math.cos(a), math.sin(a)])
            if (area.contains(proposal) and self._clear(k, proposal)
                    and not self._blocked(i, here, proposal)):
                self.floor[i] = proposal
                break
        return True

    def _blocked(self, i: int, here: np.ndarray, proposal: np.ndarray) -> bool:
        new = np.hypot(*(self.floor - proposal).T)
        old = np.hypot(*(self.floor - here).T)
        closer = (new < self.motion.min_spacing) & (new < old)
        closer[i] = False
        return bool(closer.any())

    def _new_waypoint(self, k: int) -> None:
        self.target[k] = self._waypoint(k)
        self.speed[k] = self.rng.uniform(*self.motion.speed)

    def torso(self) -> np.ndarray:
        """(n, 3) psn torso centres now."""
        return np.column_stack([self.floor, self.torso_height])

    def joints(self) -> np.ndarray:
        """(n, 16, 3) psn joints of everyone now (:data:`~where_pkg.sim.body.JOINT_NAMES`)."""
        return np.array([
            body_joints(self.floor[i], self.heading[i], self.height[i], self.radius[i],
                        self.torso_height[i], self.phase[i], self.gait_speed[i],
                        self.arm_raise[i], self.arm_wave[i], self.wave_swing[i])
            for i in range(len(self))]).reshape(-1, 16, 3)

    def poses(self) -> list[BodyPose]:
        """Everyone's articulated body now."""
        return BodyPose.many(self.joints())
