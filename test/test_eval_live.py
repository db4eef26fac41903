"""Live evaluation: the truth of /where messages from hand-made series, bags written here
(no master), and a real psn.launch run recorded with rosbag and scored."""
import argparse
import csv
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import time

import genpy.dynamic
import numpy as np
import pytest
import rosbag
import rospy

from where_pkg.detections import Detection, FusedHuman
from where_pkg.evaluation.live_truth import (SKIP_NO_PEOPLE, SKIP_WARMUP, UnitFrame,
                                             match_people, split_at_jumps, truth_frames)
from where_pkg.evaluation.metrics import METRICS
from where_pkg.live.admission import optical_frame
from where_pkg.msg import DetectionArray, WhereArray
from where_pkg.ros.convert import (detections_to_msg, fused_from_msg, human_to_msg,
                                   truth_people_from_msg, where_to_msg)
from where_pkg.ros.eval_live import bag_command, read_bag, score_pairs
from where_pkg.sim.body import JOINT_NAMES
from where_pkg.records import TruthPerson

from conftest import CONFIG, ROOT

PAPER = os.path.join(CONFIG, "paper.yaml")
PERIOD = 1.0 / 30.0
#: What the rostests require of the light simulator (test/psn_checks.py, check_content).
EXACT_COUNT_LIGHT_SIM = 0.95


def person(pid, x, y):
    return TruthPerson(pid, (x, y, 0.0), (x, y, 1.0))


def seen(layout, sensor, name, x, y, z=1.0):
    """A detection of ``sensor`` at psn (x, y, z), in its optical frame."""
    optical = layout.geometry(sensor).to_optical(np.array([x, y, z]))
    return Detection(sensor, name, tuple(float(v) for v in optical), (100.0, 50.0, 60.0, 200.0))


# -- truth of hand-made series (no ROS) -------------------------------------------------------
def test_the_frames_a_where_names_are_its_truth_however_late_the_recorder_got_them(paper_layout):
    # h2 walks into id2's view in its frame of 1.0 s. The fusion fused that frame and says so;
    # a loaded recorder got the frame 20 ms after the /where.
    before, now = 1.0 - PERIOD, 1.0
    crowd = (person("h1", 2.5, 1.5), person("h2", 2.5, -1.5))
    people = {before: crowd, now: crowd}
    units = {"id2": [UnitFrame(0.0, [], 0.002),              # heard from since (no warm-up)
                     UnitFrame(before, [seen(paper_layout, "id2", "p01", 2.5, 1.5)],
                               before + 0.002),
                     UnitFrame(now, [seen(paper_layout, "id2", "p01", 2.5, 1.5),
                                     seen(paper_layout, "id2", "p02", 2.5, -1.5)], now + 0.02)]}

    def seen_by(where_frames):
        (frame,), _ = truth_frames([now], people, units, paper_layout, max_age=0.5,
                                   period=PERIOD, where_received=[now + 0.005],
                                   where_frames=where_frames)
        return {p.id: p.seen_by for p in frame.people}

    assert seen_by([{"id2": now}]) == {"h1": ("id2",), "h2": ("id2",)}
    # Not said: by receive time, the frame before (h2 not in view yet).
    assert seen_by(None) == seen_by([None]) == {"h1": ("id2",), "h2": ()}
    # A unit the /where did not fuse reports nobody in it; a frame the recorder never got is
    # looked up by receive time.
    assert seen_by([{"id1": now}]) == {"h1": (), "h2": ()}
    assert seen_by([{"id2": now + 5 * PERIOD}]) == {"h1": ("id2",), "h2": ()}
    with pytest.raises(ValueError, match="where_frames: 2 entries for 1 /where stamps"):
        seen_by([None, None])


