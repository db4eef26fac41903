"""where_fusion against bad input, foreign publishers and a flood, with a real roscore.

The test starts a roscore of its own (conftest ``master``), where_fusion, and driver nodes:
this file run as a script (``python3 test/test_fusion_guard.py ROLE OUT``), each driver a
process of its own so that each has its own node name (the ``callerid`` the allow-list
checks) and its own interpreter (a 1 kHz publisher). A driver writes what it sent and, for
the observing ones, what it heard on /where and /diagnostics as JSON to OUT.
"""
import json
import math
import os
import shutil
import subprocess
import sys
import time

import pytest

from conftest import CONFIG, ROOT

pytestmark = pytest.mark.skipif(shutil.which("roscore") is None, reason="ROS not installed")

HERE = os.path.abspath(__file__)
#: psn floor points (x, y): where each unit's person stands (torso at 1 m), seen by that
#: unit only. id1 and id3 share one person in the bad-input run (the paper's facing pair).
SPOT = {"id1": (1.2, 1.5), "id2": (1.2, -1.5), "id3": (3.8, 1.5), "id4": (3.8, -1.5)}
SHARED = (2.5, 1.5)
INTRUDER_SPOT = (2.0, 0.5)
#: Share of the messages sent that may not reach where_fusion on a busy machine (its
#: subscriber queue per unit holds 5): none on a quiet one.
LOST_SLACK = 0.05


# -- the driver nodes (run as a script) -------------------------------------------------------
class Driver:
    """Publishers of unit frames and listeners to /where and /diagnostics."""

    def __init__(self, name: str, units, listen: bool):
        import rospy
        from diagnostic_msgs.msg import DiagnosticArray
        from where_pkg.layout import load_layout
        from where_pkg.msg import DetectionArray, WhereArray

        self.rospy = rospy
        rospy.init_node(name, disable_signals=True)
        self.layout = load_layout(os.path.join(CONFIG, "paper.yaml"))
        self.pubs = {u: rospy.Publisher(f"/{u}/detector", DetectionArray, queue_size=50,
                                        tcp_nodelay=True) for u in units}
        self.where, self.diagnostics, self.history, self.diag_stamp = [], None, [], 0.0
        self.subs = []
        if listen:
            self.subs = [rospy.Subscriber("/where", WhereArray, self.on_where, queue_size=500,
                                          tcp_nodelay=True),
                         rospy.Subscriber("/diagnostics", DiagnosticArray, self.on_diag)]
        deadline = time.monotonic() + 20.0
        while not all(p.get_num_connections() for p in self.pubs.values()) or \
                not all(s.get_num_connections() for s in self.subs):
            if time.monotonic() > deadline:
                raise SystemExit(f"{name}: where_fusion did not connect")
            time.sleep(0.05)
        time.sleep(0.3)

    def on_where(self, msg) -> None:
        self.where.append({
            "seq": msg.header.seq, "stamp": msg.header.stamp.to_sec(), "t": time.monotonic(),
            "people": [[h.human.position.x, h.human.position.y] for h in msg.humans],
            "sources": sorted({(d.sensor, d.name) for h in msg.humans
                               for d in (h.human, *h.merged)})})

    def on_diag(self, msg) -> None:
        self.diagnostics = {s.name: {"level": s.level, "message": s.message,
                                     **{kv.key: kv.value for kv in s.values}}
                            for s in msg.status}
        self.history.append(self.diagnostics)
        self.diag_stamp = msg.header.stamp.to_sec()

    def frame(self, unit: str, spot, name: str = "p01", stamp=None):
        import numpy as np
        from where_pkg.detections import Detection
        from where_pkg.ros.convert import detections_to_msg

        optical = self.layout.geometry(unit).to_optical(np.array([spot[0], spot[1], 1.0]))
        det = Detection(unit, name, tuple(float(v) for v in optical), (300.0, 80.0, 60.0, 300.0))
        return detections_to_msg(unit, f"{unit}_optical_frame",
                                 stamp or self.rospy.Time.now(), [det])

    def settle(self) -> None:
        """Wait for diagnostics (1 Hz) published 0.5 s after now: they count every message
        sent so far, and the last frames have been fused, even on a busy machine."""
        after = time.time() + 0.5
        deadline = time.monotonic() + 15.0
        while self.diag_stamp < after and time.monotonic() < deadline:
            time.sleep(0.05)


