"""The unit side of the PSN on ROS without a master: world, unit observer, node parameters."""
import dataclasses
import os

import numpy as np
import pytest
import rospy
import yaml

from where_pkg.config import ConfigError
from where_pkg.layout import layout_from_dict
from where_pkg.ros.convert import detections_from_msg, detections_to_msg
from where_pkg.ros.sim_world_node import world_config
from where_pkg.ros.common import layout_from_param
from where_pkg.ros.unit_node import (empty_room_target, is_next_world_frame, openni_target,
                                     unit_config, unit_node_status)
from where_pkg.ros.units_launcher import launcher_config, unit_nodes
from where_pkg.sim import Simulation, load_scenario
from where_pkg.sim.body import JOINT_NAMES
from where_pkg.sim.single import (JUMP_M, UnitObserver, World, bodies_from_detections,
                                  layout_differences,
                                  load_named_scenario, people_from_detections,
                                  resolve_scenario, true_geometry, world_detections)

from conftest import CONFIG

SCENARIO_DIR = os.path.join(CONFIG, "scenarios")
WALK = os.path.join(SCENARIO_DIR, "paper_walk.yaml")
SCENARIOS = ("paper_walk.yaml", "paper_crowd.yaml", "ring6_crowd.yaml")


@pytest.fixture(scope="module")
def walk():
    return load_scenario(WALK)


@pytest.fixture(scope="module")
def psn_param():
    """config/paper.yaml as `rosparam load config/paper.yaml /psn` puts it on the server."""
    with open(os.path.join(CONFIG, "paper.yaml"), encoding="utf-8") as handle:
        return yaml.safe_load(handle)


# -- the single-sensor pieces agree with the offline simulator ---------------------------------
@pytest.mark.parametrize("name", SCENARIOS)
def test_true_pose_is_the_offline_simulations(name):
    scenario = load_scenario(os.path.join(SCENARIO_DIR, name))
    offline = Simulation(scenario).true_geometries
    for sid in scenario.layout.sensor_ids:
        unit = UnitObserver(scenario, sid).geometry
        assert np.array_equal(unit.position, offline[sid].position)
        assert np.array_equal(unit.orientation, offline[sid].orientation)
    # ... and the error was drawn: the true pose is not the calibrated one.
    assert not np.allclose(offline[sid].position, scenario.layout.geometry(sid).position)


def test_true_pose_from_the_parameter_server_layout(walk, psn_param):
    layout = layout_from_param(psn_param, "/psn", "id3")
    assert layout_differences(walk.layout, layout) == []
    offline = Simulation(walk).true_geometries["id3"]
    assert np.array_equal(true_geometry(walk, "id3", layout).position, offline.position)


def test_sensor_not_in_the_layout_is_named(walk):
    with pytest.raises(ConfigError, match="'id9'.*id1"):
        UnitObserver(walk, "id9")


def test_world_replays_the_offline_people_and_loops(walk):
    world = World(walk)
    for frame in Simulation(walk).frames():
        step = world.step()
        assert step.loop == 0 and step.time == pytest.approx(frame.stamp)
        assert step.ids == tuple(p.id for p in frame.people)
        assert np.array_equal(step.torso, [p.torso for p in frame.people])
        assert np.array_equal(step.floor, [p.floor for p in frame.people])
    again = world.step()
    first = next(iter(Simulation(walk).frames()))
    assert (again.loop, again.frame) == (1, 0)
    assert np.array_equal(again.torso, [p.torso for p in first.people])


def test_world_people_round_trip_through_the_message(walk):
    frame = World(walk).step()
    msg = detections_to_msg("sim", "psn", rospy.Time(5), world_detections(frame))
    assert msg.sensor == "sim" and [h.name for h in msg.humans] == ["h01", "h02", "h03"]
    assert all(h.position.z == 0.0 and h.joint_names == list(JOINT_NAMES) for h in msg.humans)
    ids, torso, height = people_from_detections(detections_from_msg(msg))
    assert ids == list(frame.ids)
    assert np.allclose(torso, frame.torso) and np.allclose(height, frame.height)
    bodies = bodies_from_detections(detections_from_msg(msg))
    assert np.allclose([b.joints for b in bodies], frame.joints)


