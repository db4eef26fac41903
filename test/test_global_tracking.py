"""Global names on /where: the tracker after the fusion rule, its config, the ID metrics."""
import dataclasses
import math
import os

import numpy as np
import pytest
import yaml

from where_pkg.detections import Detection, FusedHuman
from where_pkg.fusion import Fuser
from where_pkg.tracking.heights import HeightModel
from where_pkg.tracking.global_tracker import (GlobalTracker, GlobalTrackerConfig, Trails,
                                               global_tracker_config, name_number)
from where_pkg.config import ConfigError
from where_pkg.visualisation.top_view import KEPT, TopView
from where_pkg.sim import Simulation, load_scenario, scenario_from_dict

SCENARIOS = os.path.join(os.path.dirname(os.path.abspath(__file__)), "scenarios")
#: A unit entering someone's view counts as a crossing unless it saw them this recently, s.
REENTRY_S = 0.5


def human(x, y, *keys):
    """A fused human at floor (x, y) standing for detections ``keys`` ((sensor, name)...)."""
    keys = keys or (("id1", "p01"),)
    dets = [Detection(s, n, (0.0, 0.0, 2.0), (0, 0, 10, 10)) for s, n in keys]
    return FusedHuman(dets[0], (float(x), float(y), 1.0), tuple(dets[1:]))


# -- config --------------------------------------------------------------------------------
@pytest.mark.parametrize("key, value", [("gate", 0), ("birth_frames", 0), ("birth_frames", 1.5),
                                        ("birth_gap", -0.1),
                                        ("death_s", -1.0), ("noise", "big"), ("accel", 0.0),
                                        ("unit_swap", 1.0), ("detect_prob", 0.0),
                                        ("merge_error", 1.5)])
def test_bad_settings_name_the_key_and_value(key, value):
    with pytest.raises(ConfigError, match=rf"tracking\.{key}.*{value!r}"[:40]):
        global_tracker_config({key: value})


def test_unknown_setting_and_non_mapping_are_refused():
    with pytest.raises(ConfigError, match="unknown key.*'gait'"):
        global_tracker_config({"gait": 1})
    with pytest.raises(ConfigError, match="mapping"):
        global_tracker_config([1, 2])


def test_settings_are_read():
    cfg = global_tracker_config({"birth_frames": 5, "death_s": 2, "gate": 1.2})
    assert (cfg.birth_frames, cfg.death_s, cfg.gate) == (5, 2.0, 1.2)
    assert global_tracker_config(None) == GlobalTrackerConfig()


# -- unit cases ----------------------------------------------------------------------------
def test_name_given_after_birth_frames_hits():
    tracker = GlobalTracker(GlobalTrackerConfig(birth_frames=4))
    names = [tracker.update(k / 30, [human(2.0, 0.0)])[0].name for k in range(6)]
    assert names == ["", "", "", "w01", "w01", "w01"]


def test_a_track_keeps_its_id_from_its_first_frame_to_its_end():
    """The id is there while the track is tentative and the same once named; a second
    person, a track begun afresh and a new person after the first ended get new ids."""
    tracker = GlobalTracker(GlobalTrackerConfig(birth_frames=3, death_s=1.0))
    first = [tracker.update(k / 30, [human(2.0, 0.0)])[0] for k in range(5)]
    assert [h.name for h in first] == ["", "", "w01", "w01", "w01"]
    assert len({h.track for h in first}) == 1 and first[0].track > 0
    two = tracker.update(5 / 30, [human(2.0, 0.0), human(4.0, 0.0, ("id2", "p01"))])
    assert two[0].track == first[0].track and two[1].track not in (0, first[0].track)
    tracker.update(6 / 30, [human(2.0, 0.0)])          # the newcomer missed for longer
    tracker.update(0.45, [human(2.0, 0.0)])            # than birth_gap: dropped
    again = tracker.update(0.5, [human(2.0, 0.0), human(4.0, 0.0, ("id2", "p01"))])
    tracker.update(3.0, [])                             # everyone ended
    later = tracker.update(3.1, [human(2.0, 0.0)])
    ids = [first[0].track, two[1].track, again[1].track, later[0].track]
    assert len(set(ids)) == 4