def test_seen_by_and_sources(paper_layout):
    people = {1.0: (person("h1", 2.5, 1.5), person("h2", 2.5, -1.5), person("h3", 4.0, 0.0))}
    units = {"id1": [(0.5, []), (1.0, [seen(paper_layout, "id1", "p01", 2.55, 1.45)])],
             "id2": [(1.0, [seen(paper_layout, "id2", "p01", 2.5, 1.4),
                            seen(paper_layout, "id2", "p02", 2.45, -1.5),
                            seen(paper_layout, "id2", "p03", 1.0, -2.4)])]}   # nobody there
    (frame,), skipped = truth_frames([1.0], people, units, paper_layout, max_age=0.5,
                                     period=PERIOD, where_received=[1.4])
    assert not skipped and frame.stamp == 1.0
    assert {p.id: p.seen_by for p in frame.people} == {"h1": ("id1", "id2"), "h2": ("id2",),
                                                       "h3": ()}
    assert frame.sources == {("id1", "p01"): "h1", ("id2", "p01"): "h1", ("id2", "p02"): "h2",
                             ("id2", "p03"): None}


def test_matching_is_one_to_one(paper_layout):
    geo = paper_layout.geometry("id1")
    near = (person("h1", 2.0, 1.5), person("h2", 2.5, 1.5))
    # Both detections are nearest h1; one to one, the second is h2's (0.4 m away).
    dets = [seen(paper_layout, "id1", "p01", 2.0, 1.5),
            seen(paper_layout, "id1", "p02", 2.1, 1.5)]
    assert match_people(dets, near, geo) == ["h1", "h2"]
    # A split of one person: the second detection reports nobody, not h1 again.
    alone = (person("h1", 2.0, 1.5),)
    assert match_people(dets, alone, geo) == ["h1", None]
    assert match_people(dets, alone, geo, match_m=0.05) == ["h1", None]
    assert match_people([], alone, geo) == [] and match_people(dets, (), geo) == [None, None]


def test_people_at_the_nearest_world_stamp_within_half_a_period(paper_layout):
    people = {1.0: (person("h1", 2.5, 1.5),), 1.0 + PERIOD: (person("h1", 2.6, 1.5),)}
    units = {"id1": [(0.5, [seen(paper_layout, "id1", "p01", 2.5, 1.5)]),
                     (1.0, [seen(paper_layout, "id1", "p01", 2.5, 1.5)])]}
    stamps = [1.01, 1.0 + PERIOD - 0.01, 1.0 + 2.2 * PERIOD]
    frames, skipped = truth_frames(stamps, people, units, paper_layout, max_age=0.5)
    assert [f.people[0].floor[0] if f else None for f in frames] == [2.5, 2.6, None]
    assert skipped == {SKIP_NO_PEOPLE: 1}


def test_a_units_frame_is_judged_where_people_were_at_its_stamp(paper_layout):
    # h1 walks 0.8 m between id1's frame and the /where (stamped by id2's newer frame).
    people = {1.0: (person("h1", 2.0, 1.5),), 1.1: (person("h1", 2.8, 1.5),)}
    units = {"id1": [(0.5, []), (1.0, [seen(paper_layout, "id1", "p01", 2.0, 1.5)])],
             "id2": [(0.5, []), (1.1, [])]}
    (frame,), _ = truth_frames([1.1], people, units, paper_layout, period=0.1)
    assert frame.people[0].seen_by == ("id1",) and frame.people[0].floor[0] == 2.8


