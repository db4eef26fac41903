"""Tests of the simulator's domain-shift knobs (position noise, surface offset, outliers,
camera units, snapshots, straddling pairs, declared measurements) and of where_oracle."""
import math

import numpy as np
import pytest

from where_pkg.cli import sim as sim_cli
from where_pkg.evaluation.oracle import ORACLE, oracle_layout
from where_pkg.evaluation.runner import score_frames, score_run
from where_pkg.evaluation.suite import Run, load_suite
from where_pkg.tracking.global_tracker import GlobalTrackerConfig
from where_pkg.config import ConfigError, read_yaml
from where_pkg.layout import load_layout
from where_pkg.sensors import Measurement
from where_pkg.sim import Simulation, scenario_from_dict
from where_pkg.sim.single import World

PAPER = read_yaml("config/scenarios/paper_crowd.yaml", "scenario")
RING6 = read_yaml("config/scenarios/ring6_crowd.yaml", "scenario")
PLAZA = read_yaml("config/scenarios/plaza_crowd.yaml", "scenario")
#: Every error off: reports are exact but for the knob under test.
EXACT = {"calibration_error": {}, "depth_noise": 0.0, "lateral_noise": 0.0,
         "surface_bias": 0.0, "miss_rate": 0.0}


def declared(*args) -> Measurement:
    """A measurement as a layout states it."""
    return Measurement(*args, declared=True)


def scenario(base=PAPER, **changes):
    return scenario_from_dict({**base, "duration": 3.0, **changes}, base_dir="config/scenarios")


def reports(sc, frames=None):
    """(sensor, report in psn through the calibration, true torso, true floor point) of every
    detection of a person whose box no image side cuts (a cut box moves the report)."""
    layout = sc.layout
    out = []
    for frame in frames if frames is not None else Simulation(sc).run():
        people = {p.id: p for p in frame.people}
        for det in frame.detections:
            pid = frame.sources[(det.sensor, det.name)]
            width = layout.sensors[det.sensor].image_size[0]
            if pid is None or det.roi[0] <= 0 or det.roi[0] + det.roi[2] >= width:
                continue
            geo = layout.geometry(det.sensor)
            out.append((det.sensor, geo.to_psn(np.array(det.position)),
                        np.array(people[pid].torso), np.array(people[pid].floor)))
    assert len(out) > 100
    return out


def test_position_noise_has_the_stated_floor_spread():
    sigma = 0.1
    rows = reports(scenario(**EXACT, position_noise=sigma))
    error = np.array([psn - torso for _, psn, torso, _ in rows])
    assert np.std(error[:, 0]) == pytest.approx(sigma, rel=0.1)
    assert np.std(error[:, 1]) == pytest.approx(sigma, rel=0.1)
    assert np.abs(error[:, :2].mean(axis=0)).max() < 0.02
    assert np.abs(error[:, 2]).max() < 1e-9                       # on the floor plane only
    exact = np.array([psn - torso for _, psn, torso, _ in reports(scenario(**EXACT))])
    assert np.abs(exact).max() < 1e-9


def test_a_knob_leaves_walks_misses_and_poses_as_they_were():
    plain, noisy = scenario(), scenario(position_noise=0.2, outlier_rate=0.1)
    a, b = Simulation(plain).run(), Simulation(noisy).run()
    assert [f.people for f in a] == [f.people for f in b]
    assert [sorted(f.sources.items()) for f in a] == [sorted(f.sources.items()) for f in b]
    assert any(x.position != y.position for x, y in zip(a[5].detections, b[5].detections))
    defaults = scenario(position_noise=0.0, surface_offset=0.0, outlier_rate=0.0,
                        unit_kind="depth", snapshot=False)
    assert Simulation(defaults).run() == a


@pytest.mark.parametrize("bias", [0.0, 0.5])
def test_surface_offset_moves_reports_towards_the_sensor(bias):
    offset, radius = 0.2, 0.22
    sc = scenario(**{**EXACT, "surface_bias": bias}, surface_offset=offset,
                  body={"radius": radius})
    along, across = [], []
    for sid, psn, torso, _ in reports(sc):
        ray = torso - sc.layout.geometry(sid).position
        ray /= np.linalg.norm(ray)
        shift = torso - psn
        along.append(shift @ ray)
        across.append(np.linalg.norm(shift - (shift @ ray) * ray))
    assert np.mean(along) == pytest.approx(offset + bias * radius, abs=1e-6)
    assert max(across) < 1e-6


