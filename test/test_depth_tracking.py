"""One unit's tracker: settings, names kept and new, gaps, crossings of synthetic walkers."""
from __future__ import annotations

import numpy as np
import pytest

from where_pkg.tracking.unit_tracker import Tracker, TrackerConfig, tracker_config
from where_pkg.config import ConfigError

RATE = 30.0


def test_config_defaults_and_errors():
    assert tracker_config({}) == TrackerConfig()
    assert tracker_config({"max_gap": 4, "gate": 0.7}).max_gap == 4
    for raw, words in [({"gate": -1}, ["tracker.gate", "-1"]),
                       ({"max_gap": 1.5}, ["tracker.max_gap", "1.5"]),
                       ({"speed": 1}, ["tracker", "speed"]),
                       ("fast", ["tracker", "fast"])]:
        with pytest.raises(ConfigError) as err:
            tracker_config(raw)
        for word in words:
            assert word in str(err.value)


def test_bad_input_is_refused():
    tracker = Tracker()
    with pytest.raises(ValueError, match="finite"):
        tracker.update([[0.0, np.nan]])
    with pytest.raises(ValueError, match="payloads"):
        tracker.update([[0.0, 1.0]], payloads=[1, 2])


def walk(start, velocity, frames: int, rate: float = RATE) -> np.ndarray:
    """(frames, 2) positions of a straight walk."""
    t = np.arange(frames)[:, None] / rate
    return np.asarray(start, dtype=float) + t * np.asarray(velocity, dtype=float)


def test_a_walker_keeps_one_name_and_a_newcomer_gets_a_new_one():
    rng = np.random.default_rng(1)
    tracker = Tracker()
    path = walk([0.0, 2.0], [1.2, 0.3], 90) + rng.normal(0.0, 0.03, (90, 2))
    names = [tracker.update(p[None])[0] for p in path]
    assert set(names) == {"p01"}
    names = tracker.update([path[-1] + [0.02, 0.0], [-1.5, 3.0]])
    assert names == ["p01", "p02"]
    # Names are never reused, even after everyone has gone.
    for _ in range(TrackerConfig().max_gap + 2):
        assert tracker.update(np.zeros((0, 2))) == []
    assert tracker.tracks == []
    assert tracker.update([[0.0, 2.0]]) == ["p03"]


def test_short_gaps_keep_the_name_long_ones_do_not():
    cfg = TrackerConfig(max_gap=5)
    tracker = Tracker(cfg)
    path = walk([0.0, 2.0], [1.0, 0.0], 60)
    names = []
    for f, p in enumerate(path):
        hidden = 20 <= f < 25            # 5 frames unseen: kept, position predicted
        names.append(tracker.update(np.zeros((0, 2)) if hidden else p[None]))
        if hidden:
            assert len(tracker.coasting()) == 1
    assert {n[0] for n in names if n} == {"p01"}
    tracker = Tracker(cfg)
    for f, p in enumerate(path):
        found = tracker.update(np.zeros((0, 2)) if 20 <= f < 26 else p[None])
    assert found == ["p02"]


def test_stamps_set_the_time_step():
    tracker = Tracker()
    for k in range(10):
        tracker.update([[0.1 * k, 0.0]], stamp=0.1 * k)       # 1 m/s at 10 Hz
    np.testing.assert_allclose(tracker.tracks[0].velocity, [1.0, 0.0], atol=0.1)
    # A repeated stamp is taken as the next frame, not a division by zero.
    assert tracker.update([[0.95, 0.0]], stamp=0.9) == ["p01"]


def test_payload_follows_the_track():
    tracker = Tracker()
    tracker.update([[0.0, 1.0], [2.0, 1.0]], payloads=["a", "b"])
    tracker.update([[2.0, 1.0]], payloads=["c"])
    payload = {t.name: t.payload for t in tracker.tracks}
    assert payload == {"p01": "a", "p02": "c"}


@pytest.mark.parametrize("seed", range(10))
def test_never_two_detections_with_one_name(seed):
    rng = np.random.default_rng(seed)
    tracker = Tracker()
    for _ in range(60):
        n = rng.integers(0, 6)
        # Clusters of close detections (a person seen twice, or people packed together).
        points = rng.uniform(-1.0, 1.0, (n, 2)) * rng.uniform(0.05, 2.0)
        names = tracker.update(points)
        assert len(names) == len(set(names)) == n


