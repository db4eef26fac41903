"""Tests of the detection-level simulator (where_pkg.sim) and the where_sim command."""
import dataclasses
import io
import json
import os
import subprocess
import sys
from collections import defaultdict

import numpy as np
import pytest

from where_pkg.fusion import Fuser
from where_pkg.config import ConfigError
from where_pkg.layout import layout_from_dict
from where_pkg.sim import (Room, Simulation, load_scenario, read_detections, read_truth,
                           room_from_views, scenario_from_dict, write_detections, write_truth)
from where_pkg.sim.people import BodyModel, Crowd, MotionModel, ScriptedPerson

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCENARIOS = os.path.join(ROOT, "config", "scenarios")
CROWDS = ("paper_crowd", "row3_crowd", "ring6_crowd", "corridor_crowd")

#: One level Kinect at the origin looking along +x (defaults: 57 x 43 degrees, 0.5-4.5 m).
ONE_SENSOR = {"sensors": {"s1": {"position": [0.0, 0.0, 1.0], "orientation": [0, 0, 0]}}}
#: s1 and a second one 5.5 m away looking back at it.
FACING = {"sensors": {"s1": {"position": [0.0, 0.0, 1.0], "orientation": [0, 0, 0]},
                      "s2": {"position": [5.5, 0.0, 1.0], "orientation": [0, 0, 180]}}}
#: A detector without noise or bias: reports land exactly on the (true) torso centre.
EXACT = {"depth_noise": 0.0, "lateral_noise": 0.0, "surface_bias": 0.0, "miss_rate": 0.0}


def scenario(**keys):
    """A scenario from a mapping: one sensor, a small room, 2 s, unless keys say otherwise."""
    data = {"layout": ONE_SENSOR, "room": {"x": [0.5, 4.5], "y": [-2.0, 2.0]}, "people": 0,
            "duration": 2.0, "seed": 3}
    data.update(keys)
    return scenario_from_dict(data, source="<test>")


def standing(*points, height=1.75, radius=0.22):
    """Scripted people standing at floor points."""
    return [{"at": list(p), "height": height, "radius": radius} for p in points]


def crowd(name, duration=3.0, **changes):
    sc = load_scenario(os.path.join(SCENARIOS, f"{name}.yaml")).with_overrides(duration=duration)
    if changes:
        sc = dataclasses.replace(sc, observation=dataclasses.replace(sc.observation, **changes))
    return sc


def person_of(frame, det):
    return frame.sources[(det.sensor, det.name)]


# -- scenario files and validation ----------------------------------------------------------
@pytest.mark.parametrize("name", CROWDS + ("paper_walk",))
def test_shipped_scenarios_load(name):
    sc = load_scenario(os.path.join(SCENARIOS, f"{name}.yaml"))
    assert sc.n_people >= 2 and sc.n_frames == round(sc.duration * sc.rate)


@pytest.mark.parametrize("name", CROWDS)
def test_crowd_settings(name):
    sc = load_scenario(os.path.join(SCENARIOS, f"{name}.yaml"))
    assert (sc.walkers, sc.motion.min_spacing) == (8, 0.45)
    assert (sc.calibration.translation, sc.calibration.rotation) == (0.05, 1.0)