def test_outliers_jump_the_stated_share_by_the_stated_size():
    rows = reports(scenario(**EXACT, outlier_rate=0.1, outlier_noise=1.0, duration=6.0))
    error = np.array([psn[:2] - torso[:2] for _, psn, torso, _ in rows])
    jumped = np.hypot(*error.T) > 1e-6
    assert jumped.mean() == pytest.approx(0.1, abs=0.03)
    assert np.std(error[jumped]) == pytest.approx(1.0, rel=0.15)


def plaza(**changes):
    return scenario(PLAZA, **{"calibration_error": {}, "miss_rate": 0.0, "people": 12,
                              **changes})


def test_camera_reports_the_floor_point_under_the_box():
    """On the floor, under the person; exactly so on the optical axis, and off it by what a
    box's bottom centre is off the feet in a camera looking down (verticals slant)."""
    sc = plaza(pixel_noise=0.0)
    assert sc.layout.sensors["c1"].measurement == declared("centre")
    for sid, psn, _, floor in reports(sc):
        geo = sc.layout.geometry(sid)
        off_axis = abs(math.degrees(math.atan2(*geo.to_optical(floor)[[0, 2]])))
        assert abs(psn[2]) < 1e-9
        assert math.dist(psn[:2], floor[:2]) < 0.01 + 0.007 * off_axis


def test_camera_error_grows_with_range():
    """The same pixel noise moves far foot points more than near ones (the same frames with
    and without it: the noise is the only difference)."""
    exact, noisy = (reports(plaza(pixel_noise=px, duration=4.0)) for px in (0.0, 2.0))
    assert len(exact) == len(noisy)
    layout = plaza().layout
    moved = np.array([math.dist(a[1][:2], b[1][:2]) for a, b in zip(exact, noisy)])
    reach = np.array([math.dist(floor[:2], layout.geometry(s).position[:2])
                      for s, _, _, floor in exact])
    near, far = reach < 10.0, reach > 16.0
    assert near.sum() > 50 and far.sum() > 50
    assert np.sqrt(np.mean(moved[far] ** 2)) > 2.0 * np.sqrt(np.mean(moved[near] ** 2))


def test_camera_sees_through_its_calibration():
    """A camera off by a degree of pitch puts far people farther off than near ones."""
    sc = plaza(pixel_noise=0.0, calibration_error={"pitch": 1.0, "model": "fixed"})
    rows = reports(sc)
    error = np.array([np.hypot(*(psn[:2] - floor[:2])) for _, psn, _, floor in rows])
    reach = np.array([np.hypot(*(floor[:2] - sc.layout.geometry(s).position[:2]))
                      for s, _, _, floor in rows])
    assert error[reach > 16.0].min() > error[reach < 10.0].max()


def test_camera_does_not_report_a_person_whose_feet_are_cut_off():
    """3.5 m in front of c1 (4 m up, looking 20 degrees down) the torso is in the image
    and the feet below it: a depth unit reports the person, a camera does not."""
    person = {"people": [{"at": [2.47, 2.47]}], "room": {"x": [1.0, 19.0], "y": [1.0, 19.0]}}
    depth = Simulation(plaza(unit_kind="depth", **person)).run()
    camera = Simulation(plaza(**person)).run()
    assert all("c1" in f.people[0].seen_by for f in depth)
    assert not any("c1" in f.people[0].seen_by for f in camera)
    assert all(f.people[0].seen_by for f in camera)              # the others see the feet


def test_a_cameras_false_reports_are_floor_points_in_its_view():
    """A camera reports a false box as it reports a real one: the floor point under its foot,
    through its calibration, within its depth range (not a point in mid-air or underground)."""
    sc = plaza(false_positive_rate=0.5, duration=4.0)
    ghosts = [d for f in Simulation(sc).run() for d in f.detections
              if f.sources[(d.sensor, d.name)] is None]
    assert len(ghosts) > 100
    for det in ghosts:
        geo = sc.layout.geometry(det.sensor)
        assert abs(geo.to_psn(np.array(det.position))[2]) < 1e-9
        assert geo.depth_range[0] <= det.position[2] <= geo.depth_range[1]


