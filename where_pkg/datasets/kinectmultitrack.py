"""KinectMultiTrack skeleton logs (two Kinect v2, one or two people) as fusion frames with counts.

What the logs hold (checked on every file in ``shared/data/kinectmultitrack``; the meaning of
the calibration columns also read from the original tracker's logger):

- One row per skeleton per tracker tick. ``Tracker_Time`` is UTC milliseconds since
  0001-01-01 (.NET ticks / 10^4), one value per tick, ~35 ms apart, with 4-30 s gaps between
  scenarios (one file holds several ``Scenario_Id``). Every tick holds the rows of both
  sensors (the tracker's whole current state), so a frame is one ``Tracker_Time``; 1-12 % of
  rows repeat a sensor's previous body frame (same ``Skeleton_Time``, 100 ns units).
- ``Skeleton_Id`` is not a body id: it is the skeleton's slot in the tracker's person, 0 for
  the reference skeleton whose sensor's camera space every joint is written in, 1 for the
  other. Each file has one reference sensor (all its rows 0). Within a sensor the bodies are
  told apart only by ``Person_Id`` (fixed at calibration), so detections are named
  ``s<Skeleton_Id>p<Person_Id>``; Person_Id is never used as the truth.
- ``Skeleton_Init_Angle`` (radians) is atan2(dz, dx) of the shoulder line in the skeleton's
  own camera space at calibration; ``Skeleton_Init_Dist`` the z (m) of its mean joint then.
  The tracker mapped the other sensor's joints into the reference camera space by a turn of
  d = angle_other - angle_ref about the vertical and the shift that makes the calibration
  centres coincide: that turn and shift *are* the other sensor's pose here. |d| is 3 deg for
  ``Kinect_Config`` 0 (nominal 0), 34-49 deg for 1 (45), 69 deg for 2 (90); with two people
  each has its own calibration, disagreeing by up to 9 deg.
- Missing joints: no -9999 in the data, but the reference sensor writes lost joints as exact
  (0, 0, 0); the other sensor's lost joints, mapped by the tracker, all land on one point,
  its own origin: where a row has such coinciding joints, the other sensor's position is
  known exactly (two-person files). Otherwise it is bounded from the data: the sensor lies on
  the line where the calibration centre is Init_Dist ahead of it, and every one of its spine
  joints must be inside its 70.6 deg view; the middle of that interval is taken (half-width
  0.4-1.0 m; on the two-person files the middle is 1-43 cm from the exact point). The fused
  psn positions do not depend on this estimate (optical points are made with the same pose
  that takes them back), only ROIs, view tests and angles do.
- Camera space: x to the sensor's left, y up, z forward (a person facing the sensor has the
  right shoulder at larger x in 99.4-100 % of rows; median foot joint at y = -0.87 .. -1.01
  with ``Kinect_Height`` 100, which is therefore cm). ``Kinect_Tilt_Angle`` is 0 everywhere
  (read as degrees down); the floor under the feet slopes by up to 3.4 deg all the same.
- True count: 1 person in ``Experiments_1_2_3_6``, 2 in ``Experiments_4``. Two-person files
  have 7-38 ticks (in runs of 3-24) where one person is hidden from both sensors (the
  README's "about 15 ticks", but mid-file, not at the start; both people show from the first
  tick): the frame's true count is the number of people the sensors show (see
  :func:`visible_count`), at most the protocol's.
"""
from __future__ import annotations

import csv
import logging
import math
import os
from dataclasses import dataclass, replace
from typing import Iterable, Sequence

import numpy as np
from scipy.optimize import linear_sum_assignment

from ..detections import Detection, Frame
from ..fusion import Fuser
from ..geometry import OPTICAL_TO_BODY, SensorGeometry, rpy_from_rotation
from ..layout import Layout, layout_from_dict
from ..sensors import FACING, PARALLEL, PARALLEL_MAX_HEADING_DIFF_DEG
from .errors import DatasetError

LOG = logging.getLogger(__name__)

#: The 25 Kinect v2 joints in the order of the log's columns.
JOINTS = ("AnkleLeft", "AnkleRight", "ElbowLeft", "ElbowRight", "FootLeft", "FootRight",
          "HandLeft", "HandRight", "HandTipLeft", "HandTipRight", "Head", "HipLeft", "HipRight",
          "KneeLeft", "KneeRight", "Neck", "ShoulderLeft", "ShoulderRight", "SpineBase",
          "SpineMid", "SpineShoulder", "ThumbLeft", "ThumbRight", "WristLeft", "WristRight")
