"""What RViz and /where/image show: /where/markers built from fake fused humans (message
objects only, no master), the label stacking rule, and the top view's names and legend."""
import dataclasses
import os

import numpy as np
import pytest
import rospy
from hypothesis import given, settings
from hypothesis import strategies as st
import yaml
from visualization_msgs.msg import Marker

from where_pkg.detections import Detection, FusedHuman
from where_pkg.tracking.global_tracker import Trails
from where_pkg.visualisation.top_view import (KEPT, LEGEND_TEXT, MERGED, SENSOR, TopView,
                                              draw_text, label_levels, sensor_colour,
                                              text_size)
from where_pkg.ros.markers import NAME_M, label_width, where_markers

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
STAMP = rospy.Time(100, 0)


def person(layout, name, xy, kept=("id1", "p01"), merged=()):
    """A fused human at floor point ``xy`` (torso 1 m up); ``merged``: (sensor, track, psn
    xyz) of the detections it replaced, given in psn and stored, as on /where, in their
    unit's optical frame."""
    replaced = tuple(Detection(sid, track, tuple(layout.geometry(sid).to_optical(np.array(p))),
                               (10.0, 10.0, 40.0, 100.0)) for sid, track, p in merged)
    return FusedHuman(Detection(kept[0], kept[1], (0.0, 0.0, 2.0), (10.0, 10.0, 40.0, 100.0)),
                      (float(xy[0]), float(xy[1]), 1.0), replaced, name=name)


def by_ns(array, ns):
    return [m for m in array.markers if m.ns == ns and m.action == Marker.ADD]


def xyz(marker):
    p = marker.pose.position
    return np.array([p.x, p.y, p.z])


def test_one_label_per_sensor_and_each_view_named(paper_layout):
    array = where_markers([], paper_layout, STAMP, Trails())
    labels = by_ns(array, "sensors")
    assert sorted(m.text for m in labels) == paper_layout.sensor_ids
    for m in labels:
        geo = paper_layout.geometry(m.text)
        assert m.type == Marker.TEXT_VIEW_FACING
        assert np.allclose(xyz(m)[:2], geo.position[:2])
    views = by_ns(array, "view_names")
    assert sorted(m.text for m in views) == [f"{sid} view" for sid in paper_layout.sensor_ids]
    for m in views:
        geo = paper_layout.geometry(m.text.split()[0])
        assert geo.in_view(xyz(m)[None], vertical=False)[0]
    assert len(by_ns(array, "views")) == len(paper_layout.sensor_ids)
    # No other texts: the labels RViz's TF display printed over each other are off.
    texts = [m for m in array.markers if m.type == Marker.TEXT_VIEW_FACING]
    assert len(texts) == 2 * len(paper_layout.sensor_ids)


def test_rviz_config_shows_no_tf_frame_names():
    with open(os.path.join(ROOT, "launch", "psn.rviz")) as f:
        config = yaml.safe_load(f)
    tf = [d for d in config["Visualization Manager"]["Displays"] if d["Class"] == "rviz/TF"]
    assert all(d["Show Names"] is False for d in tf)


def test_person_label_is_the_global_name_and_provenance_is_in_the_panel(paper_layout):
    humans = [person(paper_layout, "w02", (2.0, 0.3), ("id1", "p05"),
                     [("id2", "p03", (2.1, 0.35, 1.0))]),
              person(paper_layout, "", (3.5, -1.5), ("id4", "p07"))]
    array = where_markers(humans, paper_layout, STAMP, Trails())
    assert sorted(m.text for m in by_ns(array, "names")) == ["?", "w02"]
    panel, = by_ns(array, "provenance")
    lines = panel.text.splitlines()
    assert "w02: id1/p05 + id2/p03" in lines and "?: id4/p07" in lines
    assert lines.index("w02: id1/p05 + id2/p03") < lines.index("?: id4/p07")


def test_trails_end_with_the_person(paper_layout):
    trails = Trails(span_s=3.0)
    walk = [person(paper_layout, "w01", (1.0 + 0.1 * k, 0.0)) for k in range(5)]
    other = [person(paper_layout, "w02", (3.0, 1.0 + 0.1 * k)) for k in range(5)]
    for k in range(5):
        trails.update(0.1 * k, [walk[k], other[k]], {"w01", "w02"})
    both = where_markers([walk[-1], other[-1]], paper_layout, STAMP, Trails())
    assert by_ns(both, "trails") == []          # these trails hold nothing
    both = where_markers([walk[-1], other[-1]], paper_layout, STAMP, trails)
    assert sorted(m.id for m in by_ns(both, "trails")) == [1, 2]
    # w01 left /where; the tracker still holds the track, and the core its trail.
    trails.update(0.5, [other[-1]], {"w01", "w02"})
    assert len(trails["w01"]) == 5
    left = where_markers([other[-1]], paper_layout, STAMP, trails)
    assert [m.id for m in by_ns(left, "trails")] == [2]
    assert left.markers[0].action == Marker.DELETEALL   # the old w01 trail goes too


