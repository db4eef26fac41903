"""Import of KinectMultiTrack skeleton logs: parsing, poses, detections, true counts, errors."""
from __future__ import annotations

import csv
import math
import os

import numpy as np
import pytest

from where_pkg.datasets.kinectmultitrack import (DatasetError, count_score, read_studies,
                                                 read_study, score_study, visible_count)
from where_pkg.detections import Detection

HERE = os.path.dirname(os.path.abspath(__file__))
FIXTURES = os.path.join(HERE, "data", "kinectmultitrack")
ONE = os.path.join(FIXTURES, "Experiments_1_2_3_6", "Study_0_Kinect_0_Time_11_35_09_AM.csv")
TWO = os.path.join(FIXTURES, "Experiments_4", "Study_23_Kinect_1_Time_2_39_55_PM.csv")
REAL = os.path.join(HERE, "..", "..", "shared", "data", "kinectmultitrack", "Experiments_4",
                    "Study_24_Kinect_1_Time_2_49_46_PM.csv")
METHODS = ("where", "paper", "distance")


@pytest.fixture(scope="module")
def one():
    return read_study(ONE)


@pytest.fixture(scope="module")
def two():
    return read_study(TWO)


def _rows(path):
    """The file's rows as dicts of stripped strings, independently of the importer."""
    with open(path, newline="") as handle:
        reader = csv.reader(handle, skipinitialspace=True)
        header = [h.strip() for h in next(reader)]
        return [dict(zip(header, row)) for row in reader]


def _joint(row, name):
    return np.array([float(row[f"{name}_{a}"]) for a in "XYZ"])


# -- the fixtures parse ----------------------------------------------------------------------
def test_one_person_fixture_parses(one):
    assert len(one.frames) == 100                     # 100 ticks, 200 rows
    assert one.sensors == {"k1": "138.251.207.136", "k2": "138.251.213.82"}
    assert one.reference == "k1"
    assert (one.study_id, one.config, one.scenarios) == (0, 0, (1, 2))
    assert one.frame_scenarios.count(1) == 68 and one.frame_scenarios.count(2) == 32
    assert one.protocol_count == 1 and set(one.true_counts) == {1}
    assert one.skipped == 0 and one.inferred == 0
    assert all(sorted(d.sensor for d in f.detections) == ["k1", "k2"] for f in one.frames)
    stamps = [f.stamp for f in one.frames]
    assert stamps == sorted(stamps)
    assert stamps[0] == pytest.approx(1426592143.735)   # 2015-03-17, from .NET milliseconds


def test_one_person_poses_plausible(one):
    rows = _rows(ONE)
    k1, k2 = one.layout.sensors["k1"], one.layout.sensors["k2"]
    assert k1.position == (0.0, 0.0, 1.0)              # Kinect_Height 100 cm
    assert k1.orientation == (0.0, 0.0, 0.0)
    # The turn is the difference of the two skeletons' init angles (radians in the file).
    turn = math.degrees(float(rows[1]["Skeleton_Init_Angle"])
                        - float(rows[0]["Skeleton_Init_Angle"]))
    assert k2.orientation[2] == pytest.approx(turn, abs=1e-6)
    assert abs(turn) < 10.0                            # Kinect_Config 0: parallel
    assert k2.position[2] == pytest.approx(1.0)
    assert 0.0 < np.hypot(*k2.position[:2]) < 2.0
    assert one.poses["k2"].method == "view" and one.poses["k2"].in_view >= 0.9
    assert one.layout.pairs[frozenset(("k1", "k2"))] == "parallel"
    assert k1.fov == (70.6, 60.0) and k1.image_size == (512, 424)


def test_two_person_fixture_truth_and_pose(two):
    assert two.protocol_count == 2                    # from the Experiments_4 folder
    assert len(two.frames) == 49
    # Three ticks show one skeleton per sensor, 3-11 cm apart: one person, the other hidden.
    assert two.true_counts.count(1) == 3 and two.inferred == 3
    assert two.true_counts.count(2) == 46
    k2 = two.poses["k2"]
    assert "origin" in k2.method
    # Four joints of one k2 row coincide: k2's own origin, mapped into k1's camera space.
    origin = _joint(_rows(TWO)[23], "Neck")
    assert np.allclose(origin, _joint(_rows(TWO)[23], "SpineShoulder"))
    psn = np.array([origin[2], origin[0], origin[1] + 1.0])     # z fwd, x left, y up
    assert np.linalg.norm(np.array(k2.position) - psn) < 0.05
    assert abs(abs(two.layout.sensors["k2"].orientation[2]) - 45.0) < 10.0


