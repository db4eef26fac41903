"""Gesture plug-ins: the built-ins on simulated people, the registry, and broken plug-ins.

Tracks come from the simulator's ground-truth joints (World frames, every person named by
their id) for each case of test/scenarios/gesture_cases.yaml, and, for raise_hand, from the
depth detector on a rendered Kinect (the joints it reports, mapped to psn).
"""
from __future__ import annotations

import copy
import logging
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from where_pkg.depth.unit import DepthUnit, SimDepthCamera
from where_pkg.detections import Detection, FusedHuman
from where_pkg.gestures import (BUILTINS, GestureEngine, GestureEvaluator, GestureEvent,
                                Occurrences, PersonRecord, Zone, load_evaluators,
                                read_gesture_config, resolve_evaluator)
from where_pkg.gestures.builtin import reversals
from where_pkg.gestures.testing import Raises, ReturnsGarbage
from where_pkg.config import ConfigError
from where_pkg.layout import load_layout
from where_pkg.sim.body import JOINT_NAMES, BodyPose
from where_pkg.sim.scenario import scenario_from_dict
from where_pkg.sim.single import World

HERE = Path(__file__).resolve().parent
CONFIG = HERE.parent / "config"
CASES = yaml.safe_load((HERE / "scenarios" / "gesture_cases.yaml").read_text())
LAYOUT = load_layout(str(CONFIG / "paper.yaml"))


def truth_frames(scenario):
    """(stamp, records) per World frame: everyone named by their id, all 16 joints, no
    velocity (the engine estimates it, as for a source without a tracker)."""
    world = World(scenario)
    for _ in range(world.n_frames):
        frame = world.step()
        yield frame.time, [PersonRecord(pid, tuple(torso), None, (0.0, 0.0, 10.0, 10.0),
                                        dict(zip(JOINT_NAMES, map(tuple, joints))))
                           for pid, torso, joints in zip(frame.ids, frame.torso.tolist(),
                                                         frame.joints.tolist())]


def run(engine, frames):
    """Every event with the stamp of the frame it was decided on."""
    return [(stamp, e) for stamp, records in frames for e in engine.update(stamp, records)]


def check_due(events, due, within):
    """Each due gesture reported once, within ``within`` s; nothing else."""
    left = [(pid, t) for pid, times in due.items() for t in times]
    for decided, event in events:
        hits = [(pid, t) for pid, t in left
                if pid == event.person and t - 0.1 <= decided <= t + within]
        assert hits, f"unexpected event {event} at {decided:.2f} s (due: {left})"
        left.remove(hits[0])
        assert event.start <= decided and event.end == pytest.approx(decided)
        assert 0.0 < event.confidence <= 1.0
    assert not left, f"not reported within {within} s: {left}; events {events}"


# -- built-ins on the simulator's ground truth -------------------------------------------------
@pytest.mark.parametrize("case", sorted(CASES["cases"]))
def test_builtin_on_simulated_people(case):
    spec = CASES["cases"][case]
    scenario = scenario_from_dict(spec["scenario"], source=case, base_dir=CONFIG)
    engine = GestureEngine(load_evaluators(spec["evaluators"], LAYOUT))
    events = run(engine, truth_frames(scenario))
    assert {e.gesture for _, e in events} <= {case}
    check_due(events, spec["due"], CASES["within"])
    assert not engine.disabled


def test_default_config_loads_every_builtin_and_runs():
    evaluators = load_evaluators(read_gesture_config(), LAYOUT, "config/gestures/default.yaml")
    assert [type(e).__name__ for e in evaluators] == ["RaiseHand", "Wave", "Dwell", "Approach"]
    assert evaluators[3].target == (0.0, 1.5)                  # id1 of the paper layout
    spec = CASES["cases"]["raise_hand"]
    scenario = scenario_from_dict(spec["scenario"], source="raise", base_dir=CONFIG)
    events = run(GestureEngine(evaluators), truth_frames(scenario))
    raised = [(s, e) for s, e in events if e.gesture == "raise_hand"]
    check_due(raised, spec["due"], CASES["within"])


