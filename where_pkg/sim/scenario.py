"""Simulation scenarios: the YAML file (layout, room, people, sensor errors, clock), validated.

Keys (all but ``layout`` and ``people`` optional)::

    layout: paper.yaml          # file (beside this one or in config/), or an inline layout,
                                # or {random: {sensors: 4, room: [6, 5], ...}}: a layout drawn
                                # from the seed (where_pkg/sim/random_layout.py)
    room: {x: [0, 5], y: [-2, 2]}   # psn metres; default: the sensors' views at torso height
    people: 8                   # random walkers; or a list of scripted people; or
                                # {walkers: 8, scripted: [...], straddling: {...}}
    #   straddling: {pairs: 2, spacing: [0.3, 0.5]}: pairs of people side by side, spacing
    #   metres apart (drawn per pair), walking up and down one unit's view border, one
    #   just inside its horizontal view and one just outside, both seen by another unit;
    #   the border, stretch and walk drawn from the seed for any layout (sim/straddle.py)
    #   scripted person: {at: [x, y]} standing, or {path: [[t, x, y], ...]};
    #   optional radius, height (metres), heading (degrees faced before the first move;
    #   default: along the path, or towards the room's centre), gestures: a list of
    #   {arm: left|right, t: [start, end]} (that arm raised, 0.5 s up and down ramps;
    #   add kind: wave for the forearm waving side to side at 2 Hz; default kind: raise)
    furniture:                  # walkers keep out of it; the depth renderer draws it
      - {kind: chair, at: [x, y], yaw: 0}       # yaw degrees (default 0); a chair is fixed:
                                                # seat 0.45 x 0.45 at 0.45 m, back to 0.9 m
      - {kind: table, at: [x, y], size: [1.2, 0.8, 0.75]}   # width, depth, height (default)
      - {kind: box, at: [x, y], size: [0.4, 0.4, 0.4]}      # (default size)
    walls: {x: [-0.5, 5.5], y: [-3, 3], height: 2.8}  # room walls and ceiling, for depth;
                                # default: around the room and every sensor, plus 0.5 m,
                                # 2.8 m high (any key left out keeps its default)
    min_spacing: 0.45           # metres, centre to centre on the floor
    speed: [0.5, 1.4]           # walkers, m/s (a number: all the same)
    pause: [0.0, 2.0]           # walkers, seconds at each waypoint
    body: {radius: [0.2, 0.25], height: [1.55, 1.95]}
    calibration_error: {translation: 0.05, rotation: 1.0, pitch: 0.0, roll: 0.0}
    #   model: gaussian (default: sigmas per axis) or fixed (every sensor off by exactly
    #   that much: translation on the floor in a random direction, angles in a random sense)
    clock_skew: 0.0             # seconds: every second unit (layout order) reports frames
                                # this much older than their stamps say (its clock is ahead)
    depth_noise: 0.0015         # sigma along the ray = depth_noise * z^2
    lateral_noise: 0.03         # metres
    surface_bias: 0.5           # fraction of the body radius towards the sensor
    surface_offset: 0.0         # metres, also towards the sensor along the ray (0 to 0.5)
    position_noise: 0.0         # sigma, metres, of an extra isotropic floor-plane error of
                                # every report (psn x and y; on top of the two above)
    outlier_rate: 0.0           # probability per report of a jump (skeleton jump, wrong box)
    outlier_noise: 0.5          # sigma of that jump on the floor plane, metres per axis
    unit_kind: depth            # depth: torso centres as above; camera: the floor point
                                # under the person, the bottom-centre pixel of its clipped
                                # box (plus pixel_noise) back-projected onto the floor through
                                # the unit's calibrated pose; a box whose foot the image
                                # bottom cuts off is not reported. A camera ignores
                                # depth_noise, lateral_noise, surface_bias, surface_offset
    pixel_noise: 2.0            # camera: sigma of the foot pixel per image axis, pixels
    miss_rate: 0.0              # per frame and visible person
    false_positive_rate: 0.0    # mean false detections per unit and frame
    false_positive_frames: 10   # mean lifetime of a false detection, frames
    min_visible: 0.4            # least visible fraction of the body width
    min_visible_height: 0.25    # least visible fraction of the body height
    max_occlusion: 0.65         # most covered fraction still detected
    track_gap: 5                # frames a unit keeps a name without seeing the person
    snapshot: false             # true: every frame independent, as if minutes apart: the
                                # walkers placed afresh at random (min_spacing, room,
                                # furniture), scripted people where their path is, no unit
                                # keeps a name (false positives last one frame)
    declare: true               # the scenario's layout states what its units report, for
                                # every sensor without a measurement block: point surface,
                                # offset surface_bias * mean body radius + surface_offset
                                # (when > 0, else centre; camera units: centre), no noise.
                                # false: the layout as written (the fusion must learn it)
    duration: 60.0              # seconds
    rate: 30.0                  # frames per second
    seed: 0
    description: free text
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, Mapping

import numpy as np

from ..config import (ConfigError, parse_settings, read_yaml, refuse_unknown, require,
                      setting, setting_value, settings_keys, settings_to_dict,
                      span_setting)
from ..layout import Layout, layout_from_dict, resolve_layout
from ..sensors import CENTRE, SURFACE, Measurement
from .observe import CAMERA, CalibrationNoise, ObservationModel
from .people import (BodyModel, Furniture, FurnitureKind, Gesture, GestureKind, MotionModel,
                     Room, ScriptedPerson, Walls)
from .random_layout import random_layout, random_layout_room
from .straddle import Straddling, StraddlingPair, straddling_pairs

#: Torso height at which the default room is the union of the sensors' views, metres.
DEFAULT_ROOM_HEIGHT = 1.0
#: Grid step of the default-room search, metres.
DEFAULT_ROOM_STEP = 0.05
#: Most of the inset room walkers' spacing discs may cover (random placement jams near 0.55).
MAX_PLACEMENT_COVERAGE = 0.45
#: Default walls: this far around the room and every sensor, metres, and this high.
WALL_MARGIN, WALL_HEIGHT = 0.5, 2.8
#: Stream keys of the domain-shift noise and of the straddling pairs:
#: SeedSequence(seed, spawn_key=(key,)), beside Simulation's four (SeedSequence(seed)
#: .spawn(4)) and the depth renderers' (4, unit), so they change none of those.
SHIFT_STREAM, STRADDLE_STREAM = 5, 6


@dataclass(frozen=True)
class Scenario:
    """A validated scenario: everything a simulation run needs.

    The furniture is part of the ``room`` (walkers avoid it); ``walls`` of None are the
    default ones (:func:`default_walls`). ``layout`` is the layout as simulated: with
    ``declare`` its sensors state what they report (:func:`declared_layout`);
    ``written_layout`` is the layout as the scenario names it (None: ``layout``).
    ``scripted`` ends with the ``straddling`` pairs' people (inside, outside of each).
    """

    layout: Layout
    room: Room
    walkers: int = 0
    scripted: tuple[ScriptedPerson, ...] = ()
    body: BodyModel = field(default_factory=BodyModel)
    motion: MotionModel = field(default_factory=MotionModel)
    calibration: CalibrationNoise = field(default_factory=CalibrationNoise)
    observation: ObservationModel = field(default_factory=ObservationModel)
    duration: float = 10.0
    rate: float = 30.0
    seed: int = 0
    description: str = ""
    source: str = "<scenario>"
    walls: Walls | None = None
    clock_skew: float = 0.0
    snapshot: bool = False
    straddling: tuple[StraddlingPair, ...] = ()
    written_layout: Layout | None = None
    #: The mapping it was validated from (a random layout and straddling pairs are redrawn
    #: from it for a new seed).
    data: Mapping[str, Any] | None = field(default=None, compare=False, repr=False)
    base_dir: str | None = field(default=None, compare=False, repr=False)

    def __post_init__(self):
        if self.walls is None:
            object.__setattr__(self, "walls", default_walls(self.layout, self.room))
        if self.written_layout is None:
            object.__setattr__(self, "written_layout", self.layout)

    @property
    def furniture(self) -> tuple[Furniture, ...]:
        """The room's furniture."""
        return self.room.furniture

    @property
    def n_frames(self) -> int:
        """Frames in a run: duration times rate, at least one."""
        return max(1, int(round(self.duration * self.rate)))

    @property
    def n_people(self) -> int:
        """Walkers and scripted people."""
        return self.walkers + len(self.scripted)

    def with_overrides(self, seed: int | None = None,
                       duration: float | None = None) -> "Scenario":
        """A copy with the seed and/or duration replaced (command-line options), validated.

        What was drawn from the seed when validating (a random layout, straddling pairs,
        whose walks last the duration) is drawn again.
        """
        changes: dict[str, Any] = {}
        if seed is not None:
            changes["seed"] = setting_value(int, seed, f"{self.source}: seed", {"minimum": 0})
        if duration is not None:
            changes["duration"] = setting_value(float, duration, f"{self.source}: duration",
                                                {"above": 0.0})
        if changes and self.data is not None and _drawn_when_validated(self.data):
            return scenario_from_dict({**self.data, **changes}, self.source, self.base_dir)
        return dataclasses.replace(self, **changes)


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario YAML file."""
    path = Path(path)
    data = read_yaml(path, "scenario")
    return scenario_from_dict(data, source=str(path), base_dir=path.parent)


@dataclass(frozen=True)
class RoomBlock:
    """``room``: the floor rectangle walkers keep to, psn metres."""

    x: tuple[float, float] = span_setting(strict=True)
    y: tuple[float, float] = span_setting(strict=True)


@dataclass(frozen=True)
class WallsBlock:
    """``walls``: a side or the height left out keeps its default (:func:`default_walls`)."""

    x: tuple[float, float] | None = span_setting(None, strict=True)
    y: tuple[float, float] | None = span_setting(None, strict=True)
    height: float | None = setting(None, above=0.0)


@dataclass(frozen=True)
class FurnitureBlock:
    """A ``furniture`` item: ``yaw`` degrees; ``size`` (width, depth, height, metres) None:
    the kind's (:data:`~where_pkg.sim.people.FURNITURE_SIZES`)."""

    kind: FurnitureKind = setting()
    at: tuple[float, float] = setting()
    yaw: float = 0.0
    size: tuple[float, float, float] | None = setting(None, above=0.0)

    def validate(self, where: str) -> None:
        """A chair is drawn to one fixed shape."""
        require(self.kind != "chair" or self.size is None, where, "size",
                None if self.size is None else list(self.size),
                "a chair has a fixed size; leave it out")


