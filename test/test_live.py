"""Live fusion (the fusion node's core) without a master: refusals, staleness, health."""
import math

import numpy as np
import pytest

from where_pkg.detections import Detection, FusedHuman
from where_pkg.config import ConfigError
from where_pkg.evaluation.live_truth import seen_count
from where_pkg.live.admission import LiveConfig, LiveFusion, optical_frame
from where_pkg.visualisation.top_view import KEPT, MERGED, TopView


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
    # The legend shows the kept colour; the map has none without people.
    assert not np.all(empty[:view.map_size[0]] == KEPT, axis=-1).any()
    row, col = view.pixel((2.5, 1.5))
    assert green[max(row - 30, 0):row + 30, col - 30:col + 30].any()


def test_seen_count_is_the_people_some_unit_reported(paper_layout):
    truth = {5.0: {"h1": (2.5, 1.5), "h2": (2.5, -1.5), "h3": (4.0, 0.0)}}
    id1 = [det("id1", "p01", (0.05, 0.0, 2.45))]                 # h1, 7 cm off
    id2 = [det("id2", "p01", (0.0, 0.0, 2.5)), det("id2", "p02", (2.0, 0.0, 2.5))]  # h2, none
    frames = [("id1", 5.0, id1), ("id2", 5.0, id2), ("id3", 5.0, [])]
    assert seen_count(frames, truth, paper_layout) == 2
    assert seen_count([("id1", 6.0, id1)], truth, paper_layout) is None


def test_seen_count_matches_a_unit_frame_one_to_one(paper_layout):
    """Two reports of one unit, both nearest h1, one also within reach of h4: a unit frame
    shows each person once, so they are h1 and h4 (a nearest-person rule gave h1 twice)."""
    truth = {5.0: {"h1": (2.5, 1.5), "h4": (2.5, 1.0)}}
    id1 = [det("id1", "p01", (0.0, 0.0, 2.5)), det("id1", "p02", (0.2, 0.0, 2.5))]
    assert seen_count([("id1", 5.0, id1)], truth, paper_layout) == 2


# -- refusals added for bad input, foreign publishers and floods -----------------------------
@pytest.mark.parametrize("dets, said", [
    ([det(position=(0.0, 0.0, -1.0))], "position z (forward)"),
    ([det(position=(0.0, 0.0, 0.0))], "position z (forward)"),
    ([det(roi=(600.0, 10.0, 80.0, 100.0))], "leaves the 640x480 image"),
    ([det(roi=(10.0, 400.0, 40.0, 100.0))], "leaves the 640x480 image"),
    ([det(roi=(-5.0, 10.0, 40.0, 100.0))], "leaves the 640x480 image"),
])
def test_refuses_detections_the_calibration_rules_out(live, dets, said):
    reason = live.accept("id1", "id1", optical_frame("id1"), 10.0, dets, now=10.0)
    assert reason.startswith("bad_detection:") and said in reason
    # A box scaled from a smaller capture may round one pixel past the border.
    assert live.accept("id1", "id1", optical_frame("id1"), 10.0,
                       [det(roi=(600.0, 0.0, 41.0, 481.0))], now=10.0) is None


def test_a_converter_is_called_only_for_a_message_of_the_right_source(live):
    calls = []

    def convert():
        calls.append(1)
        raise ValueError("humans[0] ('p01').position.x: nan")

    assert live.accept("id1", "id9", "id9_optical_frame", 10.0, convert, 10.0).startswith(
        "unknown_sensor:")
    assert not calls
    reason = live.accept("id1", "id1", optical_frame("id1"), 10.0, convert, 10.0)
    assert reason == "bad_detection: humans[0] ('p01').position.x: nan" and calls == [1]
    assert live.accept("id1", "id1", optical_frame("id1"), 10.0, lambda: [det()], 10.0) is None
    assert dict(live.units["id1"].dropped) == {"unknown_sensor": 1, "bad_detection": 1}