def tall(x, y, z, unit="id1", name="p01"):
    """A fused human at floor (x, y) whose torso centre is ``z`` high, one unit's report."""
    return dataclasses.replace(human(x, y, (unit, name)), position=(float(x), float(y), z))


def come_back(tracker, first, second, back):
    """Two people standing 0.4 m apart for 2 s (``first`` and ``second``: callables of
    frame k giving each one's fused human), unseen for 1 s, then the one human ``back``:
    the name it gets, and the two names before."""
    for k in range(60):
        named = tracker.update(k / 30, [first(k), second(k)])
    tracker.update(3.0, [])
    return tracker.update(3.0 + 1 / 30, [back])[0].name, [h.name for h in named]


@pytest.mark.parametrize("heights", [True, False])
def test_who_comes_back_is_told_by_their_height(heights):
    """Nearer to where the short one stood, but as tall as the other: the taller one, when
    heights are evidence; the nearer one by position alone."""
    tracker = GlobalTracker(GlobalTrackerConfig(heights=heights))
    rng = np.random.default_rng(1)
    got, (short, taller) = come_back(
        tracker, lambda k: tall(2.0, -0.2, 0.95 + rng.normal(0, 0.02), name="p01"),
        lambda k: tall(2.0, 0.2, 1.10 + rng.normal(0, 0.02), name="p02"),
        tall(2.0, -0.05, 1.10, name="p09"))
    assert got == (taller if heights else short)


def test_each_units_height_offset_is_learnt_and_removed():
    """id2 reports everyone 0.1 m higher than id1; each person is seen by one unit at a
    time, by both in turn. The short one, back in id2's view as high as the taller one in
    id1's, is the short one."""
    tracker = GlobalTracker()

    def seen(x, y, z, name):
        return lambda k: (tall(x, y, z, "id1", name) if k % 2 else
                          tall(x, y, z + 0.1, "id2", name))
    got, (short, taller) = come_back(tracker, seen(2.0, -0.2, 0.95, "p01"),
                                     seen(2.0, 0.2, 1.05, "p02"),
                                     tall(2.0, 0.0, 1.05, "id2", "p09"))
    assert got == short
    assert tracker.heights.offset["id2"][0] - tracker.heights.offset["id1"][0] == \
        pytest.approx(0.1, abs=0.01)


def test_heights_that_do_not_differ_are_no_evidence():
    """Units that report floor points (z 0 for everyone) give every track the same cost."""
    tracker = GlobalTracker()
    for k in range(30):
        tracker.update(k / 30, [tall(1.0, 0.0, 0.0, name="p01"), tall(2.0, 0.0, 0.0, name="p02"),
                                tall(3.0, 0.0, 0.0, name="p03")])
    cost = tracker.heights.cost(np.arange(3), np.zeros(2))
    assert not cost.any()


def swapped_return(tracker, rng, shorter, taller):
    """Two people 0.5 m apart, torso heights ``shorter`` and ``taller`` (reports err by
    2 cm), seen for 10 s by id1, then unseen for 0.17 s; the shorter one comes back where
    the taller one stood (under a new unit name), the taller one 0.5 s later where the
    shorter one stood, and both stay for 3 s. The shorter one's name before, just after
    the return and at the end, the taller one's at the end, and the taller one's before."""
    def report(y, z, name):
        return tall(2.0, y + rng.normal(0, 0.01), z + rng.normal(0, 0.02), name=name)
    for k in range(300):
        before = tracker.update(k / 30, [report(-0.25, shorter, "p01"),
                                         report(0.25, taller, "p02")])
    for k in range(305, 400):
        humans = [report(0.25, shorter, "p09")] + (
            [report(-0.25, taller, "p10")] if k >= 320 else [])
        out = tracker.update(k / 30, humans)
        if k == 306:
            just_after = out[0].name
    return before[0].name, just_after, out[0].name, out[1].name, before[1].name