@pytest.mark.parametrize("change, match", [
    (lambda d: d.__class__(d.sensor, d.name, d.position, d.roi), "need joints"),
    (lambda d: d.__class__(d.sensor, d.name, d.position, d.roi, 1.0,
                           ((0.0, 0.0, 2.0), (0.0, 0.0, 1.0)), ("torso", "head")), "below"),
])
def test_bad_world_person_is_refused_by_name(walk, change, match):
    people = world_detections(World(walk).step())
    with pytest.raises(ValueError, match=f"'h01'.*{match}"):
        people_from_detections([change(people[0])] + people[1:])


def test_unit_sees_the_people_in_its_view_with_stable_names(walk):
    world, unit = World(walk), UnitObserver(walk, "id1")
    names: dict[str, str] = {}
    seen = 0
    for _ in range(walk.n_frames):
        frame = world.step()
        detections, persons = unit.observe(frame.ids, frame.torso, frame.height)
        for det, pid in zip(detections, persons):
            where = unit.geometry.to_psn(np.asarray(det.position))
            truth = frame.torso[frame.ids.index(pid)]
            assert np.hypot(*(where - truth)[:2]) < 0.5
            assert det.sensor == "id1"
            assert names.setdefault(det.name, pid) == pid   # a name is one person's
            seen += 1
    assert seen > 100
    # Names stay: with 5 % misses and track_gap 5, about one name per visit to the view.
    assert len(names) <= 3 * len(world.ids)


def test_unit_sees_what_the_offline_units_see():
    """Same pose, same model (no misses): the same people seen in nearly every frame."""
    scenario = load_scenario(os.path.join(SCENARIO_DIR, "paper_crowd.yaml"))
    scenario = scenario.with_overrides(duration=5.0)
    for sid in ("id1", "id4"):
        world, unit = World(scenario), UnitObserver(scenario, sid)
        agree = total = 0
        for frame in Simulation(scenario).frames():
            step = world.step()
            _, persons = unit.observe(step.ids, step.torso, step.height)
            offline = {p.id for p in frame.people if sid in p.seen_by}
            ours = {p for p in persons if p is not None}
            agree += len(offline & ours)
            total += len(offline | ours)
        assert total > 100 and agree / total > 0.8, (sid, agree, total)


def test_a_person_who_jumps_gets_a_new_name(walk):
    sure = dataclasses.replace(walk, observation=dataclasses.replace(walk.observation,
                                                                     miss_rate=0.0))
    unit = UnitObserver(sure, "id1")
    torso, height = np.array([[2.5, 1.5, 1.0]]), np.array([1.75])
    names = [d.name for _ in range(3) for d in unit.observe(["h01"], torso, height)[0]]
    assert names == ["p01"] * 3
    moved = torso + [0.0, -(JUMP_M + 0.1), 0.0]
    assert [d.name for d in unit.observe(["h01"], moved, height)[0]] == ["p02"]
    walked = moved + [0.0, JUMP_M - 0.1, 0.0]
    assert [d.name for d in unit.observe(["h01"], walked, height)[0]] == ["p02"]


# -- parameters ---------------------------------------------------------------------------------
def test_unit_config_defaults():
    config = unit_config({"sensor": "id1"}, WALK)
    assert (config.source, config.rate, config.layout_ns, config.scenario) == (
        "sim", 30.0, "/psn", WALK)
    assert (config.sim_mode, config.depth_size, config.publish_depth) == (
        "depth", (320, 240), False)
    assert config.frame_id == "id1_optical_frame"
    recording = unit_config({"sensor": "id1", "source": "openni2", "oni": "a.oni"})
    assert recording.rate is None and recording.loop is False    # the file's own rate


def test_openni_target_from_parameters_or_the_layout(psn_param, tmp_path):
    recording = tmp_path / "id2.oni"
    recording.write_bytes(b"NI10")
    param = {**psn_param, "sensors": {**psn_param["sensors"]}}
    param["sensors"]["id2"] = {**param["sensors"]["id2"], "oni": "id2.oni", "rate": 15}
    param["sensors"]["id3"] = {**param["sensors"]["id3"], "device": "Dummy"}
    layout = layout_from_param(param, "/psn")
    openni = {"source": "openni2", "oni_dir": str(tmp_path)}
    assert openni_target(unit_config({**openni, "sensor": "id2"}), layout) == (
        "oni", str(recording), 15.0)
    assert openni_target(unit_config({**openni, "sensor": "id3"}), layout) == (
        "device", "Dummy", None)
    assert openni_target(unit_config({**openni, "sensor": "id1"}), layout) == (
        "device", None, None)
    given = unit_config({**openni, "sensor": "id3", "oni": str(recording), "rate": 5})
    assert openni_target(given, layout) == ("oni", str(recording), 5.0)
    with pytest.raises(ConfigError, match="~oni: no recording file 'gone.oni'"):
        openni_target(unit_config({**openni, "sensor": "id1", "oni": "gone.oni"}), layout)


