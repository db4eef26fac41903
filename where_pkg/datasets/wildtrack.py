"""Multi-camera datasets in the Wildtrack format (also MultiviewX): read as unit detections
with ground truth, and written from the simulator for fixtures.

A dataset folder holds::

    calibrations/intrinsic_zero/intr_<CAM>.xml   camera_matrix, distortion_coefficients
                                                 (MultiviewX: calibrations/intrinsic/)
    calibrations/extrinsic/extr_<CAM>.xml        rvec, tvec (world -> camera, OpenCV)
    annotations_positions/<frame>.json           [{personID, positionID,
                                                   views: [{viewNum, xmin, ymin, xmax, ymax}]}]

The XML files are OpenCV FileStorage, read here with ``xml.etree`` (no OpenCV): a value is
either an ``opencv-matrix`` element (``<rows> <cols> <dt> <data>``) or its numbers as plain
text (Wildtrack's extrinsics: ``<rvec>a b c</rvec>``). ``tvec`` is in the dataset's unit
(Wildtrack: centimetres, MultiviewX: metres); the floor grid of ``positionID`` is in metres
in both (:class:`FloorGrid`).

The cameras become the sensors of a layout (psn = the dataset's world in metres, z up) and
each annotated box a detection of its camera: the floor point under the box's bottom centre,
raised to torso height, with depth-like noise (:class:`DetectionNoise`). The annotated
floor points are the ground truth. These are camera annotations, not depth-sensor output:
the detections are body centres (each sensor's ``measurement`` says so) and their noise is
the model's, not the cameras'; the ``where`` rule is not told it, and learns it.
"""
from __future__ import annotations

import json
import logging
import math
import os
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from ..depth.camera import Intrinsics
from ..detections import Detection
from ..geometry import OPTICAL_TO_BODY, rpy_from_rotation
from ..config import ConfigError
from ..layout import Layout, layout_from_dict
from ..records import SimFrame, TruthPerson
from ..sensors import SENSOR_ID
from .errors import DatasetError

LOG = logging.getLogger(__name__)

#: Metres per unit of ``tvec``.
UNITS = {"mm": 0.001, "cm": 0.01, "m": 1.0}
#: Intrinsics folders, in order of preference (undistorted first).
INTRINSIC_DIRS = ("intrinsic_zero", "intrinsic")
EXTRINSIC_DIR = "extrinsic"
ANNOTATION_DIR = "annotations_positions"
#: 180 degrees about x: a z-down world turned z up (y flips with it, keeping it right-handed).
Z_FLIP = np.diag([1.0, -1.0, -1.0])
#: Distortion coefficients undistorted here: OpenCV's k1 k2 p1 p2 [k3 [k4 k5 k6]].
MAX_DISTORTION = 8
#: Fixed-point iterations of the undistortion (OpenCV's undistortPoints does 5 by default).
UNDISTORT_ITERATIONS = 20
#: Camera names safe as file names and layout / ROS names.
CAMERA_NAME = SENSOR_ID


@dataclass(frozen=True)
class FloorGrid:
    """The floor grid that ``positionID`` counts cells of, metres.

    X = x0 + step * (positionID mod width), Y = y0 + step * (positionID div width).
    """

    origin: tuple[float, float]
    step: float
    width: int

    def __post_init__(self):
        if not (self.step > 0 and math.isfinite(self.step)):
            raise ValueError(f"FloorGrid.step: must be a positive number of metres, "
                             f"got {self.step!r}")
        if isinstance(self.width, bool) or not isinstance(self.width, int) or self.width < 1:
            raise ValueError(f"FloorGrid.width: must be a whole number >= 1, got {self.width!r}")

    def point(self, position_id: int) -> tuple[float, float]:
        """The floor point (X, Y) of a cell, dataset world metres."""
        row, col = divmod(int(position_id), self.width)
        return (self.origin[0] + self.step * col, self.origin[1] + self.step * row)

    def position_id(self, x: float, y: float) -> int:
        """The cell nearest (x, y); ValueError if the point is off the grid."""
        col = int(round((x - self.origin[0]) / self.step))
        row = int(round((y - self.origin[1]) / self.step))
        if not (0 <= col < self.width and row >= 0):
            raise ValueError(f"floor point ({x:.3f}, {y:.3f}) is off the grid {self}")
        return col + row * self.width