@dataclass(frozen=True)
class GestureBlock:
    """A scripted person's ``gestures`` item: ``arm`` raised (or waving) over ``t``, s."""

    arm: Literal["left", "right"] = setting()
    t: tuple[float, float] = span_setting(strict=True)
    kind: GestureKind = "raise"


@dataclass(frozen=True)
class ScriptedBlock:
    """A ``people.scripted`` item: standing ``at`` a point or walking a ``path`` of
    ``[t, x, y]``; ``radius`` and ``height`` metres, ``heading`` degrees (None: drawn,
    and along the path)."""

    at: tuple[float, float] | None = None
    path: tuple[tuple[float, float, float], ...] | None = None
    radius: float | None = setting(None, above=0.0)
    height: float | None = setting(None, above=0.0)
    heading: float | None = None
    gestures: tuple[GestureBlock, ...] = ()

    def validate(self, where: str) -> None:
        """One of ``at`` and ``path``; a path's times increase."""
        if (self.at is None) == (self.path is None):
            raise ConfigError(f"{where}: need {{at: [x, y]}} or {{path: [[t, x, y], ...]}}, "
                              f"not both or neither")
        if self.path is not None:
            require(len(self.path) > 0, where, "path", [], "need a non-empty list of [t, x, y]")
            times = [p[0] for p in self.path]
            require(all(b > a for a, b in zip(times, times[1:])), where, "path", times,
                    "times must increase")

    def person(self) -> ScriptedPerson:
        """The person this item scripts."""
        path = ((0.0, *self.at),) if self.at is not None else self.path
        size = {k: v for k, v in (("radius", self.radius), ("height", self.height))
                if v is not None}
        return ScriptedPerson(path, heading=self.heading, gestures=tuple(
            Gesture(g.arm, g.t[0], g.t[1], g.kind) for g in self.gestures), **size)