def test_the_frame_the_fusion_held_counts_not_later_news(paper_layout):
    people = {t: (person("h1", 2.5, 1.5),) for t in (1.0, 1.0 + PERIOD, 1.0 + 2 * PERIOD)}
    later = 1.0 + PERIOD
    units = {"id1": [UnitFrame(0.4, [], 0.4),
                     UnitFrame(1.0, [], 1.0),
                     UnitFrame(later, [seen(paper_layout, "id1", "p01", 2.5, 1.5)], later)]}
    # A /where stamped `later` but received before id1's frame of `later` came: id1's frame
    # of 1.0 (nobody) was the fusion's. Without receive times, the stamp alone decides.
    (before,), _ = truth_frames([later], people, units, paper_layout,
                                where_received=[later - 0.001])
    (after,), _ = truth_frames([later], people, units, paper_layout, where_received=[later])
    (by_stamp,), _ = truth_frames([later], people, units, paper_layout)
    assert before.people[0].seen_by == () and after.people[0].seen_by == ("id1",)
    assert by_stamp.people[0].seen_by == ("id1",)
    # A frame stamped after the /where is never in it, whenever it came.
    (early,), _ = truth_frames([1.0], people, units, paper_layout, where_received=[5.0],
                               max_age=4.0)
    assert early.people[0].seen_by == ()


def test_stale_units_report_nobody_and_warm_up_is_skipped(paper_layout):
    people = {t / 10: (person("h1", 2.5, 1.5),) for t in range(0, 40)}
    dets = [seen(paper_layout, "id1", "p01", 2.5, 1.5)]
    units = {"id1": [(0.0, dets), (1.0, dets)], "id2": [(t / 10, []) for t in range(40)]}
    frames, skipped = truth_frames([0.2, 1.2, 1.6, 2.0], people, units, paper_layout,
                                   max_age=0.5)
    assert frames[0] is None and skipped == {SKIP_WARMUP: 1}
    assert [f.people[0].seen_by for f in frames[1:]] == [("id1",), (), ()]
    assert frames[3].sources == {}


def test_unknown_unit_names_the_layout(paper_layout):
    with pytest.raises(ValueError, match=r"\['id9'\].*paper.yaml"):
        truth_frames([1.0], {1.0: ()}, {"id9": [(1.0, [])]}, paper_layout)


# -- message conversions ----------------------------------------------------------------------
def test_fused_from_where_keeps_position_name_and_provenance():
    kept = Detection("id1", "p03", (0.2, -0.5, 2.7), (120.0, 40.0, 60.0, 200.0), 0.75)
    other = Detection("id3", "p01", (0.0, 0.1, 2.0), (10.0, 20.0, 30.0, 90.0))
    msg = where_to_msg([FusedHuman(kept, (2.0, 1.0, 1.1), (other,), name="w02",
                                   velocity=(0.5, 0.0, 0.0))], rospy.Time(3), "where")
    (human,) = fused_from_msg(msg)
    assert human.position == (2.0, 1.0, 1.1) and human.name == "w02"
    assert human.velocity == (0.5, 0.0, 0.0)
    assert (human.kept.sensor, human.kept.name) == ("id1", "p03")
    assert human.merged == (other,)


def world_msg(stamp, people):
    """A /sim/people message as where_sim_world publishes it (floor point, all joints)."""
    humans = []
    for pid, x, y in people:
        joints = tuple((x, y, 0.1 * (k + 1)) for k in range(len(JOINT_NAMES)))
        named = dict(zip(JOINT_NAMES, joints))
        named["head"], named["torso"] = (x, y, 1.75), (x, y, 1.2)
        humans.append(Detection("sim", pid, (x, y, 0.0), (0.0, 0.0, 0.0, 0.0), 1.0,
                                tuple(named[n] for n in JOINT_NAMES), JOINT_NAMES))
    return detections_to_msg("sim", "psn", rospy.Time.from_sec(stamp), humans)


def test_truth_people_from_the_world_message():
    (h1,) = truth_people_from_msg(world_msg(1.0, [("h01", 2.0, 1.0)]))
    assert h1 == TruthPerson("h01", (2.0, 1.0, 0.0), (2.0, 1.0, 1.2))