#: Wildtrack: 480 x 1440 cells of 2.5 cm from (-3, -9) m.
WILDTRACK_GRID = FloorGrid((-3.0, -9.0), 0.025, 480)
#: MultiviewX: 1000 x 640 cells of 2.5 cm from (0, 0) m.
MULTIVIEWX_GRID = FloorGrid((0.0, 0.0), 0.025, 1000)


@dataclass(frozen=True)
class DetectionNoise:
    """How an annotated box becomes a depth-sensor-like detection.

    Attributes
    ----------
    torso_height : the floor point is raised this far along psn z, metres, so the fusion
        sees a torso centre as from a depth unit.
    depth : sigma along the camera ray is ``depth * z**2`` metres (z the optical depth);
        the Kinect-class model the simulator uses.
    lateral : sigma across the ray, metres.
    """

    torso_height: float = 1.0
    depth: float = 0.0015
    lateral: float = 0.03

    def __post_init__(self):
        for key in ("torso_height", "depth", "lateral"):
            value = getattr(self, key)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ValueError(f"DetectionNoise.{key}: must be a number >= 0, got {value!r}")


@dataclass(frozen=True, eq=False)
class Camera:
    """One camera's calibration as the files give it (OpenCV conventions).

    ``rotation`` and ``translation`` map world points to the camera frame, x_cam = R x + t,
    with ``translation`` already in metres; the camera frame (x right, y down, z forward)
    is the unit's optical frame.
    """

    name: str                  # CAM of the file names
    sensor: str                # its sensor id in the layout
    matrix: np.ndarray         # (3, 3) K
    distortion: np.ndarray     # (8,) k1 k2 p1 p2 k3 k4 k5 k6
    rotation: np.ndarray       # (3, 3) world -> camera
    translation: np.ndarray    # (3,) metres

    @property
    def centre(self) -> np.ndarray:
        """The camera centre in the world, metres: -R^T t."""
        return -self.rotation.T @ self.translation


@dataclass(frozen=True)
class Dataset:
    """A dataset read as the fusion sees it.

    ``frames`` carry the detections, the true people (``floor`` from ``positionID``) and
    whose each detection is; ``skipped`` counts the boxes that gave no detection (their
    bottom centre's ray misses the floor in front of the camera, the point is out of the
    depth range, or the box lies outside the image).
    """

    name: str
    layout: Layout
    frames: list[SimFrame]
    skipped: int = 0
    cameras: tuple[Camera, ...] = field(default=(), repr=False)


# -- reading ----------------------------------------------------------------------------------
def read_wildtrack(root: str | os.PathLike, *, unit: str = "cm", grid: FloorGrid = WILDTRACK_GRID,
                   noise: DetectionNoise = DetectionNoise(), seed: int = 0,
                   image_size: Sequence[int] = (1920, 1080),
                   cameras: Sequence[str] | None = None, rate: float = 2.0,
                   max_frames: int | None = None,
                   range_m: Sequence[float] = (0.5, 40.0)) -> Dataset:
    """Read a Wildtrack-format dataset as a layout and frames of detections with truth.

    Parameters
    ----------
    root : the dataset folder (holding ``calibrations/`` and ``annotations_positions/``).
    unit : unit of ``tvec``: "cm" (Wildtrack), "m" (MultiviewX) or "mm".
    grid : the ``positionID`` grid, metres (:data:`WILDTRACK_GRID`, :data:`MULTIVIEWX_GRID`).
    noise : how boxes become detections (:class:`DetectionNoise`); its rng is ``seed``.
    image_size : (width, height) of every camera's image, pixels; ROIs are clipped to it.
    cameras : the CAM names in ``viewNum`` order; default: those of the intrinsics folder,
        in natural order (CVLab1, CVLab2, ..., IDIAP1; C2 before C10).
    rate : annotated frames per second (Wildtrack and MultiviewX annotate at 2 Hz); the
        stamp of the i-th frame file (numerical order) is i / rate.
    max_frames : read only the first this many frame files.
    range_m : [near, far] optical depth of a usable detection, metres (the layout's range).

    Returns
    -------
    Dataset, its layout's sensors named after the cameras (see :func:`sensor_id`).

    Raises
    ------
    DatasetError naming the file and the problem; ValueError for a bad argument.

    Notes
    -----
    psn is the dataset's world in metres. If most cameras sit below z = 0 (a z-down world),
    it is turned 180 degrees about x, so z points up; the truth's floor points are turned
    with it (their y changes sign). The layout's pinhole has its principal point at the
    image centre, so ``SensorGeometry.project`` is off by (cx - w/2, cy - h/2) pixels for a
    camera whose K is not centred; the detections themselves use the files' K exactly.
    A true person's ``seen_by`` lists the cameras whose box gave a detection (as the
    simulator's truth lists the units that reported them). A box's bottom centre is taken
    as the floor point under the person; a box cut by the image's bottom edge puts it too
    near the camera.
    """
    unit_scale(unit)
    size = checked_image_size(image_size)
    near, far = _range(range_m)
    if not (isinstance(rate, (int, float)) and math.isfinite(rate) and rate > 0):
        raise ValueError(f"rate: must be a positive number of frames per second, got {rate!r}")
    if max_frames is not None and (isinstance(max_frames, bool) or not isinstance(max_frames, int)
                                   or max_frames < 1):
        raise ValueError(f"max_frames: must be a whole number >= 1 or None, got {max_frames!r}")
    root = Path(root)
    if not root.is_dir():
        raise DatasetError(f"{root}: no such dataset folder")
    cams = read_cameras(root, unit=unit, cameras=cameras)
    z_down = float(np.mean([c.centre[2] < 0.0 for c in cams])) > 0.5
    flip = Z_FLIP if z_down else np.eye(3)
    if z_down:
        LOG.info("%s: cameras below z = 0; world turned 180 degrees about x (z up)", root)
    layout = _layout(root, cams, flip, size, (near, far), noise)
    model = _FrameReader(cams, flip, grid, noise, size, (near, far), seed)
    files = annotation_files(root)
    if max_frames is not None:
        files = files[:max_frames]
    frames = [model.frame(path, index / float(rate)) for index, path in enumerate(files)]
    LOG.info("%s: %d frames, %d cameras, %d boxes skipped", root, len(frames), len(cams),
             model.skipped)
    return Dataset(root.resolve().name, layout, frames, model.skipped, tuple(cams))


