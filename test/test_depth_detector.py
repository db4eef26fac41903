"""The depth human detector: settings, floor, background rules, analytic and rendered scenes.

Analytic tests build depth images by exact ray casting (floor, a wall, cylinder people and
boxes); acceptance tests render scenario sequences (test/scenarios/depth_*.yaml) with the
simulated Kinect and compare with the simulation's ground truth.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

import numpy as np
import pytest
import yaml
from scipy.optimize import linear_sum_assignment

from where_pkg.depth.camera import Intrinsics
from where_pkg.depth.background import BackgroundModel
from where_pkg.depth.detector import DetectorConfig, HumanDetector, detector_config
from where_pkg.depth.floor import FloorPlane
from where_pkg.sim.kinect import DepthRenderer, KinectModel, StaticScene
from where_pkg.config import parse_settings
from where_pkg.geometry import SensorGeometry
from where_pkg.config import ConfigError
from where_pkg.sim.body import BodyPose
from where_pkg.sim.scenario import Scenario, scenario_from_dict
from where_pkg.sim.single import World, true_geometry

SCENARIOS = Path(__file__).parent / "scenarios"
CONFIG = Path(__file__).resolve().parent.parent / "config"

#: A level Kinect 1 m over the floor at the psn origin, looking along +x (the paper's mounting).
LEVEL = SensorGeometry([0.0, 0.0, 1.0], [0.0, 0.0, 0.0], [57.0, 43.0], [0.5, 4.5], [320, 240])


# -- analytic depth images -------------------------------------------------------------------
@dataclass(frozen=True)
class Cylinder:
    """A person facing -x (a sensor at the origin): an elliptic cylinder to the shoulders,
    ``width`` across (y) and ``depth`` front to back (x, the detector's effective torso
    half depth), and a round head above it."""

    x: float
    y: float
    height: float = 1.75
    width: float = 0.22
    depth: float = 0.09

    @property
    def torso_psn(self) -> np.ndarray:
        return np.array([self.x, self.y, 0.575 * self.height])


def analytic_depth(geo: SensorGeometry, intr: Intrinsics, people=(), wall_x: float | None = 5.0,
                   boxes=()) -> np.ndarray:
    """Exact depth (uint16 mm) of the floor, a wall x = wall_x, cylinder people and boxes
    ((x0, x1, y0, y1, height), axis-aligned on the floor); 0 beyond 8 m."""
    d = np.stack(np.broadcast_arrays(intr.ray_x.astype(float)[None, :],
                                     intr.ray_y.astype(float)[:, None], 1.0), axis=-1)
    ray = d @ geo.optical_to_psn.T                  # psn direction per unit optical z
    o = geo.position
    with np.errstate(divide="ignore", invalid="ignore"):
        t = -o[2] / ray[..., 2]
        z = np.where(t > 0, t, np.inf)
        if wall_x is not None:
            t = (wall_x - o[0]) / ray[..., 0]
            z = np.where((t > 0) & (t < z), t, z)
        for person in people:
            for sx, sy, z0, z1 in ((person.depth, person.width, 0.0, 0.82 * person.height),
                                   (0.1, 0.1, 0.82 * person.height, person.height)):
                # In coordinates scaled by the semi-axes the cylinder is round, radius 1.
                ox, oy = (o[0] - person.x) / sx, (o[1] - person.y) / sy
                rx, ry = ray[..., 0] / sx, ray[..., 1] / sy
                a = rx ** 2 + ry ** 2
                b = ox * rx + oy * ry
                disc = b * b - a * (ox * ox + oy * oy - 1.0)
                t = (-b - np.sqrt(disc)) / a
                hz = o[2] + t * ray[..., 2]
                z = np.where((disc > 0) & (t > 0) & (hz >= z0) & (hz <= z1) & (t < z), t, z)
        for x0, x1, y0, y1, top in boxes:
            lo, hi = np.array([x0, y0, 0.0]), np.array([x1, y1, top])
            t1, t2 = (lo - o) / ray, (hi - o) / ray
            t_in = np.fmax.reduce(np.fmin(t1, t2), axis=-1)
            t_out = np.fmin.reduce(np.fmax(t1, t2), axis=-1)
            z = np.where((t_in <= t_out) & (t_in > 0) & (t_in < z), t_in, z)
    return np.where(np.isfinite(z) & (z < 8.0), np.rint(z * 1000.0), 0).astype(np.uint16)


def analytic_detector(geo: SensorGeometry = LEVEL, config: DetectorConfig = DetectorConfig(),
                      calibrated: SensorGeometry | None = None, **scene) -> HumanDetector:
    """A detector that has learned the analytic room (floor and wall) without people."""
    intr = Intrinsics.from_geometry(geo)
    det = HumanDetector(intr, calibrated or geo, config, "k1")
    det.learn_background([analytic_depth(geo, intr, **scene)])
    return det


def detect_analytic(people=(), geo: SensorGeometry = LEVEL, frames: int = 1, **kw):
    det = analytic_detector(geo)
    image = analytic_depth(geo, det.intrinsics, people, **kw)
    for _ in range(frames):
        found = det.detect(image)
    return det, found


def optical(geo: SensorGeometry, psn) -> np.ndarray:
    return geo.to_optical(np.asarray(psn, dtype=float))


# -- settings ---------------------------------------------------------------------------------
def test_default_config_is_valid_and_round_trips():
    cfg = detector_config({})
    assert cfg == DetectorConfig()
    cfg = detector_config({"cell": 0.04, "tracker": {"max_gap": 3}})
    assert cfg.cell == 0.04 and cfg.tracker.max_gap == 3
    assert detector_config(None) == DetectorConfig()


@pytest.mark.parametrize("raw, words", [
    ({"cel": 0.05}, ["detector", "cel"]),
    ({"cell": -0.05}, ["detector.cell", "-0.05"]),
    ({"cell": "big"}, ["detector.cell", "big"]),
    ({"absorb_frames": 2.5}, ["detector.absorb_frames", "2.5"]),
    ({"min_height": 2.5}, ["detector.max_height", "min_height"]),
    ({"bg_alpha": 0.0}, ["detector.bg_alpha", "0.0"]),
    ({"tracker": {"gate": 0}}, ["detector.tracker.gate", "0"]),
    ({"tracker": 5}, ["detector.tracker", "5"]),
    ([1, 2], ["detector", "[1, 2]"]),
])
def test_bad_config_names_key_and_value(raw, words):
    with pytest.raises(ConfigError) as err:
        detector_config(raw)
    for word in words:
        assert word in str(err.value)


@pytest.mark.parametrize("frame, words", [
    (np.zeros((240, 320), dtype=np.float32), ["float32", "uint16"]),
    (np.zeros((480, 640), dtype=np.uint16), ["(480, 640)", "(240, 320)"]),
    (np.zeros((240, 320, 1), dtype=np.uint16), ["(240, 320, 1)"]),
    ([[0, 0]], ["list"]),
])
def test_bad_frame_names_shape_and_dtype(frame, words):
    det = HumanDetector(Intrinsics.from_geometry(LEVEL), LEVEL, sensor="k1")
    with pytest.raises(ValueError) as err:
        det.detect(frame)
    for word in words + ["'k1'"]:
        assert word in str(err.value)
    with pytest.raises(ValueError):
        det.learn_background([])


# -- the floor --------------------------------------------------------------------------------
def test_floor_plane_from_geometry_gives_psn_height():
    geo = SensorGeometry([0.3, -0.2, 2.1], [2.0, 25.0, 40.0], [57, 43], [0.5, 4.5], [320, 240])
    plane = FloorPlane.from_geometry(geo)
    rng = np.random.default_rng(0)
    psn = rng.uniform([-3, -3, 0], [3, 3, 2.5], (50, 3))
    opt = geo.to_optical(psn)
    np.testing.assert_allclose(plane.height(opt), psn[:, 2], atol=1e-9)
    # point() inverts the floor coordinates and height.
    back = np.array([plane.point(p @ plane.across, p @ plane.along, h)
                     for p, h in zip(opt, psn[:, 2])])
    np.testing.assert_allclose(back, opt, atol=1e-9)


@pytest.mark.parametrize("pitch", [0.0, 20.0])
def test_floor_is_refined_from_a_miscalibrated_pose(pitch):
    truth = replace_pose(LEVEL, orientation=[0.0, pitch, 0.0])
    calibrated = replace_pose(truth, position=[0.03, -0.02, 1.05],
                              orientation=[1.2, pitch + 1.5, 0.7])
    true_floor = FloorPlane.from_geometry(truth)
    assert FloorPlane.from_geometry(calibrated).angle_to(true_floor) > 1.5
    # Boxes on the floor and the wall's foot must not tilt the fit.
    det = analytic_detector(truth, calibrated=calibrated, boxes=[(2.0, 2.6, 0.3, 0.9, 0.2)])
    assert det.floor.angle_to(true_floor) < 0.05
    assert abs(det.floor.offset - true_floor.offset) < 0.005


def test_floor_refinement_refuses_a_wild_fit():
    # Calibrated 0.5 m too high: nothing lies near the expected floor; the calibration stays.
    calibrated = replace_pose(LEVEL, position=[0.0, 0.0, 1.5])
    det = analytic_detector(LEVEL, calibrated=calibrated)
    assert det.floor is det.calibrated_floor
    assert det.refine_floor() is False


def replace_pose(geo: SensorGeometry, position=None, orientation=None) -> SensorGeometry:
    return SensorGeometry(geo.position if position is None else position,
                          geo.orientation if orientation is None else orientation,
                          geo.fov, geo.depth_range, geo.image_size)


# -- the background model ---------------------------------------------------------------------
def _model(**kw) -> BackgroundModel:
    cfg = DetectorConfig(**kw)
    bg = BackgroundModel((1, 4), cfg)
    bg.learn([np.array([[3.0, 3.0, 0.0, 3.0]], dtype=np.float32)] * 3)
    return bg


def _feed(bg: BackgroundModel, z, protect=(False,) * 4, times: int = 1) -> np.ndarray:
    z = np.asarray([z], dtype=np.float32)
    protect = np.asarray([protect], dtype=bool)
    for _ in range(times):
        classes = bg.classify(z)
        fg = bg.foreground(classes)
        bg.update(z, classes, protect)
    return fg[0]


def test_background_learned_from_the_median_and_zero_pixels_stay_unknown():
    bg = _model()
    np.testing.assert_allclose(bg.depth, [[3.0, 3.0, 0.0, 3.0]])
    # No reading: neither foreground nor background, and nothing changes.
    fg = _feed(bg, [0.0, 0.0, 0.0, 0.0], times=10)
    assert not fg.any()
    np.testing.assert_allclose(bg.depth, [[3.0, 3.0, 0.0, 3.0]])


def test_farther_reading_replaces_the_background_once_stable():
    bg = _model(stable_frames=3)
    assert not _feed(bg, [4.0, 3.0, 0.0, 3.0], times=2).any()
    assert bg.depth[0, 0] == pytest.approx(3.0)
    _feed(bg, [4.0, 3.0, 0.0, 3.0])
    assert bg.depth[0, 0] == pytest.approx(4.0)
    # A farther reading that does not repeat is noise, not the background.
    bg = _model(stable_frames=3)
    for far in (4.0, 5.0, 4.0, 5.0, 4.0):
        _feed(bg, [far, 3.0, 0.0, 3.0])
    assert bg.depth[0, 0] == pytest.approx(3.0)


def test_nearer_object_is_absorbed_unless_protected():
    bg = _model(absorb_frames=10)
    z = [2.0, 2.0, 0.0, 3.0]
    protect = (False, True, False, False)
    fg = _feed(bg, z, protect, times=9)
    assert fg[:2].all() and not fg[3]
    fg = _feed(bg, z, protect, times=1)
    assert fg[:2].all()                        # still foreground this frame ...
    assert bg.depth[0, 0] == pytest.approx(2.0)   # ... then the moved chair is background
    assert bg.depth[0, 1] == pytest.approx(3.0)   # the protected person is not
    assert _feed(bg, z, protect, times=100)[1]
    # One unprotected frame in a long protected run does not absorb either.
    _feed(bg, z, (False,) * 4)
    assert _feed(bg, z, protect, times=5)[1]


def test_unknown_pixel_is_foreground_until_its_reading_is_stable():
    bg = _model(stable_frames=3)
    assert _feed(bg, [3.0, 3.0, 2.5, 3.0], times=3)[2]
    assert bg.depth[0, 2] == pytest.approx(2.5)
    assert not _feed(bg, [3.0, 3.0, 2.5, 3.0])[2]


# -- analytic scenes -------------------------------------------------------------------------
def test_empty_room_and_low_boxes_give_nothing():
    det, found = detect_analytic(frames=3)
    assert found == []
    # A chair-high box (0.9 m) and a table-high one that appear after the background.
    det, found = detect_analytic(boxes=[(2.0, 2.45, 0.2, 0.65, 0.9), (3.0, 3.8, -1.0, -0.2, 0.75)],
                                 frames=3)
    assert found == []


@pytest.mark.parametrize("x, y", [(1.2, 0.0), (2.5, 0.3), (3.9, -0.8)])
def test_one_person_found_at_their_torso(x, y):
    person = Cylinder(x, y)
    det, found = detect_analytic([person])
    assert len(found) == 1
    d = found[0]
    truth = optical(LEVEL, person.torso_psn)
    # The torso centre, not the visible surface in front of it.
    assert np.linalg.norm(np.array(d.position) - truth) < 0.05
    assert d.sensor == "k1" and d.name == "p01" and 0.0 < d.confidence <= 1.0
    u, v = det.intrinsics.project(truth[None])[0]
    x0, y0, w, h = d.roi
    assert x0 <= u <= x0 + w and y0 <= v <= y0 + h
    if x >= 2.5:   # head in the image: reported at its top
        head = dict(zip(d.joint_names, d.joints))["head"]
        assert LEVEL.to_psn(np.array(head))[2] == pytest.approx(person.height, abs=0.05)


def test_two_people_side_by_side_and_in_depth_are_two():
    det, found = detect_analytic([Cylinder(2.5, 0.25), Cylinder(2.5, -0.25, 1.65)])
    assert len(found) == 2
    det, found = detect_analytic([Cylinder(2.0, 0.0), Cylinder(3.0, -0.3, 1.85)])
    assert len(found) == 2
    names = {d.name for d in found}
    assert len(names) == 2


def test_person_at_the_image_border_has_a_clipped_roi():
    edge = 2.5 * math.tan(math.radians(28.5))
    det, found = detect_analytic([Cylinder(2.5, -edge)])       # half out, on the right
    assert len(found) == 1
    x0, y0, w, h = found[0].roi
    assert x0 + w == det.intrinsics.width and 0 < w < 40
    truth = optical(LEVEL, Cylinder(2.5, -edge).torso_psn)
    assert abs(found[0].position[0] - truth[0]) < 0.15


# -- rendered scenes --------------------------------------------------------------------------
@dataclass
class Case:
    """A rendered test scene: its file's settings, the scenario, renderer and detector."""

    spec: dict
    scenario: Scenario
    truth: SensorGeometry
    intrinsics: Intrinsics
    renderer: DepthRenderer
    detector: HumanDetector