@pytest.mark.parametrize("keys, named", [
    ({"rate": 0}, "rate: must be > 0, got 0"),
    ({"duration": -1.0}, "duration: must be > 0, got -1.0"),
    ({"min_spacing": "wide"}, "min_spacing: must be a finite number, got 'wide'"),
    ({"room": {"x": [3.0, 1.0], "y": [0, 2]}}, "room.x: need [min, max] with min < max"),
    ({"room": [0, 5]}, "room: must be a mapping, got [0, 5]"),
    ({"room": {"x": [0, 5]}}, "room: missing key 'y'"),
    ({"people": -2}, "people: must be a whole number >= 0, got -2"),
    ({"people": 2.5}, "people: must be a whole number >= 0, got 2.5"),
    ({"people": {"walkers": 2, "crowd": 3}}, "people: unknown key(s) ['crowd']"),
    ({"people": [{"at": [1, 2, 3]}]}, "people.scripted[0].at: need a list of 2 numbers"),
    ({"people": [{"path": [[1, 0, 0], [0, 1, 1]]}]},
     "people.scripted[0].path: times must increase, got [1.0, 0.0]"),
    ({"people": [{"at": [1, 1], "height": 0}]}, "people.scripted[0].height: must be > 0, got 0"),
    ({"calibration_error": {"translation": -0.1}},
     "calibration_error.translation: must be >= 0 m, got -0.1"),
    ({"calibration_error": {"rotation": 50}},
     "calibration_error.rotation: must be in [0, 45) degrees, got 50"),
    ({"calibration_error": {"yaw": 1}},
     "calibration_error: unknown key(s) ['yaw'] (known: ['model',"),
    ({"miss_rate": 1.5}, "miss_rate: must be in [0, 1), got 1.5"),
    ({"max_occlusion": 2}, "max_occlusion: must be in [0, 1], got 2"),
    ({"track_gap": 1.5}, "track_gap: must be a whole number >= 0, got 1.5"),
    ({"seed": -1}, "seed: must be a whole number >= 0, got -1"),
    ({"speed": [1.4, 0.5]}, "speed: need [min, max] with min <= max, got [1.4, 0.5]"),
    ({"speed": 0}, "speed: must be > 0, got 0"),
    ({"body": {"radius": [0.2, 0.25], "weight": 70}},
     "body: unknown key(s) ['weight'] (known: ['height', 'radius'])"),
    ({"wind": 3}, "unknown key(s) ['wind']"),
    ({"durtion": 5}, "unknown key(s) ['durtion'] (known: ["),
    ({"durtion": 5}, "did you mean 'duration'?"),
    ({"miss_rat": 0.1}, "did you mean 'miss_rate'?"),
    ({"unit_kind": "lidar"}, "unit_kind: must be one of ['depth', 'camera'], got 'lidar'"),
    ({"snapshot": "yes"}, "snapshot: must be true or false, got 'yes'"),
    ({"layout": "no_such_layout.yaml"}, "layout: no file 'no_such_layout.yaml'"),
    ({"layout": {"sensors": {}}}, "sensors is empty"),
    ({"people": 400}, "people: 400 walkers 0.45 m apart do not fit in room"),
    ({"people": {"straddling": {"spacing": 0.3}}}, "people.straddling: missing key 'pairs'"),
    ({"people": {"straddling": {"pairs": 1, "spacing": [0, 0.5]}}},
     "people.straddling.spacing: must be > 0, got [0, 0.5]"),
    ({"people": {"straddling": {"pairs": 1, "spacing": 3}}},
     "people.straddling.spacing: must be at most 2 m apart, got [3.0, 3.0]"),
    ({"people": [{"at": [1, 1], "path": [[0, 1, 1]]}]},
     "people.scripted[0]: need {at: [x, y]} or {path: [[t, x, y], ...]}, not both or neither"),
    ({"people": [{"path": []}]}, "people.scripted[0].path: need a non-empty list of [t, x, y]"),
    ({"people": [{"path": [[0, 1]]}]}, "people.scripted[0].path[0]: need a list of 3 numbers"),
])
def test_bad_scenario_names_key_and_value(keys, named):
    with pytest.raises(ConfigError) as err:
        scenario(**keys)
    assert named in str(err.value)
    assert str(err.value).startswith("<test>")


def test_missing_keys_and_overrides():
    with pytest.raises(ConfigError, match="missing key 'people'"):
        scenario_from_dict({"layout": ONE_SENSOR}, source="<test>")
    with pytest.raises(ConfigError, match=r"duration: must be > 0, got -2"):
        scenario().with_overrides(duration=-2)
    sc = scenario().with_overrides(seed=9, duration=1.0)
    assert (sc.seed, sc.n_frames) == (9, 30)