def read_cameras(root: str | os.PathLike, *, unit: str = "cm",
                 cameras: Sequence[str] | None = None) -> list[Camera]:
    """The calibrated cameras of a dataset, in ``viewNum`` order (see :func:`read_wildtrack`);
    DatasetError naming the file for a missing or bad calibration file."""
    scale = unit_scale(unit)
    root = Path(root)
    calib = root / "calibrations"
    intr_dir = next((calib / d for d in INTRINSIC_DIRS if (calib / d).is_dir()), None)
    if intr_dir is None:
        raise DatasetError(f"{calib}: no intrinsics folder (need one of "
                           f"{[str(calib / d) for d in INTRINSIC_DIRS]})")
    extr_dir = calib / EXTRINSIC_DIR
    if not extr_dir.is_dir():
        raise DatasetError(f"{extr_dir}: no extrinsics folder")
    if cameras is None:
        names = sorted((p.name[len("intr_"):-len(".xml")] for p in intr_dir.glob("intr_*.xml")),
                       key=_natural_key)
        if not names:
            raise DatasetError(f"{intr_dir}: no intr_<CAM>.xml files")
    else:
        names = [str(c) for c in cameras]
        if not names or len(set(names)) != len(names):
            raise ValueError(f"cameras: need a list of different CAM names, got {cameras!r}")
    out, ids = [], {}
    for name in names:
        intr, extr = intr_dir / f"intr_{name}.xml", extr_dir / f"extr_{name}.xml"
        values = read_opencv_xml(intr, ("camera_matrix",), ("distortion_coefficients",))
        matrix = _shaped(values["camera_matrix"], (3, 3), intr, "camera_matrix")
        if (matrix[0, 0] <= 0 or matrix[1, 1] <= 0
                or not np.allclose(matrix[2], [0.0, 0.0, 1.0])):
            raise DatasetError(f"{intr}: camera_matrix: need [[fx, s, cx], [0, fy, cy], "
                               f"[0, 0, 1]] with fx, fy > 0, got {matrix.tolist()}")
        distortion = _distortion(values.get("distortion_coefficients"), intr)
        values = read_opencv_xml(extr, ("rvec", "tvec"))
        rvec = _shaped(values["rvec"], (3,), extr, "rvec")
        tvec = _shaped(values["tvec"], (3,), extr, "tvec")
        sid = sensor_id(name)
        if sid in ids:
            raise DatasetError(f"{intr}: camera {name!r} and {ids[sid]!r} both become sensor "
                               f"id {sid!r}")
        ids[sid] = name
        out.append(Camera(name, sid, matrix, distortion, rodrigues(rvec), tvec * scale))
    return out