# -- raise_hand through the depth detector -----------------------------------------------------
DEPTH_SCENARIO = {
    "layout": {"sensors": {"k1": {"position": [0.0, 0.0, 1.0], "orientation": [0, 0, 0]}}},
    "room": {"x": [0.8, 4.5], "y": [-1.8, 1.8]},
    "people": [
        {"at": [3.2, -0.7], "heading": 180, "height": 1.75,
         "gestures": [{"arm": "right", "t": [1.5, 3.5]}]},
        {"at": [3.4, 0.8], "heading": 180, "height": 1.7},                    # arms down
        {"path": [[0.0, 2.2, 1.6], [2.0, 2.2, -1.4], [4.5, 2.2, 1.6]], "height": 1.8}],
    "duration": 4.5, "seed": 2}


def depth_frames(scenario, sensor="k1"):
    """(stamp, records, truth ids) per frame: the detector's people in psn (named by its
    track names), and the true person nearest each."""
    camera = SimDepthCamera(scenario, sensor, size=(320, 240))
    unit = DepthUnit(sensor, scenario.layout.geometry(sensor), camera.intrinsics)
    unit.learn_background([camera.render([]) for _ in range(5)])
    to_psn = scenario.layout.geometry(sensor).to_psn
    world = World(scenario)
    for k in range(world.n_frames):
        frame = world.step()
        found = unit.process(camera.render([BodyPose.from_joints(j) for j in frame.joints]),
                             frame.time)
        records, truth = [], {}
        for det in found:
            position = to_psn(np.asarray(det.position))
            joints = {n: tuple(to_psn(np.asarray(j)))
                      for n, j in zip(det.joint_names, det.joints)}
            records.append(PersonRecord(det.name, tuple(position), None, det.roi, joints))
            nearest = np.argmin(np.hypot(*(frame.torso[:, :2] - position[:2]).T))
            truth[det.name] = frame.ids[nearest]
        yield frame.time, records, truth


def test_raise_hand_through_the_depth_detector():
    scenario = scenario_from_dict(DEPTH_SCENARIO, source="depth raise", base_dir=CONFIG)
    engine = GestureEngine(load_evaluators({"raise_hand": {}}))
    events, owners = [], {}
    for stamp, records, truth in depth_frames(scenario):
        owners.update(truth)
        events += [(stamp, e) for e in engine.update(stamp, records)]
    assert len(events) == 1, events
    decided, event = events[0]
    assert owners[event.person] == "h01"
    assert 1.5 <= decided <= 2.5


def test_wave_through_the_depth_detector():
    """A person facing the unit waves the right forearm at 2 Hz for 3 s beside one standing
    and one walking: one wave, theirs, no raise_hand, and never reported twice (the waving
    hand, as high as a head, was once a second person beside them)."""
    spec = copy.deepcopy(DEPTH_SCENARIO)
    spec["people"][0]["gestures"] = [{"arm": "right", "t": [1.0, 4.0], "kind": "wave"}]
    scenario = scenario_from_dict(spec, source="depth wave", base_dir=CONFIG)
    engine = GestureEngine(load_evaluators({"wave": {}, "raise_hand": {}}))
    events, owners = [], {}
    for stamp, records, truth in depth_frames(scenario):
        owners.update(truth)
        assert list(truth.values()).count("h01") <= 1, (stamp, truth)
        events += [(stamp, e) for e in engine.update(stamp, records)]
    assert [(e.gesture, owners[e.person]) for _, e in events] == [("wave", "h01")], events
    assert 1.0 <= events[0][0] <= 3.0


# -- the pieces ---------------------------------------------------------------------------------
def test_reversals_count_swings_of_the_amplitude_only():
    t = np.linspace(0.0, 1.5, 46)
    swing = 0.15 * np.sin(2 * math.pi * 2.0 * t)
    assert reversals(swing.tolist(), 0.1) == 6          # 6 extremes, the first sets the way
    assert reversals((0.03 * np.sin(2 * math.pi * 2.0 * t)).tolist(), 0.1) == 0
    assert reversals(np.linspace(0, 1, 20).tolist(), 0.1) == 0
    assert reversals([], 0.1) == 0


