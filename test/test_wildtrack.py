"""Wildtrack / MultiviewX import: a simulated run written in the format and read back, the
real files' XML forms, the geometry helpers, and a clear error for each bad file."""
import json
import math
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from where_pkg.datasets import (MULTIVIEWX_GRID, WILDTRACK_GRID, DatasetError, DetectionNoise,
                                FloorGrid, read_wildtrack)
from where_pkg.datasets.wildtrack import (Z_FLIP, distort, read_cameras, rodrigues,
                                          rotation_vector, sensor_id, undistort)
from where_pkg.fusion import Fuser
from where_pkg.sim.wildtrack_export import write_wildtrack
from where_pkg.geometry import rotation_rpy, rpy_from_rotation
from where_pkg.sim import scenario_from_dict

#: Six wall-mounted, tilted cameras around a room; walkers at 2 Hz, as Wildtrack annotates.
SCENARIO = {"layout": "ring6.yaml", "people": 6, "duration": 10.0, "rate": 2.0, "seed": 3,
            "miss_rate": 0.0}
NO_NOISE = DetectionNoise(depth=0.0, lateral=0.0)
#: Farthest a snapped grid point lies from the true floor point: half a cell's diagonal.
SNAP = WILDTRACK_GRID.step * math.sqrt(2.0) / 2.0


@pytest.fixture(scope="module")
def scenario():
    return scenario_from_dict(SCENARIO, source="test_wildtrack")


@pytest.fixture(scope="module", params=["m", "cm"])
def written(request, scenario, tmp_path_factory):
    """(unit, folder, simulated frames) of the scenario written in that tvec unit."""
    root = tmp_path_factory.mktemp(f"wildtrack_{request.param}")
    return request.param, root, write_wildtrack(root, scenario, unit=request.param)


def _optical_to_psn(layout, sid):
    return layout.geometry(sid).optical_to_psn


def test_cameras_round_trip(written, scenario):
    unit, root, _ = written
    layout = read_wildtrack(root, unit=unit, max_frames=1).layout
    assert layout.sensor_ids == scenario.layout.sensor_ids
    for sid in layout.sensor_ids:
        mine, theirs = layout.sensors[sid], scenario.layout.sensors[sid]
        assert np.allclose(mine.position, theirs.position, atol=1e-3)
        assert np.allclose(_optical_to_psn(layout, sid), _optical_to_psn(scenario.layout, sid),
                           atol=1e-9)
        assert np.allclose(mine.fov, theirs.fov)
        assert mine.image_size == (1920, 1080)
    assert layout.fusion.method == "where"
    # Read in the other unit, the positions are 100 times off: the unit is applied.
    other = read_wildtrack(root, unit="cm" if unit == "m" else "m", max_frames=1).layout
    assert not np.allclose(other.stacked_position, layout.stacked_position, atol=0.1)


def test_layout_projects_like_the_files(written):
    """The layout's pinhole and pose put a point on the pixel the files' K, R, t do."""
    unit, root, _ = written
    layout = read_wildtrack(root, unit=unit, max_frames=1).layout
    rng = np.random.default_rng(1)
    points = np.column_stack([rng.uniform(0, 6, 500), rng.uniform(0, 5, 500),
                              rng.uniform(0, 2, 500)])
    checked = 0
    for cam in read_cameras(root, unit=unit):
        geo = layout.geometry(cam.sensor)
        inside = points[geo.in_view(points)]
        pixel = (inside @ cam.rotation.T + cam.translation) @ cam.matrix.T
        pixel = pixel[:, :2] / pixel[:, 2:]
        ours = geo.project(geo.to_optical(inside))
        assert np.abs(ours - pixel).max() < 1.0
        checked += len(inside)
    assert checked > 500


def test_truth_round_trip(written):
    unit, root, sim_frames = written
    data = read_wildtrack(root, unit=unit, noise=NO_NOISE)
    assert data.name == root.name
    assert len(data.frames) == len(sim_frames) == 20
    assert data.skipped == 0
    for k, (frame, sim) in enumerate(zip(data.frames, sim_frames)):
        assert frame.stamp == pytest.approx(k / 2.0)
        assert len(frame.people) == len(sim.people)
        for mine, true in zip(frame.people, sim.people):
            assert math.dist(mine.floor, true.floor) <= SNAP + 1e-9
            assert mine.torso[2] == pytest.approx(NO_NOISE.torso_height)
            assert sorted(mine.seen_by) == sorted(true.seen_by)


