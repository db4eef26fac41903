"""Fuzzing what reaches where_fusion from outside (hypothesis, derandomized): unit messages
field by field through the node's own path (take_message, then FusionCore: admission,
conversion, LiveFusion, fusion, global tracker; where_message: /where), the layout YAML and
the node's parameters.

Each case draws a good message and a few mutations, each either surely bad (with the reason
the node must give) or an arbitrary value (any outcome but an exception). No master needed.
"""
import copy
import io
import math
import os
import struct

import genpy
import numpy as np
import pytest
import rospy
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from where_pkg.config import ConfigError, read_yaml
from where_pkg.layout import layout_from_dict
from where_pkg.live.admission import REASONS, LiveConfig, optical_frame
from where_pkg.ros.convert import (MAX_HUMANS, detection_array_from_bytes, detections_to_msg,
                                   frame_of, human_to_msg)
from where_pkg.live.core import FusionCore
from where_pkg.ros.fusion_node import params_from_dict, take_message, where_message
from where_pkg.detections import Detection

from conftest import CONFIG

PAPER = read_yaml(os.path.join(CONFIG, "paper.yaml"), "layout")
LAYOUT = layout_from_dict(PAPER)
UNITS = LAYOUT.sensor_ids
ALLOWED = "/{sensor}/where_unit"
FUZZ = settings(max_examples=150, derandomize=True, deadline=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
NOW = 1000.0
PERIOD = 1.0 / 30.0
#: Anything a float64 field can hold.
any_float = st.floats(allow_nan=True, allow_infinity=True)
#: Values that no position, joint or confidence may have.
bad_coordinate = st.sampled_from([math.nan, math.inf, -math.inf, 1e4, -1e6, 1e300])
#: Any text a string field can hold (surrogates: what rospy makes of bytes that are not UTF-8).
any_text = st.text(max_size=80) | st.sampled_from(["", "\udcff", "p 01", "\n", "x" * 70])


def person(sensor, name, x, y):
    """A good detection of ``sensor`` of a person at psn (x, y), torso at 1 m."""
    optical = LAYOUT.geometry(sensor).to_optical(np.array([x, y, 1.0]))
    return Detection(sensor, name, tuple(float(v) for v in optical), (300.0, 100.0, 60.0, 250.0),
                     0.9, ((float(optical[0]), float(optical[1]) - 0.6, float(optical[2])),),
                     ("head",))


def good_msg(sensor, stamp, count=1):
    """``count`` people 0.8 m apart in the middle of the room, as ``sensor`` reports them."""
    people = [person(sensor, f"p{k + 1:02d}", 2.5, -1.2 + 0.8 * k) for k in range(count)]
    return detections_to_msg(sensor, optical_frame(sensor), rospy.Time.from_sec(stamp), people)


def wire(msg):
    """``msg`` as where_fusion receives it: its bytes, in a rospy.AnyMsg; None if it cannot
    be sent at all (rospy refuses it at the publisher, so no node ever receives it)."""
    buffer = io.BytesIO()
    try:
        msg.serialize(buffer)
    except (genpy.SerializationError, struct.error, ArithmeticError, ValueError, TypeError):
        return None
    raw = rospy.AnyMsg()
    raw._buff = buffer.getvalue()
    return raw


def warmed_core(config=None):
    """A fusion core that has had half a second of good frames from every unit."""
    core = FusionCore(LAYOUT, config or LiveConfig(allowed_publishers=(ALLOWED,)))
    for k in range(15):
        for unit in UNITS:
            stamp = NOW - 0.5 + k * PERIOD
            msg = wire(good_msg(unit, stamp))
            msg._connection_header = {"callerid": ALLOWED.format(sensor=unit)}
            assert take_message(core, unit, msg, stamp + 0.005) is None
    return core


# -- mutations of a unit message: (field path, how, the reason it must give or None: any) ----
def _field(msg, path):
    """(object, attribute) of a dotted path such as ``humans[1].roi.width``."""
    target = msg
    *parents, last = path.split(".")
    for part in parents:
        name, _, index = part.partition("[")
        target = getattr(target, name)
        if index:
            target = target[int(index[:-1])]
    return target, last


def change(path, value, reason):
    def apply(msg):
        try:
            target, attribute = _field(msg, path)
        except IndexError:      # an earlier change emptied the list: bad already
            return
        setattr(target, attribute, value)
    return path, apply, reason


def duplicate(i, j):
    """humans[j] takes humans[i]'s name."""
    def apply(msg):
        msg.humans[j].name = msg.humans[i].name
    return f"humans[{j}].name", apply, "duplicate_name"


@st.composite
def mutation(draw, unit, count):
    """One change to a good message of ``unit`` holding ``count`` humans."""
    i = draw(st.integers(0, max(count - 1, 0)))
    h = f"humans[{i}]"
    axis = draw(st.sampled_from("xyz"))
    others = [u for u in UNITS if u != unit]
    choices = [
        change("sensor", draw(st.sampled_from(["id9", "", "ID1", unit + " "])),
               "unknown_sensor"),
        change("sensor", draw(st.sampled_from(others)), "wrong_topic"),
        change("header.frame_id", draw(st.sampled_from(
            ["", "psn", optical_frame(others[0]), unit, unit + "_link"])), "frame_id"),
        change("header.stamp", rospy.Time(0), "bad_stamp"),
        change("header.stamp", rospy.Time.from_sec(NOW + draw(st.floats(1.0, 1e6))),
               "future_stamp"),
        change("header.stamp", rospy.Time(draw(st.integers(0, 2 ** 32 - 1)),
                                          draw(st.integers(0, 999999999))), None),
        change("sensor", draw(any_text), None),
        change("header.frame_id", draw(any_text), None),
    ]
    if count:
        side = draw(st.sampled_from(["width", "height"]))
        corner = draw(st.sampled_from(["x_offset", "y_offset", "width", "height"]))
        choices += [
            change(f"{h}.position.{axis}", draw(bad_coordinate), "bad_detection"),
            change(f"{h}.position.z", draw(st.sampled_from([0.0, -0.5, -3.0])),
                   "bad_detection"),
            change(f"{h}.position.{axis}", draw(any_float), None),
            change(f"{h}.confidence", draw(st.sampled_from(
                [math.nan, math.inf, -math.inf, -0.5, 1.5])), "bad_detection"),
            change(f"{h}.confidence", draw(st.floats(width=32)), None),
            change(f"{h}.roi.{side}", 0, "bad_detection"),
            change(f"{h}.roi.x_offset", draw(st.integers(641, 2 ** 32 - 1)), "bad_detection"),
            change(f"{h}.roi.height", draw(st.integers(482, 2 ** 32 - 1)), "bad_detection"),
            change(f"{h}.roi.{corner}", draw(st.integers(0, 2 ** 32 - 1)), None),
            change(f"{h}.name", draw(st.sampled_from(["", "\udcff", "x" * 65, "a\tb"])),
                   "bad_detection"),
            change(f"{h}.name", draw(any_text), None),
            change(f"{h}.sensor", draw(st.sampled_from(others + ["id9"])), "bad_detection"),
            change(f"{h}.joint_names", draw(st.sampled_from([[], [""], ["head", "head"]])),
                   "bad_detection"),
            change(f"{h}.joints", [], "bad_detection"),
            change(f"{h}.joints[0].{axis}", draw(bad_coordinate), "bad_detection"),
            change(f"{h}.joint_names", [draw(any_text)], None),
        ]
    if count >= 2:
        choices.append(duplicate(i, (i + 1) % count))
    return draw(st.sampled_from(choices))


@st.composite
def fuzzed_messages(draw):
    """(unit topic, message, the first reason it must be refused for (None: taken), whether
    an arbitrary value may add an earlier one)."""
    unit = draw(st.sampled_from(UNITS))
    count = draw(st.integers(0, 4))
    msg = good_msg(unit, NOW - 0.02, count)
    expected, arbitrary = set(), False
    if draw(st.integers(0, 9)) == 0:
        msg.humans = [human_to_msg(person(unit, f"q{k}", 2.5, 0.0))
                      for k in range(MAX_HUMANS + 1)]
        expected.add("bad_detection")
    else:
        # The last change of a field counts; a name copied onto another goes last.
        changes = {}
        for path, apply, reason in draw(st.lists(mutation(unit, count), max_size=3)):
            changes.pop(path, None)
            changes[path] = (apply, reason)
        for path, (apply, reason) in sorted(changes.items(),
                                            key=lambda c: c[1][1] == "duplicate_name"):
            apply(msg)
            if reason:
                expected.add(reason)
            arbitrary |= reason is None
    publisher = ALLOWED.format(sensor=unit)
    if draw(st.integers(0, 7)) == 0:       # now and then a publisher not allowed
        publisher = draw(st.sampled_from(["/intruder", ALLOWED.format(sensor="id9"), None]))
    if publisher != ALLOWED.format(sensor=unit):
        expected.add("publisher")
    msg = wire(msg)
    assume(msg is not None)      # what rospy cannot send, no node receives
    if publisher is not None:
        msg._connection_header = {"callerid": publisher}
    first = min(expected, key=REASONS.index) if expected else None
    return unit, msg, first, arbitrary


@settings(FUZZ, max_examples=250)
@given(st.lists(fuzzed_messages(), min_size=1, max_size=3))
def test_bad_messages_are_refused_counted_and_good_ones_still_fused(cases):
    core = warmed_core()
    now = NOW
    refused = {u: 0 for u in UNITS}
    for k, (unit, msg, expected, arbitrary) in enumerate(cases):
        now += 0.001
        before = core.live.units[unit].received
        reason = take_message(core, unit, msg, now)
        kind = None if reason is None else reason.split(":", 1)[0]
        assert kind is None or kind in REASONS, reason
        if not arbitrary:
            assert kind == expected, (expected, reason)
        elif expected is not None:      # arbitrary values may only add problems
            assert kind is not None and REASONS.index(kind) <= REASONS.index(expected), (
                expected, reason)
        refused[unit] += reason is not None
        assert core.live.units[unit].received == before + (reason is None)
        # A good frame of another unit right after: taken and fused.
        other = UNITS[(UNITS.index(unit) + 1 + k) % len(UNITS)]
        good = wire(good_msg(other, now - 0.01))
        good._connection_header = {"callerid": ALLOWED.format(sensor=other)}
        assert take_message(core, other, good, now) is None
        stamp, detections, received, used, unit_stamps = core.frames(now)
        humans, stamp = core.fuse(now, stamp, detections, used)
        out = where_message(core, humans, stamp, received, dict(zip(used, unit_stamps)))
        assert any(d.sensor == other for h in humans for d in (h.kept, *h.merged))
        assert all(math.isfinite(v) for h in humans for v in h.position)
        assert out.humans and math.isfinite(out.header.stamp.to_sec())
        out.serialize(io.BytesIO())                   # /where can be published
    for unit in UNITS:
        assert sum(core.live.units[unit].dropped.values()) == refused[unit]


# -- the layout YAML ---------------------------------------------------------------------
#: Any value a YAML file can give.
yaml_value = st.recursive(
    st.none() | st.booleans() | st.integers(-10 ** 12, 10 ** 12) | any_float | st.text(max_size=12),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner,
                                                                max_size=3),
    max_leaves=8)
