"""A recorded PSN plays on one clock (a real roscore, psn.launch, libOpenNI2 playback): every
unit shows the frame recorded at the same instant at the same time, stamped with it, at the
recorded pace, however the units started."""
import json
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from where_pkg.depth.recording import record_scenario
from where_pkg.records import read_truth
from where_pkg.sim.single import load_named_scenario

from conftest import CONFIG, stop_group

WALK = os.path.join(CONFIG, "scenarios", "paper_walk.yaml")
LISTEN_S = 4.0
#: Listens to DetectionArray topics (a node of its own) and prints, per topic, each message's
#: stamp and its humans' floor points by name, and the recordings' clock.
LISTENER = textwrap.dedent("""
    import json, sys, time
    import rospy
    from where_pkg.msg import DetectionArray
    topics, seconds = sys.argv[1].split(","), float(sys.argv[2])
    rospy.init_node("stamps", anonymous=True, disable_signals=True)
    got = {t: [] for t in topics}
    for t in topics:
        rospy.Subscriber(t, DetectionArray, lambda m, t=t: got[t].append(
            [m.header.stamp.to_sec(), {h.name: [h.position.x, h.position.y] for h in m.humans}]),
            queue_size=200)
    deadline = time.time() + 60
    while time.time() < deadline and not all(got.values()):
        time.sleep(0.05)
    start = time.time()
    while time.time() - start < seconds:
        time.sleep(0.05)
    print(json.dumps({"messages": got,
                      "clock": rospy.get_param("/where_units/playback_clock", None)}))
""")


def listen(master, topics) -> dict:
    """What LISTENER heard on ``topics`` for LISTEN_S seconds once each had a message."""
    out = subprocess.run([sys.executable, "-c", LISTENER, ",".join(topics), str(LISTEN_S)],
                         env=master, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-3000:]
    return json.loads(out.stdout)


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    walk = load_named_scenario(WALK).with_overrides(duration=8.0)
    folder = tmp_path_factory.mktemp("psn")
    record_scenario(walk, str(folder), (160, 120))
    return folder, walk.layout.sensor_ids


def test_every_unit_plays_the_same_recorded_instant_at_the_same_time(master, recorded):
    folder, units = recorded
    launch = subprocess.Popen(
        ["roslaunch", "where_pkg", "psn.launch", "source:=openni2",
         f"config:={folder / 'layout.yaml'}"], env=master, stdout=subprocess.DEVNULL,
        stderr=subprocess.STDOUT, start_new_session=True)
    try:
        heard = listen(master, [f"/{u}/detector" for u in units])["messages"]
        stamps = {u: np.array([m[0] for m in heard[f"/{u}/detector"]]) for u in units}
    finally:
        stop_group(launch)
    first = stamps[units[0]]
    assert len(first) >= 0.8 * 30 * LISTEN_S, {u: len(v) for u, v in stamps.items()}
    # The recorded pace: one frame every 1/30 s of the clock.
    assert np.median(np.diff(first)) == pytest.approx(1 / 30, abs=1e-3)
    for unit in units[1:]:
        # Each stamp of one unit is a stamp of every other: the same instants, on one clock.
        nearest = np.min(np.abs(first[:, None] - stamps[unit][None, :]), axis=1)
        inside = (first > stamps[unit].min()) & (first < stamps[unit].max())
        assert np.mean(nearest[inside] < 1e-3) >= 0.95, (unit, np.percentile(nearest, 90))


def test_a_recordings_truth_plays_on_their_clock(master, recorded):
    # psn.launch truth:= publishes the truth of recording time t on /sim/people when the
    # units show their frames of time t, stamped alike: where_eval live can score it.
    folder, units = recorded
    with open(folder / "truth.jsonl", encoding="utf-8") as stream:
        truth = {round(f.stamp, 4): f for f in read_truth(stream)}
    launch = subprocess.Popen(
        ["roslaunch", "where_pkg", "psn.launch", "source:=openni2",
         f"config:={folder / 'layout.yaml'}", f"truth:={folder / 'truth.jsonl'}"],
        env=master, stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT,
        start_new_session=True)
    try:
        heard = listen(master, [f"/{units[0]}/detector", "/sim/people"])
    finally:
        stop_group(launch)
    clock, truth_messages = heard["clock"], heard["messages"]["/sim/people"]
    unit = np.array([m[0] for m in heard["messages"][f"/{units[0]}/detector"]])
    assert len(truth_messages) >= 0.8 * 30 * LISTEN_S, len(truth_messages)
    for stamp, people in truth_messages:
        # Each truth message is the frame of its recording time, at a stamp a unit shows.
        recorded_at = clock["origin"] + (stamp - clock["start"]) * clock["speed"]
        frame = truth[round(recorded_at, 4)]
        want = {p.id: p.floor[:2] for p in frame.people}
        assert set(people) == set(want), (stamp, sorted(people), sorted(want))
        assert max(np.hypot(*np.subtract(people[k], want[k])) for k in want) < 1e-3
        if unit.min() < stamp < unit.max():
            assert np.min(np.abs(unit - stamp)) < 1e-3, stamp