# -- bags written here (no master) ------------------------------------------------------------
def write_run_bag(path, layout, seconds=1.0, where_topic="/where", people_topic="/sim/people",
                  units=("id1", "id2"), fused_count=None, where_type=None):
    """A run of two people standing, both units seeing h01 and id2 seeing h02 too, and a
    /where after each world frame with ``fused_count`` people (default: the right 2), naming
    the frames it fused; ``where_type``: a WhereArray class of another definition to write
    it as (its header, humans and method)."""
    spots = [("h01", 2.5, 0.0), ("h02", 2.5, -1.5)]
    with rosbag.Bag(path, "w") as bag:
        for k in range(int(seconds * 30)):
            stamp = 10.0 + k * PERIOD
            t = rospy.Time.from_sec(stamp)
            bag.write(people_topic, world_msg(stamp, spots), t)
            seen_now = {"id1": [seen(layout, "id1", "p01", 2.5, 0.0)],
                        "id2": [seen(layout, "id2", "p07", 2.5, 0.05),
                                seen(layout, "id2", "p08", 2.5, -1.5)]}
            for sid in units:
                bag.write(f"/{sid}/detector", detections_to_msg(sid, optical_frame(sid), t,
                                                                seen_now[sid]),
                          rospy.Time.from_sec(stamp + 0.002))
            fused = [FusedHuman(seen_now["id2"][0], (2.5, 0.02, 1.0), (seen_now["id1"][0],),
                                name="w01", track=1),
                     FusedHuman(seen_now["id2"][1], (2.5, -1.5, 1.0), name="w02", track=2)]
            where = where_to_msg(fused[:fused_count], t, "where",
                                 fused_frames={sid: stamp for sid in units})
            if where_type is not None:
                where = where_type(header=where.header, humans=where.humans,
                                   method=where.method)
            bag.write(where_topic, where, rospy.Time.from_sec(stamp + 0.004))


def test_read_bag_pairs_each_where_with_its_truth(paper_layout, tmp_path, capsys):
    path = str(tmp_path / "run.bag")
    write_run_bag(path, paper_layout)
    pairs = read_bag(path, PAPER)
    assert len(pairs) == 30 - 15 and "15 skipped (warm-up)" in capsys.readouterr().err
    fused, truth = pairs[0]
    assert [(h.name, h.track) for h in fused] == [("w01", 1), ("w02", 2)]
    assert {p.id: p.seen_by for p in truth.people} == {"h01": ("id1", "id2"), "h02": ("id2",)}
    assert truth.sources == {("id1", "p01"): "h01", ("id2", "p07"): "h01",
                             ("id2", "p08"): "h02"}
    result = score_pairs(pairs).to_dict()
    assert result["count_exact_rate"] == 1.0 and result["false_merges"] == 0
    assert result["idf1"] == 1.0 and result["switches"] == 0


def test_a_bag_recorded_before_where_named_its_frames_is_scored_by_receive_times(
        paper_layout, tmp_path, capsys):
    # WhereArray as it was before units, unit_stamps and FusedHuman's track, as such a bag
    # stores it.
    old_text = re.sub(r"^(string\[\] units|time\[\] unit_stamps|uint32 track) .*\n", "",
                      WhereArray._full_text, flags=re.M)
    old_where = genpy.dynamic.generate_dynamic(WhereArray._type, old_text)[WhereArray._type]
    assert "units" not in old_where.__slots__ and old_where._md5sum != WhereArray._md5sum
    path = str(tmp_path / "old.bag")
    write_run_bag(path, paper_layout, where_type=old_where)
    pairs = read_bag(path, PAPER)
    assert len(pairs) == 30 - 15 and "15 skipped (warm-up)" in capsys.readouterr().err
    seen_by = {p.id: p.seen_by for p in pairs[0][1].people}
    assert seen_by == {"h01": ("id1", "id2"), "h02": ("id2",)}
    assert [(h.name, h.track) for h in pairs[0][0]] == [("w01", 0), ("w02", 0)]
    assert score_pairs(pairs).to_dict()["count_exact_rate"] == 1.0