def test_merged_detections_are_spheres_at_their_psn_positions(paper_layout):
    replaced = [("id2", "p03", (2.2, 0.4, 1.1)), ("id3", "p08", (1.9, 0.2, 0.9))]
    humans = [person(paper_layout, "w02", (2.0, 0.3), merged=replaced),
              person(paper_layout, "w04", (3.5, -1.5))]
    array = where_markers(humans, paper_layout, STAMP, Trails())
    spheres, = by_ns(array, "merged")
    links, = by_ns(array, "merged_links")
    points = np.array([[p.x, p.y, p.z] for p in spheres.points])
    assert np.allclose(points, [p for _, _, p in replaced])
    ends = np.array([[p.x, p.y, p.z] for p in links.points])
    assert np.allclose(ends[0::2], points) and np.allclose(ends[1::2], [2.0, 0.3, 1.0])
    assert by_ns(where_markers(humans[1:], paper_layout, STAMP, Trails()), "merged") == []


def names_overlap(a, b):
    """Whether two name markers could print over each other, seen from any side."""
    reach = (label_width(a.text) + label_width(b.text)) / 2
    close = np.linalg.norm(xyz(a)[:2] - xyz(b)[:2]) < reach
    return close and abs(xyz(a)[2] - xyz(b)[2]) < NAME_M


@pytest.mark.parametrize("gap", [0.0, 0.2, 0.4])
def test_names_of_close_people_do_not_overlap(paper_layout, gap):
    humans = [person(paper_layout, "w02", (2.0, 0.0)), person(paper_layout, "w10", (2.0 + gap, 0)),
              person(paper_layout, "", (2.0, gap))]
    names = by_ns(where_markers(humans, paper_layout, STAMP, Trails()), "names")
    assert len(names) == 3
    assert not any(names_overlap(a, b) for i, a in enumerate(names) for b in names[i + 1:])
    # The oldest name keeps its place above the head; a lifted one gets a leader line.
    assert min(xyz(m)[2] for m in names) == xyz(names[0])[2]
    assert by_ns(where_markers(humans, paper_layout, STAMP, Trails()), "name_leaders")


def test_names_of_a_random_crowd_do_not_overlap_and_far_ones_stay_low(paper_layout):
    rng = np.random.default_rng(3)
    humans = [person(paper_layout, f"w{k:02d}", rng.uniform((1.0, -1.0), (2.5, 1.0)))
              for k in range(1, 9)]
    names = by_ns(where_markers(humans, paper_layout, STAMP, Trails()), "names")
    assert not any(names_overlap(a, b) for i, a in enumerate(names) for b in names[i + 1:])
    apart = [person(paper_layout, "w01", (1.0, -1.0)), person(paper_layout, "w02", (3.0, 1.0))]
    heights = {xyz(m)[2] for m in by_ns(where_markers(apart, paper_layout, STAMP, Trails()),
                                        "names")}
    assert len(heights) == 1


def test_label_levels_lift_only_what_clashes():
    # Image labels: one horizontal coordinate (column), then height; 10 wide, 7 high.
    centres = [(100, 50), (105, 50), (300, 50), (104, 55)]
    assert label_levels(centres, [5, 5, 5, 5], 3.5, 9) == [0, 1, 0, 2]
    assert label_levels([], [], 3.5, 9) == []


def test_people_markers_expire_and_sensor_markers_do_not(paper_layout):
    array = where_markers([person(paper_layout, "w01", (2.0, 0.0))], paper_layout, STAMP,
                          Trails(), lifetime=0.3)
    assert by_ns(array, "people")[0].lifetime.to_sec() == pytest.approx(0.3)
    assert by_ns(array, "sensors")[0].lifetime.to_sec() == 0.0
    assert all(m.header.frame_id == "psn" and m.header.stamp == STAMP
               for m in array.markers[1:])


# -- the top view ----------------------------------------------------------------------------
def colour_mask(image, colour):
    return np.all(image == colour, axis=-1)


def test_top_view_has_a_legend_with_a_swatch_of_each_colour(paper_layout):
    view = TopView(paper_layout, width=640)
    image = view.draw([])
    assert view.size[0] > view.map_size[0] and image.shape == (*view.size, 3)
    assert view.font >= 3          # glyphs of 15 x 21 pixels, readable at half size
    legend = image[view.map_size[0] + 1:]
    for colour in (KEPT, MERGED, SENSOR) + tuple(sensor_colour(k) for k in range(4)):
        assert colour_mask(legend, colour).sum() >= 4 * view.font ** 2, colour
    # A scale bar of a round length, as long as it says: the longest run of legend ink.
    assert view.scale_bar_m in (0.5, 1.0, 2.0, 5.0)
    ink = colour_mask(legend, LEGEND_TEXT).astype(int)
    runs = np.zeros(ink.shape[0], dtype=int)
    length = np.zeros(ink.shape[0], dtype=int)
    for column in ink.T:
        length = (length + 1) * column
        runs = np.maximum(runs, length)
    assert abs(runs.max() - view.scale_bar_m * view.scale) <= 1