def _changed(change):
    """A builder of id1's good frame with ``change`` applied to its human."""
    def build(driver, stamp):
        msg = driver.frame("id1", SHARED, stamp=stamp)
        change(msg.humans[0])
        return msg
    return build


def _future(driver, stamp):
    return driver.frame("id1", SHARED, stamp=stamp + driver.rospy.Duration(60.0))


def _renamed(sensor=None, frame_id=None, twice=False):
    def build(driver, stamp):
        msg = driver.frame("id1", SHARED, stamp=stamp)
        msg.sensor = sensor or msg.sensor
        msg.header.frame_id = frame_id or msg.header.frame_id
        if twice:
            msg.humans.append(msg.humans[0])
        return msg
    return build


#: (reason where_fusion must count, builder (driver, stamp) -> message) for kinds of bad
#: input on id1's topic.
BAD_MESSAGES = [
    ("bad_detection", _changed(lambda h: setattr(h.position, "x", math.nan))),
    ("bad_detection", _changed(lambda h: setattr(h.position, "y", math.inf))),
    ("bad_detection", _changed(lambda h: setattr(h.position, "z", -1.0))),
    ("bad_detection", _changed(lambda h: setattr(h.position, "z", 1e9))),
    ("bad_detection", _changed(lambda h: setattr(h, "confidence", math.nan))),
    ("bad_detection", _changed(lambda h: setattr(h.roi, "width", 0))),
    ("bad_detection", _changed(lambda h: setattr(h.roi, "x_offset", 5000))),
    ("bad_detection", _changed(lambda h: setattr(h, "name", ""))),
    ("bad_detection", _changed(lambda h: setattr(h, "sensor", "id4"))),
    ("bad_detection", _changed(lambda h: h.joint_names.append("head"))),
    ("duplicate_name", _renamed(twice=True)),
    ("unknown_sensor", _renamed(sensor="id9")),
    ("wrong_topic", lambda driver, stamp: driver.frame("id2", SHARED, stamp=stamp)),
    ("frame_id", _renamed(frame_id="psn")),
    ("future_stamp", _future),
]


#: Rounds of good frames (one of id1 and one of id3 each) after the burst.
ROUNDS_AFTER = 45


def drive_burst(out_path: str) -> None:
    """Good frames of id1 and id3 (one shared person), a burst of every kind of bad message
    on id1's topic at 60 Hz (within ~max_rate; the node's subscriber queue is 5), then good
    frames again."""
    driver = Driver("burst_driver", ["id1", "id3"], listen=True)
    sent: dict[str, int] = {}
    rate = driver.rospy.Rate(30)
    for _ in range(30):
        for unit in ("id1", "id3"):
            driver.pubs[unit].publish(driver.frame(unit, SHARED))
        rate.sleep()
    before = len(driver.where)
    burst = driver.rospy.Rate(60)
    for k in range(150):
        reason, build = BAD_MESSAGES[k % len(BAD_MESSAGES)]
        driver.pubs["id1"].publish(build(driver, driver.rospy.Time.now()))
        sent[reason] = sent.get(reason, 0) + 1
        burst.sleep()
    after = len(driver.where)
    for _ in range(ROUNDS_AFTER):
        for unit in ("id1", "id3"):
            driver.pubs[unit].publish(driver.frame(unit, SHARED))
        rate.sleep()
    driver.settle()
    json.dump({"sent": sent, "where": driver.where[after:], "before": before,
               "diagnostics": driver.diagnostics}, open(out_path, "w"))


def drive_publisher(out_path: str, unit: str, spot, seconds: float, rate_hz: float,
                    listen: bool, name: str) -> None:
    """One unit's frames at ``rate_hz`` for ``seconds``, each named f<frame number>."""
    driver = Driver(name, [unit], listen=listen)
    rate = driver.rospy.Rate(rate_hz)
    start, sent = time.monotonic(), 0
    while time.monotonic() - start < seconds:
        driver.pubs[unit].publish(driver.frame(unit, spot, f"f{sent:05d}"))
        sent += 1
        rate.sleep()
    elapsed = time.monotonic() - start
    if listen:
        driver.settle()
    json.dump({"sent": sent, "rate_hz": sent / elapsed, "where": driver.where,
               "diagnostics": driver.diagnostics}, open(out_path, "w"))


