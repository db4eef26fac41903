"""The simulator in pieces for the ROS nodes: a looping world of people, and one unit's view.

The offline :class:`~where_pkg.sim.Simulation` steps the crowd and every unit together. On
ROS the world (``where_sim_world``) and each unit (``where_unit``) are separate processes;
these classes give them the same draws from the scenario seed, so that

- :class:`World` yields, loop after loop, exactly the people of ``Simulation.frames()``;
- :func:`true_geometry` is exactly ``Simulation(scenario).true_geometries[sensor]``;
- :class:`UnitObserver` sees people through that pose with the scenario's detector model.

The units' noise and misses come from per-unit children of the simulation's detection
stream, so they are reproducible but not the offline run's (that one draws for all units
at once). A unit rendering depth draws its noise from :func:`depth_rng`, a stream of its own.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from ..detections import Detection
from ..geometry import SensorGeometry
from ..config import ConfigError, find_file
from ..paths import CONFIG_DIR
from ..layout import Layout
from ..records import TruthFrame
from .body import JOINT_NAMES, BodyPose
from .observe import Namer, Observer
from .people import Crowd
from .scenario import SHIFT_STREAM, Scenario, load_scenario

#: Folder searched for a scenario given by a bare or relative file name.
SCENARIO_DIR = os.path.join(CONFIG_DIR, "scenarios")
#: Index of each stream in ``scenario_streams``.
CALIBRATION_STREAM, WALK_STREAM, DETECT_STREAM, GHOST_STREAM = range(4)
#: Stream key of the depth renderers' noise: SeedSequence(seed, spawn_key=(DEPTH_STREAM,
#: unit index)), next to the four above without changing them.
DEPTH_STREAM = 4
#: A person whose floor point moves farther than this between two observed frames is taken
#: as someone new (the world restarted its loop): units give them a new track name.
JUMP_M = 0.5


def resolve_scenario(value: object, key: str = "scenario") -> Path:
    """The scenario file named by ``value``: as given (absolute, or relative to the working
    directory), else in the package's ``config/scenarios/`` folder. ConfigError naming
    ``key`` and the value if there is no such file."""
    if not isinstance(value, str) or not value:
        raise ConfigError(f"{key}: must be a scenario file name, got {value!r}")
    if os.sep in value:   # a path: read as given, so that an error names that file
        return Path(value)
    return Path(find_file(value, ["", SCENARIO_DIR], key, "scenario"))


def load_named_scenario(value: object, key: str = "scenario") -> Scenario:
    """Resolve (see :func:`resolve_scenario`) and load a scenario; ConfigError if bad."""
    return load_scenario(resolve_scenario(value, key))


def scenario_streams(scenario: Scenario) -> list[np.random.SeedSequence]:
    """The four streams of a scenario's seed (index them with CALIBRATION_STREAM,
    WALK_STREAM, DETECT_STREAM, GHOST_STREAM): the one spawn ``Simulation`` and the ROS
    nodes' pieces both draw from."""
    return np.random.SeedSequence(scenario.seed).spawn(4)


def true_geometries(scenario: Scenario, layout: Layout | None = None
                    ) -> dict[str, SensorGeometry]:
    """Every sensor's true pose, drawn as ``Simulation`` draws it from the scenario seed.

    ``layout`` is the calibration the error is added to (default: the scenario's). With the
    scenario's own layout, this equals ``Simulation(scenario).true_geometries``.
    """
    rng = np.random.default_rng(scenario_streams(scenario)[CALIBRATION_STREAM])
    return scenario.calibration.true_geometries(layout or scenario.layout, rng)


def true_geometry(scenario: Scenario, sensor: str, layout: Layout | None = None
                  ) -> SensorGeometry:
    """One sensor's true pose (see :func:`true_geometries`); ConfigError if not in the layout."""
    layout = layout or scenario.layout
    if sensor not in layout.sensors:
        raise ConfigError(f"sensor: {sensor!r} is not in the calibration {layout.source} "
                          f"(known: {layout.sensor_ids})")
    return true_geometries(scenario, layout)[sensor]