@pytest.mark.parametrize("lag", [2.0, 0.0])
def test_a_wrong_name_after_an_absence_is_revised_by_the_heights_after(lag):
    """Position says the shorter one, back first where the taller one stood, is the taller
    one; their heights differ by four reports' sigmas, which one frame does not outweigh.
    The frames after do: with the look-ahead both have their own names at the end and the
    revision is counted; without it, they keep each other's."""
    tracker = GlobalTracker(GlobalTrackerConfig(lag=lag))
    short, early, late, tall_late, taller = swapped_return(
        tracker, np.random.default_rng(3), 1.00, 1.08)
    assert early == taller                  # the frame's own decision: by position
    if lag:
        assert (late, tall_late, tracker.revisions) == (short, taller, 1)
    else:
        assert (late, tall_late, tracker.revisions) == (taller, short, 0)


def test_people_as_tall_as_each_other_are_not_revised():
    """The same return with heights 1 cm apart, less than a report errs: the frame's
    decision stands, however many frames follow."""
    tracker = GlobalTracker()
    short, early, late, tall_late, taller = swapped_return(
        tracker, np.random.default_rng(3), 1.03, 1.04)
    assert (early, late, tracker.revisions) == (taller, taller, 0)


def test_a_mean_of_drifting_reports_is_no_surer_than_their_drift():
    """Sixty reports that look like the other track of two 5 cm apart: proof when reports
    err frame by frame, none when they also stray by 5 cm for a second at a time (which
    units see someone, how much of them), as the model learns from the stream itself."""
    def model(drift):
        heights, rng = HeightModel(), np.random.default_rng(5)
        people = np.array([0.95, 1.00, 1.05, 1.12])
        heights.add(people)
        for k in range(600):
            swing = drift * np.sin(np.pi * k / 30 + np.arange(4) * 1.7)
            got = people + swing + rng.normal(0, 0.02, 4)
            heights.learn(np.arange(4), got, got, [("id1",)] * 4)
        return heights
    for drift, decisive in ((0.0, True), (0.05, False)):
        heights = model(drift)
        means = (float(heights.mean[1]), float(heights.mean[2]))
        evidence = heights.swap_evidence(means, (600, 600), ((means[1] * 60, 60), (0.0, 0)))
        assert (evidence > 2 * math.log(1000)) == decisive, (drift, evidence, heights.drift2)


def test_tentative_track_unseen_longer_than_birth_gap_is_dropped():
    tracker = GlobalTracker(GlobalTrackerConfig(birth_frames=3, birth_gap=0.2))
    tracker.update(0.0, [human(2.0, 0.0)])
    tracker.update(1 / 30, [human(2.0, 0.0)])
    tracker.update(0.25, [])
    assert tracker.tracks == []
    assert [tracker.update(0.25 + (1 + k) / 30, [human(2.0, 0.0)])[0].name
            for k in range(3)] == ["", "", "w01"]


@pytest.mark.parametrize("error, learnt", [(0.01, (0.05, 0.05)), (0.15, (0.10, 0.18))])
def test_the_error_of_fused_positions_is_learnt_never_below_the_configured(error, learnt):
    """A walker reported with ``error`` (m, per axis) for 10 s: the tracker's noise ends
    near it (0.124 for 0.15: a filter that believed the reports sharper followed some of
    their error), or at the configured 0.05 m when the reports are sharper than that."""
    tracker, rng = GlobalTracker(), np.random.default_rng(7)
    for k in range(300):
        x, y = 1.0 + 0.04 * k + rng.normal(0, error), rng.normal(0, error)
        tracker.update(k / 30, [human(x, y)])
    assert learnt[0] <= tracker.noise <= learnt[1]