def load_case(name: str, config: DetectorConfig | None = None,
              calibration: tuple | None = None, learn: bool = True) -> Case:
    """Build a scene from ``test/scenarios/<name>.yaml``; ``calibration`` = (position
    offset, orientation offset) of the detector's pose from the true one."""
    spec = yaml.safe_load((SCENARIOS / f"{name}.yaml").read_text())
    return build_case(spec, scenario_from_dict(spec["scenario"], source=name, base_dir=CONFIG),
                      config, calibration, learn)


def build_case(spec: dict, scenario: Scenario, config: DetectorConfig | None = None,
               calibration: tuple | None = None, learn: bool = True, seed: int = 0) -> Case:
    sensor = spec["sensor"]
    truth = true_geometry(scenario, sensor)
    intr = Intrinsics.from_geometry(truth, spec["size"])
    scene = StaticScene.from_scenario(scenario)
    renderer = DepthRenderer(truth, intr, scene, KinectModel(), np.random.default_rng(seed))
    if config is None:
        config = parse_settings(DetectorConfig, spec.get("detector", {}), "detector")
    calibrated = truth
    if calibration is not None:
        calibrated = replace_pose(truth, truth.position + np.asarray(calibration[0]),
                                  truth.orientation + np.asarray(calibration[1]))
    det = HumanDetector(intr, calibrated, config, sensor)
    n_learn = spec.get("learn_frames", 5) if learn else 0
    if n_learn:
        empty = renderer
        if spec.get("learn_without_furniture"):
            empty = DepthRenderer(truth, intr, StaticScene(scene.walls), KinectModel(),
                                  np.random.default_rng(seed + 1))
        det.learn_background([empty.render([]) for _ in range(n_learn)])
    return Case(spec, scenario, truth, intr, renderer, det)