def test_only_allowed_publishers_are_taken(paper_layout):
    live = LiveFusion(paper_layout, LiveConfig.from_params(
        {"allowed_publishers": ["{sensor}/where_unit", "/replay"]}))
    frame = ("id1", optical_frame("id1"), 10.0, [det()])
    assert live.accept("id1", *frame, now=10.0, publisher="/id1/where_unit") is None
    assert live.accept("id1", *frame, now=10.0, publisher="/replay") is None
    for intruder in ("/id2/where_unit", "/intruder", "id1/where_unit", None):
        reason = live.accept("id1", *frame, now=10.0, publisher=intruder)
        assert reason.startswith("publisher:") and repr(intruder) in reason
    assert live.units["id1"].dropped["publisher"] == 4 and live.units["id1"].received == 2
    # An intruder's messages do not use up the unit's rate.
    assert live.units["id1"].incoming_rate(10.0, 2.0) == pytest.approx(1.0)
    anyone = LiveFusion(paper_layout, LiveConfig())
    assert anyone.accept("id1", *frame, now=10.0, publisher="/intruder") is None


def test_a_flood_is_cut_to_max_rate_and_reported_the_others_untouched(paper_layout):
    live = LiveFusion(paper_layout, LiveConfig(max_rate=120.0))
    for k in range(2000):                       # 2 s of id1 at 1 kHz
        now = 10.0 + k / 1000
        live.accept("id1", "id1", optical_frame("id1"), now, [det()], now=now)
        if k % 33 == 0:                         # id2 at 30 Hz meanwhile
            assert live.accept("id2", "id2", optical_frame("id2"), now, [det("id2")],
                               now=now) is None
    id1 = live.units["id1"]
    # One second's burst, then max_rate: 120 + 2 s x 120.
    assert id1.received == pytest.approx(360, abs=2)
    assert id1.dropped["flood"] == 2000 - id1.received
    health = {h.sensor: h for h in live.health(now=12.0)}
    assert health["id1"].flooding and health["id1"].incoming_rate == pytest.approx(1000, 1)
    assert sum(t > 11.0 for t in id1.arrivals) == pytest.approx(120, abs=2)   # the 2nd s
    assert not health["id2"].flooding and health["id2"].dropped == {}
    assert live.units["id2"].received == 61
    # A flooding unit's frames wait for the others' frames while another unit is live.
    live.take_set(12.0)
    live.accept("id1", "id1", optical_frame("id1"), 12.0005, [det()], now=12.0005)
    assert not live.due(12.001)                 # id2, live, has not delivered
    assert live.accept("id2", "id2", optical_frame("id2"), 12.002, [det("id2")],
                       now=12.002) is None
    assert live.due(12.002)
    # Quiet again: no longer flooding, the bucket full again.
    assert not {h.sensor: h for h in live.health(now=14.5)}["id1"].flooding
    assert live.accept("id1", "id1", optical_frame("id1"), 14.5, [det()], now=14.5) is None


def test_no_rate_limit_at_zero(paper_layout):
    live = LiveFusion(paper_layout, LiveConfig(max_rate=0.0))
    for k in range(500):
        live.accept("id1", "id1", optical_frame("id1"), 10.0, [det()], now=10.0 + k * 1e-4)
    assert live.units["id1"].received == 500


@pytest.mark.parametrize("key, value", [
    ("max_rate", -1), ("max_rate", math.inf), ("max_rate", "fast"), ("max_skew", 0),
    ("max_skew", math.nan), ("skew_window", -5), ("rate_window", True),
    ("correct_skew", "yes"), ("correct_skew", 1), ("allowed_publishers", "/id1/where_unit"),
    ("allowed_publishers", [""]), ("allowed_publishers", ["/a b"]),
    ("allowed_publishers", [3]), ("allowed_publishers", ["/{unit}/where_unit"]),
    ("allowed_publishers", ["/{sensor"]),
])
def test_bad_admission_parameters_name_the_key(key, value):
    with pytest.raises(ConfigError, match=f"~{key}"):
        LiveConfig.from_params({key: value})