def test_read_studies_walks_the_folder():
    studies = read_studies(FIXTURES)
    assert [s.name for s in studies] == ["Study_0_Kinect_0_Time_11_35_09_AM",
                                         "Study_23_Kinect_1_Time_2_39_55_PM"]
    assert [s.protocol_count for s in studies] == [1, 2]
    assert read_study(ONE, true_count=2).protocol_count == 2


# -- detections ------------------------------------------------------------------------------
def test_reference_row_detection_by_hand(one):
    row = _rows(ONE)[0]
    assert row["Kinect_Id"] == "138.251.207.136" and row["Skeleton_Id"] == "0"
    det = next(d for d in one.frames[0].detections if d.sensor == "k1")
    # Camera space x left, y up, z forward -> optical x right, y down, z forward.
    x, y, z = _joint(row, "SpineMid")
    assert det.position == pytest.approx((-x, -y, z))
    assert det.name == "s0p0"
    joints = np.array([_joint(row, j) for j in ("AnkleLeft", "AnkleRight", "ElbowLeft",
                                                "ElbowRight", "FootLeft", "FootRight",
                                                "HandLeft", "HandRight", "HandTipLeft",
                                                "HandTipRight", "Head", "HipLeft", "HipRight",
                                                "KneeLeft", "KneeRight", "Neck", "ShoulderLeft",
                                                "ShoulderRight", "SpineBase", "SpineMid",
                                                "SpineShoulder", "ThumbLeft", "ThumbRight",
                                                "WristLeft", "WristRight")])
    fx = 256.0 / math.tan(math.radians(35.3))
    fy = 212.0 / math.tan(math.radians(30.0))
    u = 256.0 - fx * joints[:, 0] / joints[:, 2]
    v = 212.0 - fy * joints[:, 1] / joints[:, 2]
    x0, y0 = max(0, math.floor(u.min())), max(0, math.floor(v.min()))
    x1, y1 = min(512, math.ceil(u.max())), min(424, math.ceil(v.max()))
    assert det.roi == (x0, y0, x1 - x0, y1 - y0)
    assert len(det.joints) == 25 and det.joint_names[19] == "torso"   # SpineMid, 20th


def test_other_sensor_detection_lands_on_the_common_frame(one):
    """k2's optical point, taken to psn with k2's estimated pose, is the logged point."""
    row = _rows(ONE)[1]
    assert row["Kinect_Id"] == "138.251.213.82"
    det = next(d for d in one.frames[0].detections if d.sensor == "k2")
    x, y, z = _joint(row, "SpineMid")
    psn = one.layout.geometry("k2").to_psn(np.array(det.position))
    assert psn == pytest.approx((z, x, y + 1.0), abs=1e-9)
    assert det.position[2] > 0.5                        # in front of k2
    w, h = det.roi[2:]
    assert 20 < w < 200 and 100 < h < 424               # a standing person 2.5 m away


def test_torso_choice(one):
    base = read_study(ONE, torso="SpineBase")
    x, y, z = _joint(_rows(ONE)[0], "SpineBase")
    det = next(d for d in base.frames[0].detections if d.sensor == "k1")
    assert det.position == pytest.approx((-x, -y, z))
    with pytest.raises(ValueError, match="Belly"):
        read_study(ONE, torso="Belly")


def test_frame_window_merges_ticks(one):
    merged = read_study(ONE, frame_window_ms=100.0)
    assert len(merged.frames) < len(one.frames)
    for frame in merged.frames:
        keys = [(d.sensor, d.name) for d in frame.detections]
        assert len(keys) == len(set(keys))              # a skeleton's latest row only


def test_only_one_scenario(one):
    part = one.only(2)
    assert len(part.frames) == 32 and part.scenarios == (2,)
    assert part.frames[0] is one.frames[68]
    with pytest.raises(ValueError, match="scenario 7"):
        one.only(7)


# -- true counts -----------------------------------------------------------------------------
def _det(sensor, name):
    return Detection(sensor, name, (0.0, 0.0, 2.0), (0.0, 0.0, 10.0, 10.0))


@pytest.mark.parametrize("sensors, points, protocol, expected", [
    (["k1", "k2"], [[0, 0, 2], [0.05, 0, 2]], 2, (1, True)),     # same person, other hidden
    (["k1", "k2"], [[0, 0, 2], [1.0, 0, 2]], 2, (2, True)),      # each sees someone else
    (["k1", "k1", "k2"], [[0, 0, 2], [1, 0, 2], [0, 0, 2]], 2, (2, False)),
    (["k1", "k2"], [[0, 0, 2], [1.0, 0, 2]], 1, (1, False)),     # the protocol caps it
    (["k1"], [[0, 0, 2]], 2, (1, False)),
])
def test_visible_count(sensors, points, protocol, expected):
    dets = [_det(s, f"p{i}") for i, s in enumerate(sensors)]
    assert visible_count(dets, np.array(points, dtype=float), protocol) == expected