def test_zone_polygon_and_circle():
    square = Zone({"polygon": [[0, 0], [2, 0], [2, 1], [0, 1]]})
    assert square.contains(1.0, 0.5) and not square.contains(2.5, 0.5)
    assert not square.contains(1.0, -0.1)
    circle = Zone({"center": [1, 1], "radius": 0.5})
    assert circle.contains(1.2, 1.2) and not circle.contains(1.6, 1.0)


def test_approach_is_judged_on_the_walk_not_on_one_velocity():
    """A walker heading 57 degrees off id1 (closing at 0.33 m/s), whose fused position
    steps 8 cm sideways towards id1 where another unit takes over and whose tracker
    velocity then points at id1 for a few frames, as /where shows it through depth units:
    no approach. A person walking straight at id1 from 4 m: one."""
    engine = GestureEngine(load_evaluators({"approach": {"target": "id1"}}, LAYOUT))
    rng = np.random.default_rng(3)
    events = []
    for k in range(150):                                     # 5 s at 30 Hz
        t = k / 30
        y = -0.8 + 0.6 * t
        handover = t >= 1.0
        walker = (3.5 - 0.08 * handover + rng.normal(0, 0.02), y + rng.normal(0, 0.02), 1.0)
        swing = 1.0 <= t < 1.2                               # the tracker's jump, in velocity
        velocity = (-0.4, 0.5, 0.0) if swing else (0.0, 0.6, 0.0)
        walk = max(0.0, min(t - 1.0, 2.9))                   # from t = 1 s, 1 m/s, 2.9 m
        performer = (4.0 - walk + rng.normal(0, 0.02), 0.5 + rng.normal(0, 0.02), 1.0)
        moving = 1.0 <= t < 3.9
        events += engine.update(t, [PersonRecord("walker", walker, velocity),
                                    PersonRecord("performer", performer,
                                                 (-1.0 * moving, 0.0, 0.0))])
    assert [e.person for e in events] == ["performer"], events


def test_occurrences_report_once_and_bridge_short_gaps():
    occ = Occurrences(hold=0.3, release=0.5)
    stamps = np.arange(0.0, 4.0, 0.1)
    active = [(1.0 <= t < 2.0 and abs(t - 1.1) > 0.05) or 3.0 <= t < 3.5 for t in stamps]
    found = [(t, occ.step("a", t, a)) for t, a in zip(stamps, active)]
    reported = [(t, f) for t, f in found if f is not None]
    assert [round(t, 1) for t, _ in reported] == [1.3, 3.3]
    assert reported[0][1] == pytest.approx((1.0, 1.3, 0.75))        # 1.1 missed


def test_fused_humans_are_taken_as_they_come_from_the_fusion():
    engine = GestureEngine(load_evaluators({"raise_hand": {"hold": 0.0}}))
    kept = Detection("id1", "p01", (0.0, 0.0, 3.0), (1, 2, 3, 4), 1.0,
                     ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0)), ("head", "right_hand"))
    human = FusedHuman(kept, (2.0, 0.0, 1.0), joints=((2.0, 0.0, 1.75), (2.0, -0.3, 2.1)),
                       name="w01", velocity=(0.1, 0.0, 0.0))
    unnamed = FusedHuman(kept, (2.0, 1.0, 1.0), joints=human.joints)
    events = engine.update(10.0, [human, unnamed])
    assert [(e.person, e.gesture, e.start) for e in events] == [("w01", "raise_hand", 10.0)]
    assert engine.people == ["w01"] and engine.unnamed == 1