# -- clock skew: hand-made stamp series ------------------------------------------------------
PERIOD = 1.0 / 30.0
UNITS = ("id1", "id2", "id3", "id4")


def stamp_series(seconds=3.0, offsets=None, latency=0.008, jitter=0.004, lost=(),
                 delayed=None, seed=1):
    """(arrival, unit, capture, stamp) of four 30 Hz units, staggered, sorted by arrival.

    ``offsets``: unit -> s its clock is ahead (a function of the capture time or a number);
    ``latency`` + uniform ``jitter``: capture to arrival; ``lost``: (unit, frame) never
    arriving; ``delayed``: (unit, frame) -> extra s in the network.
    """
    rng = np.random.default_rng(seed)
    offsets, delayed = offsets or {}, delayed or {}
    out = []
    for u, unit in enumerate(UNITS):
        offset = offsets.get(unit, 0.0)
        for k in range(int(seconds * 30)):
            capture = 100.0 + k * PERIOD + u * PERIOD / 4
            if (unit, k) in lost:
                continue
            skew = offset(capture) if callable(offset) else offset
            arrival = capture + latency + rng.uniform(0, jitter) + delayed.get((unit, k), 0.0)
            out.append((arrival, unit, capture, capture + skew))
    return sorted(out)


def run_series(live, series, detections=lambda unit, capture: []):
    """Feed a series; (arrival, unit, capture, refusal) of each message."""
    out = []
    for arrival, unit, capture, stamp in series:
        out.append((arrival, unit, capture, live.accept(
            unit, unit, optical_frame(unit), stamp, detections(unit, capture), now=arrival)))
    return out


def skews(live, now):
    return {h.sensor: (h.skew, h.skewed) for h in live.health(now)}


def test_a_unit_clock_off_by_100_ms_is_detected_within_a_few_frames(paper_layout):
    for offset in (0.1, -0.1):
        live = LiveFusion(paper_layout)
        series = stamp_series(offsets={"id2": offset})
        fed = 0
        for arrival, unit, capture, stamp in series:
            live.accept(unit, unit, optical_frame(unit), stamp, [], now=arrival)
            fed += unit == "id2"
            if live.units["id2"].skewed:
                break
        assert fed <= 6, f"offset {offset}: skew flagged after {fed} of id2's frames"
        run_series(live, [e for e in series if e[0] > arrival])
        found = skews(live, series[-1][0])
        assert found["id2"][0] == pytest.approx(offset, abs=0.005) and found["id2"][1]
        for unit in ("id1", "id3", "id4"):
            assert abs(found[unit][0]) < 0.005 and not found[unit][1]


def test_skew_estimate_ignores_jitter_a_lost_and_a_late_message(paper_layout):
    live = LiveFusion(paper_layout)
    series = stamp_series(offsets={"id3": 0.1}, jitter=0.02,
                          lost={("id3", 40), ("id3", 41), ("id1", 50)},
                          delayed={("id3", 60): 0.4, ("id1", 61): 0.4})
    run_series(live, series)
    found = skews(live, series[-1][0])
    assert found["id3"][0] == pytest.approx(0.1, abs=0.01) and found["id3"][1]
    assert all(abs(found[u][0]) < 0.01 and not found[u][1] for u in ("id1", "id2", "id4"))


def test_a_slow_network_delaying_every_unit_is_not_skew(paper_layout):
    live = LiveFusion(paper_layout)
    series = stamp_series(latency=0.25, jitter=0.03)
    run_series(live, series)
    found = skews(live, series[-1][0]).values()
    assert all(abs(skew) < 0.01 and not flagged for skew, flagged in found)
    assert live.stamp_delay(series[-1][0]) == pytest.approx(0.265, abs=0.01)


