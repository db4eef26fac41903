"""A unit's depth pipeline: simulated camera -> (optionally .oni through libOpenNI2) ->
detector, with ROIs in the calibration's image."""
import os

import numpy as np
import pytest

from where_pkg.depth.recording import record_scenario
from where_pkg.depth.unit import DepthUnit, SimDepthCamera
from where_pkg.openni.source import open_oni
from where_pkg.sim.body import BodyPose
from where_pkg.records import read_truth
from where_pkg.sim.single import World, load_named_scenario

from conftest import CONFIG

WALK = os.path.join(CONFIG, "scenarios", "paper_walk.yaml")


@pytest.fixture(scope="module")
def walk():
    return load_named_scenario(WALK).with_overrides(duration=2.0)


def frames_of(scenario, camera):
    world = World(scenario)
    for _ in range(scenario.n_frames):
        frame = world.step()
        yield camera.render([BodyPose.from_joints(j) for j in frame.joints])


def test_played_back_recording_gives_the_same_detections(walk, tmp_path):
    """The .oni round trip through the real libOpenNI2 changes nothing the detector sees."""
    files = record_scenario(walk, str(tmp_path), (320, 240))
    sensors = ["id1", "id2", "id3", "id4"]
    assert [os.path.basename(f) for f in files] == (
        [f"{s}.oni" for s in sensors] + [f"{s}.empty.oni" for s in sensors]
        + ["truth.jsonl", "layout.yaml"])
    camera = SimDepthCamera(walk, "id3", walk.layout, (320, 240))
    direct_unit = DepthUnit("id3", walk.layout.geometry("id3"), camera.intrinsics)
    direct = [direct_unit.process(f, k / 30) for k, f in enumerate(frames_of(walk, camera))]
    with open_oni(str(tmp_path / "id3.oni")) as source:
        assert source.intrinsics.size == (320, 240)
        played_unit = DepthUnit("id3", walk.layout.geometry("id3"), source.intrinsics)
        played = []
        while (frame := source.read()) is not None:
            played.append(played_unit.process(frame.depth, frame.timestamp))
    assert len(played) == len(direct) == walk.n_frames
    assert sum(len(d) for d in direct) > walk.n_frames // 2   # there were people to find
    for k, (a, b) in enumerate(zip(direct, played)):
        assert [(d.name, d.roi) for d in a] == [(d.name, d.roi) for d in b], f"frame {k}"
        assert np.allclose([d.position for d in a], [d.position for d in b], atol=1e-4)
    truth_file = str(tmp_path / "truth.jsonl")
    with open(truth_file, encoding="utf-8") as stream:
        truth = list(read_truth(stream, truth_file))
    assert len(truth) == walk.n_frames and all(p.seen_by for t in truth for p in t.seen())
    # Every person's height, as the world has it (the played truth publishes a head).
    world = World(walk)
    for frame in truth[:5]:
        assert [p.height for p in frame.people] == pytest.approx(world.step().height.tolist())


def test_a_recorded_scene_comes_with_its_empty_room(walk, tmp_path):
    """Each sensor's empty room, named in the layout as its background_oni: learnt from it,
    a unit finds the people standing still from the first frame, as a simulated unit does
    from its renderings of the room."""
    from where_pkg.layout import load_layout
    from where_pkg.openni.source import empty_room_frames
    from where_pkg.sim.scenario import scenario_from_dict

    standing = scenario_from_dict({**walk.data, "people": [{"at": [3.0, 1.5]},
                                                           {"at": [2.3, 0.5]}],
                                   "duration": 1.0}, walk.source, walk.base_dir)
    record_scenario(standing, str(tmp_path), (320, 240), empty_frames=12)
    layout = load_layout(tmp_path / "layout.yaml")
    assert layout.sensors["id3"].extra["background_oni"] == "id3.empty.oni"
    room = empty_room_frames(tmp_path / "id3.empty.oni", (320, 240))
    assert len(room) == 12
    with open_oni(str(tmp_path / "id3.oni")) as source:
        unit = DepthUnit("id3", standing.layout.geometry("id3"), source.intrinsics)
        unit.learn_background(room)
        found = []
        while (frame := source.read()) is not None:
            found.append(len(unit.process(frame.depth, frame.timestamp)))
    assert found.count(2) >= 0.9 * len(found), found
    record_scenario(standing, str(tmp_path / "none"), (320, 240), empty_frames=0)
    assert not (tmp_path / "none" / "id3.empty.oni").exists()
    assert "background_oni" not in load_layout(tmp_path / "none" / "layout.yaml").sensors[
        "id3"].extra