def annotation_files(root: str | os.PathLike) -> list[Path]:
    """The frame files of ``annotations_positions/`` in numerical order of their names."""
    folder = Path(root) / ANNOTATION_DIR
    if not folder.is_dir():
        raise DatasetError(f"{folder}: no annotations folder")
    files = []
    for path in folder.glob("*.json"):
        if not path.stem.isdigit():
            raise DatasetError(f"{path}: frame file names must be numbers (e.g. 00000005.json)")
        files.append((int(path.stem), path))
    if not files:
        raise DatasetError(f"{folder}: no <frame>.json files")
    return [p for _, p in sorted(files)]


def sensor_id(name: str) -> str:
    """The layout sensor id of a camera: its name if that is a plain identifier (a letter,
    then letters, digits, _), else the name with other characters as ``_`` and a leading
    ``c`` if it does not start with a letter, so it also serves as a ROS name."""
    if CAMERA_NAME.fullmatch(name):
        return name
    clean = re.sub(r"[^A-Za-z0-9_]", "_", name)
    return clean if clean[:1].isalpha() else "c" + clean


class _FrameReader:
    """Turns frame files into SimFrames: boxes to detections, positions to truth."""

    def __init__(self, cams: Sequence[Camera], flip: np.ndarray, grid: FloorGrid,
                 noise: DetectionNoise, size: tuple[int, int], depth: tuple[float, float],
                 seed: int):
        self.cams, self.grid, self.noise, self.depth = list(cams), grid, noise, depth
        self.flip = flip
        self.size = np.array(size, dtype=float)
        # psn pose of each camera's optical frame: p_psn = F R^T p_cam + F C.
        self.rotation = np.stack([flip @ c.rotation.T for c in cams])
        self.centre = np.stack([flip @ c.centre for c in cams])
        self.rng = np.random.default_rng(seed)
        self.skipped = 0

    def frame(self, path: Path, stamp: float) -> SimFrame:
        records = _read_json_list(path)
        people, boxes = [], []           # boxes: (person index, camera index, box)
        ids = set()
        for i, rec in enumerate(records):
            where = f"{path}: [{i}]"
            if not isinstance(rec, dict):
                raise DatasetError(f"{where}: must be an object, got {rec!r}")
            pid = _integer(rec, "personID", where)
            pos = _integer(rec, "positionID", where)
            if pos < 0:
                raise DatasetError(f"{where}: positionID must be >= 0, got {pos}")
            if pid in ids:
                raise DatasetError(f"{where}: personID {pid} given twice in one frame")
            ids.add(pid)
            views = rec.get("views")
            if not isinstance(views, list):
                raise DatasetError(f"{where}: missing key 'views' (a list)" if views is None
                                   else f"{where}: views must be a list, got {views!r}")
            for j, view in enumerate(views):
                box = self._box(view, f"{where}.views[{j}]")
                if box is not None:
                    boxes.append((len(people), box[0], box[1]))
            x, y, _ = self.flip @ np.array([*self.grid.point(pos), 0.0])
            people.append((pid, float(x), float(y)))
        detections, owners = self._detections(people, boxes)
        seen: dict[int, list[str]] = {}
        for det, owner in zip(detections, owners):
            seen.setdefault(owner, []).append(det.sensor)
        h = float(self.noise.torso_height)
        truth = tuple(TruthPerson(f"h{pid}", (x, y, 0.0), (x, y, h), tuple(seen.get(k, ())))
                      for k, (pid, x, y) in enumerate(people))
        sources = {(d.sensor, d.name): f"h{people[k][0]}" for d, k in zip(detections, owners)}
        return SimFrame(stamp, truth, sources, tuple(detections))

    def _box(self, view: Any, where: str) -> tuple[int, np.ndarray] | None:
        """(camera index, box) of one view; None where the person is not visible (-1s)."""
        if not isinstance(view, dict):
            raise DatasetError(f"{where}: must be an object, got {view!r}")
        num = _integer(view, "viewNum", where)
        if not 0 <= num < len(self.cams):
            raise DatasetError(f"{where}: viewNum {num} out of range: {len(self.cams)} cameras "
                               f"({[c.name for c in self.cams]})")
        box = []
        for key in ("xmin", "ymin", "xmax", "ymax"):
            if key not in view:
                raise DatasetError(f"{where}: missing key '{key}'")
            value = view[key]
            if (isinstance(value, bool) or not isinstance(value, (int, float))
                    or not math.isfinite(value)):
                raise DatasetError(f"{where}.{key}: must be a number, got {value!r}")
            box.append(float(value))
        if all(v == -1 for v in box):
            return None
        return num, np.array(box)

    def _detections(self, people: list, boxes: list) -> tuple[list[Detection], list[int]]:
        if not boxes:
            return [], []
        owner = np.array([b[0] for b in boxes])
        cam = np.array([b[1] for b in boxes])
        box = np.array([b[2] for b in boxes])
        n = len(boxes)
        # The ray through the bottom centre, in each camera's optical frame (z = 1).
        ray = np.ones((n, 3))
        bottom = np.column_stack([0.5 * (box[:, 0] + box[:, 2]), box[:, 3]])
        for c in np.unique(cam):
            at = cam == c
            ray[at, :2] = undistort(bottom[at], self.cams[c].matrix, self.cams[c].distortion)
        rot, origin = self.rotation[cam], self.centre[cam]
        direction = np.einsum("nij,nj->ni", rot, ray)
        with np.errstate(divide="ignore", invalid="ignore"):
            s = -origin[:, 2] / direction[:, 2]
        ok = np.isfinite(s) & (s > 0.0)
        s = np.where(ok, s, 0.0)
        torso = origin + s[:, None] * direction
        torso[:, 2] += self.noise.torso_height
        optical = np.einsum("nji,nj->ni", rot, torso - origin)     # R_psn_opt^T (p - C)
        z = optical[:, 2]
        ok &= (z >= self.depth[0]) & (z <= self.depth[1])
        lo = np.clip(box[:, :2], 0.0, self.size)
        hi = np.clip(box[:, 2:], 0.0, self.size)
        ok &= np.all(hi > lo, axis=1)
        # Noise drawn for every box, so a box's draw does not depend on which are skipped.
        unit = optical / np.maximum(np.linalg.norm(optical, axis=1, keepdims=True), 1e-12)
        along = self.rng.normal(0.0, 1.0, n) * self.noise.depth * z ** 2
        across = self.rng.normal(0.0, self.noise.lateral, (n, 3))
        across -= np.sum(across * unit, axis=1, keepdims=True) * unit
        optical = optical + along[:, None] * unit + across
        self.skipped += int(n - ok.sum())
        detections, owners = [], []
        for k in np.flatnonzero(ok).tolist():
            pid = people[owner[k]][0]
            roi = (float(lo[k, 0]), float(lo[k, 1]), float(hi[k, 0] - lo[k, 0]),
                   float(hi[k, 1] - lo[k, 1]))
            detections.append(Detection(self.cams[cam[k]].sensor, f"p{pid}",
                                        tuple(float(v) for v in optical[k]), roi))
            owners.append(int(owner[k]))
        return detections, owners