def test_people_are_forgotten_and_restart_on_a_stamp_far_back():
    seen = []

    class Recorder(GestureEvaluator):
        def update(self, track):
            seen.append((track.name, len(track)))
            return []

        def forget(self, name):
            seen.append((name, "forgotten"))

    engine = GestureEngine([Recorder()], window=1.0, forget_after=0.5)
    for t in (0.0, 0.1, 0.1, 0.05):                           # repeat, slightly back: dropped
        engine.update(t, [PersonRecord("a", (1.0, 0.0, 1.0))])
    assert seen == [("a", 1), ("a", 2)] and engine.dropped == 2
    engine.update(-5.0, [PersonRecord("a", (1.0, 0.0, 1.0))])  # a new run of the source
    assert seen[2:] == [("a", "forgotten"), ("a", 1)]
    engine.update(-4.0, [PersonRecord("b", (1.0, 0.0, 1.0))])
    assert ("a", "forgotten") in seen[4:] and engine.people == ["b"]


def test_window_keeps_what_the_evaluators_need_and_velocity_is_estimated():
    recorder = []

    class Needs(GestureEvaluator):
        window = 2.0

        def update(self, track):
            recorder.append(track)
            return []

    engine = GestureEngine([Needs()], window=1.0)
    assert engine.window == 2.0
    for k in range(100):                                     # 1 m/s along x, 30 Hz
        engine.update(k / 30, [PersonRecord("a", (k / 30, 0.0, 1.0))])
    track = recorder[-1]
    assert track.stamps[-1] - track.stamps[0] == pytest.approx(2.0, abs=0.05)
    assert track.velocities[-1] == pytest.approx([1.0, 0.0, 0.0])
    assert track.joints == {}


# -- registry ---------------------------------------------------------------------------------
class Clap(GestureEvaluator):
    """A plug-in for the tests, loaded by dotted path: 'claps' when both hands are up."""

    def __init__(self, height: float = 1.5):
        self.height = height

    def update(self, track):
        hands = [track.joint(n) for n in ("left_hand", "right_hand")]
        if all(h is not None and h[-1, 2] > self.height for h in hands):
            t = float(track.stamps[-1])
            return [GestureEvent(track.name, self.name, 1.0, t, t)]
        return []


@pytest.mark.parametrize("path", ["test_gestures:Clap", "test_gestures.Clap"])
def test_plugin_by_dotted_path(path):
    (clap,) = load_evaluators({"clap": {"type": path, "height": 1.2}})
    assert isinstance(clap, Clap) and clap.name == "clap" and clap.height == 1.2
    joints = {"left_hand": (0, 0.2, 1.3), "right_hand": (0, -0.2, 1.3)}
    events = GestureEngine([clap]).update(1.0, [PersonRecord("w03", (0, 0, 1), None,
                                                             joints=joints)])
    assert [(e.person, e.gesture) for e in events] == [("w03", "clap")]


def test_builtins_by_name_and_renamed_with_type():
    assert set(BUILTINS) == {"raise_hand", "wave", "dwell", "approach"}
    dwell, near = load_evaluators({"desk": {"type": "dwell", "zone": {"center": [1, 1],
                                                                      "radius": 0.5}},
                                   "near": {"type": "approach", "target": [1.0, 2.0]}})
    assert dwell.name == "desk" and near.target == (1.0, 2.0)
    assert resolve_evaluator("where_pkg.gestures.testing:Raises") is Raises


