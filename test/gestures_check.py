#!/usr/bin/env python3
"""rostest node for the test_gestures*.test files: one event of the gesture ``~gesture``
(raise_hand, default; wave, dwell or approach) for the person who performs it, none for
anyone else, and (``~broken``, default true) the broken evaluator plug-in disabled with a
log message.

The gestures are taken from the truth (/sim/people) by their own geometry, not by the
evaluators: the performer's hand above the top of their head for raise_hand, above their
shoulder for wave; for dwell, standing (truth speed below STILL_MPS) in the evaluator's
zone; for approach, closing on the evaluator's target at APPROACH_MPS or more. The
performer is ``~person`` (default: the first scripted person with gestures). Their /where
name is that of the /where person nearest to them during the first gesture that begins
once /where has been running for WARM_UP_S. Only named people are evaluated
(where_pkg.gestures): if /where names are empty, the global tracker is not running and the
check says so.
"""
import sys
import threading
import time
import unittest

import numpy as np
import rospy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
import rostest
from rosgraph_msgs.msg import Log

from where_pkg.msg import DetectionArray, Gesture, WhereArray
from where_pkg.gestures.builtin import Zone
from where_pkg.sim.single import load_named_scenario

WARM_UP_S = 4.0     # /where running this long before the raise that is checked
AFTER_S = 2.5       # wait this long after the raise ends for its event
MATCH_M = 0.6       # the raiser's /where person is within this of them
NODE = "/where_gestures"
STILL_MPS = 0.1     # dwell: the performer's truth floor speed below this is standing
APPROACH_MPS = 0.3  # approach: the truth closing speed on the target at least this