def test_snapshot_frames_are_independent():
    sc = scenario(snapshot=True, rate=0.1, duration=200.0, false_positive_rate=0.5)
    frames = Simulation(sc).run()
    assert len(frames) == 20
    names = [{(d.sensor, d.name) for d in f.detections} for f in frames]
    assert all(names[k].isdisjoint(names[k + 1]) for k in range(len(frames) - 1))
    floor = np.array([[p.floor[:2] for p in f.people] for f in frames])    # (frames, n, 2)
    steps = np.hypot(*(floor[1:] - floor[:-1]).transpose(2, 0, 1))
    assert np.median(steps) > 1.0                               # walking: ~0.05 m a frame
    x, y = floor[:-1, :, 0].ravel(), floor[1:, :, 0].ravel()
    assert abs(np.corrcoef(x, y)[0, 1]) < 0.3
    gaps = np.hypot(*(floor[:, :, None] - floor[:, None]).transpose(3, 0, 1, 2))
    gaps[:, np.arange(8), np.arange(8)] = np.inf
    assert gaps.min() >= sc.motion.min_spacing
    inner = sc.room.inset(sc.body.radius[0])
    assert inner.x[0] <= floor[..., 0].min() and floor[..., 0].max() <= inner.x[1]
    world = World(sc)
    assert all(np.allclose(world.step().torso[:, :2], floor[k]) for k in range(5))


@pytest.mark.parametrize("base", [PAPER, RING6, PLAZA], ids=["paper", "ring6", "plaza"])
def test_straddling_pairs_straddle_a_view_border(base):
    people = {"walkers": 4, "straddling": {"pairs": 2, "spacing": [0.3, 0.5]}}
    sc = scenario(base, people=people, duration=8.0)
    sim = Simulation(sc)
    first = len(sc.scripted) - 2 * len(sc.straddling)
    assert len(sc.straddling) == 2
    assert len({(p.sensor, p.side) for p in sc.straddling}) == 2
    walked = np.zeros(2)
    frames = sim.run()
    for k, frame in enumerate(frames):
        for j, pair in enumerate(sc.straddling):
            inside, outside = frame.people[first + 2 * j], frame.people[first + 2 * j + 1]
            geo = sim.true_geometries[pair.sensor]
            assert geo.in_view(np.array(inside.torso), vertical=False)
            assert not geo.in_view(np.array(outside.torso), vertical=False)
            gap = math.dist(inside.floor[:2], outside.floor[:2])
            assert 0.3 <= gap <= 0.5 and gap == pytest.approx(pair.spacing)
            assert any(sim.true_geometries[w].in_view(np.array([inside.torso, outside.torso]),
                                                      vertical=False).all()
                       for w in sc.layout.sensor_ids if w != pair.sensor)
            if k:
                walked[j] += math.dist(inside.floor[:2], frames[k - 1].people[
                    first + 2 * j].floor[:2])
    assert walked.min() > 2.0
    again = scenario(base, people=people, duration=8.0, seed=base["seed"] + 1)
    assert [p.spacing for p in again.straddling] != [p.spacing for p in sc.straddling]


def test_straddling_is_redrawn_for_a_new_seed_and_duration():
    sc = scenario(people={"walkers": 2, "straddling": {"pairs": 1}})
    other = sc.with_overrides(seed=7, duration=20.0)
    assert other.straddling[0].inside.path != sc.straddling[0].inside.path
    assert other.straddling[0].inside.path[-1][0] >= 20.0
    assert other.straddling == scenario(people={"walkers": 2, "straddling": {"pairs": 1}},
                                        seed=7, duration=20.0).straddling


def test_declare_states_what_the_units_report(tmp_path):
    def stated(sc):
        return {cfg.measurement for cfg in sc.layout.sensors.values()}

    assert stated(scenario()) == {declared("surface", 0.5 * 0.225)}
    assert stated(scenario(surface_offset=0.1)) == {declared("surface", 0.5 * 0.225 + 0.1)}
    assert stated(scenario(surface_bias=0.0)) == {declared("centre")}
    assert stated(scenario(unit_kind="camera")) == {declared("centre")}
    assert stated(scenario(declare=False)) == {Measurement()}
    assert scenario(declare=False).layout.to_dict() == load_layout(
        "config/paper.yaml").to_dict()
    own = load_layout("config/paper.yaml").to_dict()
    own["sensors"]["id1"]["measurement"] = {"point": "surface", "offset": 0.3, "noise": 0.1}
    layout = scenario(layout=own).layout
    assert layout.sensors["id1"].measurement == declared("surface", 0.3, 0.1)
    assert layout.sensors["id2"].measurement == declared("surface", 0.5 * 0.225)
    path = tmp_path / "sc.yaml"
    path.write_text("layout: paper.yaml\npeople: 2\nsurface_offset: 0.05\nduration: 0.1\n")
    out = tmp_path / "layout.yaml"
    assert sim_cli.main(["--scenario", str(path), "-o", str(tmp_path / "d.jsonl"),
                         "--layout-out", str(out), "--quiet"]) == 0
    written = load_layout(str(out))
    assert written.sensors["id3"].measurement == declared("surface", 0.5 * 0.225 + 0.05)