def test_a_clock_step_is_followed_within_half_the_window(paper_layout):
    live = LiveFusion(paper_layout, LiveConfig(skew_window=2.0))
    series = stamp_series(seconds=6.0, offsets={"id4": lambda t: 0.1 if t > 102.0 else 0.0})
    flagged = None
    for arrival, unit, capture, stamp in series:
        live.accept(unit, unit, optical_frame(unit), stamp, [], now=arrival)
        if flagged is None and live.units["id4"].skewed:
            flagged = capture
    assert flagged is not None and 102.0 < flagged <= 102.0 + 1.0 + 2 * PERIOD
    assert live.units["id4"].skew == pytest.approx(0.1, abs=0.005)


def test_a_backlog_after_an_outage_is_refused_and_moves_no_clock(paper_layout):
    """id2's link cut from 102 s to 105 s: its frames of the cut all arrive at 105 s, up to
    3 s late. Those later than ~max_age than id2's frames usually are are refused as stale,
    counted, and no clock sample: its skew stays 0 (it was once estimated 5 s, and
    'corrected')."""
    live = LiveFusion(paper_layout, LiveConfig(max_age=0.5))
    cut = {("id2", k): 105.0 - (100.0 + k * PERIOD + PERIOD / 4) + 0.001 * k
           for k in range(180) if 102.0 <= 100.0 + k * PERIOD + PERIOD / 4 < 105.0}
    fed = run_series(live, stamp_series(seconds=6.0, delayed=cut))
    # id2's frames arrive 8-12 ms after capture; a cut frame is late by the rest.
    late = [(a - c - 0.010, r) for a, u, c, r in fed if u == "id2" and 102.0 <= c < 105.0]
    assert all(r is not None and r.startswith("stale:") for x, r in late if x > 0.51)
    assert all(r is None for x, r in late if x < 0.49)
    stale = [r for _, r in late if r is not None]
    assert len(stale) > 60 and live.units["id2"].dropped["stale"] == len(stale)
    found = skews(live, fed[-1][0])
    assert all(abs(skew) < 0.005 and not flagged for skew, flagged in found.values()), found
    after = [r for _, u, c, r in fed if u == "id2" and c > 105.0]
    assert after and all(r is None for r in after)


def test_a_clock_stepping_back_beyond_max_age_is_learnt_again(paper_layout):
    """Not a backlog: id4's clock steps 2 s back for good. Its frames are refused as stale
    for one skew window, then its delay is learnt again and, skewed, its stamps corrected."""
    live = LiveFusion(paper_layout, LiveConfig(skew_window=2.0, max_age=0.5))
    fed = run_series(live, stamp_series(seconds=8.0,
                                        offsets={"id4": lambda t: -2.0 if t > 102.0 else 0.0}))
    id4 = [(c, r) for _, u, c, r in fed if u == "id4" and c > 102.0]
    refused = [c for c, r in id4 if r is not None]
    assert refused and all(r.startswith("stale:") for _, r in id4 if r is not None)
    assert max(refused) < 102.0 + 2.0 + 0.2          # one window, then taken
    unit = live.units["id4"]
    assert unit.skewed and unit.skew == pytest.approx(-2.0, abs=0.01)
    assert unit.stamp == pytest.approx(unit.raw_stamp + 2.0, abs=0.01)
    # /where names the frame by the unit's own stamp, not the corrected one.
    _, _, used, unit_stamps = live.frames(unit.arrival)
    assert dict(zip(used, unit_stamps))["id4"] == unit.raw_stamp