def crossing(rng: np.random.Generator, kind: str, frames: int = 120):
    """Two walkers crossing: their true paths and the detections a unit reports of them.

    ``sideways``: both walk across the view, the nearer hiding the farther for a while
    (missed frames); ``in_depth``: they pass each other side by side, one walking towards
    the sensor, and are seen as one merged detection while close.
    """
    speed = rng.uniform(0.6, 1.4, 2)
    t_cross = rng.uniform(1.5, 2.5)
    if kind == "sideways":
        near = rng.uniform(1.5, 3.0)
        far = near + rng.uniform(0.35, 1.5)
        a = walk([-speed[0] * t_cross, near], [speed[0], 0.0], frames)
        b = walk([speed[1] * t_cross, far], [-speed[1], 0.0], frames)
    else:
        gap = rng.uniform(0.4, 1.0)
        a = walk([gap / 2, 2.7 - speed[0] * t_cross], [0.0, speed[0]], frames)
        b = walk([-gap / 2, 2.7 + speed[1] * t_cross], [0.0, -speed[1]], frames)
    noise = rng.normal(0.0, 0.03, (2, frames, 2))
    seen = []
    for f in range(frames):
        pa, pb = a[f] + noise[0, f], b[f] + noise[1, f]
        if kind == "sideways":
            # The farther one is missed while the nearer one (0.22 m half wide) covers more
            # than half of them, i.e. their centre's bearing.
            bearing = abs(np.arctan2(a[f, 0], a[f, 1]) - np.arctan2(b[f, 0], b[f, 1]))
            seen.append([pa] if bearing < 0.22 / a[f, 1] else [pa, pb])
        elif np.hypot(*(a[f] - b[f])) < 0.45:
            seen.append([(pa + pb) / 2])        # one blob for the two
        else:
            seen.append([pa, pb])
    return a, b, seen


@pytest.mark.parametrize("kind", ["sideways", "in_depth"])
def test_crossings_keep_their_names(kind):
    rng = np.random.default_rng(7)
    kept = 0
    trials = 40
    for _ in range(trials):
        a, b, seen = crossing(rng, kind)
        tracker = Tracker()
        names_a, names_b = [], []
        for f, points in enumerate(seen):
            names = tracker.update(np.array(points))
            for name, p in zip(names, points):
                da, db = np.hypot(*(p - a[f])), np.hypot(*(p - b[f]))
                if min(da, db) < 0.2 and abs(da - db) > 0.2:
                    (names_a if da < db else names_b).append(name)
        kept += (names_a[0] == names_a[-1] and names_b[0] == names_b[-1]
                 and names_a[0] != names_b[0])
    assert kept / trials >= 0.95


# -- body height and occlusion ---------------------------------------------------------------
def test_new_settings_are_validated():
    for raw, words in [({"detect_prob": 1.0}, ["tracker.detect_prob", "1.0"]),
                       ({"detect_prob_hidden": 0}, ["tracker.detect_prob_hidden", "0"]),
                       ({"new_density": 0}, ["tracker.new_density", "0"]),
                       ({"height_sigma": -0.1}, ["tracker.height_sigma", "-0.1"]),
                       ({"height_outliers": 1.5}, ["tracker.height_outliers", "1.5"]),
                       ({"height_memory": 0}, ["tracker.height_memory", "0"]),
                       ({"max_gap_clear": -1}, ["tracker.max_gap_clear", "-1"])]:
        with pytest.raises(ConfigError) as err:
            tracker_config(raw)
        for word in words:
            assert word in str(err.value)


def test_bad_heights_and_hidden_flags_are_refused():
    tracker = Tracker()
    with pytest.raises(ValueError, match="heights"):
        tracker.update([[0.0, 1.0]], heights=[1.7, 1.8])
    with pytest.raises(ValueError, match="heights"):
        tracker.update([[0.0, 1.0]], heights=[-1.7])
    tracker.update([[0.0, 1.0]], heights=[1.7])
    with pytest.raises(ValueError, match="hidden"):
        tracker.update([[0.0, 1.0]], hidden=lambda p: np.zeros(len(p) + 1, dtype=bool))