def test_people_forms():
    assert scenario(people=3).walkers == 3
    sc = scenario(people=standing((2, 0), (3, 1)))
    assert (sc.walkers, len(sc.scripted)) == (0, 2)
    sc = scenario(people={"walkers": 2, "scripted": standing((2, 0))})
    assert (sc.walkers, len(sc.scripted)) == (2, 1)


def test_layout_path_resolves_in_config_folder():
    sc = scenario(layout="paper.yaml")
    assert sc.layout.sensor_ids == ["id1", "id2", "id3", "id4"]


def test_default_room_bounds_the_views():
    layout = layout_from_dict(ONE_SENSOR)
    sc = scenario_from_dict({"layout": ONE_SENSOR, "people": 1}, source="<test>")
    room = room_from_views(layout, 1.0)
    assert sc.room == room
    # 57 degrees wide, 4.5 m deep, from the origin: x 0.5..4.5, y within +-4.5 tan(28.5)
    half = 4.5 * np.tan(np.radians(28.5))
    assert room.x == pytest.approx((0.5, 4.5), abs=0.06)
    assert room.y == pytest.approx((-half, half), abs=0.06)


# -- determinism, motion --------------------------------------------------------------------
def test_same_seed_same_run_other_seed_other_run():
    sc = crowd("paper_crowd", duration=2.0, false_positive_rate=0.1)
    first, again = Simulation(sc).run(), Simulation(sc).run()
    assert first == again
    sim = Simulation(sc)
    assert list(sim.frames()) == list(sim.frames())
    other = Simulation(sc.with_overrides(seed=sc.seed + 1)).run()
    assert other[0].people != first[0].people


def test_detector_settings_leave_the_walks_alone():
    # Separate random streams: more misses or false positives do not change where people go.
    sc = crowd("paper_crowd", duration=2.0)
    noisy = dataclasses.replace(sc, observation=dataclasses.replace(
        sc.observation, miss_rate=0.5, false_positive_rate=0.3))
    assert [f.people[0].floor for f in Simulation(sc).frames()] == \
        [f.people[0].floor for f in Simulation(noisy).frames()]
    assert Simulation(sc).true_geometries["id1"].position.tolist() == \
        Simulation(noisy).true_geometries["id1"].position.tolist()


@pytest.mark.parametrize("spacing, people", [(0.45, 8), (0.6, 16)])
def test_walkers_keep_min_spacing_and_stay_in_room(spacing, people):
    sc = scenario(layout="paper.yaml", room={"x": [0.5, 4.5], "y": [-2.0, 2.0]}, people=people,
                  min_spacing=spacing, duration=20.0, rate=10.0, seed=5)
    inner = sc.room.inset(sc.body.radius[0])
    moved = 0.0
    previous = None
    for frame in Simulation(sc).frames():
        xy = np.array([p.floor[:2] for p in frame.people])
        gaps = np.linalg.norm(xy[:, None] - xy[None], axis=-1)[np.triu_indices(len(xy), 1)]
        assert gaps.min() >= spacing - 1e-9
        assert (xy[:, 0] >= inner.x[0]).all() and (xy[:, 0] <= inner.x[1]).all()
        assert (xy[:, 1] >= inner.y[0]).all() and (xy[:, 1] <= inner.y[1]).all()
        if previous is not None:
            step = np.linalg.norm(xy - previous, axis=1)
            assert step.max() <= sc.motion.speed[1] / sc.rate + 1e-9
            moved += step.sum()
        previous = xy
    assert moved > people * 5.0     # they do walk, not stand jammed


def test_scripted_path_is_followed():
    sc = scenario(people=[{"path": [[0.0, 1.0, 0.0], [2.0, 3.0, 0.0]]}, {"at": [2.0, 1.0]}],
                  duration=3.0, rate=10.0)
    frames = Simulation(sc).run()
    assert frames[0].people[0].floor[:2] == (1.0, 0.0)
    assert frames[10].people[0].floor[:2] == pytest.approx((2.0, 0.0))
    assert frames[25].people[0].floor[:2] == pytest.approx((3.0, 0.0))
    assert {f.people[1].floor[:2] for f in frames} == {(2.0, 1.0)}
    assert [p.id for p in frames[0].people] == ["h01", "h02"]


