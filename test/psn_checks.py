#!/usr/bin/env python3
"""rostest node for a running psn.launch: /where content against the simulated truth, /where's
rate against the units', and what happens when a unit dies (``_check:=content``,
``_check:=rate`` or ``_check:=fault``).

Truth count of a /where message: the simulated people (/sim/people) that at least one unit
reported in the frame the /where names for it, else its latest (where_pkg.ros.common.TruthWatcher).
"""
import sys
import threading
import time
import unittest

import numpy as np
import rosnode
import rospy
import rostest
from diagnostic_msgs.msg import DiagnosticArray

from where_pkg.layout import layout_from_dict
from where_pkg.msg import WhereArray
from where_pkg.ros.common import TruthWatcher
from where_pkg.sim.single import load_named_scenario

MATCH_M = 0.6
LOOKED_AT_S = 20.0   # about this long, rounded to whole scenario loops
RATE_WINDOW_S = 5.0  # s over which /where's and the units' rates are compared


class PsnChecks(unittest.TestCase):
    def setUp(self):
        self.layout = layout_from_dict(rospy.get_param("/psn"))
        self.lock = threading.Lock()
        self.where = []         # (received time, WhereArray, truth count)
        self.unit_levels = []   # (time, {unit: level})
        self.unit_values = {}   # unit: its last /diagnostics values
        self.fusion_values = {}  # the fusion's last /diagnostics values
        self.unit_frames = []   # (received time, unit) of every unit frame
        self.truth = TruthWatcher(self.layout, MATCH_M, on_unit=self.on_unit)
        rospy.Subscriber("/where", WhereArray, self.on_where, queue_size=200)
        rospy.Subscriber("/diagnostics", DiagnosticArray, self.on_diagnostics)

    def on_where(self, msg):
        truth = self.truth.truth_count(msg)
        with self.lock:
            self.where.append((time.monotonic(), msg, truth))

    def on_unit(self, msg, sid):
        with self.lock:
            self.unit_frames.append((time.monotonic(), sid))

    def on_diagnostics(self, msg):
        levels = {s.hardware_id: s.level for s in msg.status if s.name.startswith(
            "where_fusion: unit")}
        with self.lock:
            self.unit_levels.append((time.monotonic(), levels))
            for status in msg.status:
                if status.name.startswith("where_fusion: unit"):
                    self.unit_values[status.hardware_id] = {v.key: v.value
                                                            for v in status.values}
                elif status.name == "where_fusion: fusion":
                    self.fusion_values = {v.key: v.value for v in status.values}

    def wait_for_where(self, seconds=20.0):
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline and len(self.where) < 60:
            time.sleep(0.2)
        self.assertGreaterEqual(len(self.where), 60, "no /where after start-up")

    def test_check(self):
        getattr(self, f"check_{rospy.get_param('~check')}")()

    def check_content(self):
        # The world loops its scenario: a window of whole loops holds each close crossing
        # as often whatever the phase the window starts at, so the share does not depend on it.
        loop_s = load_named_scenario(rospy.get_param("/sim/scenario")).duration
        window_s = loop_s * max(1, round(LOOKED_AT_S / loop_s))
        self.wait_for_where()
        with self.lock:
            self.where.clear()
        time.sleep(window_s)
        with self.lock:
            rows = [(m, t) for _, m, t in self.where if t is not None]
        self.assertGreater(len(rows), 20 * window_s, f"too few /where messages in {window_s} s")
        agree = np.mean([len(m.humans) == t for m, t in rows])
        print(f"where_content: {len(rows)} /where messages in {window_s:.0f} s, count right in "
              f"{agree:.1%}", file=sys.stderr)
        self.assertGreaterEqual(agree, 0.95, f"count right in {agree:.1%} of messages")
        humans = [h for m, _ in rows for h in m.humans]
        self.assertTrue(all(h.human.name and h.human.sensor for h in humans))
        self.assertTrue(all(h.human.roi.width > 0 and h.human.roi.height > 0 for h in humans))
        merged = [d for h in humans for d in h.merged]
        self.assertGreater(len(merged), 0, "no removed detection was listed")
        self.assertTrue(all(d.name and d.sensor and d.roi.width > 0 for d in merged))
        self.assertTrue(all(d.sensor != h.human.sensor for h in humans for d in h.merged))
        # What where learnt of each unit is on /diagnostics, from pairs it saw.
        with self.lock:
            values = dict(self.unit_values)
        self.assertEqual(sorted(values), self.layout.sensor_ids)
        for unit, value in values.items():
            self.assertGreater(int(value.get("learnt_pairs", "0")), 0, f"{unit}: {value}")
            self.assertLess(float(value["learnt_sigma_along_m"]), 1.0, f"{unit}: {value}")
        # The global names revised so far (a count, from the tracker's look-ahead).
        with self.lock:
            fusion = dict(self.fusion_values)
        self.assertGreaterEqual(int(fusion.get("name_revisions", "-1")), 0, fusion)
        # The fused positions' error the tracker learnt: at least its configured 5 cm.
        self.assertGreaterEqual(float(fusion.get("tracking_noise_m", "-1")), 0.05, fusion)

    def check_rate(self):
        """/where comes once per set of new frames: at the units' rate (between 80 % of the
        slowest unit's and 110 % of the fastest's), its stamps strictly increasing."""
        self.wait_for_where()
        with self.lock:
            self.where.clear()
            self.unit_frames.clear()
        time.sleep(RATE_WINDOW_S)
        with self.lock:
            stamps = [m.header.stamp.to_sec() for _, m, _ in self.where]
            units = [sid for _, sid in self.unit_frames]
        unit_hz = {sid: units.count(sid) / RATE_WINDOW_S for sid in self.layout.sensor_ids}
        where_hz = len(stamps) / RATE_WINDOW_S
        print(f"where_rate: /where {where_hz:.1f} Hz, units {unit_hz}", file=sys.stderr)
        self.assertTrue(all(b > a for a, b in zip(stamps, stamps[1:])),
                        "a /where stamp repeated or went back")
        self.assertGreaterEqual(where_hz, 0.8 * min(unit_hz.values()), (where_hz, unit_hz))
        self.assertLessEqual(where_hz, 1.1 * max(unit_hz.values()), (where_hz, unit_hz))

    def check_fault(self):
        self.wait_for_where()
        victim = self.layout.sensor_ids[1]
        killed = time.monotonic()
        rosnode.kill_nodes([f"/{victim}/where_unit"])

        def levels_since_kill():
            with self.lock:
                return [(t - killed, lv.get(victim)) for t, lv in self.unit_levels
                        if t > killed]

        def back_after_stale():
            levels = levels_since_kill()
            stale = [t for t, level in levels if level == 1]
            return bool(stale) and any(level == 0 and t > stale[0] for t, level in levels)

        # Until the respawned unit is used again (its restart takes seconds; a loaded
        # machine, more), or 60 s.
        deadline = time.monotonic() + 60.0
        while not back_after_stale() and time.monotonic() < deadline:
            time.sleep(0.2)
        with self.lock:
            where_after = [t for t, _, _ in self.where if t > killed]
        levels = levels_since_kill()
        # /where keeps coming while the unit is gone (the others still publish).
        gaps = np.diff([killed] + where_after)
        self.assertLess(gaps.max(), 0.5, f"/where stopped for {gaps.max():.2f} s")
        stale = [t for t, level in levels if level == 1]   # WARN: stale
        self.assertTrue(stale, f"{victim} never reported stale: {levels}")
        back = [t for t, level in levels if level == 0 and t > stale[0]]
        self.assertTrue(back, f"{victim} not used again after its restart: {levels}")


if __name__ == "__main__":
    rospy.init_node("psn_checks")
    rostest.rosrun("where_pkg", "psn_checks", PsnChecks, sys.argv)