@pytest.mark.parametrize("config, words", [
    ({}, "gestures: evaluators: need a mapping"),
    ({"jump": {}}, "evaluators.jump: type: no evaluator 'jump': not a built-in"),
    ({"x": {"type": "no_such_module_xyz:Thing"}},
     "evaluators.x: type: 'no_such_module_xyz:Thing': cannot import module "
     "'no_such_module_xyz'"),
    ({"x": {"type": "where_pkg.gestures.testing:Nope"}}, "has no 'Nope'"),
    ({"x": {"type": "where_pkg.gestures.builtin.TORSO_RATIO"}}, "not an evaluator class"),
    ({"raise_hand": {"hieght": 2}},
     "evaluators.raise_hand: unknown key(s) ['hieght'] (known: ['hands',"),
    ({"raise_hand": {"hold": -1}}, "evaluators.raise_hand: hold: must be >= 0 s, got -1.0"),
    ({"raise_hand": {"hold": "long"}}, "evaluators.raise_hand: hold: must be a finite number, "
                                       "got 'long'"),
    ({"raise_hand": [1, 2]}, "evaluators.raise_hand: need a mapping of settings"),
    ({"wave": {"min_reversals": 1.5}}, "evaluators.wave: min_reversals: must be a whole"),
    ({"dwell": {}}, "evaluators.dwell: missing key 'zone'"),
    ({"dwell": {"zone": {"center": [0, 0], "radius": 1, "polygon": [[0, 0], [1, 0], [1, 1]]}}},
     "evaluators.dwell: zone: need {center: [x, y], radius: r} or {polygon: [[x, y], ...]}"),
    ({"dwell": {"zone": {"centre": [0, 0], "radius": 1}}},
     "evaluators.dwell: zone: unknown key(s) ['centre'] (known: ['center', 'polygon', "
     "'radius']); did you mean 'center'?"),
    ({"dwell": {"zone": {"polygon": [[0, 0], [1, 0], [1, "x"]]}}},
     "evaluators.dwell: zone.polygon[2]: need a point [x, y] in psn metres, got [1, 'x']"),
    ({"wave": {"amplitude": 0}}, "evaluators.wave: amplitude: must be > 0 m, got 0.0"),
    ({"approach": {"target": [1, 1], "within": -2}},
     "evaluators.approach: within: must be > 0 m, got -2.0"),
    ({"raise_hand": {"hands": []}}, "evaluators.raise_hand: hands: need a list of joint names"),
    ({"dwell": {"zone": {"polygon": [[0, 0], [1, 1]]}}},
     "evaluators.dwell: zone.polygon: need 3 or more corners"),
    ({"dwell": {"zone": {"center": [0, 0]}}}, "evaluators.dwell: zone: need {center"),
    ({"approach": {"target": "id9"}}, "evaluators.approach: target: 'id9' is not a sensor"),
    ({"approach": {"target": [1, "a"]}}, "evaluators.approach: target: need a point"),
    ({"c": {"type": "test_gestures:Clap", "speed": 1}}, "evaluators.c: bad settings"),
])
def test_registry_errors_name_the_evaluator_and_setting(config, words):
    with pytest.raises(ConfigError) as err:
        load_evaluators(config, LAYOUT)
    assert words in str(err.value)


def test_sensor_target_without_layout_and_bad_file(tmp_path):
    with pytest.raises(ConfigError, match="sensor 'id1' needs the PSN layout"):
        load_evaluators({"approach": {"target": "id1"}})
    bad = tmp_path / "g.yaml"
    bad.write_text("raise_hand: {}\n")
    with pytest.raises(ConfigError, match="g.yaml: need a mapping with the one key"):
        read_gesture_config(bad)


# -- broken plug-ins ---------------------------------------------------------------------------
@pytest.mark.parametrize("broken, reason", [
    (Raises(after=3), "raised RuntimeError: broken on purpose (call 3)"),
    (ReturnsGarbage("text"), "returned str 'not a list'"),
    (ReturnsGarbage("items"), "returned an item of type dict"),
    (ReturnsGarbage("nan"), "returned an event with non-finite"),
])
def test_broken_evaluator_is_disabled_and_logged_others_keep_working(broken, reason, caplog):
    spec = CASES["cases"]["raise_hand"]
    scenario = scenario_from_dict(spec["scenario"], source="raise", base_dir=CONFIG)
    broken.name = "broken"
    engine = GestureEngine([broken] + load_evaluators({"raise_hand": {}}))
    with caplog.at_level(logging.ERROR, logger="where_pkg.gestures.engine"):
        events = run(engine, truth_frames(scenario))
    assert engine.active == ["raise_hand"] and reason in engine.disabled["broken"]
    logged = [r for r in caplog.records if "broken" in r.getMessage()]
    assert len(logged) == 1 and "disabled" in logged[0].getMessage()
    check_due(events, spec["due"], CASES["within"])


