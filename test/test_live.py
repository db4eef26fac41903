"""Live fusion (the fusion node's core) without a master: refusals, staleness, health."""
import math

import numpy as np
import pytest

from where_pkg.detections import Detection, FusedHuman
from where_pkg.layout import ConfigError
from where_pkg.live import LiveConfig, LiveFusion, optical_frame, seen_count
from where_pkg.render import KEPT, MERGED, TopView


def det(sensor="id1", name="p01", position=(0.0, 0.0, 2.0), roi=(10.0, 10.0, 40.0, 100.0)):
    return Detection(sensor, name, position, roi)


@pytest.fixture
def live(paper_layout):
    return LiveFusion(paper_layout, LiveConfig(max_age=0.5, max_future=0.5))


def test_accepts_a_good_frame_and_fuses_it(live):
    assert live.accept("id1", "id1", optical_frame("id1"), 10.0, [det()], now=10.01) is None
    stamp, humans, used = live.fuse(now=10.02)
    assert stamp == 10.0 and used == ["id1"] and len(humans) == 1


@pytest.mark.parametrize("sensor, frame_id, stamp, dets, reason", [
    ("id9", "id9_optical_frame", 10.0, [], "unknown_sensor"),
    ("id2", "id2_optical_frame", 10.0, [], "wrong_topic"),
    ("id1", "id2_optical_frame", 10.0, [], "frame_id"),
    ("id1", "id1_optical_frame", 12.0, [], "future_stamp"),
    ("id1", "id1_optical_frame", 0.0, [], "bad_stamp"),
    ("id1", "id1_optical_frame", math.nan, [], "bad_stamp"),
    ("id1", "id1_optical_frame", 10.0, [det(position=(math.nan, 0, 2))], "bad_detection"),
    ("id1", "id1_optical_frame", 10.0, [det(position=(0, math.inf, 2))], "bad_detection"),
    ("id1", "id1_optical_frame", 10.0, [det(roi=(0, 0, 0, 10))], "bad_detection"),
    ("id1", "id1_optical_frame", 10.0, [det(roi=(0, 0, 10, -5))], "bad_detection"),
    ("id1", "id1_optical_frame", 10.0, [det(sensor="id2")], "bad_detection"),
    ("id1", "id1_optical_frame", 10.0, [det(), det()], "duplicate_name"),
])
def test_refuses_bad_frames_and_counts_them(live, sensor, frame_id, stamp, dets, reason):
    said = live.accept("id1", sensor, frame_id, stamp, dets, now=10.0)
    assert said is not None and said.startswith(reason + ":")
    assert live.units["id1"].dropped[reason] == 1 and live.units["id1"].received == 0
    assert live.fuse(now=10.0)[2] == []


def test_stale_units_are_left_out_and_come_back(live):
    live.accept("id1", "id1", optical_frame("id1"), 10.0, [det()], now=10.0)
    live.accept("id2", "id2", optical_frame("id2"), 10.0, [det("id2")], now=10.0)
    assert sorted(live.fuse(now=10.1)[2]) == ["id1", "id2"]
    live.accept("id1", "id1", optical_frame("id1"), 10.8, [det()], now=10.8)
    assert live.fuse(now=10.8)[2] == ["id1"]
    health = {h.sensor: h for h in live.health(now=10.8)}
    assert health["id1"].live and not health["id2"].live and health["id2"].age == \
        pytest.approx(0.8)
    assert health["id3"].age is None
    live.accept("id2", "id2", optical_frame("id2"), 11.0, [det("id2")], now=11.0)
    assert sorted(live.fuse(now=11.0)[2]) == ["id1", "id2"]


def test_rate_is_measured_over_the_window(live):
    for k in range(60):
        live.accept("id1", "id1", optical_frame("id1"), 10.0 + k / 30, [], now=10.0 + k / 30)
    rate = {h.sensor: h.rate for h in live.health(now=10.0 + 59 / 30)}["id1"]
    assert rate == pytest.approx(30.0, rel=0.05)


@pytest.mark.parametrize("key, value", [("max_age", 0), ("max_age", "soon"),
                                        ("max_future", -1.0)])
def test_bad_live_parameters_name_the_key(key, value):
    with pytest.raises(ConfigError, match=f"~{key}"):
        LiveConfig.from_params({key: value})


def test_top_view_draws_kept_green_and_merged_yellow(paper_layout):
    view = TopView(paper_layout, width=400)
    empty = view.draw([])
    kept = det("id1", "p01", (0.0, 0.0, 2.5))
    other = det("id3", "p02", (0.0, 0.0, 2.4))
    image = view.draw([FusedHuman(kept, (2.5, 1.5, 1.0), (other,))])
    assert image.shape == (view.size[0], 400, 3) and image.dtype == np.uint8
    green = np.all(image == KEPT, axis=-1)
    yellow = np.all(image == MERGED, axis=-1)
    assert green.sum() > 50 and yellow.sum() > 50
    assert not np.all(empty == KEPT, axis=-1).any()
    row, col = view.pixel((2.5, 1.5))
    assert green[max(row - 30, 0):row + 30, col - 30:col + 30].any()


def test_seen_count_is_the_people_some_unit_reported(paper_layout):
    truth = {5.0: {"h1": (2.5, 1.5), "h2": (2.5, -1.5), "h3": (4.0, 0.0)}}
    id1 = [det("id1", "p01", (0.05, 0.0, 2.45))]                 # h1, 7 cm off
    id2 = [det("id2", "p01", (0.0, 0.0, 2.5)), det("id2", "p02", (2.0, 0.0, 2.5))]  # h2, none
    frames = [("id1", 5.0, id1), ("id2", 5.0, id2), ("id3", 5.0, [])]
    assert seen_count(frames, truth, paper_layout) == 2
    assert seen_count([("id1", 6.0, id1)], truth, paper_layout) is None