def test_a_split_off_human_s_track_dies_when_the_split_ends():
    """A second human 0.3 m from a named person for two frames (their detections not
    merged), then not: its tentative track is dropped at once, however young."""
    tracker = GlobalTracker(GlobalTrackerConfig(birth_frames=3, birth_gap=0.2))
    for k in range(5):
        tracker.update(k / 30, [human(2.0, 0.0)])
    for k in range(5, 7):
        tracker.update(k / 30, [human(2.0, 0.0), human(2.3, 0.0, ("id2", "p07"))])
    tracker.update(7 / 30, [human(2.0, 0.0)])
    assert [t.name for t in tracker.tracks] == ["w01"]


def test_a_person_missed_among_their_first_frames_keeps_their_track():
    """Missed in the second and third of their first frames (within birth_gap): the same
    track throughout, named at its third hit."""
    tracker = GlobalTracker(GlobalTrackerConfig(birth_frames=3, birth_gap=0.2))
    out = [tracker.update(k / 30, [human(2.0 + 0.03 * k, 0.0)] if k not in (1, 2) else [])
           for k in range(6)]
    seen = [o[0] for o in out if o]
    assert [h.track for h in seen] == [1, 1, 1, 1]
    assert [h.name for h in seen] == ["", "", "w01", "w01"]


def test_track_ends_after_death_s_unseen_and_names_are_never_reused():
    tracker = GlobalTracker(GlobalTrackerConfig(birth_frames=1, death_s=1.0))
    assert tracker.update(0.0, [human(2.0, 0.0)])[0].name == "w01"
    assert tracker.update(0.9, [human(2.0, 0.0)])[0].name == "w01"     # 0.9 s unseen: kept
    assert tracker.active_names == {"w01"}
    tracker.update(1.5, [])
    assert tracker.active_names == {"w01"}
    tracker.update(2.0, [])                                             # 1.1 s: ended
    assert tracker.active_names == set()
    assert tracker.update(2.1, [human(2.0, 0.0)])[0].name == "w02"


def test_two_people_keep_their_names_and_the_same_order():
    tracker = GlobalTracker(GlobalTrackerConfig(birth_frames=1))
    first = tracker.update(0.0, [human(1.0, 0.0), human(3.0, 0.0, ("id2", "p01"))])
    later = tracker.update(0.1, [human(3.0, 0.05, ("id2", "p01")), human(1.05, 0.0)])
    assert [h.name for h in first] == ["w01", "w02"]
    assert [h.name for h in later] == ["w02", "w01"]
    assert [h.position for h in later] == [(3.0, 0.05, 1.0), (1.05, 0.0, 1.0)]


def test_velocity_estimate_of_a_steady_walk():
    tracker = GlobalTracker()
    rng = np.random.default_rng(0)
    velocities = []
    for k in range(90):
        t = k / 30
        out = tracker.update(t, [human(1.0 + 1.2 * t + rng.normal(0, 0.03),
                                       -0.6 * t + rng.normal(0, 0.03))])
        velocities.append(out[0].velocity)
    vx, vy, vz = np.mean(velocities[-30:], axis=0)          # the last second: no bias
    assert abs(vx - 1.2) < 0.1 and abs(vy + 0.6) < 0.1 and vz == 0.0
    assert np.all(np.abs(np.array(velocities[-30:])[:, :2] - (1.2, -0.6)) < 0.4)