#: (path into paper.yaml, a surely bad value, what the error must name).
BAD_LAYOUT = [
    (("sensors", "id2", "position"), [0.0, math.nan, 1.0], "sensors.id2.position"),
    (("sensors", "id2", "position"), [0.0, 1.0], "sensors.id2.position"),
    (("sensors", "id3", "orientation"), "north", "sensors.id3.orientation"),
    (("sensors", "id1", "fov"), [0.0, 43.0], "sensors.id1.fov"),
    (("sensors", "id1", "fov"), [57.0, 180.0], "sensors.id1.fov"),
    (("sensors", "id4", "range"), [3.0, 1.0], "sensors.id4.range"),
    (("sensors", "id4", "range"), [-1.0, 4.0], "sensors.id4.range"),
    (("sensors", "id2", "image_size"), [640.5, 480], "sensors.id2.image_size"),
    (("sensors", "id2", "image_size"), [0, 480], "sensors.id2.image_size"),
    (("sensors", "id2", "colour"), "red", "sensors.id2"),
    (("sensors",), {}, "sensors"),
    (("sensors",), [1, 2], "sensors[0]"),
    (("frame_id",), "", "frame_id"),
    (("fusion", "method"), "nearest", "fusion.method"),
    (("fusion", "distance_threshold"), -0.5, "fusion.distance_threshold"),
    (("fusion", "distance_threshold"), math.inf, "fusion.distance_threshold"),
    (("fusion", "where"), {"gate": 2.0}, "fusion.where"),
    (("fusion", "where"), {"no_such_option": 1}, "fusion.where"),
    (("pairs",), [{"sensors": ["id1", "id9"], "configuration": "parallel"}], "pairs[0]"),
    (("pairs",), [{"sensors": ["id1", "id2"], "configuration": "diagonal"}], "pairs[0]"),
    (("extra",), 1, "extra"),
]
#: Places an arbitrary value may go.
LAYOUT_PATHS = [("frame_id",), ("sensors",), ("sensors", "id1"), ("pairs",), ("fusion",),
                ("fusion", "method"), ("fusion", "where"), ("fusion", "paper"),
                ("fusion", "distance"), ("fusion", "distance_threshold")] + [
    ("sensors", "id2", key) for key in ("position", "orientation", "fov", "range",
                                        "image_size", "measurement", "rate")] + [
    ("fusion", "where", key) for key in ("gate", "calibration_error", "position_noise",
                                         "max_distance", "memory_frames", "chunk_size",
                                         "self_calibration", "view_margin")]