@dataclass(frozen=True)
class PeopleBlock:
    """``people`` as a mapping (a count is ``walkers``, a list ``scripted``)."""

    walkers: int = setting(0, minimum=0)
    scripted: tuple[ScriptedBlock, ...] = ()
    straddling: Straddling | None = None


def _people(value: Any, where: str) -> PeopleBlock:
    if isinstance(value, list):
        value = {"scripted": value}
    elif not isinstance(value, Mapping):
        return PeopleBlock(walkers=setting_value(int, value, where, {"minimum": 0}))
    return parse_settings(PeopleBlock, value, where)


def _calibration(value: Any, where: str) -> CalibrationNoise:
    """``calibration_error: 0`` (or left empty) is no error."""
    return CalibrationNoise() if value == 0 else parse_settings(CalibrationNoise, value, where)


@dataclass(frozen=True)
class ScenarioFile:
    """The keys of a scenario file beside the observation model's (``ObservationModel``,
    at the same level), with their types and bounds; ``scenario_from_dict`` puts the blocks
    together, as they depend on each other (the layout's default room, walls around it,
    straddling pairs on its borders)."""

    layout: Any = setting()           # a layout file, a mapping, or {random: ...}
    people: PeopleBlock = setting(parse=_people)
    room: RoomBlock | None = None     # None: the sensors' views (room_from_views)
    body: BodyModel = setting(default_factory=BodyModel)
    furniture: tuple[FurnitureBlock, ...] | None = None
    walls: WallsBlock = setting(default_factory=WallsBlock)
    calibration_error: CalibrationNoise = setting(default_factory=CalibrationNoise,
                                                  parse=_calibration)
    speed: tuple[float, float] = span_setting(MotionModel.speed, positive=True)
    pause: tuple[float, float] = span_setting(MotionModel.pause)
    min_spacing: float = setting(MotionModel.min_spacing, minimum=0.0, unit="m")
    duration: float = setting(Scenario.duration, above=0.0)     # s
    rate: float = setting(Scenario.rate, above=0.0)             # Hz
    seed: int = setting(Scenario.seed, minimum=0)
    description: str = ""
    clock_skew: float = setting(0.0, minimum=0.0, unit="s")
    snapshot: bool = False
    declare: bool = True