def test_irregular_repeated_and_backward_stamps():
    """Fused on every unit message: stamps 2-30 ms apart, some repeated, some slightly back.
    The walk's velocity still comes out right and the name holds."""
    tracker = GlobalTracker()
    rng = np.random.default_rng(1)
    t, names = 0.0, set()
    for k in range(300):
        step = rng.choice([0.0, -0.004, rng.uniform(0.002, 0.03)], p=[0.1, 0.05, 0.85])
        t += step
        out = tracker.update(t, [human(1.0 + 0.8 * t + rng.normal(0, 0.02), 0.5)])
        names.add(out[0].name)
    assert names == {"", "w01"}
    assert abs(out[0].velocity[0] - 0.8) < 0.1 and abs(out[0].velocity[1]) < 0.1
    assert len(tracker.tracks) == 1
    with pytest.raises(ValueError, match="stamp"):
        tracker.update(float("nan"), [])


@pytest.mark.parametrize("kept, hop", [(True, 0.17), (False, 0.16)])
def test_shared_unit_name_keeps_names_when_positions_hop(kept, hop):
    """Two people 0.3 m apart; their fused positions hop towards each other, past the
    middle (the kept detection now from another unit, with its calibration error, or the
    rule's estimate moved). By position alone the names would swap; the unit names they
    still carry (as the kept detection's, or a merged one's: weaker evidence) keep them."""
    def run(config):
        tracker = GlobalTracker(config)
        a, b = ("id1", "p03"), ("id2", "p01")
        for k in range(30):
            out = tracker.update(k / 30, [human(2.0, 0.15, a), human(2.0, -0.15, b)])
        before = [h.name for h in out]
        keys_a = (a, ("id3", "p02")) if kept else (("id3", "p02"), a)
        keys_b = (b, ("id4", "p07")) if kept else (("id4", "p07"), b)
        after = tracker.update(1.0, [human(2.0, 0.15 - hop, *keys_a),
                                     human(2.0, hop - 0.15, *keys_b)])
        return before, [h.name for h in after]

    before, after = run(GlobalTrackerConfig())
    assert after == before
    before, after = run(GlobalTrackerConfig(unit_swap=0.49, merge_error=0.01))  # names unused
    assert after == before[::-1]


def test_trails_span_and_forget_ended_names():
    trails = Trails(span_s=1.0)
    for k in range(30):
        trails.update(k * 0.1, [replace_name(human(k * 0.1, 0.0), "w01")], {"w01"})
    assert 10 <= len(trails["w01"]) <= 11 and trails["w01"][-1] == (pytest.approx(2.9), 0.0)
    assert trails.update(3.0, [], set()) == ["w01"] and trails["w01"] == []


def replace_name(h, name):
    return FusedHuman(h.kept, h.position, h.merged, h.joints, name)


def test_top_view_numbers_people_by_global_name(paper_layout):
    view = TopView(paper_layout, width=400)
    h = human(2.5, 1.5)
    unnamed = view.draw([h])
    named = view.draw([replace_name(h, "w07")])
    other = view.draw([replace_name(h, "w01")])
    assert name_number("w07") == 7 and name_number("") is None
    green = [np.all(im == KEPT, axis=-1).sum() for im in (unnamed, named, other)]
    assert green[0] < green[1] and green[0] < green[2] and green[1] != green[2]


# -- simulated walks -----------------------------------------------------------------------
def track_run(scenario, config=GlobalTrackerConfig()):
    """Fuse and track a simulation; per frame the truth present (seen by some unit), the
    names given, the (truth, name) matches through the kept detection, and seen_by."""
    sim = Simulation(scenario)
    fuser = Fuser(scenario.layout)
    tracker = GlobalTracker(config)
    out = {"truth": [], "names": [], "matches": [], "seen": [], "stamp": [], "floor": []}
    for frame in sim.frames():
        humans = tracker.update(frame.stamp, fuser.fuse(frame.detections))
        pairs, used = [], set()
        for h in humans:
            tid = frame.sources.get((h.kept.sensor, h.kept.name))
            if h.name and tid is not None and tid not in used:
                used.add(tid)
                pairs.append((tid, h.name))
        out["truth"].append([p.id for p in frame.people if p.seen_by])
        out["names"].append([h.name for h in humans if h.name])
        out["matches"].append(pairs)
        out["seen"].append({p.id: set(p.seen_by) for p in frame.people})
        out["floor"].append({p.id: p.floor[:2] for p in frame.people})
        out["stamp"].append(frame.stamp)
    return out


