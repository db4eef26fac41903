#!/usr/bin/env python3
"""rostest node: /where of four openni2 units playing recordings of one simulated scene.

The recordings (made by ``where_record_oni --scenario``) come with the scene's ground
truth (``truth.jsonl``: who is in each frame and which units can see them). The units play
their files independently (no common clock), so /where is judged against a count that does
not change during the scene: the test first checks the scene keeps the same number of people
in view of at least one unit all along, then that /where holds that many in at least
``~min_fraction`` of its messages, judged from when every unit of the layout has published
``~warmup_frames`` frames on its ``detector`` topic (its background model learnt; a unit
started late or slowed by a loaded machine is waited for, up to ``~ready_timeout``).
"""
import collections
import os
import sys
import threading
import time
import unittest

import rospy
import rostest

from where_pkg.msg import DetectionArray, WhereArray
from where_pkg.ros.common import layout_from_param
from where_pkg.ros.convert import fused_from_msg
from where_pkg.records import read_truth


class OniPsn(unittest.TestCase):
    def test_where_count_equals_the_recorded_truth(self):
        truth_file = os.path.join(rospy.get_param("~oni_dir"), "truth.jsonl")
        with open(truth_file, encoding="utf-8") as stream:
            counts = {len(frame.seen()) for frame in read_truth(stream, truth_file)}
        self.assertEqual(len(counts), 1, f"the recorded scene's count changes: {counts}")
        expected = counts.pop()
        self.assertGreater(expected, 0)
        lock, counts_seen = threading.Lock(), []
        judging = threading.Event()
        # In the messages with a wrong count: each fused human's units, to tell next time
        # which unit's reports stood apart (issue 17: units that do not play in step).
        wrong_units = collections.Counter()

        def on_where(msg):
            if judging.is_set():
                with lock:
                    counts_seen.append(len(msg.humans))
                    if len(msg.humans) != expected:
                        for human in fused_from_msg(msg):
                            wrong_units[",".join(sorted(
                                {d.sensor for d in (human.kept, *human.merged)}))] += 1

        rospy.Subscriber("/where", WhereArray, on_where, queue_size=100)
        self.wait_for_units(lock)
        judging.set()
        time.sleep(rospy.get_param("~duration", 8.0))
        judging.clear()
        with lock:
            got = list(counts_seen)
        self.assertGreater(len(got), 30, "hardly any /where messages")
        right = sum(c == expected for c in got) / len(got)
        histogram = {c: got.count(c) for c in sorted(set(got))}
        print(f"oni_psn_check: {len(got)} /where messages, {right:.1%} with the {expected} "
              f"people of the recording; counts {histogram}")
        self.assertGreaterEqual(right, rospy.get_param("~min_fraction", 0.95),
                                f"counts {histogram}, expected {expected}; in the wrong "
                                f"messages, humans by the units fused in them: "
                                f"{dict(wrong_units)}")

    def wait_for_units(self, lock):
        """Until every unit of /psn has published ~warmup_frames detector frames."""
        layout = layout_from_param(rospy.get_param("/psn", None), "/psn")
        frames = {sid: 0 for sid in layout.sensor_ids}

        def on_detector(_msg, sid):
            with lock:
                frames[sid] += 1

        subs = [rospy.Subscriber(f"/{sid}/detector", DetectionArray, on_detector, sid,
                                 queue_size=50) for sid in frames]
        warm = int(rospy.get_param("~warmup_frames", 150))
        timeout = float(rospy.get_param("~ready_timeout", 60.0))
        deadline = time.monotonic() + timeout
        try:
            while True:
                with lock:
                    slow = {sid: n for sid, n in frames.items() if n < warm}
                if not slow:
                    return
                self.assertLess(time.monotonic(), deadline,
                                f"units below {warm} detector frames after {timeout} s: {slow}")
                time.sleep(0.1)
        finally:
            for sub in subs:
                sub.unregister()


if __name__ == "__main__":
    rospy.init_node("oni_psn_check")
    rostest.rosrun("where_pkg", "oni_psn_check", OniPsn, sys.argv)