def test_a_walker_steps_aside_from_a_scripted_person():
    # A scripted person walks at 1 m/s straight through where a walker stands in a long
    # pause: the walker gets out of the way, so that no two bodies ever share a place.
    room = Room((0.0, 6.0), (-2.0, 2.0))
    walk = ScriptedPerson(((0.0, 0.5, 0.0), (5.0, 5.5, 0.0)))
    motion = MotionModel(pause=(10.0, 10.0))
    crowd = Crowd(room, 1, (walk,), BodyModel(), motion, np.random.default_rng(1))
    crowd.floor[1] = (3.0, 0.05)
    crowd.pause[0] = 10.0
    closest = np.inf
    for step in range(1, 51):
        crowd.step(step * 0.1, 0.1)
        closest = min(closest, float(np.hypot(*(crowd.floor[1] - crowd.floor[0]))))
    assert crowd.floor[0] == pytest.approx((5.5, 0.0))     # the scripted one kept its path
    # Within one step of the spacing: the walker is slower to see than to move.
    assert closest >= motion.min_spacing - 0.1 - 1e-9


# -- what units see -------------------------------------------------------------------------
@pytest.mark.parametrize("name", CROWDS)
def test_detections_come_only_from_true_views_and_rois_fit(name):
    sc = crowd(name, duration=3.0, miss_rate=0.0)
    sim = Simulation(sc)
    n = 0
    for frame in sim.frames():
        torso = {p.id: np.array(p.torso) for p in frame.people}
        for det in frame.detections:
            geo = sim.true_geometries[det.sensor]
            p = geo.to_optical(torso[person_of(frame, det)])
            assert geo.depth_range[0] <= p[2] <= geo.depth_range[1]
            # At least 40 % of the body width is in the image: the centre is at most
            # 0.2 radius (< 0.25 m) outside the horizontal view.
            assert abs(p[0]) <= geo.tan_half_fov[0] * p[2] + 0.25 * 0.2 + 1e-9
            x, y, w, h = det.roi
            width, height = geo.image_size
            assert w > 0 and h > 0 and x >= 0 and y >= 0 and x + w <= width and y + h <= height
            n += 1
        for person in frame.people:
            assert set(person.seen_by) == {d.sensor for d in frame.detections
                                           if person_of(frame, d) == person.id}
    assert n > 100


def test_a_person_fully_in_view_is_always_detected():
    sc = scenario(people=1, room={"x": [1.5, 4.3], "y": [-0.6, 0.6]}, duration=10.0, **EXACT)
    sim = Simulation(sc)
    geo = sim.true_geometries["s1"]
    checked = 0
    for frame in sim.frames():
        p = geo.to_optical(np.array(frame.people[0].torso))
        if abs(p[0]) + 0.25 < geo.tan_half_fov[0] * p[2] and p[2] < geo.depth_range[1] - 0.1:
            assert frame.people[0].seen_by == ("s1",)
            checked += 1
    assert checked > 200


def test_roi_matches_the_pinhole_projection():
    sc = scenario(people=standing((3.0, 0.0), height=1.8, radius=0.2), **EXACT)
    frame = next(Simulation(sc).frames())
    x, y, w, h = frame.detections[0].roi
    geo = sc.layout.geometry("s1")
    # 0.4 m wide and 1.8 m tall at 3 m, centred; feet 1 m below the optical axis.
    assert w == pytest.approx(geo.fx * 0.4 / 3.0, abs=2.0)
    assert y == pytest.approx(geo.cy - geo.fy * 0.8 / 3.0, abs=1.0)
    assert y + h == pytest.approx(geo.cy + geo.fy * 1.0 / 3.0, abs=1.0)
    assert x + w / 2 == pytest.approx(geo.cx, abs=1.0)