def view_crossings(run) -> int:
    """Times someone already seen walks into another unit's view (a unit that has not seen
    them for REENTRY_S)."""
    last_seen: dict = {}
    first: set = set()
    count = 0
    for stamp, seen in zip(run["stamp"], run["seen"]):
        for pid, units in seen.items():
            for unit in units:
                if pid in first and stamp - last_seen.get((pid, unit), -math.inf) > REENTRY_S:
                    count += 1
                last_seen[pid, unit] = stamp
            if units:
                first.add(pid)
    return count


@pytest.fixture(scope="module")
def walks():
    scenario = load_scenario(os.path.join(SCENARIOS, "track_walks.yaml"))
    return [track_run(scenario.with_overrides(seed=seed)) for seed in (3, 4)]


def test_walks_cross_all_four_views_often(walks):
    for run in walks:
        units = set().union(*(u for seen in run["seen"] for u in seen.values()))
        assert units == {"id1", "id2", "id3", "id4"}
    assert sum(view_crossings(run) for run in walks) >= 200


def identity(runs):
    """(IDF1, ID switches) of the runs together, by motmetrics: each frame's true people,
    the tracker's names, and the matches between them (each run's ids kept apart)."""
    import motmetrics

    acc = motmetrics.MOTAccumulator(auto_id=True)
    ids: dict = {}
    for k, run in enumerate(runs):
        for truth, names, matches in zip(run["truth"], run["names"], run["matches"]):
            t = [ids.setdefault(("truth", k, p), len(ids)) for p in truth]
            h = [ids.setdefault(("name", k, n), len(ids)) for n in names]
            dist = np.full((len(t), len(h)), np.nan)
            for person, name in matches:
                dist[list(truth).index(person), list(names).index(name)] = 0.0
            acc.update(t, h, dist)
    summary = motmetrics.metrics.create().compute(acc, metrics=["idf1", "num_switches"])
    return float(summary["idf1"].iloc[0]), int(summary["num_switches"].iloc[0])


def test_walks_keep_global_names_across_views(walks):
    crossings = sum(view_crossings(run) for run in walks)
    idf1, switches = identity(walks)
    print(f"walks: {crossings} view crossings, {switches} ID switches, IDF1 {idf1:.4f}")
    assert switches <= crossings / 100
    assert idf1 >= 0.95


def crossing_scenarios():
    """The seeded crossing runs of track_crossings.yaml: (scenario, time of closest approach)."""
    with open(os.path.join(SCENARIOS, "track_crossings.yaml")) as f:
        data = yaml.safe_load(f)
    spec = data.pop("crossings")
    rng = np.random.default_rng(spec["seed"])
    half = spec["half_length"]
    out = []
    for _ in range(spec["count"]):
        centre = np.array([rng.uniform(*spec["at"]["x"]), rng.uniform(*spec["at"]["y"])])
        heading = rng.uniform(0.0, 2.0 * math.pi)
        turn = math.radians(rng.uniform(*spec["angle"])) * rng.choice([-1.0, 1.0])
        u = [np.array([math.cos(a), math.sin(a)]) for a in (heading, heading + turn)]
        v = [rng.uniform(*spec["speed"]) for _ in range(2)]
        closest = rng.uniform(*spec["closest"])
        # B passes the crossing point delta s after A: closest distance |delta| vB |uB x w|/|w|
        w = v[0] * u[0] - v[1] * u[1]
        cross = abs(u[1][0] * w[1] - u[1][1] * w[0])
        delta = closest * np.linalg.norm(w) / (v[1] * cross) * rng.choice([-1.0, 1.0])
        passes = [half / v[0], half / v[0] + delta]
        start = [p - half / s for p, s in zip(passes, v)]
        shift = -min(start) + 0.5
        people = []
        for k in range(2):
            t0 = start[k] + shift
            a, b = centre - half * u[k], centre + half * u[k]
            people.append({"path": [[t0, float(a[0]), float(a[1])],
                                    [t0 + 2 * half / v[k], float(b[0]), float(b[1])]]})
        scenario = scenario_from_dict(
            dict(data, people=people, seed=int(rng.integers(1 << 30)),
                 duration=max(p["path"][1][0] for p in people) + 0.5),
            source="track_crossings.yaml", base_dir=SCENARIOS)
        # closest approach time: minimise |A(t) - B(t)| on a fine grid
        ts = np.arange(0.0, scenario.duration, 0.01)
        gap = np.hypot(*(np.array([scenario.scripted[0].position(t) - scenario.scripted[1]
                                   .position(t) for t in ts]).T))
        out.append((scenario, float(ts[gap.argmin()])))
    return out