#: Detection joint names: the project's (where_pkg.sim.body) where one matches, else snake case.
JOINT_NAMES = {"Head": "head", "Neck": "neck", "SpineMid": "torso", "SpineBase": "pelvis",
               "SpineShoulder": "spine_shoulder",
               **{f"{kinect}{side}": f"{side.lower()}_{ours}" for side in ("Left", "Right")
                  for kinect, ours in (("Shoulder", "shoulder"), ("Elbow", "elbow"),
                                       ("Wrist", "wrist"), ("Hand", "hand"),
                                       ("HandTip", "hand_tip"), ("Thumb", "thumb"),
                                       ("Hip", "hip"), ("Knee", "knee"), ("Ankle", "ankle"),
                                       ("Foot", "foot"))}}
#: Columns before the joints; the integer ones, and the sensor's IP (text).
META = ("Study_Id", "Kinect_Config", "Scenario_Id", "Tracker_Time", "Person_Id", "Skeleton_Id",
        "Skeleton_Time", "Skeleton_Init_Angle", "Skeleton_Init_Dist", "Kinect_Id",
        "Kinect_Tilt_Angle", "Kinect_Height")
INTEGER = ("Study_Id", "Kinect_Config", "Scenario_Id", "Tracker_Time", "Person_Id",
           "Skeleton_Id", "Skeleton_Time")
NUMERIC = tuple(c for c in META if c != "Kinect_Id") + tuple(
    f"{j}_{a}" for j in JOINTS for a in "XYZ")
#: The log's mark of a joint it did not have.
MISSING = -9999.0

#: Kinect v2 depth camera: field of view (deg), image (px), body-tracking range (m).
FOV = (70.6, 60.0)
IMAGE_SIZE = (512, 424)
DEPTH_RANGE = (0.5, 4.5)
#: Nominal turn of the second sensor per Kinect_Config (0 parallel, 1/3 45 deg right/left,
#: 2/4 90 deg right/left, as the original tracker numbers them).
NOMINAL_TURN = {0: 0.0, 1: 45.0, 2: 90.0, 3: 45.0, 4: 90.0}
#: How far the turn from the init angles may be from the nominal one before the file is
#: refused: the data's own spread (shoulder lines of people facing 45-90 deg away) is 21 deg.
TURN_TOLERANCE_DEG = 30.0
#: Spine joints, which must be in a sensor's image for it to track the body at all.
SPINE = ("SpineBase", "SpineMid", "SpineShoulder")
#: Fraction of spine joints the view bound may leave outside (joint noise, inferred joints).
VIEW_TRIM = 0.01
#: Fewer of a sensor's torso detections than this inside its estimated view: pose refused.
MIN_IN_VIEW = 0.9
#: Spread (1 sigma, m) of one sensor's origin between the calibrations of two people: their
#: mapped origins differ by 0.19-0.30 m in the data.
PERSON_SPREAD_M = 0.15
#: Torsos of two different people are never this close (m); the same person seen by both
#: sensors agrees to 2-14 cm in the data.
SAME_PERSON_M = 0.3
#: Joints of one row closer than this (m) are one point: the other sensor's mapped origin.
COINCIDENT_M = 1e-6
#: .NET's 0001-01-01 to the Unix epoch, milliseconds.
DOTNET_TO_UNIX_MS = 62135596800000
#: Folder whose studies had two people (per the data's README); others had one.
TWO_PERSON_FOLDER = "Experiments_4"


@dataclass(frozen=True)
class PoseEstimate:
    """How one sensor's pose was obtained, and how sure it is.

    ``method``: ``reference`` (the frame the joints are in), ``origin`` (the other sensor's
    mapped origin seen in the data, exact for that person's calibration), ``view`` (bounded
    by its field of view; ``view_halfwidth`` is the half-width of the feasible interval, m)
    or ``origin+view`` with two people. ``yaw_spread`` / ``position_spread``: largest
    difference of one person's calibration from the mean (deg, m). ``in_view``: fraction of
    the sensor's torso detections inside its estimated horizontal view.
    """

    sensor: str
    method: str
    position: tuple[float, float, float]
    orientation: tuple[float, float, float]
    nominal_turn: float = 0.0
    yaw_spread: float = 0.0
    position_spread: float = 0.0
    view_halfwidth: float = 0.0
    in_view: float = 1.0


