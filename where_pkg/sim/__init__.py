"""Detection-level PSN simulator: people walk, units detect them with the errors of real ones.

Example::

    sim = Simulation(load_scenario("config/scenarios/paper_walk.yaml"))
    for frame in sim.frames():
        fused = fuser.fuse(frame.detections)   # frame.people, frame.sources: the truth
"""
from __future__ import annotations

from typing import Iterator

import numpy as np

from ..geometry import SensorGeometry
from .observe import CalibrationNoise, ObservationModel, Observer
from .people import BodyModel, MotionModel, Room, ScriptedPerson
from ..records import (RecordError, SimFrame, TruthFrame, TruthPerson, detections_to_json,
                       read_detections, read_truth, truth_to_json, write_detections, write_truth)
from .scenario import SHIFT_STREAM, Scenario, load_scenario, room_from_views, scenario_from_dict
from .single import DETECT_STREAM, GHOST_STREAM, World, scenario_streams, true_geometries

__all__ = ["BodyModel", "CalibrationNoise", "MotionModel", "ObservationModel", "RecordError",
           "Room", "Scenario", "ScriptedPerson", "SimFrame", "Simulation", "TruthFrame",
           "TruthPerson", "detections_to_json", "load_scenario", "read_detections", "read_truth",
           "room_from_views", "scenario_from_dict", "truth_to_json", "write_detections",
           "write_truth"]


class Simulation:
    """A scenario run: frames of unit detections with their ground truth.

    The seed fixes everything. Calibration error, walking, detection, false positives and
    the domain-shift knobs (position noise, outliers, camera pixel noise) draw from separate
    streams of it, so changing e.g. the miss rate leaves the walks and the sensors' true
    poses as they were. ``frames()`` starts the run afresh each call. A ``snapshot``
    scenario places everyone afresh every frame and its units keep no names.

    Parameters
    ----------
    scenario : the validated scenario.
    """

    def __init__(self, scenario: Scenario):
        self.scenario = scenario
        self.layout = scenario.layout
        streams = scenario_streams(scenario)
        self._streams = (streams[DETECT_STREAM], streams[GHOST_STREAM])
        self._shift = np.random.SeedSequence(scenario.seed, spawn_key=(SHIFT_STREAM,))
        #: Each sensor's true pose (calibration perturbed by the scenario's error), by id.
        self.true_geometries: dict[str, SensorGeometry] = true_geometries(scenario)

    @property
    def n_frames(self) -> int:
        """Frames ``frames()`` yields."""
        return self.scenario.n_frames

    def frames(self) -> Iterator[SimFrame]:
        """The run, frame by frame; raises ConfigError if the walkers cannot be placed."""
        sc = self.scenario
        detect, ghosts = (np.random.default_rng(s) for s in self._streams)
        world = World(sc)       # the people, stepped as the ROS world node steps them
        crowd = world.crowd
        calibrated = {sid: self.layout.geometry(sid) for sid in self.layout.sensor_ids}
        observer = Observer(self.true_geometries, sc.observation, detect, ghosts,
                            np.random.default_rng(self._shift), calibrated, sc.snapshot)
        ids = world.ids
        skew = ClockSkew(self.layout.sensor_ids, sc.clock_skew, sc.rate)
        for _ in range(sc.n_frames):
            frame = world.step(joints=False)
            stamp, torso = frame.time, frame.torso
            detections, persons, seen_by = skew.delay(*observer.observe(
                torso, crowd.radius, crowd.height, crowd.torso_height))
            people = tuple(
                TruthPerson(ids[i], (float(x), float(y), 0.0), (float(x), float(y), float(z)),
                            tuple(seen_by[i]))
                for i, (x, y, z) in enumerate(torso.tolist()))
            sources = {(d.sensor, d.name): (None if p is None else ids[p])
                       for d, p in zip(detections, persons)}
            yield SimFrame(stamp, people, sources, tuple(detections))

    def run(self) -> list[SimFrame]:
        """All frames as a list."""
        return list(self.frames())


class ClockSkew:
    """Units whose clocks run ahead: every second unit (layout order) stamps each frame
    ``skew`` seconds later than it was seen, so a fusion pairing frames by stamp fuses its
    view of ``skew`` ago with the others' view of now.

    The delay is a whole number of frames (``skew * rate`` rounded): at 30 Hz, steps of 33 ms.
    The lagging units report nothing until they have a frame that old.
    """

    def __init__(self, sensor_ids, skew: float, rate: float):
        self.lag = int(round(skew * rate))
        self.lagging = set(sensor_ids[1::2]) if self.lag else set()
        self.history: list[tuple[list, list, list]] = []

    def delay(self, detections: list, persons: list, seen_by: list) -> tuple[list, list, list]:
        """One frame's (detections, whose each is, who saw each person) with the lagging
        units' parts replaced by theirs of ``lag`` frames ago."""
        if not self.lag:
            return detections, persons, seen_by
        self.history.append((detections, persons, seen_by))
        if len(self.history) > self.lag + 1:
            self.history.pop(0)
        old = self.history[0] if len(self.history) == self.lag + 1 else ([], [], [])
        keep = [(d, p) for d, p in zip(detections, persons) if d.sensor not in self.lagging]
        keep += [(d, p) for d, p in zip(old[0], old[1]) if d.sensor in self.lagging]
        seen = [[s for s in now if s not in self.lagging] for now in seen_by]
        for person, then in enumerate(old[2]):
            seen[person] += [s for s in then if s in self.lagging]
        return [d for d, _ in keep], [p for _, p in keep], seen