def _layout(root: Path, cams: Sequence[Camera], flip: np.ndarray, size: tuple[int, int],
            depth: tuple[float, float], noise: DetectionNoise) -> Layout:
    sensors = {}
    for cam in cams:
        k = cam.matrix
        optical_to_psn = flip @ cam.rotation.T
        fov = Intrinsics(size[0], size[1], float(k[0, 0]), float(k[1, 1]), float(k[0, 2]),
                         float(k[1, 2])).fov
        off = (float(k[0, 2]) - size[0] / 2.0, float(k[1, 2]) - size[1] / 2.0)
        if max(abs(off[0]) / size[0], abs(off[1]) / size[1]) > 0.01:
            LOG.info("%s: principal point %.0f px, %.0f px off the image centre; the layout's "
                     "pinhole is centred", cam.name, *off)
        sensors[cam.sensor] = {
            "position": [float(v) for v in flip @ cam.centre],
            "orientation": list(rpy_from_rotation(optical_to_psn @ OPTICAL_TO_BODY.T)),
            "fov": [float(v) for v in fov], "range": [float(v) for v in depth],
            "image_size": [int(size[0]), int(size[1])],
            # A box's foot point lies under the body centre.
            "measurement": {"point": "centre"}}
    fusion = {"method": "where"}
    try:
        return layout_from_dict({"sensors": sensors, "fusion": fusion},
                                source=f"{root}/calibrations")
    except ConfigError as err:
        raise DatasetError(str(err)) from err