@dataclass(frozen=True)
class Study:
    """One log file as fusion input: a layout, frames, and each frame's true count.

    ``frames[i]`` holds one tick's detections (stamp: Unix seconds), ``true_counts[i]`` its
    true number of people, ``frame_scenarios[i]`` its Scenario_Id. ``skipped`` counts rows
    dropped for a missing or implausible torso; ``inferred`` the frames whose true count was
    settled by geometry (see :func:`visible_count`). ``sensors`` maps ids (``k1``, ``k2``
    by first appearance) to IP addresses; ``reference`` is the sensor whose camera space the
    joints are logged in (at the psn origin); ``poses`` says how each pose was estimated.
    """

    name: str
    path: str
    study_id: int
    config: int
    scenarios: tuple[int, ...]
    layout: Layout
    frames: list[Frame]
    true_counts: list[int]
    frame_scenarios: list[int]
    skipped: int
    protocol_count: int
    sensors: dict[str, str]
    reference: str
    poses: dict[str, PoseEstimate]
    inferred: int = 0

    def only(self, scenario: int) -> "Study":
        """The same study restricted to one scenario's frames."""
        keep = [i for i, s in enumerate(self.frame_scenarios) if s == scenario]
        if not keep:
            raise ValueError(f"{self.path}: no frames of scenario {scenario} "
                             f"(scenarios: {list(self.scenarios)})")
        return replace(self, scenarios=(scenario,), frames=[self.frames[i] for i in keep],
                       true_counts=[self.true_counts[i] for i in keep],
                       frame_scenarios=[scenario] * len(keep))


@dataclass(frozen=True)
class CountScore:
    """How one method counted people over a study's frames."""

    frames: int
    exact: float          # fraction of frames with the true count
    mae: float            # mean |fused count - true count|
    mean_count: float     # mean fused count
    mean_true: float      # mean true count
    over: int             # frames with more people than the truth
    under: int            # frames with fewer

    def to_dict(self) -> dict:
        return {"frames": self.frames, "exact": self.exact, "mae": self.mae,
                "mean_count": self.mean_count, "mean_true": self.mean_true,
                "over": self.over, "under": self.under}


# -- reading ---------------------------------------------------------------------------------
@dataclass
class _Table:
    """The parsed rows of one file, as arrays."""

    path: str
    lines: np.ndarray          # (n,) line number of each row in the file
    values: dict[str, np.ndarray]
    ips: list[str]
    joints: np.ndarray         # (n, 25, 3) Kinect camera space of the reference, NaN = missing


def _read_table(path: str) -> _Table:
    """Parse a log; DatasetError naming the file, line and column of the first problem."""
    try:
        with open(path, newline="", encoding="utf-8") as handle:
            reader = csv.reader(handle, skipinitialspace=True)
            header = next(reader, None)
            if header is None:
                raise DatasetError(f"{path}: empty file (no header row)")
            header = [h.strip() for h in header]
            missing = [c for c in META + NUMERIC if c not in header]
            if missing:
                raise DatasetError(f"{path}, line 1: missing column(s) {missing[:6]}"
                                   f"{' ...' if len(missing) > 6 else ''}")
            rows, lines = [], []
            for row in reader:
                if not row or all(not v.strip() for v in row):
                    continue
                if len(row) != len(header):
                    raise DatasetError(f"{path}, line {reader.line_num}: {len(row)} fields, "
                                       f"the header has {len(header)}")
                rows.append(row)
                lines.append(reader.line_num)
    except OSError as err:
        raise DatasetError(f"{path}: cannot read: {err.strerror}") from err
    except UnicodeDecodeError as err:
        raise DatasetError(f"{path}: not a text (UTF-8) file: {err}") from err
    except csv.Error as err:
        raise DatasetError(f"{path}: not valid CSV: {err}") from err
    if not rows:
        raise DatasetError(f"{path}: no data rows after the header")
    column = {name: i for i, name in enumerate(header)}
    text = np.array(rows, dtype=object)
    values = {}
    for name in NUMERIC:
        cells = text[:, column[name]]
        try:
            numbers = np.array([float(v) for v in cells])
        except ValueError:
            numbers = None
        bad = (np.flatnonzero(~np.isfinite(numbers)) if numbers is not None else
               [i for i, v in enumerate(cells) if not _is_number(v)])
        if len(bad):
            raise DatasetError(f"{path}, line {lines[bad[0]]}: column {name}: not a finite "
                               f"number: {cells[bad[0]]!r}")
        if name in INTEGER:
            frac = np.flatnonzero(numbers != np.round(numbers))
            if len(frac):
                raise DatasetError(f"{path}, line {lines[frac[0]]}: column {name}: not a whole "
                                   f"number: {cells[frac[0]]!r}")
            numbers = numbers.astype(np.int64)
        values[name] = numbers
    ips = [v.strip() for v in text[:, column["Kinect_Id"]]]
    empty = [i for i, v in enumerate(ips) if not v]
    if empty:
        raise DatasetError(f"{path}, line {lines[empty[0]]}: column Kinect_Id is empty")
    joints = np.stack([np.stack([values[f"{j}_{a}"] for a in "XYZ"], axis=-1) for j in JOINTS],
                      axis=1)
    lost = (joints == MISSING).any(axis=2) | (joints == 0.0).all(axis=2)
    joints[lost] = np.nan
    return _Table(path, np.asarray(lines), values, ips, joints)