def test_occluded_person_not_reported():
    # A at 2 m from s1 hides B at 3.5 m; from s2 (5.5 m away, facing back) B hides A.
    sc = scenario(layout=FACING, people=standing((2.0, 0.0), (3.5, 0.0)), **EXACT)
    for frame in Simulation(sc).frames():
        seen = {p.id: p.seen_by for p in frame.people}
        assert seen == {"h01": ("s1",), "h02": ("s2",)}
    # Half a metre to the side, each is mostly visible behind the other.
    sc = scenario(layout=FACING, people=standing((2.0, 0.0), (3.5, 0.5)), **EXACT)
    frame = next(Simulation(sc).frames())
    assert {p.id: p.seen_by for p in frame.people} == {"h01": ("s1", "s2"), "h02": ("s1", "s2")}


def test_visible_surface_and_border_bias():
    bias = 0.5
    sc = scenario(people=standing((3.0, 0.0), radius=0.2),
                  **{**EXACT, "surface_bias": bias})
    frame = next(Simulation(sc).frames())
    true = sc.layout.geometry("s1").to_optical(np.array(frame.people[0].torso))
    got = np.array(frame.detections[0].position)
    assert np.linalg.norm(true) - np.linalg.norm(got) == pytest.approx(bias * 0.2)
    # Half cut by the right border: the reported centre is that of the visible part, inwards.
    edge_y = -3.0 * np.tan(np.radians(28.5))      # the right edge of the view at x = 3 m
    sc = scenario(people=standing((3.0, edge_y + 0.05), radius=0.2), **EXACT)
    frame = next(Simulation(sc).frames())
    det = frame.detections[0]
    true = sc.layout.geometry("s1").to_optical(np.array(frame.people[0].torso))
    assert det.roi[0] + det.roi[2] == 640
    assert det.position[0] < true[0] - 0.05


def test_misses_follow_the_miss_rate():
    sc = scenario(people=standing((2.5, 0.0)), duration=20.0, **{**EXACT, "miss_rate": 0.3})
    seen = np.mean([bool(f.detections) for f in Simulation(sc).frames()])
    assert seen == pytest.approx(0.7, abs=0.05)


def test_false_positives_have_no_person():
    sc = scenario(people=standing((2.5, 0.0)), duration=30.0, false_positive_rate=0.5)
    frames = Simulation(sc).run()
    ghosts = [(f, d) for f in frames for d in f.detections if person_of(f, d) is None]
    assert len(ghosts) / len(frames) == pytest.approx(0.5, abs=0.2)
    for _, det in ghosts:
        assert det.roi[2] > 0 and det.roi[3] > 0 and 0.5 <= det.position[2] <= 4.5
    # A ghost is reported at one spot under one name for a while, like a real false track.
    spots = defaultdict(set)
    for _, det in ghosts:
        spots[det.name].add(det.position)
    assert all(len(s) == 1 for s in spots.values())
    assert len(spots) < len(ghosts) / 3
    assert all(len(f.people[0].seen_by) == 1 for f in frames)


# -- track names ----------------------------------------------------------------------------
def test_names_stable_while_seen_and_new_after_long_absence():
    # In view 0-1 s, out of the side of the view 1.5-3 s, back in view from 3.5 s.
    path = [[0.0, 2.0, 0.0], [1.0, 2.0, 0.0], [1.5, 2.0, 3.0], [3.0, 2.0, 3.0],
            [3.5, 2.0, 0.0], [5.0, 2.0, 0.0]]
    sc = scenario(people=[{"path": path}], duration=5.0, **EXACT)
    names = [(k, d.name) for k, f in enumerate(Simulation(sc).frames()) for d in f.detections]
    first = [k for k, n in names if n == "p01"]
    second = [k for k, n in names if n == "p02"]
    assert {n for _, n in names} == {"p01", "p02"}
    assert first == list(range(first[0], first[-1] + 1)) and first[0] == 0
    assert second == list(range(second[0], 150)) and second[0] - first[-1] > 6


