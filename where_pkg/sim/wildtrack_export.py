"""Simulated runs written as Wildtrack-format datasets (test fixtures, examples): the
simulator's side of the format that ``where_pkg.datasets.wildtrack`` reads, so that the
importers do not depend on the simulator."""
from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Sequence

import numpy as np

from ..datasets.wildtrack import (ANNOTATION_DIR, CAMERA_NAME, EXTRINSIC_DIR, INTRINSIC_DIRS,
                                  WILDTRACK_GRID, FloorGrid, checked_image_size,
                                  rotation_vector, unit_scale)
from ..depth.camera import Intrinsics
from ..geometry import SensorGeometry
from ..records import SimFrame
from . import Simulation
from .observe import ObservationModel, Observer
from .scenario import Scenario
from .single import World

#: Cylinder of a person when the simulator does not say, metres (radius, height).
DEFAULT_BODY = (0.25, 1.75)


def write_wildtrack(root: str | os.PathLike, scenario: Scenario, *, unit: str = "m",
                    grid: FloorGrid = WILDTRACK_GRID, image_size: Sequence[int] = (1920, 1080),
                    frames: int | None = None) -> list[SimFrame]:
    """Write a simulated run as a Wildtrack-format dataset (test fixtures, examples).

    Each sensor of the scenario's layout becomes a camera named after its id: K from its
    fov and ``image_size`` (principal point at the centre, no distortion), R and t from its
    calibrated pose, psn being the world (z up). Each frame's people are snapped to the
    ``grid`` (positionID); a person gets a box in the cameras that saw them in the
    simulation (``seen_by``), else -1s. The box is the simulator's body box through the
    sensor's *true* pose (a scenario's calibration error thus stays in the files): as wide
    as a standing cylinder of the person's radius, from the top of the head to the floor,
    its middle over the floor point under the person, so that its bottom centre is where
    they stand (the convention :func:`read_wildtrack` reads). It is not clipped to the
    image.

    Parameters
    ----------
    root : the folder to write (created; existing files of the same names are replaced).
    scenario : the simulation to run.
    unit : unit of ``tvec`` in the files ("m", "cm" or "mm").
    grid : the positionID grid; every person must stand on it.
    image_size : (width, height) of every camera's image, pixels.
    frames : write only the first this many frames (default: the whole run).

    Returns
    -------
    The simulated frames written (with the unsnapped truth).

    Raises
    ------
    ValueError if a sensor id cannot be a file name or a person stands off the grid.
    """
    scale = unit_scale(unit)
    size = checked_image_size(image_size)
    if frames is not None and (isinstance(frames, bool) or not isinstance(frames, int)
                               or frames < 1):
        raise ValueError(f"frames: must be a whole number >= 1 or None, got {frames!r}")
    root = Path(root)
    layout = scenario.layout
    for sid in layout.sensor_ids:
        if not CAMERA_NAME.fullmatch(sid):
            raise ValueError(f"sensor id {sid!r}: cannot be a camera file name (need a letter, "
                             f"then letters, digits or _)")
    intr_dir = root / "calibrations" / INTRINSIC_DIRS[0]
    extr_dir = root / "calibrations" / EXTRINSIC_DIR
    notes = root / ANNOTATION_DIR
    for folder in (intr_dir, extr_dir, notes):
        folder.mkdir(parents=True, exist_ok=True)
    for sid, geo in zip(layout.sensor_ids, layout.geometries):
        k = Intrinsics.from_fov(geo.fov, size)
        matrix = np.array([[k.fx, 0.0, k.cx], [0.0, k.fy, k.cy], [0.0, 0.0, 1.0]])
        rotation = geo.optical_to_psn.T
        translation = -rotation @ geo.position / scale
        (intr_dir / f"intr_{sid}.xml").write_text(_intrinsics_xml(matrix), encoding="utf-8")
        (extr_dir / f"extr_{sid}.xml").write_text(_extrinsics_xml(rotation_vector(rotation),
                                                                  translation),
                                                  encoding="utf-8")
    sim = Simulation(scenario)
    true = [sim.true_geometries[sid] for sid in layout.sensor_ids]
    observer = Observer({sid: SensorGeometry(g.position, g.orientation, g.fov, g.depth_range,
                                             size) for sid, g in zip(layout.sensor_ids, true)},
                        ObservationModel(), np.random.default_rng(0), np.random.default_rng(0))
    world = World(scenario)
    body = dict(zip(world.ids, zip(world.crowd.radius.tolist(), world.crowd.height.tolist())))
    written = []
    for index, frame in enumerate(sim.frames()):
        if frames is not None and index >= frames:
            break
        written.append(frame)
        records = _annotations(frame, body, observer, layout.sensor_ids, grid, index)
        (notes / f"{index:08d}.json").write_text(json.dumps(records), encoding="utf-8")
    return written