def test_the_empty_room_from_a_parameter_or_the_layout(psn_param, tmp_path):
    room = tmp_path / "room2.oni"
    room.write_bytes(b"NI10")
    param = {**psn_param, "sensors": {**psn_param["sensors"]}}
    param["sensors"]["id2"] = {**param["sensors"]["id2"], "background_oni": "room2.oni"}
    param["sensors"]["id3"] = {**param["sensors"]["id3"], "background_oni": 7}
    layout = layout_from_param(param, "/psn")
    openni = {"source": "openni2", "oni_dir": str(tmp_path)}
    assert empty_room_target(unit_config({**openni, "sensor": "id2"}), layout) == str(room)
    assert empty_room_target(unit_config({**openni, "sensor": "id1"}), layout) is None
    given = unit_config({**openni, "sensor": "id1", "background_oni": str(room)})
    assert empty_room_target(given, layout) == str(room)
    with pytest.raises(ConfigError, match="~background_oni: no empty-room recording file "
                                          "'gone.oni'"):
        empty_room_target(unit_config({**openni, "sensor": "id1", "background_oni": "gone.oni"}),
                          layout)
    with pytest.raises(ConfigError, match="/psn/sensors/id3/background_oni: must be a file "
                                          "name, got 7"):
        empty_room_target(unit_config({**openni, "sensor": "id3"}), layout)
    # An openni2 unit takes no lead-in as the empty room unless asked; sim renders 30.
    assert unit_config({**openni, "sensor": "id1"}).background_frames == 0
    assert unit_config({**openni, "sensor": "id1", "background_frames": 15}
                       ).background_frames == 15
    assert unit_config({"sensor": "id1", "scenario": "s.yaml"}).background_frames == 30


@pytest.mark.parametrize("params, match", [
    ({}, "~sensor: required"),
    ({"sensor": ""}, "~sensor"),
    ({"sensor": "id1", "sim_mode": "pixels"},
     r"~sim_mode: must be one of \['depth', 'detections'\], got 'pixels'"),
    ({"sensor": "id1", "scenario": "s.yaml", "depth_size": [320]}, r"~depth_size: .*\[320\]"),
    ({"sensor": "id1", "scenario": "s.yaml", "loop": "yes"}, "~loop: must be true or false, "
                                                             "got 'yes'"),
    ({"sensor": "id1", "source": "openni2", "device": "", "rate": 30},
     "~rate: a device delivers"),
    ({"sensor": "id1", "source": "openni2", "device": "x", "oni": "y.oni"}, "give one"),
    ({"sensor": "id1", "scenario": "s.yaml", "detector": 3}, "~detector: must be a mapping"),
    ({"sensor": "id1", "source": "kinect"},
     r"~source: must be one of \['sim', 'openni2'\], got 'kinect'"),
    ({"sensor": "id1", "rate": 0}, "~rate: .*got 0"),
    ({"sensor": "id1", "rate": "fast"}, "~rate: .*'fast'"),
    ({"sensor": "id1", "sensr": "id1"}, r"unknown parameter\(s\) \['~sensr'\]"),
    ({"sensor": "id1", "scenario": None}, "~scenario: source 'sim' needs"),
])
def test_unit_config_errors_name_the_parameter(params, match):
    with pytest.raises(ConfigError, match=match):
        unit_config(params)


def test_calibration_errors_name_what_is_wrong(psn_param):
    with pytest.raises(ConfigError, match="no calibration at '/psn'"):
        layout_from_param(None, "/psn", "id1")
    with pytest.raises(ConfigError, match="'id7' is not in the calibration at /psn"):
        layout_from_param(psn_param, "/psn", "id7")
    with pytest.raises(ConfigError, match="parameter /psn: missing key 'sensors'"):
        layout_from_param({"frame_id": "psn"}, "/psn", "id1")