@pytest.mark.parametrize("name", ["paper_crowd", "ring6_crowd"])
def test_names_survive_short_gaps_only(name):
    sc = crowd(name, duration=6.0, miss_rate=0.35)
    gap = sc.observation.track_gap
    tracks = defaultdict(list)           # (sensor, person) -> [(frame, name)]
    owner = {}
    for k, frame in enumerate(Simulation(sc).frames()):
        for det in frame.detections:
            person = person_of(frame, det)
            tracks[(det.sensor, person)].append((k, det.name))
            assert owner.setdefault((det.sensor, det.name), person) == person  # never reused
    kept = renamed = 0
    for seq in tracks.values():
        for (k0, n0), (k1, n1) in zip(seq, seq[1:]):
            if k1 - k0 - 1 <= gap:
                assert n1 == n0
                kept += 1
            else:
                assert n1 != n0
                renamed += 1
    assert kept > 100 and renamed > 0


# -- calibration error ----------------------------------------------------------------------
def test_calibration_error_displaces_fused_positions():
    people = standing((2.5, 0.3))
    exact = scenario(people=people, **EXACT)
    # distance keeps detections' own positions; where would add its own estimate.
    fused = Fuser(exact.layout.with_fusion("distance")).fuse(
        next(Simulation(exact).frames()).detections)
    truth = next(Simulation(exact).frames()).people[0].torso
    assert fused[0].position == pytest.approx(truth, abs=1e-9)

    off = scenario(people=people, calibration_error={"translation": 0.2, "rotation": 3.0},
                   **EXACT)
    sim = Simulation(off)
    frame = next(sim.frames())
    fused = Fuser(off.layout.with_fusion("distance")).fuse(frame.detections)
    torso = np.array(frame.people[0].torso)
    expected = off.layout.geometry("s1").to_psn(sim.true_geometries["s1"].to_optical(torso))
    assert fused[0].position == pytest.approx(expected, abs=1e-9)
    assert np.linalg.norm(np.array(fused[0].position) - torso) > 0.05


def test_true_poses_scatter_like_the_calibration_error():
    layout = {"sensors": {f"s{i}": {"position": [0.0, float(i), 1.0], "orientation": [0, 0, 0]}
                          for i in range(200)}}
    sc = scenario(layout=layout, calibration_error={"translation": 0.05, "rotation": 1.0})
    sim = Simulation(sc)
    shift = np.array([sim.true_geometries[s].position - sc.layout.geometry(s).position
                      for s in sc.layout.sensor_ids])
    turn = np.array([sim.true_geometries[s].orientation - sc.layout.geometry(s).orientation
                     for s in sc.layout.sensor_ids])
    assert shift.std(axis=0) == pytest.approx([0.05] * 3, rel=0.2)
    assert turn[:, 2].std() == pytest.approx(1.0, rel=0.2)
    assert np.all(turn[:, :2] == 0.0)
    exact = Simulation(scenario(layout=layout))
    assert all(np.array_equal(exact.true_geometries[s].position, sc.layout.geometry(s).position)
               for s in sc.layout.sensor_ids)


# -- files ----------------------------------------------------------------------------------
def test_jsonl_round_trip():
    frames = Simulation(crowd("paper_walk", duration=1.0, false_positive_rate=0.3)).run()
    det_text, truth_text = io.StringIO(), io.StringIO()
    assert write_detections(frames, det_text) == len(frames)
    assert write_truth(frames, truth_text) == len(frames)
    first = json.loads(det_text.getvalue().splitlines()[0])
    assert set(first) == {"stamp", "detections"}
    assert set(first["detections"][0]) == {"sensor", "name", "position", "roi", "confidence"}
    back = list(read_detections(io.StringIO(det_text.getvalue())))
    truth = list(read_truth(io.StringIO(truth_text.getvalue())))
    assert len(back) == len(truth) == len(frames)
    assert any(None in f.sources.values() for f in truth)
    for orig, det_frame, truth_frame in zip(frames, back, truth):
        assert det_frame.stamp == truth_frame.stamp == orig.stamp
        assert [(d.sensor, d.name, d.roi) for d in det_frame.detections] == \
            [(d.sensor, d.name, d.roi) for d in orig.detections]
        for a, b in zip(det_frame.detections, orig.detections):
            assert a.position == pytest.approx(b.position, abs=1e-6)
        assert truth_frame.sources == orig.sources
        assert [(p.id, p.seen_by) for p in truth_frame.people] == \
            [(p.id, p.seen_by) for p in orig.people]
        for a, b in zip(truth_frame.people, orig.people):
            assert a.torso == pytest.approx(b.torso, abs=1e-6)
            assert a.floor == pytest.approx(b.floor, abs=1e-6)