def test_detections_lie_on_the_truth_without_noise(written):
    unit, root, _ = written
    data = read_wildtrack(root, unit=unit, noise=NO_NOISE)
    count = 0
    for frame in data.frames:
        truth = {p.id: p for p in frame.people}
        assert set(frame.sources) == {(d.sensor, d.name) for d in frame.detections}
        for det in frame.detections:
            person = truth[frame.sources[(det.sensor, det.name)]]
            assert det.name == "p" + person.id[1:]
            point = data.layout.geometry(det.sensor).to_psn(np.array(det.position))
            # Only the box corners' whole pixels stand between the two.
            assert math.dist(point[:2], person.floor[:2]) < 0.03
            assert point[2] == pytest.approx(NO_NOISE.torso_height, abs=1e-6)
            x, y, w, h = det.roi
            assert 0 <= x and 0 <= y and w > 0 and h > 0 and x + w <= 1920 and y + h <= 1080
            count += 1
    assert count > 300


def test_noise_is_seeded_and_depth_like(written):
    unit, root, _ = written
    a, b = (read_wildtrack(root, unit=unit, seed=5) for _ in range(2))
    c = read_wildtrack(root, unit=unit, seed=6)
    exact = read_wildtrack(root, unit=unit, noise=NO_NOISE)
    assert a.frames == b.frames
    assert a.frames != c.frames
    along, across = [], []
    for noisy, clean in zip(a.frames, exact.frames):
        for d, e in zip(noisy.detections, clean.detections):
            p, q = np.array(d.position), np.array(e.position)
            ray = q / np.linalg.norm(q)
            along.append((p - q) @ ray / (DetectionNoise().depth * q[2] ** 2))
            across.append(np.linalg.norm((p - q) - ((p - q) @ ray) * ray))
    # Unit-variance draws along the ray; two sideways components of sigma 3 cm.
    assert np.std(along) == pytest.approx(1.0, abs=0.15)
    assert np.sqrt(np.mean(np.square(across)) / 2.0) == pytest.approx(0.03, abs=0.005)


def test_where_counts_the_people(written):
    unit, root, _ = written
    data = read_wildtrack(root, unit=unit, seed=2)
    fuser = Fuser(data.layout)
    exact = sum(len(fuser.fuse(f.detections)) == len(f.seen()) for f in data.frames)
    assert exact / len(data.frames) >= 0.9


def test_depth_range_skips_far_boxes(written):
    unit, root, _ = written
    full = read_wildtrack(root, unit=unit, noise=NO_NOISE)
    near = read_wildtrack(root, unit=unit, noise=NO_NOISE, range_m=(0.5, 3.5))
    boxes = sum(len(f.detections) for f in full.frames)
    kept = sum(len(f.detections) for f in near.frames)
    assert 0 < kept < boxes
    assert near.skipped == boxes - kept
    assert all(d.position[2] <= 3.5 for f in near.frames for d in f.detections)
    assert near.layout.sensors["w1"].range == (0.5, 3.5)


def test_z_down_world_is_turned_up(written, tmp_path):
    """The same cameras and people in a z-down world (y flipped with it) read the same."""
    unit, root, _ = written
    down = tmp_path / "down"
    shutil.copytree(root, down)
    grid = WILDTRACK_GRID
    flipped = FloorGrid((grid.origin[0], -6.0), grid.step, grid.width)
    for path in (down / "calibrations" / "extrinsic").glob("extr_*.xml"):
        text = path.read_text()
        rvec = np.array(text.split("<rvec>")[1].split("</rvec>")[0].split(), dtype=float)
        new = rotation_vector(rodrigues(rvec) @ Z_FLIP)    # x_cam = R F x_down + t
        path.write_text(text.replace(text.split("<rvec>")[1].split("</rvec>")[0],
                                     " ".join(repr(v) for v in new)))
    for path in (down / "annotations_positions").glob("*.json"):
        records = json.loads(path.read_text())
        for rec in records:
            x, y = grid.point(rec["positionID"])
            rec["positionID"] = flipped.position_id(x, -y)
        path.write_text(json.dumps(records))
    up = read_wildtrack(root, unit=unit, noise=NO_NOISE)
    turned = read_wildtrack(down, unit=unit, noise=NO_NOISE, grid=flipped)
    assert np.allclose(turned.layout.stacked_position, up.layout.stacked_position, atol=1e-9)
    assert np.allclose(turned.layout.stacked_rotation, up.layout.stacked_rotation, atol=1e-9)
    for a, b in zip(turned.frames, up.frames):
        assert np.allclose([p.floor for p in a.people], [p.floor for p in b.people], atol=1e-9)
        assert np.allclose([d.position for d in a.detections], [d.position for d in b.detections],
                           atol=1e-6)