@dataclass
class Step:
    frame: int
    bodies: list
    torso: np.ndarray         # (n, 3) true torso centres, true optical frame
    depth: np.ndarray
    found: list


def play(case: Case, frames: int | None = None) -> Iterator[Step]:
    world = World(case.scenario)
    for f in range(frames or case.spec["frames"]):
        wf = world.step()
        bodies = [BodyPose.from_joints(j) for j in wf.joints]
        depth = case.renderer.render(bodies)
        found = case.detector.detect(depth, stamp=wf.time)
        yield Step(f, bodies, case.truth.to_optical(wf.torso), depth, found)


def in_view_fraction(case: Case, step: Step) -> np.ndarray:
    """Fraction of each body's width inside the image sideways."""
    half = math.tan(math.radians(case.intrinsics.fov[0] / 2.0))
    radius = np.array([b.radius for b in step.bodies])
    x, z = step.torso[:, 0], step.torso[:, 2]
    edge = half * z
    shown = np.minimum(edge, x + radius) - np.maximum(-edge, x - radius)
    return np.clip(shown / (2 * radius), 0.0, 1.0)


def unoccluded_fraction(case: Case, step: Step) -> np.ndarray:
    """Fraction of each body's pixels not hidden by someone nearer."""
    _, label = case.renderer.ideal(step.bodies)
    out = []
    for i, body in enumerate(step.bodies):
        alone = np.count_nonzero(case.renderer.ideal([body])[1] == 0)
        out.append(np.count_nonzero(label == i) / alone if alone else 0.0)
    return np.array(out)