def _is_number(value: str) -> bool:
    try:
        return math.isfinite(float(value))
    except ValueError:
        return False


def _constant(table: _Table, name: str, rows: np.ndarray | slice = slice(None),
              what: str = "the file") -> float:
    """The single value of a column over ``rows``; DatasetError naming the first other."""
    column = table.values[name][rows]
    lines = table.lines[rows]
    other = np.flatnonzero(column != column[0])
    if len(other):
        raise DatasetError(f"{table.path}, line {lines[other[0]]}: column {name} changes "
                           f"within {what} ({column[0]} then {column[other[0]]}); one value "
                           f"is needed")
    return column[0]


# -- geometry --------------------------------------------------------------------------------
def _camera_to_optical(points: np.ndarray) -> np.ndarray:
    """Kinect camera space (x left, y up, z forward) to optical (x right, y down, z forward)."""
    return points * np.array([-1.0, -1.0, 1.0])


def _turn(delta: float) -> np.ndarray:
    """The tracker's turn (about camera y) from the other sensor's optical frame into the
    reference's: camera x' = x cos d + z sin d, z' = -x sin d + z cos d."""
    c, s = math.cos(delta), math.sin(delta)
    return np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]])


@dataclass
class _Calibration:
    """One person's calibration of one non-reference sensor, in reference camera space."""

    delta: float               # turn, radians
    position: np.ndarray       # the sensor's origin (3,), camera space of the reference
    exact: bool                # from its mapped origin seen in the data
    halfwidth: float           # half-width of the view interval (m), 0 when exact


def _calibration(table: _Table, ref: np.ndarray, own: np.ndarray, person: int,
                 sensor_height: float, ref_height: float, what: str) -> _Calibration:
    """The pose a person's calibration gives a non-reference sensor (rows ``own``), from the
    reference skeleton's rows ``ref`` of the same person.

    The tracker made the calibration centres coincide: centre_ref = s + T(d) centre_own,
    with centre_own = (x, y, Init_Dist) unknown but for its z, so s lies on a line along
    the sensor's own x axis. Where the sensor's lost joints show its mapped origin, s is
    that point; otherwise x is bounded by keeping the sensor's spine joints in its view.
    """
    v = table.values
    ref = ref[np.argsort(v["Tracker_Time"][ref], kind="stable")]
    delta = float(v["Skeleton_Init_Angle"][own][0] - v["Skeleton_Init_Angle"][ref][0])
    turn = _turn(delta)
    # Camera-space unit axes of the sensor (x left, z forward), in reference camera space.
    left = np.array([turn[0, 0], 0.0, -turn[2, 0]])
    forward = np.array([-turn[0, 2], 0.0, turn[2, 2]])
    start = table.joints[ref][:5].reshape(-1, 3)
    start = start[np.isfinite(start).all(axis=1)]
    if not len(start):
        raise DatasetError(f"{table.path}: {what}: the reference skeleton of person {person} "
                           f"has no joints in its first rows; its calibration centre is unknown")
    centre = start.mean(axis=0)
    centre[2] = v["Skeleton_Init_Dist"][ref][0]
    line = centre - v["Skeleton_Init_Dist"][own][0] * forward
    line[1] = sensor_height - ref_height      # camera y is up: both on one floor, tilt 0
    origin = _mapped_origin(table.joints[own], line, left)
    if origin is not None:
        return _Calibration(delta, origin, True, 0.0)
    spine = table.joints[own][:, [JOINTS.index(j) for j in SPINE]].reshape(-1, 3)
    spine = spine[np.isfinite(spine).all(axis=1)]
    rel = spine - line
    across, depth = rel @ left, rel @ forward
    near = depth >= DEPTH_RANGE[0]
    tan = math.tan(math.radians(FOV[0] / 2.0))
    if near.sum() < 2:
        raise DatasetError(f"{table.path}: {what}: person {person} has too few joints in "
                           f"front of the sensor to bound its position")
    # The sensor at line + u*left sees a point iff |across - u| <= depth * tan.
    low = float(np.quantile(across[near] - depth[near] * tan, 1.0 - VIEW_TRIM))
    high = float(np.quantile(across[near] + depth[near] * tan, VIEW_TRIM))
    if low > high:
        raise DatasetError(f"{table.path}: {what}: no position keeps person {person}'s spine "
                           f"joints in the sensor's {FOV[0]} deg view (turn "
                           f"{math.degrees(delta):.1f} deg); the pose cannot be estimated")
    return _Calibration(delta, line + 0.5 * (low + high) * left, False, 0.5 * (high - low))