def crossing_kept(run, t_close: float):
    """Whether both people had the same name before and after their closest approach (the
    most common name 0.7 to 2 s before, and after); None when one was not tracked then."""
    before, after = {}, {}
    for stamp, pairs in zip(run["stamp"], run["matches"]):
        window = before if t_close - 2.0 <= stamp <= t_close - 0.7 else (
            after if t_close + 0.7 <= stamp <= t_close + 2.0 else None)
        if window is not None:
            for tid, name in pairs:
                window.setdefault(tid, []).append(name)
    if len(before) != 2 or len(after) != 2 or set(before) != set(after):
        return None
    common = {k: {t: max(set(v), key=v.count) for t, v in w.items()}
              for k, w in (("before", before), ("after", after))}
    return common["before"] == common["after"] and len(set(common["before"].values())) == 2


def test_crossing_pairs_keep_their_names():
    results = [crossing_kept(track_run(scenario), t) for scenario, t in crossing_scenarios()]
    judged = [r for r in results if r is not None]
    print(f"crossings: {sum(judged)} of {len(judged)} kept names ({len(results)} runs)")
    assert len(judged) >= 20
    assert sum(judged) >= 0.95 * len(judged)


# -- bounded state (bench/soak.py) ------------------------------------------------------
def test_trails_keep_a_point_per_step_however_often_fused():
    trails = Trails(span_s=1.0, step_s=0.05)
    for k in range(600):                        # 300 fusions a second for 2 s
        t = k / 300
        trails.update(t, [dataclasses.replace(human(t, 0.0), name="w01")], {"w01"})
    stamps = [s for s, _, _ in trails.points["w01"]]
    assert trails["w01"][-1] == (pytest.approx(599 / 300), 0.0)   # ends at the newest
    assert len(stamps) <= 2 * 1.0 / 0.05 + 2                       # not 300 a second
    assert stamps[0] >= 599 / 300 - 1.0 - 1e-9                      # still span_s long
    assert all(b - a >= 0.05 - 1e-9 for a, b in zip(stamps, stamps[2:]))


def test_unit_names_nobody_carried_for_death_s_are_forgotten():
    tracker = GlobalTracker(GlobalTrackerConfig(birth_frames=1, death_s=1.0))
    for k in range(30):                         # unit id1 names the walker p01 ...
        tracker.update(k / 30, [human(k / 30, 0.0, ("id1", "p01"))])
    for k in range(30, 120):                    # ... then p02 (it lost and found them)
        named = tracker.update(k / 30, [human(k / 30, 0.0, ("id1", "p02"))])
    assert [h.name for h in named] == ["w01"]
    assert ("id1", "p01") not in tracker.owner and ("id1", "p01") not in tracker.key_seen
    assert tracker.owner[("id1", "p02")] == tracker.ids[0]