def _put(data, path, value):
    target = data
    for key in path[:-1]:
        if not isinstance(target.get(key), dict):
            target[key] = {}
        target = target[key]
    target[path[-1]] = value


#: An arbitrary value at an arbitrary place.
layout_change = st.tuples(st.sampled_from(LAYOUT_PATHS), yaml_value)


@FUZZ
@given(st.lists(layout_change, max_size=3), st.one_of(st.none(), st.sampled_from(BAD_LAYOUT)))
def test_bad_layouts_raise_config_error_naming_the_key(changes, bad):
    data = copy.deepcopy(PAPER)
    for path, value in changes:
        _put(data, path, value)
    if bad is not None:
        path, value, named = bad
        # A surely bad value where the arbitrary ones did not already break the layout.
        data = copy.deepcopy(PAPER)
        _put(data, path, value)
    try:
        layout = layout_from_dict(data)
    except ConfigError as err:
        assert bad is None or named in str(err), (named, str(err))
        return
    assert bad is None, f"accepted {bad}"
    assert layout.sensor_ids and all(np.isfinite(layout.stacked_position).ravel())


@pytest.mark.parametrize("method", [[], {"where": 1}])
def test_a_method_that_is_no_name_is_a_config_error(method):
    data = copy.deepcopy(PAPER)
    data["fusion"]["method"] = method
    with pytest.raises(ConfigError, match="fusion.method"):
        layout_from_dict(data)


