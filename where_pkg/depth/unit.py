"""One PSN unit's depth pipeline, ROS-free: a depth camera (simulated or OpenNI2) feeding the
human detector, detections reported in the calibration's image.

The calibration (layout) gives each sensor an ``image_size``: the image in which the fusion
reads ROIs (e.g. whether a person is cut by the image border) and draws them. A unit may
capture at another resolution of the same view (a Kinect v1 has 640x480 and 320x240 depth
modes); its ROIs are scaled to the calibration's image, so /where means the same whatever
each unit captures at.
"""
from __future__ import annotations

from dataclasses import replace
from typing import Sequence

import numpy as np

from ..detections import Detection
from ..geometry import SensorGeometry
from ..layout import Layout
from ..sim.body import BodyPose
from ..sim.scenario import Scenario
from ..sim.single import depth_rng, true_geometry
from .camera import Intrinsics
from .detector import DetectorConfig, HumanDetector
from ..sim.kinect import DepthRenderer, KinectModel, StaticScene


#: A unit's frames and its calibration this far apart in field of view (degrees, on either
#: axis) are worth a warning.
FOV_TOLERANCE_DEG = 1.0


class DepthUnit:
    """Depth frames in, this unit's named detections out (optical frame, calibration ROIs).

    Parameters
    ----------
    sensor : the unit's id.
    geometry : its calibrated pose and sensor model (what the unit believes).
    capture : the intrinsics of the frames it will be given.
    config : the detector's settings.
    """

    def __init__(self, sensor: str, geometry: SensorGeometry, capture: Intrinsics,
                 config: DetectorConfig = DetectorConfig()):
        self.sensor = sensor
        self.geometry = geometry
        self.capture = capture
        self.detector = HumanDetector(capture, geometry, config, sensor)
        width, height = (float(v) for v in geometry.image_size)
        scale = np.array([width / capture.width, height / capture.height] * 2)
        #: Capture ROI -> calibration ROI factors; None when the two images are the same.
        self.roi_scale = None if np.allclose(scale, 1.0) else scale

    def field_of_view(self, source: str) -> tuple[str, bool]:
        """What the unit says of the field of view it works with: the frames' (``source``
        names where they come from, e.g. "the recording's"), which places people, against
        the calibration's; and whether the two differ by more than FOV_TOLERANCE_DEG on an
        axis (worth a warning: one of them is wrong, and positions follow the frames')."""
        used = self.capture.fov
        stated = tuple(float(v) for v in self.geometry.fov)
        differs = max(abs(a - b) for a, b in zip(used, stated)) > FOV_TOLERANCE_DEG
        text = (f"field of view {used[0]:.1f} x {used[1]:.1f} deg, {source} (the calibration "
                f"says {stated[0]:.1f} x {stated[1]:.1f} deg)")
        if differs:
            text += (f"; they differ by more than {FOV_TOLERANCE_DEG:g} deg: people are placed "
                     f"with {source}, boxes scaled to the calibration's image")
        return text, differs

    def learn_background(self, frames: Sequence[np.ndarray]) -> None:
        """Frames of the empty room (the scene the unit watches, nobody in it)."""
        self.detector.learn_background(frames)

    def process(self, depth_mm: np.ndarray, stamp: float | None = None) -> list[Detection]:
        """The people in one frame captured at ``stamp`` (seconds; None: frames are taken
        1/30 s apart); ValueError naming the problem for a bad frame."""
        found = self.detector.detect(depth_mm, stamp)
        if self.roi_scale is None:
            return found
        return [replace(d, roi=tuple(float(v) for v in np.asarray(d.roi) * self.roi_scale))
                for d in found]


class SimDepthCamera:
    """A simulated unit's Kinect v1: the scenario's room, furniture and people, seen from the
    sensor's true pose (drawn from the scenario seed as the offline simulator draws it), with
    the unit's own noise stream.

    Parameters
    ----------
    scenario : the room, furniture, calibration error and seed.
    sensor : the unit's id.
    layout : the calibration the true pose is perturbed from (default: the scenario's).
    size : (width, height) captured, default the calibration's image.
    model : the depth errors.
    """

    def __init__(self, scenario: Scenario, sensor: str, layout: Layout | None = None,
                 size: Sequence[int] | None = None, model: KinectModel = KinectModel()):
        layout = layout or scenario.layout
        self.geometry = true_geometry(scenario, sensor, layout)
        self.intrinsics = Intrinsics.from_geometry(self.geometry, size)
        self.renderer = DepthRenderer(self.geometry, self.intrinsics,
                                      StaticScene.from_scenario(scenario), model,
                                      depth_rng(scenario, sensor, layout))

    def render(self, bodies: Sequence[BodyPose]) -> np.ndarray:
        """One (H, W) uint16 millimetre frame of these people."""
        return self.renderer.render(bodies)
