#!/usr/bin/env python3
"""rostest node: the units' detections are of people in their view, with stable names.

Listens to /sim/people and every unit's ``/<id>/detector`` for ``~duration`` seconds, then
checks each detection against the world frame it was observed in (same stamp), mapped to
psn through the unit's true pose (drawn from the scenario seed as the units draw it).
"""
from __future__ import annotations

import collections
import sys
import threading
import unittest

import numpy as np
import rospy
import rostest

from where_pkg.msg import DetectionArray
from where_pkg.ros.convert import detections_from_msg
from where_pkg.ros.common import layout_from_param
from where_pkg.sim.single import JUMP_M, load_named_scenario, people_from_detections
from where_pkg.sim.single import true_geometries

#: A detection is of a person if the floor distance is below this (noise, surface bias and
#: a body cut by the image border move it by at most ~0.3 m), metres.
MATCH_M = 0.5
#: "In view" allows the body radius and noise outside the frustum, metres.
VIEW_MARGIN_M = 0.35
UNIT_RATE = 30.0
#: A detection whose two nearest people are this close in distance is not attributed, m.
AMBIGUOUS_M = 0.2
#: Two torsos closer than this are bodies in contact (walkers keep 0.45 m apart), metres ...
CONTACT_M = 0.4
#: ... and a name swap up to this long after a contact is excused, seconds.
CONTACT_WINDOW_S = 1.0