# -- the node's parameters -----------------------------------------------------------------
#: (key, a surely bad value) of where_fusion's private parameters.
BAD_PARAMS = [
    ("max_age", 0), ("max_age", -1.0), ("max_age", "soon"), ("max_age", math.nan),
    ("max_future", math.inf), ("rate_window", None), ("max_rate", -5), ("max_rate", "x"),
    ("max_skew", 0.0), ("skew_window", [5]), ("correct_skew", "no"),
    ("allowed_publishers", "/id1/where_unit"), ("allowed_publishers", ["/{x}/unit"]),
    ("allowed_publishers", [""]), ("allowed_publishers", [None]),
    ("detector_topic", "/detector"), ("detector_topic", "/{sensor}/{topic}"),
    ("detector_topic", 5), ("image_rate", -1), ("image_rate", math.nan),
    ("markers_rate", 0), ("image_width", 10), ("image_width", 100.5), ("image_width", 10 ** 9),
    ("image_width", True), ("layout_ns", ""), ("layout_ns", 3), ("method", 3),
    ("threshold", "far"), ("tracking", {"gate": -1.0}), ("tracking", {"no_such": 1}),
    ("tracking", "fast"), ("max_rat", 120),
]
PARAM_KEYS = sorted({k for k, _ in BAD_PARAMS} - {"max_rat"})