# -- geometry -----------------------------------------------------------------------------------
def rodrigues(rvec: Sequence[float]) -> np.ndarray:
    """The rotation matrix of a rotation vector (axis times angle, radians), as cv2.Rodrigues."""
    r = np.asarray(rvec, dtype=float).reshape(3)
    theta = float(np.linalg.norm(r))
    if theta < 1e-12:
        return np.eye(3)
    k = r / theta
    skew = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + math.sin(theta) * skew + (1.0 - math.cos(theta)) * (skew @ skew)


def rotation_vector(rot: np.ndarray) -> np.ndarray:
    """The rotation vector of a rotation matrix (the inverse of :func:`rodrigues`)."""
    rot = np.asarray(rot, dtype=float)
    cos = float(np.clip((np.trace(rot) - 1.0) / 2.0, -1.0, 1.0))
    axis = np.array([rot[2, 1] - rot[1, 2], rot[0, 2] - rot[2, 0], rot[1, 0] - rot[0, 1]])
    # The angle from its sine and cosine: acos alone loses half the digits near a half turn
    # (1e-8 rad for the last bit of the trace, which differs between BLAS builds).
    theta = math.atan2(float(np.linalg.norm(axis)) / 2.0, cos)
    if theta < 1e-9:
        return axis / 2.0
    if cos >= 0.0:
        return axis / (2.0 * math.sin(theta)) * theta
    # Beyond a quarter turn the skew part shrinks (to nothing at a half turn, and its
    # rounding turns the axis); the symmetric part is cos I + (1 - cos) k k^T: the axis is
    # its longest column, the sign from the skew part while there is one.
    outer = ((rot + rot.T) / 2.0 - cos * np.eye(3)) / (1.0 - cos)
    i = int(np.argmax(np.diag(outer)))
    k = outer[:, i]
    if float(k @ axis) < 0.0:
        k = -k
    return k / np.linalg.norm(k) * theta


def distort(points: np.ndarray, coefficients: np.ndarray) -> np.ndarray:
    """OpenCV's lens model on normalised image points (n, 2): k1 k2 p1 p2 k3 k4 k5 k6."""
    k1, k2, p1, p2, k3, k4, k5, k6 = np.asarray(coefficients, dtype=float)
    x, y = points[:, 0], points[:, 1]
    r2 = x * x + y * y
    radial = (1 + r2 * (k1 + r2 * (k2 + r2 * k3))) / (1 + r2 * (k4 + r2 * (k5 + r2 * k6)))
    return np.column_stack([x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x),
                            y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y])


def undistort(pixels: np.ndarray, matrix: np.ndarray, coefficients: np.ndarray) -> np.ndarray:
    """Normalised undistorted points (n, 2) (x/z, y/z in the camera frame) of pixels (n, 2)."""
    pixels = np.asarray(pixels, dtype=float).reshape(-1, 2)
    k = np.asarray(matrix, dtype=float)
    y = (pixels[:, 1] - k[1, 2]) / k[1, 1]
    x = (pixels[:, 0] - k[0, 2] - k[0, 1] * y) / k[0, 0]
    seen = np.column_stack([x, y])
    if not np.any(coefficients):
        return seen
    point = seen.copy()
    for _ in range(UNDISTORT_ITERATIONS):
        point += seen - distort(point, coefficients)
    return point


# -- OpenCV FileStorage XML ------------------------------------------------------------------
def read_opencv_xml(path: Path, required: Sequence[str],
                    optional: Sequence[str] = ()) -> dict[str, np.ndarray]:
    """The named values of an OpenCV FileStorage XML file as float arrays (a matrix keeps
    its rows x cols shape, plain text is flat); DatasetError naming the file and the key."""
    if not path.is_file():
        raise DatasetError(f"{path}: missing calibration file")
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as err:
        raise DatasetError(f"{path}: not valid XML: {err}") from err
    except OSError as err:
        raise DatasetError(f"{path}: cannot read: {err.strerror}") from err
    out = {}
    for key in (*required, *optional):
        node = root.find(key)
        if node is None:
            if key in required:
                raise DatasetError(f"{path}: missing '{key}'")
            continue
        out[key] = _xml_value(node, f"{path}: {key}")
    return out