# -- scoring ---------------------------------------------------------------------------------
def test_count_score_by_hand():
    score = count_score([1, 2, 3, 2], [2, 2, 2, 2])
    assert (score.frames, score.over, score.under) == (4, 1, 1)
    assert score.exact == 0.5 and score.mae == 0.5 and score.mean_count == 2.0


@pytest.mark.parametrize("study", ["one", "two"])
def test_score_every_method(study, request):
    s = request.getfixturevalue(study)
    scores = score_study(s, METHODS)
    assert set(scores) == set(METHODS)
    for score in scores.values():
        assert score.frames == len(s.frames)
        assert score.mean_true == pytest.approx(np.mean(s.true_counts))
        assert score.exact == pytest.approx(1.0 - (score.over + score.under) / score.frames)
    assert scores["where"].exact >= 0.95
    assert {sensor.measurement.point for sensor in s.layout.sensors.values()} == {"centre"}


# -- bad files -------------------------------------------------------------------------------
def _write(tmp_path, lines, name="bad.csv"):
    path = tmp_path / name
    path.write_text("".join(lines))
    return str(path)


def _lines():
    with open(ONE) as handle:
        return handle.readlines()[:11]


def test_missing_column(tmp_path):
    lines = _lines()
    cells = [[c.strip() for c in line.split(",")] for line in lines]
    drop = cells[0].index("SpineMid_X")
    path = _write(tmp_path, [", ".join(c[:drop] + c[drop + 1:]) + "\n" for c in cells])
    with pytest.raises(DatasetError, match=r"bad\.csv.*line 1.*SpineMid_X"):
        read_study(path)


def test_text_in_a_number_column(tmp_path):
    lines = _lines()
    cells = [c.strip() for c in lines[3].split(",")]
    cells[8] = "far"                                        # Skeleton_Init_Dist
    lines[3] = ", ".join(cells) + "\n"
    path = _write(tmp_path, lines)
    with pytest.raises(DatasetError, match=r"bad\.csv, line 4: column Skeleton_Init_Dist.*far"):
        read_study(path)


@pytest.mark.parametrize("content, problem", [
    ("", "empty file"),
    (None, "no data rows"),
])
def test_empty_files(tmp_path, content, problem):
    path = _write(tmp_path, [_lines()[0]] if content is None else [content])
    with pytest.raises(DatasetError, match=rf"bad\.csv.*{problem}"):
        read_study(path)


def test_short_row(tmp_path):
    lines = _lines()
    lines[5] = ", ".join(lines[5].split(",")[:20]) + "\n"
    with pytest.raises(DatasetError, match=r"bad\.csv, line 6: 20 fields"):
        read_study(_write(tmp_path, lines))


def test_pose_that_contradicts_the_config(tmp_path):
    """Kinect_Config 2 (90 deg) with init angles 3 deg apart: refused, not guessed."""
    lines = _lines()
    out = [lines[0]]
    for line in lines[1:]:
        cells = [c.strip() for c in line.split(",")]
        cells[1] = "2"
        out.append(", ".join(cells) + "\n")
    with pytest.raises(DatasetError, match=r"bad\.csv.*k2.*-3\.1 deg.*Kinect_Config 2"):
        read_study(_write(tmp_path, out))


def test_reference_sensor_unknown(tmp_path):
    lines = _lines()
    out = [lines[0]]
    for line in lines[1:]:
        cells = [c.strip() for c in line.split(",")]
        cells[5] = "1"                                      # no sensor holds Skeleton_Id 0
        out.append(", ".join(cells) + "\n")
    with pytest.raises(DatasetError, match=r"bad\.csv.*reference sensor"):
        read_study(_write(tmp_path, out))


# -- one real file ---------------------------------------------------------------------------
@pytest.mark.skipif(not os.path.isfile(REAL), reason="shared KinectMultiTrack data not present")
def test_real_two_person_study():
    study = read_study(REAL)
    assert len(study.frames) == 533 and study.protocol_count == 2
    assert study.scenarios == (4, 8, 5)
    assert study.poses["k2"].method == "origin"
    assert abs(study.layout.sensors["k2"].orientation[2] - 45.0) < 5.0
    scores = score_study(study, METHODS)
    assert scores["where"].exact >= 0.98
    assert all(s.frames == 533 for s in scores.values())