def test_scenario_is_found_by_bare_name_and_a_missing_one_is_named():
    assert resolve_scenario("paper_walk.yaml").samefile(WALK)
    assert resolve_scenario("paper_walk").samefile(WALK)   # as a user types it
    with pytest.raises(ConfigError, match="~scenario: no scenario file 'nope.yaml'"):
        load_named_scenario("nope.yaml", "~scenario")


def test_a_recorded_truth_is_published_as_the_worlds_people(tmp_path):
    from where_pkg.records import TruthFrame, TruthPerson, write_truth
    from where_pkg.ros.sim_world_node import recorded_truth

    person = TruthPerson("h01", (1.0, 2.0, 0.0), (1.0, 2.0, 1.0), ("id1",), 1.8)
    path = tmp_path / "truth.jsonl"
    with open(path, "w", encoding="utf-8") as stream:
        write_truth([TruthFrame(0.0, (person,)), TruthFrame(1 / 30, ())], stream)
    (stamp, people), (later, nobody) = recorded_truth(str(path))
    assert (stamp, later, nobody) == (0.0, pytest.approx(1 / 30), [])
    msg = detections_to_msg("sim", "psn", rospy.Time(5), people)
    ids, torso, height = people_from_detections(detections_from_msg(msg))
    assert (ids, torso.tolist(), height.tolist()) == (["h01"], [[1.0, 2.0, 1.0]], [1.8])
    with open(path, "w", encoding="utf-8") as stream:
        write_truth([TruthFrame(0.5, (TruthPerson("h02", (1, 2, 0), (1, 2, 1)),))], stream)
    with pytest.raises(ConfigError, match=r"~truth: .*truth.jsonl: person 'h02' at stamp "
                                          r"0.5 has no height; record the scene again"):
        recorded_truth(str(path))
    with pytest.raises(ConfigError, match=r"~truth: cannot read '.*nope.jsonl'"):
        recorded_truth(str(tmp_path / "nope.jsonl"))
    path.write_text("")
    with pytest.raises(ConfigError, match="holds no frames"):
        recorded_truth(str(path))
    path.write_text('{"stamp": 0, "people": [{"id": "h01"}]}\n')
    with pytest.raises(ConfigError, match=r"~truth: .*truth.jsonl:1.people\[0\]: missing "
                                          r"key 'floor'"):
        recorded_truth(str(path))


def test_world_config():
    scenario, rate = world_config({}, WALK)
    assert rate == scenario.rate == 30.0
    assert world_config({"scenario": "paper_walk.yaml", "rate": 10})[1] == 10.0
    with pytest.raises(ConfigError, match="~rate: .*-1"):
        world_config({"scenario": WALK, "rate": -1})
    with pytest.raises(ConfigError, match="~scenario: not set"):
        world_config({})


def test_launcher_starts_one_unit_per_sensor(psn_param):
    config = launcher_config({"rate": 15.0}, psn_param, WALK)
    assert config.sensors == ("id1", "id2", "id3", "id4")
    nodes = unit_nodes(config, "/")
    assert [n.namespace for n, _ in nodes] == ["/id1/", "/id2/", "/id3/", "/id4/"]
    node, params = nodes[2]
    # where_units restarts the units itself (supervise), not roslaunch's respawn: a unit
    # that refuses to run must end the PSN, not be started again for ever.
    assert node.type == "where_unit" and node.name == "where_unit" and not node.respawn
    assert params == {"/id3/where_unit/sensor": "id3", "/id3/where_unit/rate": 15.0,
                      "/id3/where_unit/source": "sim", "/id3/where_unit/layout_ns": "/psn"}


@pytest.mark.parametrize("params, layout_value, match", [
    ({}, None, "no calibration at '/psn'"),
    ({"source": "kinect"}, "psn", r"~source: must be one of \['sim', 'openni2'\], got 'kinect'"),
    ({"respawn_delay": -1}, "psn", "~respawn_delay: .*-1"),
    ({"scenario": "nope.yaml"}, "psn", "no scenario file 'nope.yaml'"),
])
def test_launcher_config_errors(psn_param, params, layout_value, match):
    value = psn_param if layout_value == "psn" else layout_value
    with pytest.raises(ConfigError, match=match):
        launcher_config(params, value, WALK)