class UnitsContent(unittest.TestCase):
    """What where_units' units publish while where_sim_world runs paper_walk."""

    @classmethod
    def setUpClass(cls):
        rospy.init_node("units_content_check")
        cls.scenario = load_named_scenario(rospy.get_param("~scenario"))
        cls.layout = layout_from_param(rospy.get_param("/psn", None), "/psn")
        cls.truth = true_geometries(cls.scenario, cls.layout)
        lock = threading.Lock()
        cls.people: dict[int, tuple[list[str], np.ndarray]] = {}
        cls.frames: dict[str, list[DetectionArray]] = collections.defaultdict(list)

        def on_people(msg):
            ids, torso, _ = people_from_detections(detections_from_msg(msg))
            with lock:
                cls.people[msg.header.stamp.to_nsec()] = (ids, torso)

        def on_detector(msg, sid):
            with lock:
                cls.frames[sid].append(msg)

        subs = [rospy.Subscriber("/sim/people", DetectionArray, on_people, queue_size=50)]
        subs += [rospy.Subscriber(f"/{sid}/detector", DetectionArray, on_detector, sid,
                                  queue_size=50) for sid in cls.layout.sensor_ids]
        # The window opens once the world and every unit are up (units start one after
        # another, and on a loaded machine the last may be seconds behind the first): it
        # measures what each unit publishes, not how long it took to start.
        deadline = rospy.Time.now() + rospy.Duration(60.0)

        def all_up():
            with lock:
                return bool(cls.people) and all(cls.frames.get(sid)
                                                for sid in cls.layout.sensor_ids)
        while not all_up() and rospy.Time.now() < deadline and not rospy.is_shutdown():
            rospy.sleep(0.1)
        with lock:
            cls.frames.clear()
        rospy.sleep(float(rospy.get_param("~duration", 5.0)))
        for sub in subs:
            sub.unregister()
        with lock:
            cls.people = dict(cls.people)
            cls.frames = {k: list(v) for k, v in cls.frames.items()}

    def observed(self, sid):
        """(stamp ns, detections, ids, torso) for the unit's frames whose world frame we saw."""
        out = []
        for msg in self.frames.get(sid, []):
            stamp = msg.header.stamp.to_nsec()
            if stamp in self.people:
                ids, torso = self.people[stamp]
                out.append((stamp, detections_from_msg(msg), ids, torso))
        return out

    def loop_stamps(self):
        """Stamps of world frames where someone jumped (the scenario restarted)."""
        stamps = sorted(self.people)
        out = []
        for a, b in zip(stamps, stamps[1:]):
            (ids_a, ta), (ids_b, tb) = self.people[a], self.people[b]
            if ids_a == ids_b and len(ta) and np.max(np.hypot(*(tb - ta)[:, :2].T)) > JUMP_M:
                out.append(b)
        return out

    def test_every_unit_publishes_its_frames(self):
        self.assertGreater(len(self.people), 60, "too few /sim/people frames")
        for sid in self.layout.sensor_ids:
            frames = self.frames.get(sid, [])
            self.assertGreater(len(frames), 60, f"{sid}: too few detector messages")
            for msg in frames:
                self.assertEqual(msg.sensor, sid)
                self.assertEqual(msg.header.frame_id, f"{sid}_optical_frame")
            # Stamps are capture times of world frames (a few of the first predate us).
            known = sum(msg.header.stamp.to_nsec() in self.people for msg in frames)
            self.assertGreater(known, 0.9 * len(frames), f"{sid}: stamps not world frames")

    def test_detections_are_of_people_in_view(self):
        checked = 0
        for sid in self.layout.sensor_ids:
            geo = self.truth[sid]
            for stamp, dets, ids, torso in self.observed(sid):
                in_view = geo.in_view(torso, VIEW_MARGIN_M, vertical=False)
                for det in dets:
                    where = geo.to_psn(np.asarray(det.position))
                    dist = np.hypot(*(torso[:, :2] - where[:2]).T)
                    nearest = int(np.argmin(dist))
                    self.assertLess(dist[nearest], MATCH_M,
                                    f"{sid} {det.name} at {where} is nobody (stamp {stamp})")
                    self.assertTrue(in_view[nearest],
                                    f"{sid} {det.name}: {ids[nearest]} is not in its view")
                    checked += 1
        self.assertGreater(checked, 100, "too few detections to check")

    def test_names_are_stable(self):
        """Within one loop of the world a name stays one person's, and a person keeps their
        name unless unseen for longer than ``~track_gap_s``: at most ``~max_name_changes``
        exceptions per unit in the window (0: the light model, whose names follow the truth;
        the depth units' tracker is judged by the seeded crossing tests of
        test_depth_detector.py, here it gets one: a person re-found after a partial view at
        the image border may come back under a new name).

        Excused: a swap between two people whose bodies touched (torsos closer than
        ``CONTACT_M``) within ``CONTACT_WINDOW_S`` before it. Simulated people may walk
        into each other (a scripted path ignores walkers); no unit can tell who is who
        after two bodies have been one.
        """
        gap_s = float(rospy.get_param("~track_gap_s",
                                      self.scenario.observation.track_gap / UNIT_RATE))
        allowed = int(rospy.get_param("~max_name_changes", 0))
        loops = self.loop_stamps()
        for sid in self.layout.sensor_ids:
            geo = self.truth[sid]
            segments: list[list[tuple[int, str, str]]] = [[]]   # (stamp, name, person)
            previous_stamp = None
            judged = 0
            for stamp, dets, ids, torso in self.observed(sid):
                if previous_stamp is not None and any(previous_stamp < s <= stamp
                                                      for s in loops):
                    # The world restarted: everyone jumped back to their start. A depth
                    # unit sees people vanish and others appear where they stood and may
                    # carry a name across; names are judged within one loop.
                    segments.append([])
                previous_stamp = stamp
                for det in dets:
                    where = geo.to_psn(np.asarray(det.position))
                    dist = np.hypot(*(torso[:, :2] - where[:2]).T)
                    order = np.argsort(dist)
                    if len(order) > 1 and dist[order[1]] - dist[order[0]] < AMBIGUOUS_M:
                        continue   # two people about as near: whose it is is unclear
                    segments[-1].append((stamp, det.name, ids[int(order[0])]))
                    judged += 1
            self.assertGreater(judged, 30, f"{sid}: too few detections to judge names")
            problems = [p for seg in segments for p in self.name_problems(seg, gap_s)]
            self.assertLessEqual(len(problems), allowed, f"{sid}: {len(problems)} name "
                                 f"changes in {judged} detections: {problems}")

    def touched(self, person, others, since, until):
        """Whether ``person`` was within CONTACT_M of one of ``others`` (None: anyone) in a
        world frame stamped in [since, until] (ns)."""
        for stamp, (ids, torso) in self.people.items():
            if since <= stamp <= until and person in ids:
                me = torso[ids.index(person), :2]
                for pid, point in zip(ids, torso):
                    if pid != person and (others is None or pid in others) \
                            and np.hypot(*(point[:2] - me)) < CONTACT_M:
                        return True
        return False

    def name_problems(self, segment, gap_s):
        """Name changes in one loop's (stamp, name, person) detections: a name passing from
        one person to another, or a person renamed after less than ``gap_s`` unseen; those
        after bodies touched are excused."""
        window = int(CONTACT_WINDOW_S * 1e9)
        problems, owner, last = [], {}, {}
        for stamp, name, person in segment:
            before = owner.get(name)
            if before and before[0] != person and not self.touched(
                    person, {before[0]}, before[1] - window, stamp):
                problems.append(f"name {name} passed from {before[0]} to {person}")
            owner[name] = (person, stamp)
            previous = last.get(person)
            if previous and previous[0] != name and (stamp - previous[1]) * 1e-9 <= gap_s \
                    and not self.touched(person, None, previous[1] - window, stamp):
                problems.append(f"{person} renamed {previous[0]} -> {name} after only "
                                f"{(stamp - previous[1]) * 1e-9:.2f} s unseen")
            last[person] = (name, stamp)
        return problems


if __name__ == "__main__":
    rostest.rosrun("where_pkg", "units_content", UnitsContent, sys.argv)