def match(found, torso: np.ndarray, gate: float = 0.5) -> list[tuple[int, int, float]]:
    """(detection, person, distance) pairs, nearest first, within the gate."""
    if not found or not len(torso):
        return []
    pos = np.array([d.position for d in found])
    dist = np.linalg.norm(pos[:, None] - torso[None], axis=-1)
    rows, cols = linear_sum_assignment(dist)
    return [(r, c, dist[r, c]) for r, c in zip(rows, cols) if dist[r, c] <= gate]


def score(case: Case, frames: int | None = None) -> dict:
    """Recall over the judged people, precision over all detections, torso errors."""
    judged = case.spec["judged"]
    hits = judged_n = false = total = 0
    errors = []
    for step in play(case, frames):
        z = step.torso[:, 2]
        judge = ((z >= judged["depth"][0]) & (z <= judged["depth"][1])
                 & (in_view_fraction(case, step) >= 1.0)
                 & (unoccluded_fraction(case, step) >= judged["visible"]))
        pairs = match(step.found, step.torso)
        seen = {c for _, c, _ in pairs}
        judged_n += int(judge.sum())
        hits += sum(1 for i in np.flatnonzero(judge) if i in seen)
        errors += [e for _, c, e in pairs if judge[c]]
        total += len(step.found)
        false += len(step.found) - len(pairs)
        assert len({d.name for d in step.found}) == len(step.found)
    return {"recall": hits / judged_n, "precision": 1.0 - false / max(total, 1),
            "median_error": float(np.median(errors)), "judged": judged_n}