def depth_rng(scenario: Scenario, sensor: str, layout: Layout | None = None
              ) -> np.random.Generator:
    """The random stream of one unit's simulated depth noise (its index in ``layout``,
    default the scenario's); ConfigError if the sensor is not in the layout."""
    layout = layout or scenario.layout
    if sensor not in layout.sensors:
        raise ConfigError(f"sensor: {sensor!r} is not in the calibration {layout.source} "
                          f"(known: {layout.sensor_ids})")
    index = layout.sensor_ids.index(sensor)
    return np.random.default_rng(np.random.SeedSequence(scenario.seed,
                                                        spawn_key=(DEPTH_STREAM, index)))


def layout_differences(a: Layout, b: Layout) -> list[str]:
    """How two layouts' sensors differ (ids, calibrated poses, sensor models); empty if not.

    What a sensor says it measures (its ``measurement`` block, which a scenario declares for
    its simulated units) is not compared: the units' views do not depend on it.
    """
    out = []
    if a.sensor_ids != b.sensor_ids:
        out.append(f"sensor ids {a.sensor_ids} vs {b.sensor_ids}")
    for sid in sorted(set(a.sensors) & set(b.sensors)):
        mine, theirs = (dict(layout.sensors[sid].to_dict()) for layout in (a, b))
        mine.pop("measurement", None)
        theirs.pop("measurement", None)
        if mine != theirs:
            out.append(f"sensor {sid}")
    return out


@dataclass(frozen=True)
class WorldFrame:
    """The people at one step of the world, psn metres."""

    frame: int               # frame within the current loop, 0 at the start of each loop
    loop: int                # loops completed before this one
    time: float              # simulated seconds since the loop's start (frame / rate)
    ids: tuple[str, ...]     # h01, h02, ... as in the truth files
    torso: np.ndarray        # (n, 3) torso centres
    height: np.ndarray       # (n,) body heights (top of the head)
    joints: np.ndarray | None  # (n, 16, 3) every joint, JOINT_NAMES order (None: not asked)

    @property
    def floor(self) -> np.ndarray:
        """(n, 3) floor points under the people (z = 0)."""
        return np.column_stack([self.torso[:, :2], np.zeros(len(self.ids))])


class World:
    """The scenario's people, stepped one frame at a time and looped.

    Each loop replays the scenario from its seed: at the scenario's rate, the first
    ``n_frames`` steps give the people of ``Simulation(scenario).frames()``; after
    ``n_frames`` steps the crowd starts over (everyone jumps back to their start). Another
    ``rate`` steps the same walks with another time step. Scripted people stand still at the
    end of their paths, so the world loops rather than running on for ever. In a
    ``snapshot`` scenario the walkers are placed afresh every step.
    """

    def __init__(self, scenario: Scenario, rate: float | None = None):
        self.scenario = scenario
        #: Frames per simulated second (the scenario's unless overridden).
        self.rate = float(rate or scenario.rate)
        #: Frames in one loop.
        self.n_frames = max(1, int(round(scenario.duration * self.rate)))
        self.loop = 0
        self._restart()
        self.frame = -1

    def _restart(self) -> None:
        sc = self.scenario
        walk = np.random.default_rng(scenario_streams(sc)[WALK_STREAM])
        self.crowd = Crowd(sc.room, sc.walkers, sc.scripted, sc.body, sc.motion, walk)
        self.ids = tuple(f"h{i + 1:02d}" for i in range(len(self.crowd)))

    def step(self, joints: bool = True) -> WorldFrame:
        """The next frame (the first call gives frame 0; without ``joints``, its joints are
        None: they cost more than the step); raises ConfigError if the walkers cannot be
        placed."""
        self.frame += 1
        if self.frame >= self.n_frames:
            self.loop += 1
            self.frame = 0
            self._restart()
        t = self.frame / self.rate
        if self.frame and self.scenario.snapshot:
            self.crowd.scatter(t)
        elif self.frame:
            self.crowd.step(t, 1.0 / self.rate)
        return WorldFrame(self.frame, self.loop, t, self.ids, self.crowd.torso().copy(),
                          self.crowd.height.copy(), self.crowd.joints() if joints else None)