def test_where_oracle_is_told_the_true_error_model():
    calibration = {"translation": 0.1, "rotation": 2.0, "model": "fixed"}
    sc = scenario(declare=False, position_noise=0.1, lateral_noise=0.0, surface_bias=0.0,
                  surface_offset=0.2, calibration_error=calibration)
    layout = oracle_layout(sc)
    assert layout.fusion.method == "where"
    told = layout.fusion.rule_options("where")
    assert (told.calibration_error.translation, told.calibration_error.rotation) == (0.1, 2.0)
    assert told.depth_noise == sc.observation.depth_noise
    for cfg in layout.sensors.values():
        assert (cfg.measurement.point, cfg.measurement.offset) == ("surface", 0.2)
        # 0.1 m of position noise and a little depth noise at a few metres
        assert 0.1 < cfg.measurement.noise < 0.13
    cameras = oracle_layout(plaza(calibration_error={"pitch": 0.1}))
    camera = cameras.sensors["c1"].measurement
    assert camera.point == "centre" and 0.05 < camera.noise < 0.5
    # 2 px on a 1371 px focal length and 0.1 degree of pitch, seen from 3.5-4 m up
    told = cameras.fusion.rule_options("where").depth_noise
    assert told == pytest.approx(math.hypot(2.0 / 1371.0, math.radians(0.1)) / 3.83, rel=0.03)


def test_where_oracle_scores_in_a_run_and_only_there():
    data = {**PAPER, "duration": 1.0, "people": 3, "declare": False}
    rows = score_run(Run("base", "paper", None, 1, data, "config/scenarios"),
                     ["where", ORACLE], 0.5, GlobalTrackerConfig())
    assert [r["method"] for r in rows] == ["where", ORACLE]
    assert 0.0 <= rows[1]["count_exact_rate"] <= 1.0 and rows[1]["frames"] == 30
    sc = scenario_from_dict(data, base_dir="config/scenarios")
    with pytest.raises(ConfigError, match=ORACLE):
        score_frames(sc.layout, Simulation(sc).run(), [ORACLE], 0.5)


def test_the_shift_suite_is_valid():
    suite = load_suite("shift")
    assert ORACLE in suite.methods
    assert all(run.data["declare"] is False for run in suite.runs)
    cases = {run.case for run in suite.runs}
    assert {"plaza", "paper_snapshot", "ring6_straddling"} <= cases
    noise = sorted({run.x for run in suite.runs if run.group == "position_noise"})
    assert noise[0] <= 0.02 and noise[-1] >= 0.3
    noisy_snapshots = {run.case for run in suite.runs if run.group == "snapshot_noise"
                       and run.data["position_noise"] >= 0.2}
    assert {"paper_snapshot", "plaza_snapshot"} <= noisy_snapshots
    assert all(run.data["snapshot"] for run in suite.runs if run.group == "snapshot_noise")
    assert {run.data["rate"] for run in suite.runs if run.group == "low_rate_noise"} == {2.0}


def test_the_straddling_suite_is_the_shift_suites_straddling_cases_over_more_seeds():
    shift = {(r.case, r.seed): r.data for r in load_suite("shift").runs
             if "straddling" in r.case}
    straddling = load_suite("straddling")
    assert len(straddling.seeds) >= 6 and straddling.methods == load_suite("shift").methods
    runs = {(r.case, r.seed): r.data for r in straddling.runs}
    assert {case for case, _ in runs} == {case for case, _ in shift}
    assert all(runs[key] == data for key, data in shift.items())


@pytest.mark.parametrize("key, value", [
    ("position_noise", -0.1), ("surface_offset", 0.8), ("outlier_rate", 1.5),
    ("outlier_noise", -1.0), ("unit_kind", "lidar"), ("pixel_noise", "two"),
    ("snapshot", "yes"), ("declare", 1)])
def test_bad_values_name_the_key(key, value):
    with pytest.raises(ConfigError, match=f"{key}: .*{value!r}"):
        scenario(**{key: value})


@pytest.mark.parametrize("value, key", [
    ({"pairs": -1}, "people.straddling.pairs"), ({"pairs": 1, "spacing": [0.5, 0.3]},
                                                 "people.straddling.spacing"),
    ({"pairs": 1, "gap": 0.3}, "people.straddling"), (3, "people.straddling")])
def test_bad_straddling_names_the_key(value, key):
    with pytest.raises(ConfigError, match=key):
        scenario(people={"walkers": 2, "straddling": value})


def test_a_layout_without_room_for_the_pairs_says_so():
    with pytest.raises(ConfigError, match="people.straddling: found no view border"):
        scenario(people={"walkers": 2, "straddling": {"pairs": 9}})