def _mapped_origin(joints: np.ndarray, line: np.ndarray, left: np.ndarray) -> np.ndarray | None:
    """The point several joints of one row coincide at, if it lies on the sensor's line
    (lost joints, all (0, 0, 0) in the sensor's own space, mapped by the tracker)."""
    found = []
    for row in joints:
        good = row[np.isfinite(row).all(axis=1)]
        if len(good) < 2:
            continue
        gap = np.linalg.norm(good[:, None] - good[None], axis=2)
        np.fill_diagonal(gap, np.inf)
        hit = np.flatnonzero((gap < COINCIDENT_M).any(axis=1))
        if len(hit):
            found.append(good[hit[0]])
    if not found:
        return None
    points = np.array(found)
    rel = points - line
    off_line = np.linalg.norm(rel - np.outer(rel @ left, left), axis=1)
    # The calibration centre's x, y come from the first rows: allow their error (~0.15 m).
    points = points[off_line < 0.25]
    return np.median(points, axis=0) if len(points) else None


def _estimate_layout(table: _Table, order: list[str], ref_ip: str, config: int,
                     ) -> tuple[Layout, dict[str, PoseEstimate], dict[str, tuple]]:
    """The study's layout, the estimate behind each pose, and for each sensor the (turn,
    origin) that take reference camera space into its optical frame (for the detections):
    optical = (camera_to_optical(p) - origin) @ turn."""
    path, ips = table.path, np.array(table.ips)
    ids = {ip: f"k{i + 1}" for i, ip in enumerate(order)}
    ref_rows = ips == ref_ip
    tilt = float(_constant(table, "Kinect_Tilt_Angle", ref_rows, f"sensor {ref_ip}"))
    height_cm = float(_constant(table, "Kinect_Height", ref_rows, f"sensor {ref_ip}"))
    if not 0.0 < height_cm <= 500.0:
        raise DatasetError(f"{path}: Kinect_Height of the reference sensor {ref_ip} is "
                           f"{height_cm:g}; need a height in (0, 500] cm to place the floor")
    nominal = NOMINAL_TURN.get(config)
    if nominal is None:
        raise DatasetError(f"{path}: Kinect_Config {config} is unknown "
                           f"(known: {sorted(NOMINAL_TURN)})")
    ref_pose = PoseEstimate(ids[ref_ip], "reference", (0.0, 0.0, height_cm / 100.0),
                            (0.0, tilt, 0.0))
    ref_geo = SensorGeometry(ref_pose.position, ref_pose.orientation, FOV, DEPTH_RANGE,
                             IMAGE_SIZE)
    poses = {ref_pose.sensor: ref_pose}
    mapping = {ref_pose.sensor: (np.eye(3), np.zeros(3))}
    for ip in order:
        if ip != ref_ip:
            poses[ids[ip]], mapping[ids[ip]] = _other_pose(table, ids[ip], ips == ip, ref_rows,
                                                           ref_pose, ref_geo, nominal, config)
    nominal_pair = PARALLEL if nominal <= PARALLEL_MAX_HEADING_DIFF_DEG else FACING
    ids_sorted = sorted(poses)
    data = {"sensors": {sid: {"position": list(p.position), "orientation": list(p.orientation),
                              "fov": list(FOV), "range": list(DEPTH_RANGE),
                              "image_size": list(IMAGE_SIZE),
                              # Skeleton torsos are body centres.
                              "measurement": {"point": "centre"}}
                        for sid, p in poses.items()},
            # The pair follows the nominal setup, so every study of one Kinect_Config gets
            # the same paper rule whatever its estimated turn (34-49 deg for 45).
            "pairs": [{"sensors": [a, b], "configuration": nominal_pair}
                      for i, a in enumerate(ids_sorted) for b in ids_sorted[i + 1:]],
            "fusion": {"method": "where"}}
    return layout_from_dict(data, source=path), poses, mapping