def test_top_view_names_each_sensor_beside_it(paper_layout):
    view = TopView(paper_layout, width=640)
    image = view.draw([])
    boxes = view.sensor_labels
    assert sorted(boxes) == paper_layout.sensor_ids
    for k, sid in enumerate(paper_layout.sensor_ids):
        r0, c0, r1, c1 = boxes[sid]
        assert 0 <= r0 < r1 <= view.map_size[0] and 0 <= c0 < c1 <= view.map_size[1]
        assert (r1 - r0, c1 - c0) == text_size(sid, view.font)
        assert colour_mask(image[r0:r1, c0:c1], sensor_colour(k)).sum() > 10
        row, col = view.pixel(paper_layout.geometry(sid).position[:2])
        assert not (r0 <= row < r1 and c0 <= col < c1)           # beside, not on it
        assert np.hypot(row - (r0 + r1) / 2, col - (c0 + c1) / 2) < 60
    corners = list(boxes.values())
    for i, a in enumerate(corners):
        for b in corners[i + 1:]:
            assert a[2] <= b[0] or b[2] <= a[0] or a[3] <= b[1] or b[3] <= a[1]


def test_top_view_labels_people_by_name_and_ties_merged_to_kept(paper_layout):
    view = TopView(paper_layout, width=640)
    kept = person(paper_layout, "w02", (2.0, 0.0), merged=[("id2", "p03", (2.6, 0.0, 1.0))])
    image = view.draw([kept])
    bare = view.draw([dataclasses.replace(kept, merged=())])
    row, col = view.pixel((2.3, 0.0))        # halfway along the link, between the boxes
    assert colour_mask(image[row - 2:row + 3, col - 2:col + 3], MERGED).any()
    assert not colour_mask(bare[row - 2:row + 3, col - 2:col + 3], MERGED).any()
    # The name is above the box.
    row, col = view.pixel((2.0, 0.0))
    above = image[max(row - 60, 0):row - 20, col - 25:col + 25]
    assert colour_mask(above, KEPT).sum() > 20


def _levels_pair_by_pair(centres, half_widths, half_height, step, gap=0.0):
    """label_levels as first written, one pair of labels at a time: the reference."""
    levels = []
    if not half_widths:
        return levels
    centres = np.asarray(centres, dtype=float).reshape(len(half_widths), -1)
    for i in range(len(centres)):
        level = 0
        while any(np.linalg.norm(centres[i, :-1] - centres[j, :-1])
                  < half_widths[i] + half_widths[j] + gap
                  and abs(centres[i, -1] + level * step - centres[j, -1] - levels[j] * step)
                  < 2 * half_height + gap for j in range(i)):
            level += 1
        levels.append(level)
    return levels


@settings(max_examples=200, derandomize=True, deadline=None)
@given(st.integers(0, 25), st.integers(1, 2), st.integers(0, 2 ** 32 - 1))
def test_label_levels_are_the_pair_by_pair_ones(count, horizontal, seed):
    rng = np.random.default_rng(seed)
    centres = rng.uniform(0, 8, (count, horizontal + 1)).round(1)   # ties and touching
    widths = rng.uniform(0.2, 1.5, count).round(1).tolist()
    assert (label_levels(centres, widths, 0.2, 0.5, gap=0.1)
            == _levels_pair_by_pair(centres, widths, 0.2, 0.5, gap=0.1))


def _text_pixel_by_pixel(image, text, row, col, colour, scale):
    """draw_text's glyphs as first written, one glyph pixel at a time: the reference."""
    from where_pkg.visualisation.top_view import _GLYPHS, GLYPH_COLS

    for k, char in enumerate(text.lower()):
        for r, bits in enumerate(_GLYPHS.get(char, _GLYPHS["?"])):
            for c in range(GLYPH_COLS):
                if bits & (16 >> c):
                    r0, c0 = row + r * scale, col + ((GLYPH_COLS + 1) * k + c) * scale
                    image[max(r0, 0):max(r0 + scale, 0), max(c0, 0):max(c0 + scale, 0)] = colour


@settings(max_examples=200, derandomize=True, deadline=None)
@given(st.text(alphabet="abw0179 ?%Z-", max_size=6), st.integers(-30, 45),
       st.integers(-40, 65), st.integers(1, 3))
def test_text_is_drawn_as_glyph_pixel_by_glyph_pixel(text, row, col, scale):
    fast, slow = np.zeros((40, 60, 3), np.uint8), np.zeros((40, 60, 3), np.uint8)
    draw_text(fast, text, row, col, (200, 10, 30), scale)
    _text_pixel_by_pixel(slow, text, row, col, (200, 10, 30), scale)
    assert np.array_equal(fast, slow)