def test_rois_are_in_the_calibrations_image(walk):
    """Captured at 320x240, reported in the layout's 640x480: the same person's ROI at both
    resolutions agrees to a few calibration pixels."""
    boxes = {}
    for size in ((320, 240), (640, 480)):
        camera = SimDepthCamera(walk, "id1", walk.layout, size)
        unit = DepthUnit("id1", walk.layout.geometry("id1"), camera.intrinsics)
        unit.learn_background([camera.render([]) for _ in range(5)])
        frames = list(frames_of(walk, camera))
        found = [unit.process(f, k / 30) for k, f in enumerate(frames)][-1]
        assert found, f"nobody found at {size}"
        boxes[size] = sorted(d.roi for d in found)
    small, large = boxes[(320, 240)], boxes[(640, 480)]
    assert len(small) == len(large)
    assert np.allclose(small, large, atol=12.0)
    assert all(x + w <= 640 and y + h <= 480 for x, y, w, h in small)


def test_the_unit_says_which_field_of_view_it_uses_and_when_the_calibration_differs(
        paper_layout):
    from where_pkg.depth.camera import Intrinsics

    geometry = paper_layout.geometry("id1")            # calibrated 57 x 43 deg
    same = DepthUnit("id1", geometry, Intrinsics.from_fov((57.0, 43.0), (320, 240)))
    text, differs = same.field_of_view("the recording's")
    assert not differs and text == ("field of view 57.0 x 43.0 deg, the recording's (the "
                                    "calibration says 57.0 x 43.0 deg)")
    wider = DepthUnit("id1", geometry, Intrinsics.from_fov((58.5, 45.6), (640, 480)))
    text, differs = wider.field_of_view("the device's")
    assert differs and text.startswith("field of view 58.5 x 45.6 deg, the device's (the "
                                       "calibration says 57.0 x 43.0 deg); they differ by "
                                       "more than 1 deg")
    slightly = DepthUnit("id1", geometry, Intrinsics.from_fov((57.8, 43.5), (640, 480)))
    assert not slightly.field_of_view("the recording's")[1]


def test_an_empty_room_recording_gives_the_unit_its_background(walk, tmp_path):
    """An openni2 unit learns the empty room from a recording of it: people standing in
    its view from the first frame are then found, as by a unit that learnt the room from
    renderings; a unit that learns the room as frames come takes them for the room."""
    from where_pkg.openni.source import OpenNIError, empty_room_frames
    from where_pkg.sim.scenario import scenario_from_dict

    empty = scenario_from_dict({**walk.data, "people": 0, "duration": 0.5}, walk.source,
                               walk.base_dir)
    standing = scenario_from_dict({**walk.data, "people": [{"at": [3.0, 1.5]},
                                                           {"at": [2.3, 0.5]}],
                                   "duration": 1.0}, walk.source, walk.base_dir)
    record_scenario(empty, str(tmp_path / "empty"), (320, 240))
    record_scenario(standing, str(tmp_path / "standing"), (320, 240))
    room = empty_room_frames(tmp_path / "empty" / "id3.oni", (320, 240))
    assert len(room) == empty.n_frames and room[0].shape == (240, 320)
    assert len(empty_room_frames(tmp_path / "empty" / "id3.oni", (320, 240), limit=4)) == 4
    with pytest.raises(OpenNIError, match=r"id3.oni: an empty room of 320x240, but the unit "
                                          r"captures 640x480"):
        empty_room_frames(tmp_path / "empty" / "id3.oni", (640, 480))
    camera = SimDepthCamera(standing, "id3", standing.layout, (320, 240))
    units = {"rendered room": DepthUnit("id3", standing.layout.geometry("id3"),
                                        camera.intrinsics)}
    units["rendered room"].learn_background([camera.render([]) for _ in range(len(room))])
    with open_oni(str(tmp_path / "standing" / "id3.oni")) as source:
        units["recorded room"] = DepthUnit("id3", standing.layout.geometry("id3"),
                                           source.intrinsics)
        units["recorded room"].learn_background(room)
        units["no room"] = DepthUnit("id3", standing.layout.geometry("id3"), source.intrinsics)
        found = {name: [] for name in units}
        while (frame := source.read()) is not None:
            for name, unit in units.items():
                found[name].append(len(unit.process(frame.depth, frame.timestamp)))
    assert sum(found["rendered room"]) >= len(found["rendered room"])   # both, mostly
    agree = np.mean(np.equal(found["recorded room"], found["rendered room"]))
    assert agree >= 0.95, found
    assert sum(found["no room"]) < 0.5 * sum(found["recorded room"]), found