# -- the real files' forms, by hand ---------------------------------------------------------
#: Intrinsics as OpenCV writes them (Wildtrack's intrinsic_zero): opencv-matrix elements.
INTRINSICS = """<?xml version="1.0"?>
<opencv_storage>
<camera_matrix type_id="opencv-matrix">
  <rows>3</rows>
  <cols>3</cols>
  <dt>d</dt>
  <data>
    1.0000000000000000e+03 0. 9.6000000000000000e+02 0.
    1.0000000000000000e+03 5.4000000000000000e+02 0. 0. 1.</data></camera_matrix>
<distortion_coefficients type_id="opencv-matrix">
  <rows>1</rows>
  <cols>5</cols>
  <dt>d</dt>
  <data>
    0. 0. 0. 0. 0.</data></distortion_coefficients>
</opencv_storage>
"""
#: Wildtrack's extrinsics: plain lists, centimetres. Rotation pi/2 about x: the camera looks
#: along world +y, level; it stands at (0, -5, 2) m (t = -R C = (0, 2, 5) m).
EXTRINSICS_PLAIN = """<?xml version="1.0"?>
<opencv_storage>
<rvec>1.5707963267948966 0. 0.</rvec>
<tvec>0. 200. 500.</tvec>
</opencv_storage>
"""
#: MultiviewX-style extrinsics as 3x1 opencv-matrix elements (same turn, camera at (3, -5, 2)).
EXTRINSICS_MATRIX = """<?xml version="1.0"?>
<opencv_storage>
<rvec type_id="opencv-matrix">
  <rows>3</rows>
  <cols>1</cols>
  <dt>d</dt>
  <data>
    1.5707963267948966e+00 0. 0.</data></rvec>
<tvec type_id="opencv-matrix">
  <rows>3</rows>
  <cols>1</cols>
  <dt>d</dt>
  <data>
    -300. 200. 500.</data></tvec>
</opencv_storage>
"""
#: A person standing at (0, 5) m: 10 m in front of C10, 2 m below its axis (v = 540 + 200).
PERSON = {"personID": 7, "positionID": 120 + 560 * 480,
          "views": [{"viewNum": 0, "xmin": -1, "ymin": -1, "xmax": -1, "ymax": -1},
                    {"viewNum": 1, "xmin": 930, "ymin": 560, "xmax": 990, "ymax": 740}]}


def _hand_made(root: Path) -> Path:
    """Cameras C2 (matrix-form extrinsics) and C10 (plain); one frame, one person."""
    calib = root / "calibrations"
    (calib / "intrinsic_zero").mkdir(parents=True)
    (calib / "extrinsic").mkdir()
    (root / "annotations_positions").mkdir()
    for cam, extr in (("C2", EXTRINSICS_MATRIX), ("C10", EXTRINSICS_PLAIN)):
        (calib / "intrinsic_zero" / f"intr_{cam}.xml").write_text(INTRINSICS)
        (calib / "extrinsic" / f"extr_{cam}.xml").write_text(extr)
    (root / "annotations_positions" / "00000000.json").write_text(json.dumps([PERSON]))
    return root


def test_real_format_by_hand(tmp_path):
    data = read_wildtrack(_hand_made(tmp_path), unit="cm", noise=NO_NOISE)
    assert data.layout.sensor_ids == ["C10", "C2"]
    assert [c.name for c in data.cameras] == ["C2", "C10"]        # viewNum order: natural
    c10, c2 = data.layout.sensors["C10"], data.layout.sensors["C2"]
    assert np.allclose(c10.position, (0.0, -5.0, 2.0))
    assert np.allclose(c2.position, (3.0, -5.0, 2.0))
    assert np.allclose(rotation_rpy(*c10.orientation), rotation_rpy(0.0, 0.0, 90.0))
    assert np.allclose(c10.fov, [2 * math.degrees(math.atan(0.96)),
                                 2 * math.degrees(math.atan(0.54))])
    (frame,) = data.frames
    (person,) = frame.people
    assert person.id == "h7" and np.allclose(person.floor, (0.0, 5.0, 0.0))
    assert person.seen_by == ("C10",)
    (det,) = frame.detections
    assert (det.sensor, det.name, det.roi) == ("C10", "p7", (930.0, 560.0, 60.0, 180.0))
    point = data.layout.geometry("C10").to_psn(np.array(det.position))
    assert np.allclose(point, (0.0, 5.0, 1.0))
    assert frame.sources == {("C10", "p7"): "h7"}