def test_an_evaluator_failing_in_forget_is_disabled_too():
    class BadForget(GestureEvaluator):
        name = "bad_forget"

        def update(self, track):
            return []

        def forget(self, name):
            raise KeyError(name)

    engine = GestureEngine([BadForget()], forget_after=0.5)
    engine.update(0.0, [PersonRecord("a", (0, 0, 1))])
    assert engine.update(1.0, []) == [] and "KeyError" in engine.disabled["bad_forget"]


# -- the simulator's wave -------------------------------------------------------------------------
def test_simulated_wave_swings_the_hand_above_the_shoulder_below_the_head():
    sc = scenario_from_dict({"layout": "paper.yaml", "people": [
        {"at": [2.0, 0.0], "heading": 0, "height": 1.75,
         "gestures": [{"arm": "right", "t": [0.0, 3.0], "kind": "wave"}]}],
        "duration": 3.0}, source="wave", base_dir=CONFIG)
    world = World(sc)
    joints = np.array([world.step().joints[0] for _ in range(world.n_frames)])[30:60]
    hand, shoulder = joints[:, JOINT_NAMES.index("right_hand")], joints[
        :, JOINT_NAMES.index("right_shoulder")]
    assert np.all(hand[:, 2] > shoulder[:, 2] + 0.1) and np.all(hand[:, 2] < 1.75)
    assert np.ptp(hand[:, 1]) > 0.25 and np.ptp(hand[:, 0]) < 0.01     # side to side
    assert reversals(hand[:, 1].tolist(), 0.1) >= 3                     # 2 Hz over 1 s
    with pytest.raises(ConfigError,
                       match=r"gestures\[0\].kind: must be one of \['raise', 'wave'\]"):
        scenario_from_dict({"layout": "paper.yaml", "people": [
            {"at": [2.0, 0.0], "gestures": [{"arm": "right", "t": [0, 1], "kind": "clap"}]}]},
            source="wave", base_dir=CONFIG)


@pytest.mark.parametrize("params, match", [
    ({"window": 0}, r"~window: must be > 0 s, got 0.0"),
    ({"forget_after": "soon"}, r"~forget_after: must be a finite number, got 'soon'"),
    ({"layout_ns": 3}, r"~layout_ns: must be a string, got 3"),
    ({"config": "no_such_gestures.yaml"}, r"no_such_gestures.yaml"),
])
def test_the_gesture_node_parameters_are_checked_naming_the_key(params, match):
    from where_pkg.ros.gestures_node import build_engine
    with pytest.raises(ConfigError, match=match):
        build_engine(params, get_param=lambda name, default=None: default)


def test_the_gesture_node_takes_its_window_and_the_package_evaluators_by_default(paper_layout):
    from where_pkg.ros.gestures_node import build_engine
    psn = paper_layout.to_dict()
    engine = build_engine({"window": 30.0},
                          get_param=lambda name, default=None: psn if name == "/psn" else default)
    assert engine.window == 30.0 and engine.evaluators


def test_the_approach_scenes_bench_prints_its_table_and_names_a_bad_value():
    """bench/approach_scenes.py on two random scenes: one row per person, and every count
    of scenes adding up; a bad --scenes is refused naming it."""
    script = [sys.executable, str(HERE.parent / "bench" / "approach_scenes.py")]
    out = subprocess.run(script + ["--scenes", "2"], capture_output=True, text=True,
                         check=True).stdout
    rows = {line.split("|")[1].strip(): [int(c) for c in line.split("|")[2:-1]]
            for line in out.splitlines() if line.startswith(("| approacher", "| passer"))}
    assert set(rows) == {"approacher", "passer"}
    assert all(sum(counts[:3]) == 2 for counts in rows.values()), out
    bad = subprocess.run(script + ["--scenes", "0"], capture_output=True, text=True)
    assert bad.returncode == 2 and "--scenes must be >= 1" in bad.stderr and "got 0" in bad.stderr
