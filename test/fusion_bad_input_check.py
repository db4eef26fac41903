#!/usr/bin/env python3
"""rostest node: malformed detector messages are dropped and counted; /where stays right.

Two units (id1, id3) see one person at psn (2.5, 1.5); between their good frames, every
kind of malformed message is sent on id1's topic.
"""
import math
import sys
import threading
import time
import unittest

import rospy
import rostest
from diagnostic_msgs.msg import DiagnosticArray

from where_pkg.detections import Detection
from where_pkg.msg import DetectionArray, WhereArray
from where_pkg.ros.convert import detections_to_msg

PERSON = (0.0, 0.0, 2.5)   # in id1's and id3's optical frames: psn (2.5, 1.5, 1.0)
ROI = (300.0, 60.0, 60.0, 300.0)


def good(sensor, stamp):
    return detections_to_msg(sensor, f"{sensor}_optical_frame", stamp,
                             [Detection(sensor, "p01", PERSON, ROI)])


def malformed(stamp):
    """(reason the node should count, message) for each kind of bad input."""
    out = []
    for value in (math.nan, math.inf):
        msg = good("id1", stamp)
        msg.humans[0].position.x = value
        out.append(("bad_detection", msg))
    msg = good("id1", stamp)
    msg.humans[0].roi.width = 0
    out.append(("bad_detection", msg))
    msg = good("id1", stamp)
    msg.sensor = "id9"
    out.append(("unknown_sensor", msg))
    msg = good("id1", stamp)
    msg.header.frame_id = "id3_optical_frame"
    out.append(("frame_id", msg))
    out.append(("future_stamp", good("id1", stamp + rospy.Duration(30.0))))
    out.append(("wrong_topic", good("id2", stamp)))
    return out


#: Rounds of good frames of id1 and id3 (one bad message on id1's topic every third).
ROUNDS = 210


class BadInput(unittest.TestCase):
    def setUp(self):
        self.lock = threading.Lock()
        self.where, self.diagnostics = [], None
        rospy.Subscriber("/where", WhereArray, self.on_where)
        rospy.Subscriber("/diagnostics", DiagnosticArray, self.on_diagnostics)
        self.pubs = {s: rospy.Publisher(f"/{s}/detector", DetectionArray, queue_size=50)
                     for s in ("id1", "id3")}
        # Ready when the fusion node has subscribed to both topics and is diagnosing.
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline and not rospy.is_shutdown() and not (
                all(p.get_num_connections() for p in self.pubs.values())
                and self.diagnostics is not None):
            time.sleep(0.1)
        self.assertIsNotNone(self.diagnostics, "where_fusion never came up")

    def on_where(self, msg):
        with self.lock:
            self.where.append(msg)

    def on_diagnostics(self, msg):
        with self.lock:
            self.diagnostics = msg

    def test_malformed_messages_are_dropped_and_counted(self):
        sent = {}
        rate = rospy.Rate(30)
        for k in range(ROUNDS):
            stamp = rospy.Time.now()
            self.pubs["id1"].publish(good("id1", stamp))
            self.pubs["id3"].publish(good("id3", stamp))
            if k % 3 == 1:   # one bad message between good ones: no subscriber queue loss
                reason, msg = malformed(stamp)[(k // 3) % 7]
                self.pubs["id1"].publish(msg)
                sent[reason] = sent.get(reason, 0) + 1
            rate.sleep()
        # The first diagnostics made after the last message was taken (they come at 1 Hz).
        sent_by = rospy.Time.now() + rospy.Duration(0.2)
        deadline = time.monotonic() + 10.0
        while time.monotonic() < deadline and not rospy.is_shutdown():
            with self.lock:
                if self.diagnostics.header.stamp > sent_by:
                    break
            time.sleep(0.05)
        with self.lock:
            # The /where of the frames sent (once they stop, an empty /where comes each second).
            where = [m for m in self.where if m.header.stamp <= stamp]
            diagnostics = self.diagnostics
        self.assertGreater(diagnostics.header.stamp, sent_by, "no /diagnostics after the input")
        # One /where per round of new frames (id1's and id3's), a few lost on a busy machine.
        self.assertGreater(len(where), 0.9 * ROUNDS, "the node stopped publishing /where")
        late = where[len(where) // 2:]
        self.assertTrue(all(len(m.humans) == 1 for m in late),
                        [len(m.humans) for m in late if len(m.humans) != 1][:5])
        self.assertTrue(all(len(m.humans[0].merged) == 1 for m in late))
        self.assertIsNotNone(diagnostics, "no /diagnostics")
        id1 = next(s for s in diagnostics.status if s.name == "where_fusion: unit id1")
        values = {kv.key: kv.value for kv in id1.values}
        for reason, count in sent.items():
            self.assertEqual(int(values.get(f"dropped_{reason}", 0)), count, (reason, values))
        self.assertEqual(int(values["dropped"]), sum(sent.values()))
        id2 = next(s for s in diagnostics.status if s.name == "where_fusion: unit id2")
        self.assertEqual(id2.level, id2.ERROR)   # never heard from on its own topic


if __name__ == "__main__":
    rospy.init_node("fusion_bad_input_check")
    rostest.rosrun("where_pkg", "fusion_bad_input", BadInput, sys.argv)