def _other_pose(table: _Table, sid: str, rows: np.ndarray, ref_rows: np.ndarray,
                ref: PoseEstimate, ref_geo: SensorGeometry, nominal: float, config: int,
                ) -> tuple[PoseEstimate, tuple]:
    """A non-reference sensor's pose (its rows ``rows``) from the calibrations of the people
    it shares with the reference sensor (rows ``ref_rows``), and its (turn, origin)."""
    v, path = table.values, table.path
    what = f"sensor {sid} ({table.ips[np.flatnonzero(rows)[0]]})"
    height = float(_constant(table, "Kinect_Height", rows, what)) / 100.0
    if float(_constant(table, "Kinect_Tilt_Angle", rows, what)) != ref.orientation[1]:
        LOG.warning("%s: %s is tilted unlike the reference; the tracker's turn-only mapping "
                    "ignores that, and so does its pose here", path, what)
    calibrations = []
    for person in np.unique(v["Person_Id"][rows]):
        own = np.flatnonzero(rows & (v["Person_Id"] == person))
        partner = np.flatnonzero(ref_rows & (v["Person_Id"] == person))
        if np.any(v["Skeleton_Id"][own] == 0):
            raise DatasetError(f"{path}, line {table.lines[own][0]}: {what} has a reference "
                               f"skeleton (Skeleton_Id 0) as well as {ref.sensor}; its joints "
                               f"are in another frame")
        if not len(partner):
            continue          # its reference skeleton never reported: no centre
        _constant(table, "Skeleton_Init_Angle", own, f"{what} person {person}")
        _constant(table, "Skeleton_Init_Angle", partner, f"{ref.sensor} person {person}")
        calibrations.append(_calibration(table, partner, own, int(person), height,
                                         ref.position[2], what))
    if not calibrations:
        raise DatasetError(f"{path}: {what}: no person was seen by it and the reference sensor "
                           f"at calibration; its pose cannot be estimated")
    deltas = np.array([c.delta for c in calibrations])
    delta = math.atan2(np.sin(deltas).mean(), np.cos(deltas).mean())
    if abs(abs(math.degrees(delta)) - nominal) > TURN_TOLERANCE_DEG:
        raise DatasetError(f"{path}: {what}: the init angles turn it by "
                           f"{math.degrees(delta):.1f} deg but Kinect_Config {config} says "
                           f"{nominal:g} deg; the pose cannot be trusted")
    # One pose serves every person's calibration: their origins, weighed by how well each
    # is known (a mapped origin is exact for its own person only).
    origins = np.array([c.position for c in calibrations])
    sigma2 = np.array([PERSON_SPREAD_M ** 2 + c.halfwidth ** 2 / 3.0 for c in calibrations])
    origin = (origins / sigma2[:, None]).sum(axis=0) / (1.0 / sigma2).sum()
    turn = _turn(delta)
    position = ref_geo.to_psn(_camera_to_optical(origin))
    orientation = rpy_from_rotation(ref_geo.optical_to_psn @ turn @ OPTICAL_TO_BODY.T)
    pose = PoseEstimate(
        sid, "+".join(sorted({"origin" if c.exact else "view" for c in calibrations})),
        tuple(float(x) for x in position), orientation, nominal,
        float(np.degrees(np.abs(np.angle(np.exp(1j * (deltas - delta))))).max()),
        float(np.linalg.norm(origins - origin, axis=1).max()),
        max(c.halfwidth for c in calibrations))
    return pose, (turn, _camera_to_optical(origin))


# -- frames and truth ------------------------------------------------------------------------
def visible_count(detections: Sequence[Detection], positions: np.ndarray,
                  protocol: int) -> tuple[int, bool]:
    """The number of people a frame's detections show, and whether geometry decided it.

    At least the most any one sensor reports (one sensor does not see one person twice),
    at most the protocol's count and the number of detections. When these differ (one
    detection per sensor, two people in the room: one may be hidden from both), the
    detections of different sensors closer than SAME_PERSON_M are one person.
    ``positions``: (N, 3) common-frame torsos of the detections.
    """
    sensors = [d.sensor for d in detections]
    per_sensor = {s: sensors.count(s) for s in set(sensors)}
    low = max(per_sensor.values(), default=0)
    high = min(protocol, len(detections))
    if low >= high:
        return high, False
    # Match detections sensor pair by sensor pair; a match is one person seen twice.
    groups = sorted(per_sensor)
    owner = np.arange(len(detections))
    for a_index, a in enumerate(groups):
        for b in groups[a_index + 1:]:
            ia = [i for i, s in enumerate(sensors) if s == a and owner[i] == i]
            ib = [i for i, s in enumerate(sensors) if s == b and owner[i] == i]
            if not ia or not ib:
                continue
            gap = np.linalg.norm(positions[ia][:, None] - positions[ib][None], axis=2)
            rows, cols = linear_sum_assignment(gap)
            for r, c in zip(rows, cols):
                if gap[r, c] < SAME_PERSON_M:
                    owner[ib[c]] = ia[r]
    distinct = int((owner == np.arange(len(owner))).sum())
    return int(min(high, max(low, distinct))), True