#: Joints a world person must have for the detection-level units: the torso centre and the
#: top of the head, psn metres (the message carries all of :data:`JOINT_NAMES`).
WORLD_JOINTS = ("torso", "head")
#: The sensor name of the world's ground truth.
WORLD_SENSOR = "sim"


def world_detections(frame: WorldFrame) -> list[Detection]:
    """The world's people as detections of sensor ``sim`` (the /sim/people message): name =
    person id, position = floor point, joints = every joint in :data:`JOINT_NAMES` order
    (psn)."""
    out = []
    for pid, (x, y, _), joints in zip(frame.ids, frame.torso.tolist(), frame.joints.tolist()):
        out.append(Detection(WORLD_SENSOR, pid, (x, y, 0.0), (0.0, 0.0, 0.0, 0.0), 1.0,
                             tuple(map(tuple, joints)), JOINT_NAMES))
    return out


def truth_detections(frame: TruthFrame, where: str) -> list[Detection]:
    """A recording's ground truth as the world's people (the /sim/people message): name =
    person id, position = floor point, joints :data:`WORLD_JOINTS` (the torso centre and the
    top of the head, so that it is judged as the world's own; no limbs: no simulated unit
    can render them). ConfigError naming ``where`` and the person when the truth gives no
    height (a file written before where_record_oni wrote one)."""
    out = []
    for person in frame.people:
        if person.height is None:
            raise ConfigError(f"{where}: person {person.id!r} at stamp {frame.stamp} has no "
                              f"height; record the scene again with where_record_oni")
        x, y, _ = person.floor
        out.append(Detection(WORLD_SENSOR, person.id, (x, y, 0.0), (0.0, 0.0, 0.0, 0.0), 1.0,
                             (tuple(person.torso), (x, y, float(person.height))),
                             WORLD_JOINTS))
    return out


def bodies_from_detections(people: Sequence[Detection]) -> list[BodyPose]:
    """The articulated bodies of the world's people (the /sim/people message), for the depth
    renderer; ValueError naming the person for a record without all of :data:`JOINT_NAMES`
    or whose joints cannot be a body."""
    joints = []
    for det in people:
        named = dict(zip(det.joint_names, det.joints))
        missing = [n for n in JOINT_NAMES if n not in named]
        if len(det.joints) != len(det.joint_names) or missing:
            raise ValueError(f"person {det.name!r}: need joints {list(JOINT_NAMES)}; missing "
                             f"{missing} (got names {list(det.joint_names)} for "
                             f"{len(det.joints)} joints)")
        joints.append([named[n] for n in JOINT_NAMES])
    return BodyPose.many(np.asarray(joints, dtype=float), [d.name for d in people])


def people_from_detections(people: Sequence[Detection]
                           ) -> tuple[list[str], np.ndarray, np.ndarray]:
    """Ids, (n, 3) torso centres and (n,) heights of the world's people; ValueError naming
    the person and the problem for a record that does not describe a person."""
    ids, torso, height = [], [], []
    for det in people:
        joints = dict(zip(det.joint_names, det.joints))
        if len(det.joints) != len(det.joint_names) or not set(WORLD_JOINTS) <= set(joints):
            raise ValueError(f"person {det.name!r}: need joints {list(WORLD_JOINTS)}, got "
                             f"names {list(det.joint_names)} for {len(det.joints)} joints")
        t, h = joints["torso"], joints["head"][2]
        if not (np.all(np.isfinite(t)) and np.isfinite(h) and 0.0 < t[2] < h):
            raise ValueError(f"person {det.name!r}: need a finite torso below the head, got "
                             f"torso {tuple(t)}, head height {h}")
        if det.name in ids:
            raise ValueError(f"person {det.name!r}: given twice")
        ids.append(det.name)
        torso.append(t)
        height.append(h)
    return ids, np.asarray(torso, dtype=float).reshape(-1, 3), np.asarray(height, dtype=float)


