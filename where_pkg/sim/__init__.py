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
from .people import BodyModel, Crowd, MotionModel, Room, ScriptedPerson
from .records import (RecordError, SimFrame, TruthFrame, TruthPerson, detections_to_json,
                      read_detections, read_truth, truth_to_json, write_detections,
                      write_truth)
from .scenario import Scenario, load_scenario, room_from_views, scenario_from_dict

__all__ = ["BodyModel", "CalibrationNoise", "MotionModel", "ObservationModel", "RecordError",
           "Room", "Scenario", "ScriptedPerson", "SimFrame", "Simulation", "TruthFrame",
           "TruthPerson", "detections_to_json", "load_scenario", "read_detections", "read_truth",
           "room_from_views", "scenario_from_dict", "truth_to_json", "write_detections",
           "write_truth"]


class Simulation:
    """A scenario run: frames of unit detections with their ground truth.

    The seed fixes everything. Calibration error, walking, detection and false positives
    draw from separate streams of it, so changing e.g. the miss rate leaves the walks and
    the sensors' true poses as they were. ``frames()`` starts the run afresh each call.

    Parameters
    ----------
    scenario : the validated scenario.
    """

    def __init__(self, scenario: Scenario):
        self.scenario = scenario
        self.layout = scenario.layout
        streams = np.random.SeedSequence(scenario.seed).spawn(4)
        self._streams = streams[1:]
        #: Each sensor's true pose (calibration perturbed by the scenario's error), by id.
        self.true_geometries: dict[str, SensorGeometry] = scenario.calibration.true_geometries(
            self.layout, np.random.default_rng(streams[0]))

    @property
    def n_frames(self) -> int:
        """Frames ``frames()`` yields."""
        return self.scenario.n_frames

    def frames(self) -> Iterator[SimFrame]:
        """The run, frame by frame; raises ConfigError if the walkers cannot be placed."""
        sc = self.scenario
        walk, detect, ghosts = (np.random.default_rng(s) for s in self._streams)
        crowd = Crowd(sc.room, sc.walkers, sc.scripted, sc.body, sc.motion, walk)
        observer = Observer(self.true_geometries, sc.observation, detect, ghosts)
        ids = [f"h{i + 1:02d}" for i in range(len(crowd))]
        dt = 1.0 / sc.rate
        for k in range(sc.n_frames):
            stamp = k / sc.rate
            if k:
                crowd.step(stamp, dt)
            torso = crowd.torso()
            detections, persons, seen_by = observer.observe(torso, crowd.radius, crowd.height,
                                                            crowd.torso_height)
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