def _frames(table: _Table, ids: dict[str, str], mapping: dict, layout: Layout, torso: str,
            window_ms: float | None, protocol: int):
    """Detections per tick (or per window of ticks), their true counts and scenarios."""
    v = table.values
    torso_index = JOINTS.index(torso)
    sensor = np.array([ids[ip] for ip in table.ips])
    optical = np.full_like(table.joints, np.nan)
    for sid, (turn, origin) in mapping.items():
        rows = sensor == sid
        optical[rows] = (_camera_to_optical(table.joints[rows]) - origin) @ turn
    depth = optical[..., 2]
    usable = np.isfinite(optical[:, torso_index]).all(axis=1) & (
        depth[:, torso_index] >= DEPTH_RANGE[0])
    time = v["Tracker_Time"]
    order = np.argsort(time, kind="stable")
    # Group ticks: one per Tracker_Time, or all ticks within window_ms of a group's first.
    starts, group = [], np.empty(len(time), dtype=np.intp)
    for i in order:
        if not starts or (time[i] != time[starts[-1]] if window_ms is None
                          else time[i] - time[starts[-1]] > window_ms):
            starts.append(i)
        group[i] = len(starts) - 1
    detections = _detections(table, sensor, optical, usable, torso_index, layout)
    frames, counts, scenarios, inferred = [], [], [], 0
    members: list[list[int]] = [[] for _ in starts]
    for i in order:
        if usable[i]:
            members[group[i]].append(i)
    for g, rows in enumerate(members):
        # In a window, a skeleton's latest row stands for it.
        latest = {(sensor[i], v["Person_Id"][i], v["Skeleton_Id"][i]): i for i in rows}
        rows = sorted(latest.values(), key=lambda i: (sensor[i], v["Person_Id"][i]))
        if not rows:
            continue
        dets = tuple(detections[i] for i in rows)
        count, guessed = visible_count(dets, table.joints[rows, torso_index], protocol)
        inferred += guessed
        first = starts[g]
        frames.append(Frame((time[first] - DOTNET_TO_UNIX_MS) / 1000.0, dets))
        counts.append(count)
        scenarios.append(int(v["Scenario_Id"][first]))
    return frames, counts, scenarios, int((~usable).sum()), inferred


def _detections(table: _Table, sensor: np.ndarray, optical: np.ndarray, usable: np.ndarray,
                torso: int, layout: Layout) -> dict[int, Detection]:
    """Each usable row as its sensor's detection: the torso, and as ROI the box of its joints
    in the sensor's image (joints nearer than the depth range are not measurements)."""
    good = np.isfinite(optical).all(axis=2) & (optical[..., 2] >= DEPTH_RANGE[0])
    roi = np.zeros((len(optical), 4))
    for sid in np.unique(sensor):
        rows = np.flatnonzero((sensor == sid) & usable)
        geo = layout.geometry(str(sid))
        uv = geo.project(np.where(good[rows, :, None], optical[rows], [0.0, 0.0, 1.0]))
        uv[~good[rows]] = np.nan
        size = geo.image_size
        low = np.clip(np.floor(np.nanmin(uv, axis=1)), 0, size - 1)
        high = np.clip(np.ceil(np.nanmax(uv, axis=1)), low + 1, size)
        roi[rows] = np.concatenate([low, high - low], axis=1)
    names = [JOINT_NAMES[j] for j in JOINTS]
    skeleton, person = table.values["Skeleton_Id"], table.values["Person_Id"]
    out = {}
    for i in np.flatnonzero(usable).tolist():
        keep = np.flatnonzero(good[i]).tolist()
        out[i] = Detection(str(sensor[i]), f"s{skeleton[i]}p{person[i]}",
                           tuple(optical[i, torso].tolist()), tuple(roi[i].tolist()), 1.0,
                           tuple(map(tuple, optical[i, keep].tolist())),
                           tuple(names[j] for j in keep))
    return out


def _protocol_count(path: str) -> int:
    parts = os.path.normpath(os.path.abspath(path)).split(os.sep)
    return 2 if TWO_PERSON_FOLDER in parts else 1