@pytest.mark.parametrize("name", ["depth_walkers", "depth_walkers_high"])
def test_walkers_found_accurately(name):
    case = load_case(name)
    result = score(case)
    expect = case.spec["expect"]
    assert result["judged"] >= case.spec["frames"]   # about one judged person a frame or more
    assert result["recall"] >= expect["recall"], result
    assert result["precision"] >= expect["precision"], result
    assert result["median_error"] <= expect["median_error"], result


def test_walkers_found_with_a_miscalibrated_pose():
    # 5 cm on every axis and 1 degree on every angle off the true pose.
    case = load_case("depth_walkers", calibration=([0.05, -0.05, 0.05], [1.0, 1.0, 1.0]))
    result = score(case, frames=90)
    assert result["recall"] >= case.spec["expect"]["recall"], result
    assert result["precision"] >= case.spec["expect"]["precision"], result
    assert result["median_error"] <= case.spec["expect"]["median_error"], result


def test_people_in_view_from_the_first_frame_without_a_learned_background():
    # Nothing learned: the first frame is the background, people included; as they walk
    # away the farther readings replace them and from then on they are found.
    case = load_case("depth_walkers", learn=False)
    hits = judged = 0
    for step in play(case, 150):
        if step.frame == 0:
            assert step.found == []
        if step.frame < 60:
            continue
        judge = (in_view_fraction(case, step) >= 1.0) & (unoccluded_fraction(case, step) >= 0.7)
        seen = {c for _, c, _ in match(step.found, step.torso)}
        judged += int(judge.sum())
        hits += sum(1 for i in np.flatnonzero(judge) if i in seen)
        assert len(step.found) <= len(step.bodies)
    assert hits / judged >= 0.95


