"""Layout YAML: the shipped files load, frames are right, bad files name key and value."""
import copy
import glob
import os

import numpy as np
import pytest

from conftest import CONFIG
from where_pkg.config import ConfigError
from where_pkg.layout import layout_from_dict, load_layout

GOOD = {
    "frame_id": "psn",
    "sensors": {"id1": {"position": [0.0, 1.5, 1.0], "orientation": [0, 0, 0],
                        "fov": [57.0, 43.0], "range": [0.5, 4.5], "image_size": [640, 480]},
                "id2": {"position": [0.0, -1.5, 1.0], "orientation": [0, 0, 0]}},
    "fusion": {"method": "where", "distance_threshold": 0.5},
}


@pytest.mark.parametrize("path", sorted(glob.glob(os.path.join(CONFIG, "*.yaml"))))
def test_shipped_layouts_load(path):
    layout = load_layout(path)
    assert layout.sensor_ids
    assert layout.fusion.method == "where"


def test_paper_layout_matches_the_paper(paper_layout):
    pos = {s: paper_layout.geometry(s).position for s in paper_layout.sensor_ids}
    assert np.linalg.norm(pos["id1"] - pos["id2"]) == pytest.approx(3.0)
    assert np.linalg.norm(pos["id1"] - pos["id3"]) == pytest.approx(5.0)
    assert np.allclose((pos["id1"] + pos["id2"])[:2] / 2, 0.0)   # origin between id1, id2
    assert paper_layout.pair_configuration("id1", "id2") == "parallel"
    assert paper_layout.pair_configuration("id3", "id4") == "parallel"
    assert paper_layout.pair_configuration("id1", "id3") == "facing"
    assert paper_layout.pair_configuration("id2", "id4") == "facing"


def test_optical_frame_convention(paper_layout):
    geo = paper_layout.geometry("id1")              # at (0, 1.5, 1), looking along +x
    assert np.allclose(geo.to_psn([0, 0, 2.0]), [2.0, 1.5, 1.0])   # z forward
    assert np.allclose(geo.to_psn([1, 0, 2.0]), [2.0, 0.5, 1.0])   # x right = -y psn
    assert np.allclose(geo.to_psn([0, 1, 2.0]), [2.0, 1.5, 0.0])   # y down
    facing = paper_layout.geometry("id3")           # at (5, 1.5, 1), looking along -x
    assert np.allclose(facing.to_psn([0, 0, 2.0]), [3.0, 1.5, 1.0])
    point = np.array([1.2, -0.3, 2.7])
    assert np.allclose(geo.to_optical(geo.to_psn(point)), point)


def test_positive_pitch_looks_down():
    layout = layout_from_dict({"sensors": {"s": {"position": [0, 0, 2.0],
                                                 "orientation": [0, 30, 0]}}})
    ahead = layout.geometry("s").to_psn([0, 0, 1.0])
    assert ahead[2] < 2.0 and ahead[0] > 0


def test_stated_pair_overrides_geometry():
    data = copy.deepcopy(GOOD)
    data["pairs"] = [{"sensors": ["id1", "id2"], "configuration": "facing"}]
    assert layout_from_dict(data).pair_configuration("id1", "id2") == "facing"


def test_defaults_are_kinect_v1():
    layout = layout_from_dict(GOOD)
    assert layout.sensors["id2"].fov == (57.0, 43.0)
    assert layout.sensors["id2"].range == (0.5, 4.5)


def _with(path, value):
    data = copy.deepcopy(GOOD)
    node = data
    for key in path[:-1]:
        node = node[key]
    if value is KeyError:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return data


@pytest.mark.parametrize("path, value, words", [
    (("sensors", "id1", "position"), KeyError, ["sensors.id1", "missing key 'position'"]),
    (("sensors", "id1", "position"), [0, 1], ["sensors.id1.position", "[0, 1]"]),
    (("sensors", "id1", "position"), "here", ["sensors.id1.position", "'here'"]),
    (("sensors", "id1", "fov"), [57.0, 190.0], ["sensors.id1.fov", "190"]),
    (("sensors", "id1", "fov"), [0.0, 43.0], ["sensors.id1.fov", "(0, 180)"]),
    (("sensors", "id1", "range"), [4.5, 0.5], ["sensors.id1.range", "4.5"]),
    (("sensors", "id1", "image_size"), [640.5, 480], ["sensors.id1.image_size", "640.5"]),
    (("sensors", "id1", "postion"), [0, 0, 0], ["sensors.id1", "postion"]),
    (("fusion", "method"), "nearest", ["fusion.method", "'nearest'", "paper"]),
    (("fusion", "distance_threshold"), -1, ["fusion.distance_threshold", "-1"]),
    (("fusion", "distance_threshold"), "big", ["fusion.distance_threshold", "'big'"]),
    (("fusion", "where"), {"gate": 1.5}, ["fusion.where.gate", "1.5"]),
    (("fusion", "where"), {"gates": 0.9}, ["fusion.where", "gates"]),
    (("fusion", "where"), {"calibration_error": {"rotation": -1}},
     ["fusion.where.calibration_error.rotation", "-1"]),
    (("pairs",), [{"sensors": ["id1", "id9"], "configuration": "parallel"}],
     ["pairs[0].sensors", "'id9'"]),
    (("pairs",), [{"sensors": ["id1", "id2"], "configuration": "diagonal"}],
     ["pairs[0].configuration", "'diagonal'"]),
    (("sensors",), {}, ["sensors is empty"]),
    (("sensors",), KeyError, ["missing key 'sensors'"]),
])
def test_bad_layout_names_key_and_value(path, value, words):
    with pytest.raises(ConfigError) as err:
        layout_from_dict(_with(path, value), source="bad.yaml")
    message = str(err.value)
    assert message.startswith("bad.yaml")
    for word in words:
        assert word in message


def test_duplicate_sensor_id_in_list_form():
    data = {"sensors": [{"id": "a", "position": [0, 0, 1], "orientation": [0, 0, 0]},
                        {"id": "a", "position": [1, 0, 1], "orientation": [0, 0, 0]}]}
    with pytest.raises(ConfigError, match="duplicate sensor id 'a'"):
        layout_from_dict(data)


def test_duplicate_sensor_id_in_a_file(tmp_path):
    path = tmp_path / "twice.yaml"
    path.write_text("sensors:\n  id1: {position: [0, 0, 1], orientation: [0, 0, 0]}\n"
                    "  id1: {position: [1, 0, 1], orientation: [0, 0, 0]}\n")
    with pytest.raises(ConfigError, match="duplicate key 'id1'"):
        load_layout(str(path))


def test_unreadable_and_invalid_files(tmp_path):
    with pytest.raises(ConfigError, match="cannot read"):
        load_layout(str(tmp_path / "none.yaml"))
    bad = tmp_path / "bad.yaml"
    bad.write_text("sensors: [unclosed\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_layout(str(bad))


def test_round_trip_through_dict(paper_layout):
    again = layout_from_dict(paper_layout.to_dict())
    assert again.sensor_ids == paper_layout.sensor_ids
    assert np.allclose(again.stacked_rotation, paper_layout.stacked_rotation)