def read_study(path: str, *, torso: str = "SpineMid", frame_window_ms: float | None = None,
               true_count: int | None = None) -> Study:
    """Read one KinectMultiTrack log as a :class:`Study`.

    Parameters
    ----------
    path : the CSV file.
    torso : the Kinect joint (e.g. ``SpineMid``, ``SpineBase``) that stands for the body:
        a detection's position. Rows without it are skipped and counted.
    frame_window_ms : None: one frame per Tracker_Time (every tick holds both sensors);
        a number: ticks within that many ms of a frame's first tick join it, each
        skeleton's latest row kept.
    true_count : people in the study; by default 2 under ``Experiments_4``, else 1.

    Raises
    ------
    DatasetError naming the file (and line) when it cannot be read or its pose estimated.
    """
    path = str(path)
    if torso not in JOINTS:
        raise ValueError(f"torso: unknown Kinect joint {torso!r} (known: {list(JOINTS)})")
    if frame_window_ms is not None and not (math.isfinite(frame_window_ms)
                                            and frame_window_ms >= 0):
        raise ValueError(f"frame_window_ms: need a number >= 0 or None, got {frame_window_ms!r}")
    protocol = _protocol_count(path) if true_count is None else true_count
    if isinstance(protocol, bool) or not isinstance(protocol, int) or protocol < 1:
        raise ValueError(f"true_count: need a whole number >= 1, got {true_count!r}")
    table = _read_table(path)
    v = table.values
    study_id = int(_constant(table, "Study_Id"))
    config = int(_constant(table, "Kinect_Config"))
    order = list(dict.fromkeys(table.ips))
    ips = np.array(table.ips)
    refs = [ip for ip in order if np.all(v["Skeleton_Id"][ips == ip] == 0)]
    if len(refs) != 1:
        raise DatasetError(f"{path}: cannot tell the reference sensor (the one whose rows "
                           f"all have Skeleton_Id 0): candidates {refs}")
    layout, poses, mapping = _estimate_layout(table, order, refs[0], config)
    ids = {ip: f"k{i + 1}" for i, ip in enumerate(order)}
    frames, counts, scenarios, skipped, inferred = _frames(
        table, ids, mapping, layout, torso, frame_window_ms, protocol)
    if not frames:
        raise DatasetError(f"{path}: no row has a usable {torso} joint")
    poses = _with_view_check(path, poses, frames, layout)
    return Study(os.path.splitext(os.path.basename(path))[0], path, study_id, config,
                 tuple(dict.fromkeys(scenarios)), layout, frames, counts, scenarios, skipped,
                 protocol, {sid: ip for ip, sid in ids.items()}, ids[refs[0]], poses, inferred)


def _with_view_check(path: str, poses: dict[str, PoseEstimate], frames: list[Frame],
                     layout: Layout) -> dict[str, PoseEstimate]:
    """Poses with the fraction of each sensor's torsos inside its horizontal view; a pose
    that leaves too many of its own detections outside is refused."""
    out = {}
    for sid, pose in poses.items():
        points = np.array([d.position for f in frames for d in f.detections if d.sensor == sid])
        if not len(points):
            out[sid] = replace(pose, in_view=0.0)
            continue
        tan = layout.geometry(sid).tan_half_fov[0]
        inside = float(np.mean(np.abs(points[:, 0]) <= points[:, 2] * tan))
        if inside < MIN_IN_VIEW:
            raise DatasetError(f"{path}: sensor {sid}: only {inside:.0%} of its detections "
                               f"fall in its estimated view ({pose.method}); the pose cannot "
                               f"be estimated")
        out[sid] = replace(pose, in_view=inside)
    return out


def read_studies(folder: str, **options) -> list[Study]:
    """Every ``*.csv`` under ``folder`` (recursive, sorted by path) as a Study;
    ``options`` go to :func:`read_study`."""
    paths = sorted(os.path.join(root, name) for root, _, names in os.walk(folder)
                   for name in names if name.lower().endswith(".csv"))
    if not paths:
        raise DatasetError(f"{folder}: no *.csv files")
    return [read_study(p, **options) for p in paths]


# -- scoring ---------------------------------------------------------------------------------
def count_score(counts: Iterable[int], truth: Iterable[int]) -> CountScore:
    """Count accuracy of fused counts against true counts, frame by frame."""
    c, t = np.asarray(list(counts), dtype=float), np.asarray(list(truth), dtype=float)
    if len(c) != len(t):
        raise ValueError(f"count_score: {len(c)} counts for {len(t)} true counts")
    if not len(c):
        return CountScore(0, math.nan, math.nan, math.nan, math.nan, 0, 0)
    return CountScore(len(c), float(np.mean(c == t)), float(np.mean(np.abs(c - t))),
                      float(c.mean()), float(t.mean()), int((c > t).sum()), int((c < t).sum()))


def score_study(study: Study, methods: Sequence[str] = ("where", "paper", "distance"),
                ) -> dict[str, CountScore]:
    """Fuse every frame of the study with each method, in order, and score its counts.

    The study's layout already tells the ``where`` rule that skeleton torsos are body
    centres (each sensor's ``measurement``); each method gets a fresh fuser (stream state).
    """
    scores = {}
    for method in methods:
        fuser = Fuser(study.layout.with_fusion(method))
        counts = [len(fuser.fuse(frame.detections, stamp=frame.stamp))
                  for frame in study.frames]
        scores[method] = count_score(counts, study.true_counts)
    return scores


__all__ = ["CountScore", "DatasetError", "PoseEstimate", "Study", "count_score", "read_studies",
           "read_study", "score_study", "visible_count", "JOINTS", "JOINT_NAMES"]