def test_a_set_is_due_once_every_live_unit_delivered_or_after_max_wait(paper_layout):
    live = LiveFusion(paper_layout, LiveConfig(max_wait=0.05, max_age=0.5))
    for k, unit in enumerate(("id1", "id2", "id3", "id4")):        # all four live
        live.accept(unit, unit, optical_frame(unit), 10.0 + k * 0.008, [], now=10.01 + k * 0.008)
    assert live.due(10.04)
    assert live.take_set(10.04)[0] == pytest.approx(10.024)
    assert not live.due(10.04) and live.wait_left(10.04) is None
    # Three of four new frames: not due until max_wait after the first of them.
    for k, unit in enumerate(("id1", "id2", "id3")):
        live.accept(unit, unit, optical_frame(unit), 10.033 + k * 0.008, [],
                    now=10.043 + k * 0.008)
    assert not live.due(10.07) and live.wait_left(10.07) == pytest.approx(0.023)
    assert live.due(10.093)
    stamp, _, used, unit_stamps = live.take_set(10.093)
    assert stamp == pytest.approx(10.049) and sorted(used) == ["id1", "id2", "id3", "id4"]
    # Each unit's frame as it stamped it: /where says which frames it fused.
    assert dict(zip(used, unit_stamps)) == pytest.approx(
        {"id1": 10.033, "id2": 10.041, "id3": 10.049, "id4": 10.024})
    # A unit gone stale is not waited for: the other three complete the set.
    for k, unit in enumerate(("id1", "id2", "id3")):
        live.accept(unit, unit, optical_frame(unit), 10.6 + k * 0.008, [], now=10.61 + k * 0.008)
    assert live.due(10.63)                       # id4 last heard at 10.034: stale


def test_sets_only_ever_give_later_stamps(paper_layout):
    live = LiveFusion(paper_layout, LiveConfig(max_wait=0.05))
    live.accept("id1", "id1", optical_frame("id1"), 10.0, [], now=10.01)
    live.accept("id2", "id2", optical_frame("id2"), 10.02, [], now=10.021)
    assert live.take_set(10.1)[0] == 10.02
    # id1's next frame is still older than id2's: nothing newer to publish.
    live.accept("id1", "id1", optical_frame("id1"), 10.01, [], now=10.11)
    assert live.take_set(10.2) is None
    live.accept("id2", "id2", optical_frame("id2"), 10.05, [], now=10.21)
    assert live.take_set(10.3)[0] == 10.05


def test_a_unit_far_ahead_is_taken_once_its_skew_is_known(paper_layout):
    for correct in (True, False):
        live = LiveFusion(paper_layout, LiveConfig(max_future=0.5, correct_skew=correct))
        fed = run_series(live, stamp_series(offsets={"id1": 0.8}))
        refused = [r for _, unit, _, r in fed if unit == "id1" and r is not None]
        assert all(r.startswith("future_stamp") for r in refused)
        if correct:
            assert len(refused) < 6     # until the skew is known
            unit = live.units["id1"]
            assert unit.stamp == pytest.approx(unit.raw_stamp - 0.8, abs=0.005)
        else:
            assert live.units["id1"].received == 0


def walker(t):
    """A person walking along +x at 1.4 m/s through id1's and id3's facing overlap."""
    return np.array([1.5 + 1.4 * (t - 100.0), 1.5, 1.0])


def test_corrected_stamps_keep_walking_people_where_the_stamp_says(paper_layout):
    """id3's clock 100 ms ahead. Uncorrected, /where's stamp (the newest frame's) is 100 ms
    later than the frames it fuses: at 1.4 m/s, the people are 14 cm behind where they were
    at that stamp. Corrected, within the frames' own stagger (a frame period, 4.7 cm)."""
    layout = paper_layout.with_fusion("distance")     # position: the kept detection's

    def seen(unit, capture):
        if unit not in ("id1", "id3"):
            return []
        optical = layout.geometry(unit).to_optical(walker(capture))
        roi = (300.0, 100.0, 60.0 if unit == "id1" else 50.0, 200.0)   # id1's kept
        return [Detection(unit, "p01", tuple(float(v) for v in optical), roi)]

    series = stamp_series(seconds=1.4, offsets={"id3": 0.1})
    for correct, low, high in ((True, 0.0, 0.05), (False, 0.09, 0.2)):
        live = LiveFusion(layout, LiveConfig(correct_skew=correct))
        errors = []
        for arrival, unit, capture, refusal in run_series(live, series, seen):
            assert refusal is None
            stamp, humans, used = live.fuse(now=arrival)
            if arrival > 100.5 and len(humans) == 1:
                errors.append(np.linalg.norm(np.array(humans[0].position[:2])
                                             - walker(stamp)[:2]))
        assert len(errors) > 60
        assert low <= np.percentile(errors, 95) < high, (correct, np.percentile(errors, 95))