@pytest.mark.parametrize("name", ["depth_side_by_side", "depth_in_depth", "depth_standing"])
def test_people_counted_in_every_frame(name):
    case = load_case(name)
    want = case.spec["expect"]["count"]
    names = set()
    for step in play(case):
        pairs = match(step.found, step.torso, gate=0.3)
        assert len(step.found) == want, (step.frame, [d.position for d in step.found])
        assert len({d.name for d in step.found}) == want
        assert len(pairs) == want, step.frame
        names |= {d.name for d in step.found}
    assert len(names) == want     # nobody renamed


def assert_each_person_found_alone(case: Case, step: Step) -> None:
    """One detection per person of the scene, each nearer to its own person than to anyone
    else and within the scene's ``floor_error`` of their torso on the floor."""
    expect = case.spec["expect"]
    assert len(step.found) == expect["count"], (step.frame, [d.position for d in step.found])
    pos = np.array([d.position for d in step.found])
    floor = np.hypot(pos[:, None, 0] - step.torso[None, :, 0],
                     pos[:, None, 2] - step.torso[None, :, 2])
    assert sorted(np.argmin(floor, axis=1).tolist()) == list(range(expect["count"]))
    assert floor.min(axis=0).max() <= expect["floor_error"], (step.frame, floor.min(axis=0))


