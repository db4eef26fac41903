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
from typing import Any, Mapping

import numpy as np

from ..config import (ConfigError, parse_settings, read_yaml, refuse_unknown, setting,
                      setting_value, settings_keys)
from ..layout import Layout, layout_from_dict, resolve_layout
from ..sensors import CENTRE, SURFACE, Measurement
from .observe import CALIBRATION_MODELS, CAMERA, CalibrationNoise, ObservationModel
from .people import (FURNITURE_SIZES, GESTURE_KINDS, BodyModel, Furniture, Gesture,
                     MotionModel, Room, ScriptedPerson, Walls)
from .random_layout import random_layout, random_layout_room
from .straddle import StraddlingPair, parse_straddling, straddling_pairs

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
_SCRIPTED_KEYS = {"at", "path", "radius", "height", "heading", "gestures"}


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
            changes["seed"] = _whole(seed, "seed", self.source, minimum=0)
        if duration is not None:
            changes["duration"] = _positive(duration, "duration", self.source)
        if changes and self.data is not None and _drawn_when_validated(self.data):
            return scenario_from_dict({**self.data, **changes}, self.source, self.base_dir)
        return dataclasses.replace(self, **changes)


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario YAML file."""
    path = Path(path)
    data = read_yaml(path, "scenario")
    return scenario_from_dict(data, source=str(path), base_dir=path.parent)


@dataclass(frozen=True)
class ScenarioFile:
    """The keys of a scenario file beside the observation model's (``ObservationModel``,
    at the same level): types and bounds of the single values; the blocks (layout,
    people, room, body, furniture, walls, calibration_error, speed and pause spans) are
    read on by ``scenario_from_dict``, as they depend on each other."""

    layout: Any = setting()           # a layout file, a mapping, or {random: ...}
    people: Any = setting()           # a count, a list of scripted people, or a mapping
    room: Any = None
    body: Any = None
    furniture: Any = None
    walls: Any = None
    calibration_error: Any = None
    speed: Any = MotionModel.speed
    pause: Any = MotionModel.pause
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
    body = _body({} if top.body is None else top.body, source)
    motion = MotionModel(speed=_span(top.speed, "speed", source, positive=True),
                         pause=_span(top.pause, "pause", source), min_spacing=top.min_spacing)
    room = (_room(top.room, source) if top.room is not None
            else room_from_views(layout, DEFAULT_ROOM_HEIGHT))
    if random_spec is not None and top.room is None:
        room = _clip_room(room, random_layout_room(random_spec))
    room = Room(room.x, room.y, _furniture([] if top.furniture is None else top.furniture,
                                           source))
    walls = _walls({} if top.walls is None else top.walls, layout, room, source)
    walkers, scripted, straddle = _people(top.people, source)
    _check_room_fits(room, walkers, body, motion, source)
    calibration = _calibration(top.calibration_error, source)
    duration = top.duration
    pairs: tuple[StraddlingPair, ...] = ()
    if straddle[0]:
        # The borders the units really have: their true poses, as Simulation draws them.
        truth = calibration.true_geometries(
            layout, np.random.default_rng(np.random.SeedSequence(seed).spawn(4)[0]))
        rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(STRADDLE_STREAM,)))
        pairs = straddling_pairs(*straddle, truth, room, body, motion, duration, rng, source)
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
def _room(value: Any, source: str) -> Room:
    if not isinstance(value, Mapping) or set(value) != {"x", "y"}:
        raise ConfigError(f"{source}: room: need {{x: [min, max], y: [min, max]}} metres, "
                          f"got {value!r}")
    x = _span(value["x"], "room.x", source, strict=True)
    y = _span(value["y"], "room.y", source, strict=True)
    return Room(x, y)


def _body(value: Any, source: str) -> BodyModel:
    if not isinstance(value, Mapping) or set(value) - {"radius", "height"}:
        raise ConfigError(f"{source}: body: need a mapping with radius and/or height "
                          f"(each [min, max] metres), got {value!r}")
    return BodyModel(
        radius=_span(value.get("radius", BodyModel.radius), "body.radius", source,
                     positive=True),
        height=_span(value.get("height", BodyModel.height), "body.height", source,
                     positive=True))


def _people(value: Any, source: str
            ) -> tuple[int, tuple[ScriptedPerson, ...], tuple[int, tuple[float, float]]]:
    """Walkers, scripted people and the straddling pairs asked for (count, spacing)."""
    none = (0, (0.0, 0.0))
    if isinstance(value, list):
        value = {"scripted": value}
    elif not isinstance(value, Mapping):
        return _whole(value, "people", source, minimum=0), (), none
    unknown = set(value) - {"walkers", "scripted", "straddling"}
    if unknown:
        raise ConfigError(f"{source}: people: unknown key(s) {sorted(unknown)} "
                          f"(known: ['scripted', 'straddling', 'walkers'])")
    walkers = _whole(value.get("walkers", 0), "people.walkers", source, minimum=0)
    raw = value.get("scripted", [])
    if not isinstance(raw, list):
        raise ConfigError(f"{source}: people.scripted: must be a list, got {raw!r}")
    straddle = (parse_straddling(value["straddling"], source) if "straddling" in value
                else none)
    return walkers, tuple(_scripted(item, f"people.scripted[{i}]", source)
                          for i, item in enumerate(raw)), straddle


def _scripted(item: Any, key: str, source: str) -> ScriptedPerson:
    if (not isinstance(item, Mapping) or len({"at", "path"} & set(item)) != 1
            or set(item) - _SCRIPTED_KEYS):
        raise ConfigError(f"{source}: {key}: need {{at: [x, y]}} or {{path: [[t, x, y], ...]}}"
                          f", optionally radius, height, heading and gestures, got {item!r}")
    if "at" in item:
        x, y = _numbers(item["at"], 2, f"{key}.at", source)
        path: tuple[tuple[float, float, float], ...] = ((0.0, x, y),)
    else:
        raw = item["path"]
        if not isinstance(raw, list) or not raw:
            raise ConfigError(f"{source}: {key}.path: need a non-empty list of [t, x, y], "
                              f"got {raw!r}")
        path = tuple(_numbers(p, 3, f"{key}.path[{i}]", source) for i, p in enumerate(raw))
        times = [p[0] for p in path]
        if any(b <= a for a, b in zip(times, times[1:])):
            raise ConfigError(f"{source}: {key}.path: times must increase, got {times}")
    size = {k: _positive(item[k], f"{key}.{k}", source) for k in ("radius", "height")
            if k in item}
    heading = _number(item["heading"], f"{key}.heading", source) if "heading" in item else None
    raw = item.get("gestures", [])
    _check(isinstance(raw, list), f"{key}.gestures", raw, source,
           "need a list of {arm: left|right, t: [start, end]}")
    gestures = tuple(_gesture(g, f"{key}.gestures[{i}]", source) for i, g in enumerate(raw))
    return ScriptedPerson(path, heading=heading, gestures=gestures, **size)


def _gesture(item: Any, key: str, source: str) -> Gesture:
    _check(isinstance(item, Mapping) and {"arm", "t"} <= set(item)
           and not set(item) - {"arm", "t", "kind"}, key, item, source,
           "need {arm: left|right, t: [start, end]}, optionally kind: raise|wave")
    _check(item["arm"] in ("left", "right"), f"{key}.arm", item["arm"], source,
           "must be left or right")
    kind = item.get("kind", "raise")
    _check(kind in GESTURE_KINDS, f"{key}.kind", kind, source,
           f"must be one of {'|'.join(GESTURE_KINDS)}")
    start, end = _span(item["t"], f"{key}.t", source, strict=True)
    return Gesture(item["arm"], start, end, kind)


def _furniture(value: Any, source: str) -> tuple[Furniture, ...]:
    _check(isinstance(value, list), "furniture", value, source,
           "need a list of {kind: chair|table|box, at: [x, y], yaw: deg, size: [w, d, h]}")
    pieces = []
    for i, item in enumerate(value):
        key = f"furniture[{i}]"
        _check(isinstance(item, Mapping) and {"kind", "at"} <= set(item)
               and not set(item) - {"kind", "at", "yaw", "size"}, key, item, source,
               "need {kind: chair|table|box, at: [x, y]}, optionally yaw (degrees) and size")
        kind = item["kind"]
        _check(kind in FURNITURE_SIZES, f"{key}.kind", kind, source,
               f"must be one of {sorted(FURNITURE_SIZES)}")
        at = _numbers(item["at"], 2, f"{key}.at", source)
        yaw = _number(item.get("yaw", 0.0), f"{key}.yaw", source)
        size = FURNITURE_SIZES[kind]
        if "size" in item:
            _check(kind != "chair", f"{key}.size", item["size"], source,
                   "a chair has a fixed size; leave it out")
            size = _numbers(item["size"], 3, f"{key}.size", source)
            for v in size:
                _check(v > 0.0, f"{key}.size", item["size"], source, "must all be > 0")
        pieces.append(Furniture(kind, (at[0], at[1]), yaw, tuple(size)))
    return tuple(pieces)


def _walls(value: Any, layout: Layout, room: Room, source: str) -> Walls:
    _check(isinstance(value, Mapping) and not set(value) - {"x", "y", "height"}, "walls",
           value, source, "need {x: [min, max], y: [min, max], height: h} metres")
    default = default_walls(layout, room)
    walls = Walls(_span(value["x"], "walls.x", source, strict=True) if "x" in value
                  else default.x,
                  _span(value["y"], "walls.y", source, strict=True) if "y" in value
                  else default.y,
                  _positive(value["height"], "walls.height", source) if "height" in value
                  else default.height)
    for sid, point in zip(layout.sensor_ids, layout.stacked_position.tolist()):
        _check(walls.x[0] < point[0] < walls.x[1] and walls.y[0] < point[1] < walls.y[1]
               and 0.0 < point[2] < walls.height, "walls", value, source,
               f"must enclose every sensor; {sid} at {point} is outside")
    _check(walls.x[0] <= room.x[0] and room.x[1] <= walls.x[1] and walls.y[0] <= room.y[0]
           and room.y[1] <= walls.y[1], "walls", value, source,
           f"must enclose the room {room.to_dict()}")
    return walls


def _calibration(value: Any, source: str) -> CalibrationNoise:
    if value is None or value == 0:
        return CalibrationNoise()
    known = {f.name for f in dataclasses.fields(CalibrationNoise)}
    if not isinstance(value, Mapping) or set(value) - known:
        raise ConfigError(f"{source}: calibration_error: need a mapping with keys from "
                          f"{sorted(known)}, got {value!r}")
    model = value.get("model", CalibrationNoise.model)
    _check(model in CALIBRATION_MODELS, "calibration_error.model", model, source,
           f"must be one of {list(CALIBRATION_MODELS)}")
    sizes = {k: _nonnegative(v, f"calibration_error.{k}", source)
             for k, v in value.items() if k != "model"}
    for key in ("rotation", "pitch", "roll"):
        if sizes.get(key, 0.0) >= 45.0:
            raise ConfigError(f"{source}: calibration_error.{key}: must be below 45 degrees, "
                              f"got {value[key]!r}")
    return CalibrationNoise(**sizes, model=model)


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


# -- scalar checks (config.setting_value), each naming the key and the value -----------------
def _check(condition: bool, key: str, value: Any, source: str, expectation: str) -> None:
    if not condition:
        raise ConfigError(f"{source}: {key}: {expectation}, got {value!r}")


def _number(value: Any, key: str, source: str) -> float:
    return setting_value(float, value, f"{source}: {key}")


def _flag(value: Any, key: str, source: str) -> bool:
    return setting_value(bool, value, f"{source}: {key}")


def _nonnegative(value: Any, key: str, source: str) -> float:
    return setting_value(float, value, f"{source}: {key}", {"minimum": 0.0})


def _positive(value: Any, key: str, source: str) -> float:
    return setting_value(float, value, f"{source}: {key}", {"above": 0.0})


def _whole(value: Any, key: str, source: str, minimum: int) -> int:
    return setting_value(int, value, f"{source}: {key}", {"minimum": minimum})


def _numbers(value: Any, count: int, key: str, source: str) -> tuple[float, ...]:
    return setting_value(tuple[(float,) * count], value, f"{source}: {key}")


def _span(value: Any, key: str, source: str, positive: bool = False,
          strict: bool = False) -> tuple[float, float]:
    """A [min, max] range (a single number means min = max)."""
    lo, hi = (value, value) if not isinstance(value, (list, tuple)) else (
        _numbers(value, 2, key, source))
    lo, hi = _number(lo, key, source), _number(hi, key, source)
    _check(lo < hi if strict else lo <= hi, key, value, source,
           "need [min, max] with min < max" if strict else "need [min, max] with min <= max")
    if positive:
        _check(lo > 0.0, key, value, source, "must be > 0")
    else:
        _check(strict or lo >= 0.0, key, value, source, "must be >= 0")
    return lo, hi