def test_bag_command_prints_the_table_and_writes_the_csv(paper_layout, tmp_path, capsys):
    path = str(tmp_path / "short.bag")
    write_run_bag(path, paper_layout, fused_count=1)      # h02 is missed every frame
    args = argparse.Namespace(bag=path, layout=PAPER, gate=0.5, seconds=None,
                              out=str(tmp_path / "out"))
    assert bag_command(args) == 0
    table = capsys.readouterr().out.splitlines()
    assert len(table) == 3 and all(head in table[0] for _, head in METRICS)
    assert table[2].startswith("| short.bag | 15 | 0.000 | 1.000 | 0.500 |")
    with open(tmp_path / "out" / "bag_short.csv", newline="") as handle:
        (row,) = csv.DictReader(handle)
    assert float(row["recall"]) == 0.5 and int(row["misses"]) == 15


@pytest.mark.parametrize("make, match", [
    (lambda p, lay: None, r"gone\.bag: no such bag file"),
    (lambda p, lay: open(p, "w").write("not a bag\n"), r"gone\.bag: not a readable rosbag"),
    (lambda p, lay: write_run_bag(p, lay, where_topic="/where2"), r"gone\.bag: no /where "),
    (lambda p, lay: write_run_bag(p, lay, people_topic="/people"),
     r"gone\.bag: no /sim/people "),
    (lambda p, lay: write_run_bag(p, lay, units=()), r"gone\.bag: no unit topic"),
])
def test_bad_bags_name_the_file_and_topic(paper_layout, tmp_path, make, match):
    path = str(tmp_path / "gone.bag")
    make(path, paper_layout)
    with pytest.raises(ValueError, match=match):
        read_bag(path, PAPER)


@pytest.mark.parametrize("topic, msg, match", [
    ("/id9/detector", DetectionArray(sensor="id9"),
     r"'/id9/detector'\] in the bag, but the layout .*paper.yaml has no sensor \['id9'\]"),
    ("/id2/detector", WhereArray(), "/id2/detector is where_pkg/WhereArray, expected"),
    ("/where", DetectionArray(), "/where is where_pkg/DetectionArray, expected"),
])
def test_bag_of_another_layout_or_type_is_refused(paper_layout, tmp_path, topic, msg, match):
    path = str(tmp_path / "run.bag")
    write_run_bag(path, paper_layout, seconds=0.2, where_topic="/where" + "x" * (
        topic == "/where"))
    with rosbag.Bag(path, "a") as bag:
        bag.write(topic, msg, rospy.Time(11))
    with pytest.raises(ValueError, match=match):
        read_bag(path, PAPER)


def test_a_bag_needs_its_layout(paper_layout, tmp_path):
    path = str(tmp_path / "run.bag")
    write_run_bag(path, paper_layout, seconds=0.2)
    with pytest.raises(ValueError, match=r"run\.bag: no layout given.*parameter server"):
        read_bag(path)
    with pytest.raises(ValueError, match="nowhere.yaml"):
        read_bag(path, "nowhere.yaml")


def test_bad_where_message_names_the_bag_topic_and_stamp(paper_layout, tmp_path):
    path = str(tmp_path / "run.bag")
    write_run_bag(path, paper_layout, seconds=0.2)
    with rosbag.Bag(path, "a") as bag:
        bad = DetectionArray(sensor="sim", humans=[human_to_msg(seen(paper_layout, "id1",
                                                                     "h09", 1, 1))])
        bad.header.stamp = rospy.Time(12)
        bag.write("/sim/people", bad, rospy.Time(12))
    with pytest.raises(ValueError, match=r"run\.bag: /sim/people message stamped 12\.0+: "
                                         r"person 'h09'"):
        read_bag(path, PAPER)


# -- a real run: psn.launch recorded by rosbag, and scored live ------------------------------
ROS = shutil.which("roslaunch") is not None and shutil.which("rosbag") is not None