def test_half_hidden_person_behind_another_found_at_their_torso():
    # Each far person 0.65-0.8 m behind a nearer one is half hidden by them: found as their
    # own detection (not merged into the nearer one's), its centre placed from the edge
    # that is seen (the mean of the seen half is ~0.18 m off towards it).
    case = load_case("depth_occl_behind")
    expect = case.spec["expect"]
    lo, hi = expect["visible"]
    for step in play(case):
        visible = unoccluded_fraction(case, step)
        assert all(lo <= visible[i] <= hi for i in expect["hidden"]), visible
        assert_each_person_found_alone(case, step)


def test_people_close_one_behind_the_other_are_two():
    # Walking 0.46 m apart, the farther one taller and to one side: their shoulders and arms
    # come within a cell or two on the floor grid, and must not join them (issue 17: two
    # people >= 0.45 m apart and >= 60 % visible are two).
    case = load_case("depth_behind_close")
    for step in play(case):
        visible = unoccluded_fraction(case, step)
        assert visible.min() >= case.spec["expect"]["visible"], visible
        assert_each_person_found_alone(case, step)


def test_person_near_the_sensor_cut_by_the_image_top_is_reported_once():
    # Each end of the cut outline is a peak; the cut is no dip between them (issue 17: no
    # person reported twice by one unit).
    case = load_case("depth_near_cut")
    counts = [len(step.found) for step in play(case)]
    assert max(counts) == 1, counts
    assert counts.count(1) >= 0.9 * len(counts), counts


@pytest.mark.parametrize("learn", [True, False])
def test_empty_room_gives_nothing(learn):
    case = load_case("depth_empty", learn=learn)
    for step in play(case):
        assert step.found == [], step.frame


def test_person_at_the_border_found_with_clipped_roi():
    case = load_case("depth_border")
    for step in play(case):
        assert len(step.found) == 1
        x0, y0, w, h = step.found[0].roi
        assert x0 + w == case.intrinsics.width
        assert w < 0.75 * case.intrinsics.fx * 2 * step.bodies[0].radius / step.torso[0, 2]
        assert y0 >= 0 and y0 + h <= case.intrinsics.height


def test_furniture_after_the_background_gives_nothing_and_is_absorbed():
    case = load_case("depth_chair")
    det = case.detector
    furniture = case.renderer.background < case.renderer.background.max() - 0.05
    furniture &= np.isfinite(case.renderer.background)
    absorb = det.config.absorb_frames
    for step in play(case):
        assert step.found == []
        fg = det.foreground(step.depth)
        on_furniture = int(np.count_nonzero(fg & furniture[np.ix_(det.rows, det.cols)]))
        if step.frame == 0:
            first = on_furniture
            assert first > 200                   # it is foreground at first ...
        if step.frame > absorb + 5:
            assert on_furniture < 0.05 * first   # ... and background later (pixels at its
        #                                          edges read 0 half the time: they take longer)
    assert on_furniture < 10


def test_walking_into_view_found_within_3_frames_and_keeps_one_name():
    case = load_case("depth_walk_in")
    expect = case.spec["expect"]
    n = len(case.scenario.scripted)
    first_in = [None] * n
    first_found = [None] * n
    names: list[set] = [set() for _ in range(n)]
    for step in play(case):
        shown = in_view_fraction(case, step)
        for d, i, _ in match(step.found, step.torso, gate=0.4):
            names[i].add(step.found[d].name)
            if first_found[i] is None:
                first_found[i] = step.frame
        for i in range(n):
            if first_in[i] is None and shown[i] >= expect["in_view"]:
                first_in[i] = step.frame
    for i in range(n):
        assert first_in[i] is not None and first_found[i] is not None
        assert first_found[i] - first_in[i] <= expect["within_frames"], (i, first_in, first_found)
        assert len(names[i]) == 1, names