def test_cameras_can_be_named_and_ordered(tmp_path):
    root = _hand_made(tmp_path)
    data = read_wildtrack(root, unit="cm", noise=NO_NOISE, cameras=["C10", "C2"])
    # viewNum 1 is now C2, 3 m to the side of C10: the same pixel's ray meets the floor 3 m
    # to the side.
    (det,) = data.frames[0].detections
    assert det.sensor == "C2"
    assert np.allclose(data.layout.geometry("C2").to_psn(np.array(det.position))[:2], (3.0, 5.0))


def test_sensor_ids_are_plain_names():
    assert sensor_id("CVLab1") == "CVLab1"
    assert sensor_id("cam-3") == "cam_3"
    assert sensor_id("1") == "c1"


# -- geometry helpers -----------------------------------------------------------------------
def test_rotation_vector_inverts_rodrigues():
    rng = np.random.default_rng(0)
    vectors = [rng.normal(size=3) for _ in range(50)]
    vectors += [np.array([math.pi, 0.0, 0.0]), np.array([0.0, 1.0, 1.0]) / math.sqrt(2) *
                (math.pi - 1e-6), np.zeros(3), np.array([1e-10, 0.0, 0.0])]
    for v in vectors:
        rot = rodrigues(v)
        assert np.allclose(rot @ rot.T, np.eye(3)) and np.linalg.det(rot) == pytest.approx(1.0)
        assert np.allclose(rodrigues(rotation_vector(rot)), rot, atol=1e-7)
    assert np.allclose(rodrigues([0.0, 0.0, math.pi / 2]), [[0, -1, 0], [1, 0, 0], [0, 0, 1]])


def test_rotation_vector_keeps_its_digits_near_a_half_turn():
    # A camera's rotation after turning a z-down world up is often near a half turn. There
    # the angle from acos alone was 1e-8 rad off, and the axis from the skew part 1e-12
    # (test_z_down_world_is_turned_up failed on some BLAS builds).
    rng = np.random.default_rng(1)
    for gap in (1e-2, 1e-4, 1e-6, 1e-8, 0.0):
        for _ in range(20):
            axis = rng.normal(size=3)
            v = axis / np.linalg.norm(axis) * (math.pi - gap)
            back = rotation_vector(rodrigues(v))
            assert np.allclose(rodrigues(back), rodrigues(v), rtol=0.0, atol=1e-12), (gap, v)


@pytest.mark.parametrize("rpy", [(0, 0, 0), (10, -20, 130), (-5, 35, -170), (0, 90, 30),
                                 (0, -90, -60), (3, 89.9, 10)])
def test_rpy_round_trip(rpy):
    rot = rotation_rpy(*rpy)
    assert np.allclose(rotation_rpy(*rpy_from_rotation(rot)), rot, atol=1e-9)


def test_undistort_inverts_the_lens_model():
    k = np.array([[1000.0, 0.0, 950.0], [0.0, 990.0, 530.0], [0.0, 0.0, 1.0]])
    coefficients = np.array([-0.3, 0.1, 0.001, -0.002, -0.02, 0.0, 0.0, 0.0])
    rng = np.random.default_rng(0)
    points = rng.uniform(-0.6, 0.6, (100, 2))
    pixels = distort(points, coefficients) @ k[:2, :2].T + k[:2, 2]
    assert np.allclose(undistort(pixels, k, coefficients), points, atol=1e-6)
    assert np.abs(undistort(pixels, k, np.zeros(8)) - points).max() > 0.01


def test_grids():
    assert WILDTRACK_GRID.point(0) == (-3.0, -9.0)
    assert WILDTRACK_GRID.point(481) == pytest.approx((-2.975, -8.975))
    assert MULTIVIEWX_GRID.point(2 * 1000 + 4) == pytest.approx((0.1, 0.05))
    assert WILDTRACK_GRID.position_id(*WILDTRACK_GRID.point(123456)) == 123456
    with pytest.raises(ValueError, match="off the grid"):
        MULTIVIEWX_GRID.position_id(-1.0, 0.0)


# -- errors ---------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def small(scenario, tmp_path_factory):
    root = tmp_path_factory.mktemp("wildtrack_small")
    write_wildtrack(root, scenario, unit="cm", frames=2)
    return root


def _edit(relative, change):
    def apply(root):
        path = root / relative
        path.write_text(change(path.read_text()))
        return path
    return apply


def _json_edit(change):
    def edit(text):
        records = json.loads(text)
        change(records)
        return json.dumps(records)
    return _edit("annotations_positions/00000001.json", edit)


def _remove(relative):
    def apply(root):
        path = root / relative
        shutil.rmtree(path) if path.is_dir() else path.unlink()
        return path
    return apply