@pytest.mark.parametrize("sid", ["id-1", "cam 1", "1cam", "_c"])
def test_a_sensor_id_that_cannot_be_a_namespace_is_refused_everywhere(psn_param, sid):
    """The layout refuses it, so the fusion node, the launcher and where_fuse all do."""
    bad = dict(psn_param, sensors={sid: psn_param["sensors"]["id1"]})
    match = f"sensor id '{sid}': must be a letter, then letters, digits or _"
    with pytest.raises(ConfigError, match=match):
        layout_from_dict(bad)
    with pytest.raises(ConfigError, match=match):
        launcher_config({}, bad, WALK)
    with pytest.raises(ConfigError, match=match):
        layout_from_param(bad, "/psn")


def test_the_units_diagnostics_give_frames_and_stage_times():
    from diagnostic_msgs.msg import DiagnosticStatus

    from where_pkg.live.stages import StageTimes
    from where_pkg.ros.unit_node import UNIT_STAGES

    stages = StageTimes(UNIT_STAGES)
    stages.record(capture_age=0.016, grab=0.002, detect=0.004, publish=0.0003)
    status = unit_node_status("id2", 31, 0, stages.diagnostic_values())
    values = {kv.key: kv.value for kv in status.values}
    assert status.name == "where_unit id2" and status.level == DiagnosticStatus.OK
    assert values["frames"] == "31" and values["detect_p50_ms"] == "4.000"
    assert values["capture_age_p99_ms"] == "16.000" and values["publish_p50_ms"] == "0.300"
    idle = unit_node_status("id2", 0, 0, {})
    assert idle.level == DiagnosticStatus.WARN and idle.message == "no frame published yet"
    bad = unit_node_status("id2", 5, 2, {})
    assert bad.level == DiagnosticStatus.WARN and "2 bad frames dropped" in bad.message


def test_a_sim_unit_takes_each_new_world_frame_once_at_most_at_its_rate():
    step = 0.9 / 30.0
    assert is_next_world_frame(10.0, None, step)
    assert not is_next_world_frame(10.0, 10.0, step)              # the same frame again
    assert is_next_world_frame(10.0 + 1 / 30, 10.0, step)         # the world's next frame
    assert not is_next_world_frame(10.0 + 1 / 30, 10.0, 0.9 / 15.0)   # ~rate 15: skipped
    assert is_next_world_frame(10.0 + 2 / 30, 10.0, 0.9 / 15.0)
    assert is_next_world_frame(3.0, 10.0, step)                   # the world started again


def test_a_unit_that_refused_is_not_restarted_one_that_crashed_is():
    from where_pkg.ros.units_launcher import unit_verdict

    assert unit_verdict(2) == "refused"
    assert [unit_verdict(c) for c in (1, -9, -15, 0, None)] == ["restart"] * 5


def test_a_recorded_psn_is_given_one_clock(tmp_path):
    from where_pkg.depth.recording import record_scenario

    walk = load_named_scenario(WALK).with_overrides(duration=1.0)
    record_scenario(walk, str(tmp_path), (160, 120))
    with open(tmp_path / "layout.yaml", encoding="utf-8") as handle:
        layout_value = yaml.safe_load(handle)
    params = {"source": "openni2", "oni_dir": str(tmp_path), "start_offset": 0.2,
              "playback_speed": 0.5, "start_lead": 2.0}
    config = launcher_config(params, layout_value).started_at(100.0)
    shared = config.unit_params
    assert (shared["playback_start"], shared["playback_speed"]) == (102.0, 0.5)
    assert shared["playback_length"] == pytest.approx(1.0)
    origins = [params[f"/{sid}/where_unit/playback_origin"]
               for sid, (_, params) in zip(walk.layout.sensor_ids, unit_nodes(config, "/"))]
    assert origins == [pytest.approx(0.2)] * 4    # one time base: all start at 0.2 s
    unit = unit_config({**shared, "sensor": "id1", "playback_origin": 0.2})
    assert (unit.playback_start, unit.playback_origin) == (102.0, 0.2)
    with pytest.raises(ConfigError, match=r"start_offset: must be in \[0, 1.000\) s"):
        launcher_config({**params, "start_offset": 5.0}, layout_value)
    with pytest.raises(ConfigError, match=r"~playback_speed: must be in \(0, 100\], got 0.0"):
        launcher_config({**params, "playback_speed": 0}, layout_value)