class GesturesCheck(unittest.TestCase):
    def setUp(self):
        scenario = load_named_scenario(rospy.get_param("/sim/scenario"))
        ids = [f"h{i + 1:02d}" for i in range(scenario.n_people)]
        self.gesture = rospy.get_param("~gesture", "raise_hand")
        self.raiser = rospy.get_param("~person", "") or ids[
            [bool(p.gestures) for p in scenario.scripted].index(True)]
        settings = rospy.get_param(f"{NODE}/evaluators/{self.gesture}", {})
        self.zone = Zone(settings["zone"]) if self.gesture == "dwell" else None
        self.target = None
        if self.gesture == "approach":
            target = settings["target"]
            if isinstance(target, str):     # a sensor id: its floor point in the layout
                target = rospy.get_param(f"/psn/sensors/{target}/position")
            self.target = np.array(target[:2], dtype=float)
        self.previous = None    # the performer's last truth (stamp, floor point)
        self.check_broken = rospy.get_param("~broken", True)
        self.lock = threading.Lock()
        self.truth = []         # (stamp, {id: (x, y)}, the performer doing the gesture)
        self.where = []         # (stamp, [(name, x, y)])
        self.events = []        # Gesture messages
        self.logs = []          # rosout messages of the gesture node
        rospy.Subscriber("/sim/people", DetectionArray, self.on_people, queue_size=100)
        rospy.Subscriber("/where", WhereArray, self.on_where, queue_size=200)
        rospy.Subscriber("/where/gestures", Gesture, self.on_gesture, queue_size=100)
        rospy.Subscriber("/rosout_agg", Log, self.on_log, queue_size=200)
        self.evaluator_status = {}   # evaluator name -> (level, message), latest
        rospy.Subscriber("/diagnostics", DiagnosticArray, self.on_diagnostics, queue_size=20)

    def on_people(self, msg):
        stamp = msg.header.stamp.to_sec()
        where = {h.name: (h.position.x, h.position.y) for h in msg.humans}
        up = False
        for h in msg.humans:
            if h.name == self.raiser:
                up = self.performing(stamp, h)
        with self.lock:
            self.truth.append((stamp, where, up))

    def performing(self, stamp, human):
        """Whether the truth ``human`` (the performer) is doing the gesture at ``stamp``."""
        joints = dict(zip(human.joint_names, human.joints))
        floor = np.array([human.position.x, human.position.y])
        previous, self.previous = self.previous, (stamp, floor)
        if self.gesture == "wave":
            return any(joints[f"{side}_hand"].z > joints[f"{side}_shoulder"].z
                       for side in ("left", "right"))
        if self.gesture == "raise_hand":
            return max(joints["right_hand"].z, joints["left_hand"].z) > joints["head"].z
        if previous is None or stamp <= previous[0]:
            return False
        velocity = (floor - previous[1]) / (stamp - previous[0])
        if self.gesture == "dwell":
            return (float(np.hypot(*velocity)) < STILL_MPS
                    and self.zone.contains(float(floor[0]), float(floor[1])))
        towards = self.target - floor
        return float(velocity @ towards) / float(np.hypot(*towards)) >= APPROACH_MPS

    def on_where(self, msg):
        with self.lock:
            self.where.append((msg.header.stamp.to_sec(), [
                (h.name, h.human.position.x, h.human.position.y) for h in msg.humans]))

    def on_gesture(self, msg):
        with self.lock:
            self.events.append(msg)

    def on_diagnostics(self, msg):
        with self.lock:
            for status in msg.status:
                if status.name.startswith("where_gestures: evaluator "):
                    name = status.name.split("evaluator ", 1)[1]
                    self.evaluator_status[name] = (status.level, status.message)

    def on_log(self, msg):
        if msg.name == NODE:
            with self.lock:
                self.logs.append(msg.msg)

    def performances(self):
        """(start, end) of the truth performances seen so far (end None while going on)."""
        out, start = [], None
        with self.lock:
            rows = [(t, up) for t, _, up in self.truth]
        for t, up in rows:
            if up and start is None:
                start = t
            elif not up and start is not None:
                out.append((start, t))
                start = None
        return out + ([(start, None)] if start is not None else [])

    def wait_for(self, what, seconds, message):
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline and not rospy.is_shutdown():
            found = what()
            if found:
                return found
            time.sleep(0.2)
        self.fail(message)

    def name_at(self, stamp):
        """The raiser's /where name near ``stamp``: the nearest /where person to them."""
        with self.lock:
            truth = min(self.truth, key=lambda r: abs(r[0] - stamp))[1][self.raiser]
            frame = min(self.where, key=lambda r: abs(r[0] - stamp))[1]
        dist = [np.hypot(x - truth[0], y - truth[1]) for _, x, y in frame]
        self.assertTrue(dist and min(dist) <= MATCH_M,
                        f"nobody on /where within {MATCH_M} m of {self.raiser} at {truth}")
        return frame[int(np.argmin(dist))][0]

    def test_one_event_for_the_gesturer(self):
        first = self.wait_for(lambda: self.where and self.where[0][0], 90.0, "no /where")
        start, end = self.wait_for(
            lambda: next(((a, b) for a, b in self.performances() if a > first + WARM_UP_S
                          and b is not None), None), 90.0,
            f"the scripted person never made a {self.gesture} after /where started")
        time.sleep(AFTER_S)
        name = self.name_at(0.5 * (start + end))
        self.assertNotEqual(name, "", "names on /where are empty: the global tracker has not "
                            "landed in where_fusion, and where_gestures evaluates named people "
                            "only")
        with self.lock:
            events = [e for e in self.events if e.gesture == self.gesture]
            logs = list(self.logs)
        # Judged by when an event is reported: approach dates its start back to the first
        # frame of its window, which may be before the walk began.
        window = [e for e in events if start - 0.1 <= e.header.stamp.to_sec() <= end + AFTER_S]
        mine = [e for e in window if e.person == name]
        seen = [(e.person, e.header.stamp.to_sec()) for e in window]
        self.assertEqual(len(mine), 1, f"{self.gesture} events for {name} during the gesture "
                         f"{start:.2f}..{end:.2f}: {seen}")
        others = [(e.person, e.start.to_sec()) for e in events if e.person != name]
        self.assertEqual(others, [], f"{self.gesture} events for people who made none")
        if not self.check_broken:
            return
        # The plug-in is disabled at the first named person, maybe before this node had
        # subscribed to /rosout_agg: its state is judged on /diagnostics, and its log
        # message must not repeat.
        with self.lock:
            status = dict(self.evaluator_status)
        self.assertEqual(status.get("broken", (None, ""))[0], DiagnosticStatus.ERROR,
                         f"the broken plug-in is not reported disabled: {status}")
        self.assertIn("disabled", status["broken"][1])
        self.assertEqual(status.get("raise_hand", (None, ""))[0], DiagnosticStatus.OK, status)
        broken = [m for m in logs if "'broken'" in m and "disabled" in m]
        self.assertLessEqual(len(broken), 1, f"the broken plug-in logged again: {logs}")


if __name__ == "__main__":
    rospy.init_node("gestures_check")
    rostest.rosrun("where_pkg", "gestures_check", GesturesCheck, sys.argv)