def _add(relative, text):
    def apply(root):
        (root / relative).write_text(text)
        return root / relative
    return apply


EXTR_W3 = "calibrations/extrinsic/extr_w3.xml"
INTR_W2 = "calibrations/intrinsic_zero/intr_w2.xml"
BAD_FILES = {
    "no annotations folder": (_remove("annotations_positions"), "no annotations folder"),
    "no intrinsics folder": (_remove("calibrations/intrinsic_zero"), "no intrinsics folder"),
    "no extrinsics folder": (_remove("calibrations/extrinsic"), "no extrinsics folder"),
    "missing camera file": (_remove(EXTR_W3), "missing calibration file"),
    "bad XML": (_edit(EXTR_W3, lambda t: t[:-30]), "not valid XML"),
    "missing tvec": (_edit(EXTR_W3, lambda t: t.replace("tvec", "tvek")), "missing 'tvec'"),
    "short rvec": (_edit(EXTR_W3, lambda t: re.sub("<rvec>.*</rvec>", "<rvec>1 2</rvec>", t)),
                   "rvec: need shape 3"),
    "words in tvec": (_edit(EXTR_W3, lambda t: t.replace("<tvec>", "<tvec>one ")),
                      "not a list of numbers"),
    "2x3 camera_matrix": (_edit(INTR_W2, lambda t: t.replace("<rows>3</rows>", "<rows>2</rows>")
                                .replace(" 0 0 1</data>", "</data>")), "need shape 3x3"),
    "matrix size mismatch": (_edit(INTR_W2, lambda t: t.replace("<cols>3</cols>",
                                                                "<cols>4</cols>")),
                             "3x4 matrix with 9 numbers"),
    "bad camera_matrix": (_edit(INTR_W2, lambda t: t.replace("0 0 1</data>", "0 1 1</data>")),
                          "camera_matrix"),
    "bad JSON": (_edit("annotations_positions/00000001.json", lambda t: t[:-2]),
                 "not valid JSON"),
    "JSON not a list": (_edit("annotations_positions/00000001.json", lambda t: "{}"),
                        "must be a list of people"),
    "missing positionID": (_json_edit(lambda r: r[0].pop("positionID")),
                           "missing key 'positionID'"),
    "missing views": (_json_edit(lambda r: r[0].pop("views")), "missing key 'views'"),
    "missing xmin": (_json_edit(lambda r: r[0]["views"][0].pop("xmin")), "missing key 'xmin'"),
    "non-integer positionID": (_json_edit(lambda r: r[0].update(positionID=12.5)),
                               "positionID must be a whole number"),
    "text positionID": (_json_edit(lambda r: r[0].update(positionID="12")),
                        "positionID must be a whole number"),
    "negative positionID": (_json_edit(lambda r: r[0].update(positionID=-3)), "must be >= 0"),
    "viewNum out of range": (_json_edit(lambda r: r[0]["views"][0].update(viewNum=6)),
                             "viewNum 6 out of range"),
    "text box": (_json_edit(lambda r: r[0]["views"][0].update(ymax="12")), "must be a number"),
    "person twice": (_json_edit(lambda r: r.append(dict(r[0]))), "given twice"),
    "frame name": (_add("annotations_positions/frame_a.json", "[]"),
                   "file names must be numbers"),
}


@pytest.mark.parametrize("case", sorted(BAD_FILES))
def test_bad_file_names_the_file(case, small, tmp_path):
    root = tmp_path / "data"
    shutil.copytree(small, root)
    change, message = BAD_FILES[case]
    path = change(root)
    with pytest.raises(DatasetError, match=message) as info:
        read_wildtrack(root)
    assert str(path) in str(info.value)


def test_no_dataset_folder(tmp_path):
    with pytest.raises(DatasetError, match="no such dataset folder"):
        read_wildtrack(tmp_path / "nothing")


@pytest.mark.parametrize("kwargs, message", [
    ({"unit": "km"}, "unit"), ({"range_m": (5.0, 1.0)}, "range_m"), ({"rate": 0}, "rate"),
    ({"image_size": (1920,)}, "image_size"), ({"max_frames": 0}, "max_frames"),
    ({"cameras": ["w1", "w1"]}, "cameras")])
def test_bad_arguments(kwargs, message, small):
    with pytest.raises(ValueError, match=message):
        read_wildtrack(small, **kwargs)


def test_writer_refuses_people_off_the_grid(scenario, tmp_path):
    with pytest.raises(ValueError, match="off the grid"):
        write_wildtrack(tmp_path, scenario, grid=FloorGrid((3.0, 0.0), 0.025, 100), frames=1)