def drive_steady(out_path: str, seconds: float) -> None:
    """id2, id3 and id4 at 30 Hz, staggered, each frame named f<frame number>."""
    units = ("id2", "id3", "id4")
    driver = Driver("steady_units", units, listen=True)
    rate = driver.rospy.Rate(90)
    sent = {u: 0 for u in units}
    start = time.monotonic()
    k = 0
    while time.monotonic() - start < seconds:
        unit = units[k % 3]
        driver.pubs[unit].publish(driver.frame(unit, SPOT[unit], f"f{sent[unit]:05d}"))
        sent[unit] += 1
        k += 1
        rate.sleep()
    driver.settle()
    json.dump({"sent": sent, "where": driver.where, "diagnostics": driver.diagnostics,
               "history": driver.history}, open(out_path, "w"))


def drive_quiet_then_seen(out_path: str, quiet_s: float) -> None:
    """No unit for ``quiet_s``, then id1 and id3 at 30 Hz for 2 s, then none again; /where
    with the time each came."""
    driver = Driver("quiet_driver", ["id1", "id3"], listen=True)
    t0 = time.monotonic()
    marks = {"quiet": [t0, t0 + quiet_s]}
    time.sleep(quiet_s)
    rate = driver.rospy.Rate(30)
    marks["seen"] = [time.monotonic()]
    for _ in range(60):
        for unit in ("id1", "id3"):
            driver.pubs[unit].publish(driver.frame(unit, SHARED))
        rate.sleep()
    marks["seen"].append(time.monotonic())
    time.sleep(quiet_s)
    marks["after"] = [marks["seen"][1], time.monotonic()]
    json.dump({"where": driver.where, "marks": marks}, open(out_path, "w"))


def main(argv) -> None:
    import rospy

    argv = rospy.myargv(argv)
    role, out = argv[1], argv[2]
    if role == "burst":
        drive_burst(out)
    elif role == "allowed":
        # Longer than the intruder, so that all of the intruder's messages are in the last
        # diagnostics even if its process was slower to start.
        drive_publisher(out, "id1", SPOT["id1"], 4.0, 30, True, "where_unit")
    elif role == "intruder":
        drive_publisher(out, "id1", INTRUDER_SPOT, 2.0, 30, False, "intruder")
    elif role == "flood":
        drive_publisher(out, "id1", SPOT["id1"], float(argv[3]), 1000, False, "flooder")
    elif role == "steady":
        drive_steady(out, float(argv[3]))
    elif role == "quiet":
        drive_quiet_then_seen(out, float(argv[3]))
    else:
        raise SystemExit(f"unknown role {role!r}")


# -- the tests ----------------------------------------------------------------------------
@pytest.fixture
def fusion(master, tmp_path):
    """Start where_fusion with private parameters; yields the function that does it."""
    started = []
    subprocess.run(["rosparam", "load", os.path.join(CONFIG, "paper.yaml"), "/psn"],
                   env=master, check=True)

    def start(**params):
        subprocess.run(["rosparam", "delete", "/where_fusion"], env=master,
                       capture_output=True)
        for key, value in params.items():
            subprocess.run(["rosparam", "set", f"/where_fusion/{key}", json.dumps(value)],
                           env=master, check=True)
        log = open(tmp_path / "where_fusion.log", "w")
        node = subprocess.Popen(["rosrun", "where_pkg", "where_fusion", "_image_rate:=0"],
                                env=master, stdout=log, stderr=subprocess.STDOUT,
                                start_new_session=True)
        started.append((node, log))
        return node

    yield start
    for node, log in started:
        if node.poll() is None:
            node.terminate()
            try:
                node.wait(timeout=15)
            except subprocess.TimeoutExpired:
                node.kill()
                node.wait()
        log.close()


