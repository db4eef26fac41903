"""Recordings of a simulated scene: what every sensor's Kinect sees, as .oni files, with the
ground truth and a calibration that plays them back.

``record_scenario`` steps the scenario's world once and renders every sensor from its true
pose, so the recordings are of one scene, frame by frame. Written into a folder:

- ``<sensor>.oni`` for each sensor: the depth frames (libOpenNI2 plays them);
- ``truth.jsonl``: per frame, everyone present and which sensors see them (at least
  ``MIN_VISIBLE`` of their whole image visible, their torso within the sensor's range);
- ``<sensor>.empty.oni`` (unless ``empty_frames`` is 0): the empty room, what the sensor
  saw before anyone came in, for the unit to learn its background from;
- ``layout.yaml``: the scenario's calibration with each sensor's ``oni: <sensor>.oni`` (and
  ``background_oni: <sensor>.empty.oni``), for ``psn.launch source:=openni2
  config:=<folder>/layout.yaml oni_dir:=<folder>``.
"""
from __future__ import annotations

import os
from typing import Callable, Sequence

import numpy as np
import yaml

from ..openni.oni_file import OniWriter
from ..sim.body import BodyPose
from ..records import TruthFrame, TruthPerson, write_truth
from ..sim.scenario import Scenario
from ..sim.single import World
from .camera import Intrinsics
from ..sim.kinect import DepthRenderer, StaticScene
from .unit import SimDepthCamera

#: A person counts as seen by a sensor when at least this fraction of their whole image is
#: visible (the rest hidden by nearer people or furniture, or outside the image).
MIN_VISIBLE = 0.4


class VisibilityJudge:
    """Who each sensor sees: at least :data:`MIN_VISIBLE` of a person's whole image (as if
    nobody else were there and the image had no border) is visible in the real one, and
    their torso is within the sensor's range.

    The whole image is counted on a canvas three times the image's width and height around
    it (same focal lengths), so that someone cut by the border counts as partly seen.
    """

    def __init__(self, scenario: Scenario, cameras: Sequence[tuple[str, SimDepthCamera]]):
        self.cameras = list(cameras)
        scene = StaticScene.from_scenario(scenario)
        self.canvases = []
        for _, camera in self.cameras:
            i = camera.intrinsics
            wide = Intrinsics(3 * i.width, 3 * i.height, i.fx, i.fy, i.cx + i.width,
                              i.cy + i.height)
            self.canvases.append(DepthRenderer(camera.geometry, wide, scene))

    def seen_by(self, bodies: Sequence[BodyPose]) -> list[tuple[str, ...]]:
        """For each body, the sensors that see it."""
        out: list[list[str]] = [[] for _ in bodies]
        for (sensor, camera), canvas in zip(self.cameras, self.canvases):
            geometry = camera.geometry
            _, label = camera.renderer.ideal(bodies)
            visible = np.bincount(label[label >= 0].ravel(), minlength=len(bodies))
            for i, body in enumerate(bodies):
                depth = geometry.to_optical(body.joint("torso"))[2]
                if not geometry.depth_range[0] <= depth <= geometry.depth_range[1]:
                    continue
                whole = int(np.count_nonzero(canvas.ideal([body])[1] == 0))
                if whole and visible[i] >= MIN_VISIBLE * whole:
                    out[i].append(sensor)
        return [tuple(s) for s in out]


#: Frames of the empty room recorded for each sensor by default (one second at 30 Hz; a
#: simulated unit learns from as many renderings).
EMPTY_FRAMES = 30


def record_scenario(scenario: Scenario, folder: str, size: Sequence[int] | None = None,
                    progress: Callable[[int, int], None] | None = None,
                    empty_frames: int = EMPTY_FRAMES) -> list[str]:
    """Record one pass of ``scenario`` (its duration at its rate) into ``folder`` (created),
    and ``empty_frames`` frames of the empty room per sensor; the files written. ``size``
    is the capture resolution (default: each sensor's calibrated image);
    ``progress(done, total)`` is called now and then."""
    os.makedirs(folder, exist_ok=True)
    layout = scenario.layout
    cameras = [(sid, SimDepthCamera(scenario, sid, layout, size)) for sid in layout.sensor_ids]
    paths = {sid: os.path.join(folder, f"{sid}.oni") for sid in layout.sensor_ids}
    writers = [OniWriter(paths[sid], cam.intrinsics.width, cam.intrinsics.height,
                         fps=scenario.rate, fov_deg=tuple(cam.intrinsics.fov))
               for sid, cam in cameras]
    judge = VisibilityJudge(scenario, cameras)
    world, truth = World(scenario), []
    try:
        for k in range(scenario.n_frames):
            frame = world.step()
            bodies = [BodyPose.from_joints(j) for j in frame.joints]
            for writer, (_, camera) in zip(writers, cameras):
                writer.write(camera.render(bodies), int(round(frame.time * 1e6)))
            truth.append(TruthFrame(frame.time, tuple(
                TruthPerson(pid, tuple(floor), tuple(torso), sensors, height)
                for pid, floor, torso, sensors, height in zip(
                    frame.ids, frame.floor.tolist(), frame.torso.tolist(),
                    judge.seen_by(bodies), frame.height.tolist()))))
            if progress is not None and (k % 30 == 29 or k + 1 == scenario.n_frames):
                progress(k + 1, scenario.n_frames)
    finally:
        for writer in writers:
            writer.close()
    # After the scene, so that its frames' noise is the same with or without them.
    empty = {sid: os.path.join(folder, f"{sid}.empty.oni") for sid in layout.sensor_ids}
    for sid, camera in cameras if empty_frames else ():
        with OniWriter(empty[sid], camera.intrinsics.width, camera.intrinsics.height,
                       fps=scenario.rate, fov_deg=tuple(camera.intrinsics.fov)) as writer:
            for k in range(empty_frames):
                writer.write(camera.render([]), int(round(k / scenario.rate * 1e6)))
    truth_path = os.path.join(folder, "truth.jsonl")
    with open(truth_path, "w", encoding="utf-8") as stream:
        write_truth(truth, stream)
    # As written: the measurement the scenario declares is its detection-level model's, not
    # the depth detector's.
    calibration = scenario.written_layout.to_dict()
    for sid in layout.sensor_ids:
        calibration["sensors"][sid]["oni"] = f"{sid}.oni"
        if empty_frames:
            calibration["sensors"][sid]["background_oni"] = f"{sid}.empty.oni"
        calibration["sensors"][sid]["rate"] = float(scenario.rate)
        # Played back, each unit runs the depth detector, which reports body centres.
        calibration["sensors"][sid]["measurement"] = {"point": "centre"}
    layout_path = os.path.join(folder, "layout.yaml")
    with open(layout_path, "w", encoding="utf-8") as stream:
        stream.write(f"# The calibration of {scenario.source}, each sensor playing its "
                     f"recording (where_record_oni).\n")
        yaml.safe_dump(calibration, stream, sort_keys=False)
    return ([paths[sid] for sid in layout.sensor_ids]
            + ([empty[sid] for sid in layout.sensor_ids] if empty_frames else [])
            + [truth_path, layout_path])