def stop(process, timeout=20.0):
    """SIGINT to the process group (rosbag closes its bag, roslaunch its nodes), then kill."""
    if process.poll() is None:
        os.killpg(process.pid, signal.SIGINT)
        try:
            process.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait()


def wait_for_publishers(env, topics, seconds=30.0):
    import rosgraph

    master = rosgraph.Master("/test_eval_live", master_uri=env["ROS_MASTER_URI"])
    deadline = time.monotonic() + seconds
    while True:
        published = {topic for topic, _ in master.getPublishedTopics("")}
        if set(topics) <= published:
            return
        assert time.monotonic() < deadline, f"not published: {set(topics) - published}"
        time.sleep(0.3)


LIVE_SCRIPT = """
import argparse, sys
from where_pkg.ros.eval_live import live_command
sys.exit(live_command(argparse.Namespace(seconds=float(sys.argv[1]), layout=None, gate=0.5,
                                         out=sys.argv[2], bag=None)))
"""


@pytest.mark.skipif(not ROS, reason="ROS not installed")
def test_psn_launch_run_scored_from_a_bag_and_live(master, paper_layout, tmp_path):
    topics = ["/where", "/sim/people"] + [f"/{s}/detector" for s in paper_layout.sensor_ids]
    bag = str(tmp_path / "run.bag")
    launch = subprocess.Popen(
        ["roslaunch", "where_pkg", "psn.launch", "sim_mode:=detections",
         f"scenario:={os.path.join(CONFIG, 'scenarios', 'paper_walk.yaml')}"], env=master,
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    record = live = None
    try:
        wait_for_publishers(master, topics)
        record = subprocess.Popen(["rosbag", "record", "-O", bag, *topics], env=master,
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                  start_new_session=True)
        live = subprocess.run([sys.executable, "-c", LIVE_SCRIPT, "9", str(tmp_path / "live")],
                              env=master, cwd=ROOT, capture_output=True, text=True,
                              timeout=60)
        time.sleep(1.0)
    finally:
        for process in (record, launch):
            if process is not None:
                stop(process)
    # Live: the table on stdout, the CSV in --out.
    assert live.returncode == 0, live.stderr
    assert live.stdout.startswith("| run | frames |") and "| live |" in live.stdout
    with open(tmp_path / "live" / "live.csv", newline="") as handle:
        (row,) = csv.DictReader(handle)
    assert int(row["frames"]) > 200
    assert float(row["count_exact_rate"]) >= EXACT_COUNT_LIGHT_SIM, row
    # The bag: every metric there and finite, the count right as often as the rostests ask.
    result = score_pairs(read_bag(bag, PAPER)).to_dict()
    assert result["frames"] > 200
    assert all(math.isfinite(result[key]) for key, _ in METRICS), result
    assert result["count_exact_rate"] >= EXACT_COUNT_LIGHT_SIM, result
    assert result["recall"] > 0.9 and result["rmse"] < 0.3, result


def test_a_person_who_jumps_is_someone_new_to_the_truth():
    # A looping world puts h1 back at its start (2 m away) in one frame; h2 walks on, and a
    # recorder that missed a second of frames sees h2 1.2 m on: a walk, not a jump.
    people = {1.0: (person("h1", 2.0, 1.0), person("h2", 0.0, 0.0)),
              1.0 + PERIOD: (person("h1", 2.0, 1.05), person("h2", 0.05, 0.0)),
              1.0 + 2 * PERIOD: (person("h1", 2.0, -1.0), person("h2", 0.1, 0.0)),
              2.0 + 2 * PERIOD: (person("h1", 2.0, -0.95), person("h2", 1.3, 0.0))}
    split = split_at_jumps(people)
    assert [[p.id for p in split[s]] for s in sorted(split)] == [
        ["h1", "h2"], ["h1", "h2"], ["h1~1", "h2"], ["h1~1", "h2"]]
    assert split[1.0 + 2 * PERIOD][0].floor == (2.0, -1.0, 0.0)