class _KeyedNamer(Namer):
    """A Namer over stable person keys, for an observer given a different crowd each frame.

    ``Observer`` names people by their index in the arrays of one call; ``keys`` maps those
    indices to keys that stay with a person (and change when the person is someone new).
    """

    def __init__(self, track_gap: int):
        super().__init__(track_gap)
        self.keys: Sequence[int] = ()

    def name(self, person: int, frame: int) -> str:
        return super().name(self.keys[person], frame)

    def forget(self, frame: int) -> None:
        """Drop tracks too old to be continued (keeps the table small on a long run)."""
        self.tracks = {k: v for k, v in self.tracks.items()
                       if frame - v[1] <= self.track_gap + 1}


class UnitObserver:
    """One unit watching the world's people through its true pose.

    Parameters
    ----------
    scenario : gives the detector model, the body model and the seed.
    sensor : the unit's id.
    layout : the calibration its true pose is perturbed from (default: the scenario's).
    """

    def __init__(self, scenario: Scenario, sensor: str, layout: Layout | None = None):
        layout = layout or scenario.layout
        self.sensor = sensor
        self.geometry = true_geometry(scenario, sensor, layout)
        index = layout.sensor_ids.index(sensor)
        # Per-unit children of the simulation's detection, false-positive and shift streams.
        detect, ghosts, shift = (np.random.default_rng(np.random.SeedSequence(
            scenario.seed, spawn_key=(stream, index)))
            for stream in (DETECT_STREAM, GHOST_STREAM, SHIFT_STREAM))
        self.observer = Observer({sensor: self.geometry}, scenario.observation, detect, ghosts,
                                 shift, {sensor: layout.geometry(sensor)}, scenario.snapshot)
        self.namer = _KeyedNamer(scenario.observation.track_gap)
        self.observer.namers[0] = self.namer
        #: Body radius of everyone (the world does not publish it): the body model's mean.
        self.radius = float(np.mean(scenario.body.radius))
        self._keys: dict[str, int] = {}
        self._last: dict[str, np.ndarray] = {}
        self._next_key = 0

    def _key(self, pid: str, point: np.ndarray) -> int:
        """The stable key of person ``pid``: new when first seen or after a jump."""
        last = self._last.get(pid)
        if last is None or float(np.hypot(*(point[:2] - last[:2]))) > JUMP_M:
            self._keys[pid] = self._next_key
            self._next_key += 1
        self._last[pid] = point
        return self._keys[pid]

    def observe(self, ids: Sequence[str], torso: np.ndarray, height: np.ndarray
                ) -> tuple[list[Detection], list[str | None]]:
        """One frame: this unit's detections (its optical frame) and each one's person id
        (None for a false positive). ``torso`` (n, 3) psn, ``height`` (n,) metres."""
        torso = np.asarray(torso, dtype=float).reshape(-1, 3)
        height = np.asarray(height, dtype=float).reshape(-1)
        if len(ids) != len(torso) or len(height) != len(torso):
            raise ValueError(f"observe: {len(ids)} ids, {len(torso)} torsos and {len(height)} "
                             f"heights; need one each per person")
        self.namer.keys = [self._key(pid, point) for pid, point in zip(ids, torso)]
        radius = np.full(len(ids), self.radius)
        detections, persons, _ = self.observer.observe(torso, radius, height, torso[:, 2])
        self.namer.forget(self.observer.frame)
        return detections, [None if p is None else ids[p] for p in persons]