def scenario_from_dict(data: Any, source: str = "<scenario>",
                       base_dir: str | Path | None = None) -> Scenario:
    """Validate a scenario mapping; relative layout paths resolve against ``base_dir`` first,
    then the package's config/ folder.
    """
    if not isinstance(data, Mapping):
        raise ConfigError(f"{source}: a scenario must be a mapping, got {type(data).__name__}")
    observed = settings_keys(ObservationModel)
    refuse_unknown(data, settings_keys(ScenarioFile) | observed, source)
    top = parse_settings(ScenarioFile, {k: v for k, v in data.items() if k not in observed},
                         f"{source}:")
    observation = parse_settings(ObservationModel,
                                 {k: v for k, v in data.items() if k in observed}, f"{source}:")
    seed = top.seed
    random_spec = _random_layout_spec(top.layout)
    if random_spec is not None:
        layout = random_layout(random_spec, seed, f"{source}: layout.random")
    else:
        layout = resolve_layout(top.layout, base_dir, source)
    body, people = top.body, top.people
    motion = MotionModel(speed=top.speed, pause=top.pause, min_spacing=top.min_spacing)
    room = (Room(top.room.x, top.room.y) if top.room is not None
            else room_from_views(layout, DEFAULT_ROOM_HEIGHT))
    if random_spec is not None and top.room is None:
        room = _clip_room(room, random_layout_room(random_spec))
    room = Room(room.x, room.y, tuple(Furniture(f.kind, f.at, f.yaw, f.size)
                                      for f in top.furniture or ()))
    walls = _walls(top.walls, layout, room, source)
    walkers, scripted = people.walkers, tuple(p.person() for p in people.scripted)
    _check_room_fits(room, walkers, body, motion, source)
    calibration = top.calibration_error
    duration = top.duration
    pairs: tuple[StraddlingPair, ...] = ()
    if people.straddling is not None and people.straddling.pairs:
        # The borders the units really have: their true poses, as Simulation draws them.
        truth = calibration.true_geometries(
            layout, np.random.default_rng(np.random.SeedSequence(seed).spawn(4)[0]))
        rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(STRADDLE_STREAM,)))
        pairs = straddling_pairs(people.straddling.pairs, people.straddling.spacing, truth,
                                 room, body, motion, duration, rng, source)
    scripted += tuple(p for pair in pairs for p in (pair.inside, pair.outside))
    return Scenario(
        layout=declared_layout(layout, observation, body) if top.declare else layout,
        room=room, walkers=walkers, scripted=scripted, body=body, motion=motion,
        calibration=calibration, observation=observation, duration=duration,
        rate=top.rate, seed=seed, description=top.description, source=source, walls=walls,
        clock_skew=top.clock_skew, snapshot=top.snapshot, straddling=pairs,
        written_layout=layout, data=dict(data),
        base_dir=None if base_dir is None else str(base_dir))