def drivers(master, tmp_path, *roles):
    """Run driver processes at once (each ``role``: the role and its arguments, ROS
    remappings such as ``__ns:=/id1`` included); the JSON each wrote, in order."""
    env = dict(master, PYTHONPATH=os.pathsep.join(
        [ROOT, os.path.dirname(HERE), master.get("PYTHONPATH", "")]))
    procs = []
    for k, role in enumerate(roles):
        name, *rest = role.split()
        out = tmp_path / f"{name}{k}.json"
        procs.append((subprocess.Popen([sys.executable, HERE, name, str(out), *rest], env=env,
                                       stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                       text=True), out))
    results = []
    for proc, out in procs:
        text, _ = proc.communicate(timeout=90)
        assert proc.returncode == 0, text[-3000:]
        results.append(json.load(open(out)))
    return results


def unit_status(diagnostics, unit):
    assert diagnostics, "no /diagnostics heard"
    return diagnostics[f"where_fusion: unit {unit}"]


def test_a_burst_of_bad_messages_is_counted_and_fusion_goes_on(master, tmp_path, fusion):
    node = fusion()
    (run,) = drivers(master, tmp_path, "burst")
    assert node.poll() is None, "where_fusion died"
    id1 = unit_status(run["diagnostics"], "id1")
    counted = {k[len("dropped_"):]: int(v) for k, v in id1.items() if k.startswith("dropped_")}
    print(f"bad messages sent {run['sent']}, counted {counted}")
    assert set(counted) == set(run["sent"]), (run["sent"], id1)    # each for its reason
    for reason, count in run["sent"].items():
        assert 0 < counted[reason] <= count, (reason, id1)
    # Every message that reached the node is counted; on a busy machine a few may not reach
    # it (its subscriber queue holds 5).
    assert int(id1["dropped"]) >= (1 - LOST_SLACK) * sum(run["sent"].values()), id1
    # The good frames after the burst: one person, seen by both units, at the right place,
    # in one /where per round of new frames (a few lost on a busy machine).
    assert len(run["where"]) >= (1 - LOST_SLACK) * ROUNDS_AFTER, len(run["where"])
    late = run["where"][len(run["where"]) // 3:]
    for where in late:
        assert len(where["people"]) == 1, where
        assert math.dist(where["people"][0], SHARED) < 0.3, where
        assert {s for s, _ in where["sources"]} == {"id1", "id3"}, where


def test_only_allowed_publishers_reach_the_fusion(master, tmp_path, fusion):
    fusion(allowed_publishers=["/{sensor}/where_unit"])
    allowed, intruder = drivers(master, tmp_path, "allowed __ns:=/id1", "intruder")
    id1 = unit_status(allowed["diagnostics"], "id1")
    print(f"allowed: {allowed['sent']} sent, {id1['received']} taken; intruder: "
          f"{intruder['sent']} sent, {id1.get('dropped_publisher')} refused")
    refused = int(id1.get("dropped_publisher", 0))
    assert (1 - LOST_SLACK) * intruder["sent"] <= refused <= intruder["sent"], id1
    assert int(id1["dropped"]) == refused, id1      # the allowed unit's frames all taken
    assert (1 - LOST_SLACK) * allowed["sent"] <= int(id1["received"]) <= allowed["sent"], id1
    assert allowed["where"], "no /where"
    for where in allowed["where"]:
        assert all(math.dist(p, INTRUDER_SPOT) > 0.5 for p in where["people"]), where


def overwritten(where, unit, count):
    """Frames of ``unit`` (named f<k>) that no /where holds, although the observer heard
    every /where between the last one holding frame k-1 and the first holding frame k+1
    (no gap in their seq): frames the fusion replaced by the next before fusing them. A
    frame whose /where may have been lost on the way to a busy observer is not counted."""
    holding: dict[int, list[int]] = {}
    for i, w in enumerate(where):
        for sensor, name in w["sources"]:
            if sensor == unit:
                holding.setdefault(int(name[1:]), []).append(i)
    out = []
    for k in range(count):
        if k in holding:
            continue
        first = holding.get(k - 1, [0])[-1]
        last = holding.get(k + 1, [len(where) - 1])[0]
        if all(where[i + 1]["seq"] == where[i]["seq"] + 1 for i in range(first, last)):
            out.append(k)
    return out


#: The flood test's ~max_rate, Hz: well below what the flooder reaches even on a busy machine.
FLOOD_MAX_RATE = 50
#: How much larger a share of the steady units' frames may go unfused (replaced by the unit's
#: next frame before a fusion took them) during the flood than without it. On a busy machine
#: some are, flood or not: two frames of a unit arriving together after a stall.
REPLACED_SLACK = 0.05


def replaced_share(run):
    """Share of the steady units' frames that no /where held (``overwritten``)."""
    sent = sum(run["sent"].values())
    return sum(len(overwritten(run["where"], u, n)) for u, n in run["sent"].items()) / sent


def test_a_flooding_unit_is_cut_and_the_others_are_all_fused(master, tmp_path, fusion):
    fusion(max_rate=FLOOD_MAX_RATE)
    seconds = 3
    (alone,) = drivers(master, tmp_path, f"steady {seconds}")
    steady, flood = drivers(master, tmp_path, f"steady {seconds}", f"flood {seconds}")
    diagnostics = steady["diagnostics"]
    flooder = unit_status(diagnostics, "id1")
    if flood["rate_hz"] < 2 * FLOOD_MAX_RATE:
        pytest.skip(f"the flooder reached only {flood['rate_hz']:.0f} Hz: no flood to test "
                    f"(the machine is too busy)")
    assert int(flooder["dropped_flood"]) > 0, flooder
    # At most a second's burst and max_rate after it were taken.
    assert int(flooder["received"]) <= FLOOD_MAX_RATE * (1 + seconds + 1), flooder
    warned = [d["where_fusion: unit id1"]["message"] for d in steady["history"]
              if d["where_fusion: unit id1"]["level"] == 1]
    assert any("flooding at" in m for m in warned), steady["history"][-1]
    seqs = [w["seq"] for w in steady["where"]]
    print(f"flood: {flood['rate_hz']:.0f} Hz sent, {flooder['received']} taken, "
          f"{flooder['dropped_flood']} dropped; /where: {len(steady['where'])} messages "
          f"({len(alone['where'])} without the flood), "
          f"{sum(b - a - 1 for a, b in zip(seqs, seqs[1:]))} lost on the way to the observer")
    for unit, count in steady["sent"].items():
        status = unit_status(diagnostics, unit)
        assert int(status["dropped"]) == 0, status     # nothing of theirs refused
        assert int(status["received"]) - int(unit_status(alone["diagnostics"], unit)[
            "received"]) >= (1 - LOST_SLACK) * count, status
        levels = {d[f"where_fusion: unit {unit}"]["level"] for d in steady["history"]}
        assert 0 in levels and "flooding" not in status["message"], (levels, status)
    with_flood, without = replaced_share(steady), replaced_share(alone)
    print(f"steady frames not fused: {with_flood:.1%} during the flood, {without:.1%} without")
    assert with_flood <= without + REPLACED_SLACK


if __name__ == "__main__":
    main(sys.argv)


def test_where_is_empty_once_a_second_while_no_unit_is_live_and_at_their_rate_else(
        master, tmp_path, fusion):
    """Nobody heard: an empty /where each second ("no data"); two units at 30 Hz: /where
    at 30 Hz with the person; stamps strictly increasing throughout."""
    node = fusion()
    (run,) = drivers(master, tmp_path, "quiet 4")
    assert node.poll() is None, "where_fusion died"
    where, marks = run["where"], run["marks"]

    def within(name, margin):
        start, end = marks[name]
        return [w for w in where if start + margin <= w["t"] <= end - margin]

    quiet = within("quiet", 0.1)
    assert 2 <= len(quiet) <= 5 and all(not w["people"] for w in quiet), quiet
    seen = within("seen", 0.3)
    hz = len(seen) / (marks["seen"][1] - marks["seen"][0] - 0.6)
    assert 24 <= hz <= 33 and all(len(w["people"]) == 1 for w in seen), (hz, seen[:3])
    after = within("after", 0.7)                   # past ~max_age: no unit live
    assert 2 <= len(after) <= 4 and all(not w["people"] for w in after), after
    stamps = [w["stamp"] for w in where]
    assert all(b > a for a, b in zip(stamps, stamps[1:])), "a /where stamp repeated"