def test_raised_hands_reported_on_the_persons_side():
    case = load_case("depth_gesture")
    expect = case.spec["expect"]
    world_hands = {"left_hand": 6, "right_hand": 9}      # JOINT_NAMES indices
    checked = 0
    world = World(case.scenario)
    for f in range(case.spec["frames"]):
        wf = world.step()
        bodies = [BodyPose.from_joints(j) for j in wf.joints]
        found = case.detector.detect(case.renderer.render(bodies))
        if f < expect["from_frame"]:
            continue
        torso = case.truth.to_optical(wf.torso)
        for d, i, _ in match(found, torso):
            raised = "left_hand" if case.scenario.scripted[i].gestures[0].arm == "left" \
                else "right_hand"
            joints = dict(zip(found[d].joint_names, found[d].joints))
            assert raised in joints, (f, i, found[d].joint_names)
            assert ({"left_hand", "right_hand"} - {raised}).isdisjoint(joints)
            truth = case.truth.to_optical(wf.joints[i, world_hands[raised]])
            assert np.linalg.norm(np.array(joints[raised]) - truth) <= expect["hand_error"]
            checked += 1
    assert checked >= 30


# -- crossings -------------------------------------------------------------------------------
def crossing_scenes(spec: dict) -> Iterator[list[dict]]:
    """Scripted pairs of walkers crossing, drawn from the ranges of depth_crossings.yaml."""
    rng = np.random.default_rng(spec["seed"])
    side, deep = spec["sideways"], spec["in_depth"]
    for _ in range(side["count"]):
        near = rng.uniform(*side["depth"])
        far = near + rng.uniform(*side["gap"])
        v_near, v_far = rng.uniform(*side["speed"], size=2)
        t_c = rng.uniform(*side["cross_time"])
        end = spec["duration"]
        yield [{"path": [[0.0, near, v_near * t_c], [end, near, -v_near * (end - t_c)]]},
               {"path": [[0.0, far, -v_far * t_c], [end, far, v_far * (end - t_c)]]}]
    for _ in range(deep["count"]):
        a, b = deep["ends"]
        gap = rng.uniform(*deep["separation"])
        mid = rng.uniform(*deep["offset"])
        v1, v2 = rng.uniform(*deep["speed"], size=2)
        yield [{"path": [[0.0, a, mid + gap / 2], [(b - a) / v1, b, mid + gap / 2]]},
               {"path": [[0.0, b, mid - gap / 2], [(b - a) / v2, a, mid - gap / 2]]}]


def test_crossings_keep_their_names():
    spec = yaml.safe_load((SCENARIOS / "depth_crossings.yaml").read_text())
    kept = total = 0
    failures = []
    for k, people in enumerate(crossing_scenes(spec)):
        scenario = scenario_from_dict(
            {"layout": spec["layout"], "room": spec["room"], "people": people,
             "duration": spec["duration"], "seed": spec["seed"] + k}, base_dir=CONFIG)
        case = build_case(dict(spec, frames=scenario.n_frames), scenario, seed=k)
        names: list[list[str]] = [[], []]
        for step in play(case):
            for d, i, e in match(step.found, step.torso, gate=0.4):
                names[i].append(step.found[d].name)
        ok = all(len(n) >= 20 for n in names)
        if ok:
            fifth = [max(len(n) // 5, 1) for n in names]
            first = [max(set(n[:f]), key=n[:f].count) for n, f in zip(names, fifth)]
            last = [max(set(n[-f:]), key=n[-f:].count) for n, f in zip(names, fifth)]
            ok = first == last and first[0] != first[1]
        kept += ok
        total += 1
        if not ok:
            failures.append(people)
    assert total == spec["sideways"]["count"] + spec["in_depth"]["count"]
    assert kept / total >= spec["expect"]["kept"], failures