def test_fusing_the_crowd_gives_a_plausible_count():
    sc = crowd("paper_crowd", duration=5.0)
    fuser = Fuser(sc.layout)
    fused, seen, detections = [], [], []
    for frame in Simulation(sc).frames():
        fused.append(len(fuser.fuse(frame.detections)))
        seen.append(len([p for p in frame.people if p.seen_by]))
        detections.append(len(frame.detections))
    # Fusion removes most of the double reports and keeps most people.
    assert 0.7 * np.mean(seen) <= np.mean(fused) <= 1.3 * np.mean(seen)
    assert np.mean(detections) > 1.2 * np.mean(seen)


# -- where_sim ------------------------------------------------------------------------------
def where_sim(*args):
    env = dict(os.environ, PYTHONPATH=ROOT)
    return subprocess.run([sys.executable, os.path.join(ROOT, "scripts", "where_sim"), *args],
                          capture_output=True, text=True, env=env, timeout=60)


def test_where_sim_writes_detections_and_truth(tmp_path):
    out, truth = tmp_path / "det.jsonl", tmp_path / "truth.jsonl"
    done = where_sim("--scenario", os.path.join(SCENARIOS, "paper_walk.yaml"), "-o", str(out),
                     "--truth", str(truth), "--duration", "2", "--seed", "4")
    assert done.returncode == 0, done.stderr
    assert "60 frames" in done.stderr
    lines = out.read_text().splitlines()
    truth_lines = truth.read_text().splitlines()
    assert len(lines) == len(truth_lines) == 60
    frame = json.loads(lines[30])
    assert frame["stamp"] == pytest.approx(1.0) and frame["detections"]
    record = json.loads(truth_lines[30])
    assert [p["id"] for p in record["people"]] == ["h01", "h02", "h03"]
    assert {(s["sensor"], s["name"]) for s in record["sources"]} == \
        {(d["sensor"], d["name"]) for d in frame["detections"]}
    # Same seed, same output, also on stdout.
    again = where_sim("--scenario", os.path.join(SCENARIOS, "paper_walk.yaml"), "--duration", "2",
                      "--seed", "4", "--quiet")
    assert again.returncode == 0 and again.stderr == ""
    assert again.stdout.splitlines() == lines


def test_where_sim_help():
    done = where_sim("--help")
    assert done.returncode == 0 and "--scenario" in done.stdout and "--truth" in done.stdout


@pytest.mark.parametrize("text, named", [
    ("layout: paper.yaml\npeople: 3\nrate: -5\n", "rate: must be > 0, got -5"),
    ("layout: paper.yaml\npeople: [3\n", "not valid YAML"),
    ("people: 3\n", "missing key 'layout'"),
])
def test_where_sim_bad_scenario(tmp_path, text, named):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    done = where_sim("--scenario", str(path))
    assert done.returncode == 2
    assert str(path) in done.stderr and named in done.stderr
    assert done.stdout == ""


def test_where_sim_missing_file_and_bad_override(tmp_path):
    done = where_sim("--scenario", str(tmp_path / "none.yaml"))
    assert done.returncode == 2 and "none.yaml: cannot read scenario file" in done.stderr
    done = where_sim("--scenario", os.path.join(SCENARIOS, "paper_walk.yaml"), "--duration", "0")
    assert done.returncode == 2 and "duration: must be > 0, got 0" in done.stderr


def test_room_inset():
    assert Room((0.0, 4.0), (-1.0, 1.0)).inset(0.25) == Room((0.25, 3.75), (-0.75, 0.75))