def true_measurement(observation: ObservationModel, body: BodyModel) -> Measurement:
    """What the scenario's units really report: a depth unit the near surface, ``offset`` =
    surface_bias * the mean body radius + surface_offset in front of the centre (the centre
    when that is 0); a camera unit the centre (the floor point under it). No noise."""
    if observation.unit_kind == CAMERA:
        return Measurement(CENTRE, declared=True)
    offset = observation.surface_bias * float(np.mean(body.radius)) + observation.surface_offset
    return (Measurement(SURFACE, offset, declared=True) if offset > 0.0
            else Measurement(CENTRE, declared=True))


def declared_layout(layout: Layout, observation: ObservationModel, body: BodyModel) -> Layout:
    """``layout`` with :func:`true_measurement` stated for every sensor that states none."""
    stated = true_measurement(observation, body)
    return with_measurements(layout, {sid: stated for sid, cfg in layout.sensors.items()
                                      if not cfg.measurement.declared})


def with_measurements(layout: Layout, measurements: Mapping[str, Measurement],
                      where_options: Mapping[str, Any] | None = None) -> Layout:
    """A copy of ``layout`` with these sensors' measurement blocks replaced and, if given,
    these options merged into its ``fusion.where`` block; validated (ConfigError naming the
    layout and the key if the fusion does not take an option)."""
    if not measurements and not where_options:
        return layout
    data = layout.to_dict()
    for sid, measurement in measurements.items():
        data["sensors"][sid]["measurement"] = measurement.to_dict()
    if where_options:
        data["fusion"]["where"] = {**data["fusion"].get("where", {}), **where_options}
    return layout_from_dict(data, source=layout.source)


def _drawn_when_validated(data: Mapping[str, Any]) -> bool:
    """Whether validating ``data`` draws from its seed (or fits walks to its duration)."""
    people = data.get("people")
    return (_random_layout_spec(data.get("layout")) is not None
            or (isinstance(people, Mapping) and "straddling" in people))


def _random_layout_spec(value: Any) -> Any:
    """The ``random`` block of ``layout: {random: {...}}``, or None for any other layout."""
    if isinstance(value, Mapping) and set(value) == {"random"}:
        return {} if value["random"] is None else value["random"]
    return None