@FUZZ
@given(st.dictionaries(st.sampled_from(PARAM_KEYS), yaml_value, max_size=4),
       st.one_of(st.none(), st.sampled_from(BAD_PARAMS)))
def test_bad_node_parameters_raise_config_error_naming_the_key(params, bad):
    if bad is not None:
        params = {bad[0]: bad[1]}
    try:
        out = params_from_dict(params)
    except ConfigError as err:
        assert bad is None or f"~{bad[0]}" in str(err), (bad, str(err))
        return
    assert bad is None, f"accepted {bad}"
    assert isinstance(out.live, LiveConfig) and "{sensor}" in out.detector_topic


def test_one_bad_field_is_named():
    """The reason names the human, the field and the value."""
    msg = good_msg("id1", NOW - 0.02)
    msg.humans[0].position.x = math.nan
    msg = wire(msg)
    msg._connection_header = {"callerid": "/id1/where_unit"}
    assert take_message(warmed_core(), "id1", msg, NOW).startswith(
        "bad_detection: humans[0] ('p01').position.x: nan")
    with pytest.raises(ConfigError, match="~image_width"):
        params_from_dict({"image_width": 10})


# -- the raw message: what admission reads before decoding ----------------------------------
@settings(FUZZ)
@given(st.integers(0, 2 ** 32 - 1), st.integers(0, 999_999_999), any_text, any_text,
       st.integers(0, 3))
def test_stamp_frame_and_sensor_read_off_the_bytes_are_the_decoded_ones(
        secs, nsecs, frame_id, sensor, count):
    msg = good_msg("id1", NOW, count)
    msg.header.stamp, msg.header.frame_id, msg.sensor = rospy.Time(secs, nsecs), frame_id, sensor
    raw = wire(msg)
    assume(raw is not None)
    decoded = detection_array_from_bytes(raw._buff)
    assert frame_of(raw._buff) == (decoded.header.stamp.to_sec(), decoded.header.frame_id,
                                   decoded.sensor)


def test_bytes_that_are_no_detection_array_are_refused_and_counted():
    core = warmed_core()
    good = wire(good_msg("id1", NOW - 0.02))._buff
    for cut in (b"", good[:5], good[:14], good[:60], good[:12] + struct.pack("<I", 10 ** 6)):
        raw = rospy.AnyMsg()
        raw._buff, raw._connection_header = cut, {"callerid": "/id1/where_unit"}
        assert take_message(core, "id1", raw, NOW).startswith(
            "bad_detection: not a DetectionArray"), len(cut)
    assert core.live.units["id1"].dropped["bad_detection"] == 5


def test_a_message_of_another_type_is_refused_naming_it():
    raw = wire(good_msg("id1", NOW - 0.02))
    raw._connection_header = {"callerid": "/id1/where_unit", "type": "std_msgs/String",
                              "md5sum": "992ce8a1687cec8c8bd883ec73ca41d1"}
    assert take_message(warmed_core(), "id1", raw, NOW) == (
        "bad_detection: a std_msgs/String message on the topic, not a where_pkg/DetectionArray")


def test_a_flood_is_refused_before_its_humans_are_decoded():
    """Humans that cannot be decoded: an admitted message says so, a flooding or a
    disallowed one is refused for that first (its humans were never read)."""
    good = wire(good_msg("id1", NOW - 0.02))._buff
    start = 12 + 4 + len("id1_optical_frame") + 4 + len("id1")
    broken = good[:start] + struct.pack("<I", 50)       # 50 humans announced, none there
    core = warmed_core()        # ~max_rate 120: a bucket of 120 messages
    reasons = []
    for k in range(200):
        raw = rospy.AnyMsg()
        raw._buff = broken
        raw._connection_header = {"callerid": "/intruder" if k == 199 else "/id1/where_unit"}
        reasons.append(take_message(core, "id1", raw, NOW + 0.001 * k).split(":", 1)[0])
    assert reasons[0] == "bad_detection" and reasons[198] == "flood"
    assert reasons[199] == "publisher"