def _xml_value(node: ET.Element, where: str) -> np.ndarray:
    data = node.find("data")
    if data is None:
        return _xml_numbers(node.text, where)
    shape = []
    for key in ("rows", "cols"):
        child = node.find(key)
        text = (child.text or "").strip() if child is not None else ""
        if not text.isdigit():
            raise DatasetError(f"{where}: opencv-matrix needs a whole <{key}>, got "
                               f"{None if child is None else child.text!r}")
        shape.append(int(text))
    values = _xml_numbers(data.text, where)
    if values.size != shape[0] * shape[1]:
        raise DatasetError(f"{where}: {shape[0]}x{shape[1]} matrix with {values.size} numbers")
    return values.reshape(shape)


def _xml_numbers(text: str | None, where: str) -> np.ndarray:
    words = (text or "").split()
    if not words:
        raise DatasetError(f"{where}: no numbers")
    try:
        values = np.array([float(w) for w in words])
    except ValueError as err:
        raise DatasetError(f"{where}: not a list of numbers: {(text or '').strip()!r}") from err
    if not np.all(np.isfinite(values)):
        raise DatasetError(f"{where}: numbers must be finite, got {values.tolist()}")
    return values


def _shaped(values: np.ndarray, shape: tuple[int, ...], path: Path, key: str) -> np.ndarray:
    """``values`` as ``shape``; a vector may come as a row or a column."""
    if values.size != int(np.prod(shape)) or (len(shape) == 2 and values.shape != shape):
        raise DatasetError(f"{path}: {key}: need shape {'x'.join(map(str, shape))}, got "
                           f"{'x'.join(map(str, values.shape))}")
    return values.reshape(shape)


def _distortion(values: np.ndarray | None, path: Path) -> np.ndarray:
    out = np.zeros(MAX_DISTORTION)
    if values is None:
        return out
    flat = values.reshape(-1)
    if flat.size not in (4, 5, 8, 12, 14) or np.any(flat[MAX_DISTORTION:]):
        raise DatasetError(f"{path}: distortion_coefficients: need 4, 5 or 8 numbers (k1 k2 p1 "
                           f"p2 [k3 [k4 k5 k6]]; thin-prism and tilt terms must be 0), got "
                           f"{flat.tolist()}")
    out[:min(flat.size, MAX_DISTORTION)] = flat[:MAX_DISTORTION]
    return out


# -- JSON -----------------------------------------------------------------------------------
def _read_json_list(path: Path) -> list:
    try:
        with open(path, encoding="utf-8") as handle:
            data = json.load(handle)
    except OSError as err:
        raise DatasetError(f"{path}: cannot read: {err.strerror}") from err
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise DatasetError(f"{path}: not valid JSON: {err}") from err
    if not isinstance(data, list):
        raise DatasetError(f"{path}: must be a list of people, got {type(data).__name__}")
    return data


def _integer(record: dict, key: str, where: str) -> int:
    if key not in record:
        raise DatasetError(f"{where}: missing key '{key}'")
    value = record[key]
    if (isinstance(value, bool) or not isinstance(value, (int, float))
            or not float(value).is_integer()):
        raise DatasetError(f"{where}: {key} must be a whole number, got {value!r}")
    return int(value)


# -- arguments ------------------------------------------------------------------------------
def unit_scale(unit: str) -> float:
    if unit not in UNITS:
        raise ValueError(f"unit: must be one of {sorted(UNITS)}, got {unit!r}")
    return UNITS[unit]


def checked_image_size(size: Sequence[int]) -> tuple[int, int]:
    if (len(size) != 2 or not all(isinstance(s, (int, np.integer)) and not isinstance(s, bool)
                                  and s >= 1 for s in size)):
        raise ValueError(f"image_size: need (width, height) in whole pixels >= 1, got {size!r}")
    return int(size[0]), int(size[1])


def _range(range_m: Sequence[float]) -> tuple[float, float]:
    if (len(range_m) != 2 or not all(isinstance(v, (int, float)) and math.isfinite(v)
                                     for v in range_m)
            or not 0.0 <= range_m[0] < range_m[1]):
        raise ValueError(f"range_m: need [near, far] metres with 0 <= near < far, "
                         f"got {range_m!r}")
    return float(range_m[0]), float(range_m[1])


def _natural_key(name: str) -> list:
    """Sort key that orders the digit runs of a name as numbers (C2 before C10)."""
    return [int(part) if part.isdigit() else part for part in re.split(r"(\d+)", name)]