def _annotations(frame: SimFrame, body: dict, observer: Observer, sensor_ids: Sequence[str],
                 grid: FloorGrid, index: int) -> list[dict]:
    """One frame's annotation records: positionID and the box in every view."""
    if not frame.people:
        return []
    torso = np.array([p.torso for p in frame.people])
    floor = np.array([p.floor for p in frame.people])
    radius, height = (np.array([body.get(p.id, DEFAULT_BODY)[i] for p in frame.people])
                      for i in (0, 1))
    boxes = observer.views(torso, radius, height, torso[:, 2]).box    # (S, n, 4)
    # The box's width is the body's; its middle goes over the feet, which a tilted camera
    # sees to the side of the torso for someone off its centre line.
    half = (boxes[..., 2] - boxes[..., 0]) / 2.0
    feet = np.stack([g.project(g.to_optical(floor))[:, 0] for g in observer.geometries])
    boxes[..., 0], boxes[..., 2] = feet - half, feet + half
    records = []
    for i, person in enumerate(frame.people):
        try:
            pos = grid.position_id(person.floor[0], person.floor[1])
        except ValueError as err:
            raise ValueError(f"frame {index}, person {person.id}: {err}") from err
        views = []
        for s, sid in enumerate(sensor_ids):
            if sid in person.seen_by:
                x0, y0, x1, y1 = (int(round(v)) for v in boxes[s, i])
            else:
                x0 = y0 = x1 = y1 = -1
            views.append({"viewNum": s, "xmin": x0, "ymin": y0, "xmax": x1, "ymax": y1})
        records.append({"personID": i + 1, "positionID": pos, "views": views})
    return records


def _numbers_text(values: np.ndarray) -> str:
    return " ".join(f"{float(v):.17g}" for v in np.asarray(values).reshape(-1))


def _intrinsics_xml(matrix: np.ndarray) -> str:
    """The intrinsics file as OpenCV writes it: opencv-matrix elements."""
    def element(key: str, values: np.ndarray) -> str:
        rows, cols = values.shape
        return (f'<{key} type_id="opencv-matrix">\n  <rows>{rows}</rows>\n  <cols>{cols}</cols>'
                f'\n  <dt>d</dt>\n  <data>\n    {_numbers_text(values)}</data></{key}>\n')
    return ('<?xml version="1.0"?>\n<opencv_storage>\n' + element("camera_matrix", matrix)
            + element("distortion_coefficients", np.zeros((1, 5))) + "</opencv_storage>\n")


def _extrinsics_xml(rvec: np.ndarray, tvec: np.ndarray) -> str:
    """The extrinsics file as Wildtrack's: plain lists of numbers."""
    return (f'<?xml version="1.0"?>\n<opencv_storage>\n<rvec>{_numbers_text(rvec)}</rvec>\n'
            f"<tvec>{_numbers_text(tvec)}</tvec>\n</opencv_storage>\n")