def _clip_room(room: Room, bounds: tuple[float, float]) -> Room:
    """The part of ``room`` inside the rectangle [0, width] x [0, depth]."""
    x = (max(room.x[0], 0.0), min(room.x[1], bounds[0]))
    y = (max(room.y[0], 0.0), min(room.y[1], bounds[1]))
    return Room(x, y, room.furniture)


def default_walls(layout: Layout, room: Room) -> Walls:
    """Walls :data:`WALL_MARGIN` around the room and every sensor, :data:`WALL_HEIGHT` high
    (higher if a sensor is mounted above that)."""
    xy = np.vstack([layout.stacked_position[:, :2], [[room.x[0], room.y[0]],
                                                     [room.x[1], room.y[1]]]])
    lo, hi = xy.min(axis=0) - WALL_MARGIN, xy.max(axis=0) + WALL_MARGIN
    top = max(WALL_HEIGHT, float(layout.stacked_position[:, 2].max()) + WALL_MARGIN)
    return Walls((float(lo[0]), float(hi[0])), (float(lo[1]), float(hi[1])), top)


def room_from_views(layout: Layout, height: float) -> Room:
    """The floor rectangle bounding where some sensor sees a point at ``height``."""
    reach = max(g.depth_range[1] for g in layout.geometries)
    lo = layout.stacked_position[:, :2].min(axis=0) - reach
    hi = layout.stacked_position[:, :2].max(axis=0) + reach
    xs = np.arange(lo[0], hi[0] + DEFAULT_ROOM_STEP, DEFAULT_ROOM_STEP)
    ys = np.arange(lo[1], hi[1] + DEFAULT_ROOM_STEP, DEFAULT_ROOM_STEP)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    points = np.stack([gx, gy, np.full_like(gx, height)], axis=-1).reshape(-1, 3)
    seen = np.zeros(len(points), dtype=bool)
    for geo in layout.geometries:
        seen |= geo.in_view(points)
    if not seen.any():
        raise ConfigError(f"{layout.source}: no sensor sees anything at {height} m above the "
                          f"floor; give the scenario a 'room'")
    inside = points[seen]
    return Room((float(inside[:, 0].min()), float(inside[:, 0].max())),
                (float(inside[:, 1].min()), float(inside[:, 1].max())))


# -- parts ----------------------------------------------------------------------------------
def _walls(block: WallsBlock, layout: Layout, room: Room, source: str) -> Walls:
    """The walls given, sides left out as the defaults, checked to hold sensors and room."""
    default = default_walls(layout, room)
    walls = Walls(block.x or default.x, block.y or default.y, block.height or default.height)
    given = settings_to_dict(block)
    for sid, point in zip(layout.sensor_ids, layout.stacked_position.tolist()):
        require(walls.x[0] < point[0] < walls.x[1] and walls.y[0] < point[1] < walls.y[1]
                and 0.0 < point[2] < walls.height, f"{source}:", "walls", given,
                f"must enclose every sensor; {sid} at {point} is outside")
    require(walls.x[0] <= room.x[0] and room.x[1] <= walls.x[1] and walls.y[0] <= room.y[0]
            and room.y[1] <= walls.y[1], f"{source}:", "walls", given,
            f"must enclose the room {room.to_dict()}")
    return walls


def _check_room_fits(room: Room, walkers: int, body: BodyModel, motion: MotionModel,
                     source: str) -> None:
    inner = room.inset(body.radius[1])
    if walkers and (inner.x[0] >= inner.x[1] or inner.y[0] >= inner.y[1]):
        raise ConfigError(f"{source}: room: too small for a body of radius {body.radius[1]} m, "
                          f"got {room.to_dict()}")
    coverage = walkers * math.pi * (motion.min_spacing / 2.0) ** 2 / max(inner.area, 1e-12)
    if walkers and coverage > MAX_PLACEMENT_COVERAGE:
        raise ConfigError(f"{source}: people: {walkers} walkers {motion.min_spacing} m apart "
                          f"do not fit in room {room.to_dict()}; use fewer or a bigger room")