def meet_after_a_gap(tracker: Tracker, heights: tuple[float, float] | None,
                     rng: np.random.Generator) -> list[str]:
    """Two people standing 0.6 m apart (A 1.60 m tall at x = 0, B 1.95 m at x = 0.6) are
    seen for a second, unseen for 10 frames, then seen again where position alone would
    swap them: B's reading nearer A's old place and A's nearer B's. Names of (B, A) then."""
    tall = (1.60, 1.95)
    for _ in range(30):
        points = np.array([[0.0, 2.0], [0.6, 2.0]]) + rng.normal(0.0, 0.02, (2, 2))
        h = None if heights is None else np.array(tall) + rng.normal(0.0, 0.015, 2)
        first = tracker.update(points, heights=h)
    for _ in range(10):
        tracker.update(np.zeros((0, 2)))
    h = None if heights is None else [tall[1], tall[0]]
    names = tracker.update([[0.26, 2.0], [0.34, 2.0]], heights=h)
    assert first == ["p01", "p02"]
    return names


def test_body_height_keeps_names_where_position_alone_swaps_them():
    rng = np.random.default_rng(3)
    # Position alone: the reading at 0.26 is A's (p01): B's name goes to A.
    assert meet_after_a_gap(Tracker(), None, rng) == ["p01", "p02"]
    # With the measured heights, the tall reading is B's (p02) although farther.
    assert meet_after_a_gap(Tracker(), (1.60, 1.95), rng) == ["p02", "p01"]
    # Heights unused (height_sigma 0): as position alone.
    assert meet_after_a_gap(Tracker(TrackerConfig(height_sigma=0.0)), (1.60, 1.95),
                            rng) == ["p01", "p02"]


def test_height_estimate_shrugs_off_wrong_readings():
    rng = np.random.default_rng(4)
    tracker = Tracker()
    path = walk([0.0, 2.0], [1.0, 0.0], 60)
    for f, p in enumerate(path):
        # The first reading and every 7th are wrong (the head hidden: the shoulders, 0.3 m
        # lower); others are 1.80 m give or take; some frames measure nothing.
        wrong = f == 0 or f % 7 == 0
        h = 1.5 if wrong else 1.80 + rng.normal(0.0, 0.015)
        names = tracker.update(p[None], heights=[np.nan if f % 5 == 4 else h])
        assert names == ["p01"]             # a wrong height does not break the track
    assert tracker.height_of("p01") == pytest.approx(1.80, abs=0.02)
    assert tracker.tracks[0].height == tracker.height_of("p01")
    assert tracker.height_of("p99") is None


def test_a_track_in_clear_view_goes_sooner_than_a_hidden_one():
    cfg = TrackerConfig(max_gap=15, max_gap_clear=5)
    path = walk([0.0, 2.0], [1.0, 0.0], 30)
    for hidden, kept in [(True, 15), (False, 5)]:
        tracker = Tracker(cfg)
        for p in path:
            tracker.update(p[None], hidden=lambda q: np.zeros(len(q), dtype=bool))
        gone = None
        for k in range(1, 20):
            tracker.update(np.zeros((0, 2)), hidden=lambda q: np.full(len(q), hidden))
            if not tracker.tracks:
                gone = k
                break
        assert gone == kept + 1
    # Without the view known, a track coasts max_gap frames, as before.
    tracker = Tracker(cfg)
    tracker.update([[0.0, 2.0]])
    for _ in range(15):
        tracker.update(np.zeros((0, 2)))
    assert len(tracker.coasting()) == 1


def test_a_hidden_track_coasts_rather_than_take_the_detection_in_front():
    """B, tracked, walks behind A; only A is seen while B is hidden: A keeps A's name and
    B's track coasts, and it takes back B's own reading when B comes out."""
    rng = np.random.default_rng(5)
    a = walk([-1.0, 2.0], [1.0, 0.0], 60)
    b = walk([1.0, 2.5], [-1.0, 0.0], 60)
    tracker = Tracker()
    for f in range(60):
        covered = abs(a[f, 0] - b[f, 0]) < 0.2
        points = [a[f]] if covered else [a[f], b[f]]
        points = np.array(points) + rng.normal(0.0, 0.02, (len(points), 2))

        def hidden(q):
            # Behind A's detection: about A's bearing, farther than A.
            return (np.abs(np.arctan2(q[:, 0], q[:, 1]) - np.arctan2(*points[0])) < 0.1) \
                & (np.hypot(*q.T) > np.hypot(*points[0]) + 0.25)
        names = tracker.update(points, hidden=hidden)
        assert names[0] == "p01"
        if not covered:
            assert names[1] == "p02"
