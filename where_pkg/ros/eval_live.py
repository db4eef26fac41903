"""Live evaluation: /where of a rosbag or of a running PSN scored against /sim/people.

The ROS pipeline is measured the same way as the core (where_pkg.evaluation.metrics):
every /where message is one scored frame, its ground truth built from /sim/people and the
units' ``detector`` messages by where_pkg.evaluation.live_truth. The calibration is not in
a bag (it is on the parameter server), so reading a bag needs the layout the run used.
"""
from __future__ import annotations

import argparse
import collections
import csv
import math
import os
import re
import sys
import threading
import time
from typing import Any, Sequence

from where_pkg.config import refused
from where_pkg.detections import FusedHuman
from where_pkg.evaluation.live_truth import MATCH_M, UnitFrame, split_at_jumps, truth_frames
from where_pkg.evaluation.metrics import METRICS, RunResult, RunScorer
from where_pkg.layout import Layout, named_layout
from where_pkg.live.admission import LiveFusion
from where_pkg.ros.convert import (detections_from_msg, fused_frames_from_msg, fused_from_msg,
                                   truth_people_from_msg)
from where_pkg.evaluation.scoring import DEFAULT_GATE
from where_pkg.records import TruthFrame

WHERE_TOPIC = "/where"
PEOPLE_TOPIC = "/sim/people"
WHERE_TYPE = "where_pkg/WhereArray"
DETECTIONS_TYPE = "where_pkg/DetectionArray"
_DETECTOR = re.compile(r"^/([^/]+)/detector$")
PROGRESS_EVERY_S = 1.0

#: One scored frame: the fused set of a /where message and its ground truth.
Pairs = list[tuple[list[FusedHuman], TruthFrame]]


def detector_topic(sensor: str) -> str:
    """A unit's topic as psn.launch arranges it."""
    return f"/{sensor}/detector"


def _stamp(msg) -> float:
    return msg.header.stamp.to_sec()


def _expected_type(topic: str, kind: str) -> str | None:
    """What is wrong with a message type ``kind`` on ``topic``, or None."""
    want = WHERE_TYPE if topic == WHERE_TOPIC else DETECTIONS_TYPE
    return None if kind == want else f"{topic} is {kind}, expected {want}"


class RunRecording:
    """The messages of one run, converted to core data as they come (in receive order).

    A unit message the fusion node would refuse (where_pkg.live.admission.LiveFusion.refuse: wrong
    sensor or frame, bad detection) is not truth either: it is dropped and counted.
    """

    def __init__(self, layout: Layout, source: str):
        self.layout, self.source = layout, source
        # stamp, received, the fused set, the units' frames it fused (None: not said)
        self.where: list[tuple[float, float, list[FusedHuman], dict | None]] = []
        self.people: dict[float, tuple] = {}
        self.units: dict[str, list] = {sid: [] for sid in layout.sensor_ids}
        self.refused: collections.Counter = collections.Counter()
        self._rules = LiveFusion(layout)

    def add(self, topic: str, msg: Any, received: float) -> None:
        """Take one message of WHERE_TOPIC, PEOPLE_TOPIC or a unit's detector topic, received
        at ``received`` (s, the recorder's clock); ValueError naming the source, topic and
        stamp for one that cannot be read."""
        wrong = _expected_type(topic, msg._type)
        if wrong is not None:
            raise ValueError(f"{self.source}: {wrong}")
        try:
            if topic == WHERE_TOPIC:
                self.where.append((_stamp(msg), received, fused_from_msg(msg),
                                   fused_frames_from_msg(msg)))
            elif topic == PEOPLE_TOPIC:
                self.people[_stamp(msg)] = truth_people_from_msg(msg)
            else:
                self._add_unit(_DETECTOR.match(topic).group(1), msg, received)
        except ValueError as err:
            raise ValueError(f"{self.source}: {topic} message stamped {_stamp(msg):.6f}: "
                             f"{err}") from err

    def _add_unit(self, sensor: str, msg: Any, received: float) -> None:
        stamp, detections = _stamp(msg), detections_from_msg(msg)
        if self._rules.refuse(sensor, msg.sensor, msg.header.frame_id, stamp, detections,
                              now=stamp) is not None:
            self.refused[sensor] += 1
            return
        self.units[sensor].append(UnitFrame(stamp, detections, received))

    def pairs(self, match_m: float = MATCH_M) -> Pairs:
        """Each /where message's fused set with its ground truth, in receive order; those
        without truth are left out and, with refused unit messages, reported on stderr."""
        if not self.where:
            raise ValueError(f"{self.source}: no {WHERE_TOPIC} message (where_fusion "
                             f"publishes it)")
        if not self.people:
            raise ValueError(f"{self.source}: no {PEOPLE_TOPIC} message (the simulated world "
                             f"publishes it: psn.launch source:=sim)")
        truth, skipped = truth_frames([w[0] for w in self.where], split_at_jumps(self.people),
                                      self.units, self.layout, match_m,
                                      where_received=[w[1] for w in self.where],
                                      where_frames=[w[3] for w in self.where])
        out = [(w[2], frame) for w, frame in zip(self.where, truth) if frame is not None]
        notes = [f"{n} skipped ({reason})" for reason, n in sorted(skipped.items())]
        notes += [f"{n} {detector_topic(sid)} messages refused" for sid, n in
                  sorted(self.refused.items())]
        silent = [sid for sid, frames in self.units.items() if not frames]
        if silent:
            notes.append(f"no frame from {silent}")
        print(f"where_eval: {self.source}: {len(self.where)} {WHERE_TOPIC} messages, "
              f"{len(out)} scored" + "".join(f"; {note}" for note in notes), file=sys.stderr)
        return out


def as_layout(layout: Layout | str | os.PathLike | None, what: str) -> Layout:
    """The layout given as a Layout or a file (a path, or a name in the package's
    ``config/``); ValueError naming ``what`` needs it when there is none."""
    if layout is None:
        raise ValueError(f"{what}: no layout given: the calibration the run used is on the "
                         f"parameter server, not in the bag; give it (--layout "
                         f"config/paper.yaml for psn.launch's default)")
    if isinstance(layout, Layout):
        return layout
    path = os.fspath(layout)
    return named_layout(path, "--layout")


def read_bag(path: str | os.PathLike, layout: Layout | str | os.PathLike | None = None,
             match_m: float = MATCH_M) -> Pairs:
    """The scored frames of a bag holding /where, /sim/people and the units' detectors.

    Parameters
    ----------
    path : the bag (``rosbag record -O run.bag /where /sim/people /id1/detector ...``).
    layout : the calibration the run used (a Layout or a layout file); required, since it
        is on the parameter server, not in the bag.
    match_m : farthest floor distance at which a unit's detection reports a person, m.

    Raises ValueError naming the file and the topic: no such file, not a bag, no /where or
    /sim/people, a topic of the wrong type, a unit the layout does not have.
    """
    import rosbag

    path = os.fspath(path)
    if not os.path.isfile(path):
        raise ValueError(f"{path}: no such bag file")
    layout = as_layout(layout, f"bag {path}")
    try:
        bag = rosbag.Bag(path)
    except rosbag.ROSBagException as err:
        raise ValueError(f"{path}: not a readable rosbag: {err}") from err
    with bag:
        types = {topic: info.msg_type
                 for topic, info in bag.get_type_and_topic_info().topics.items()}
        topics = _bag_topics(path, types, layout)
        recording = RunRecording(layout, path)
        for topic, msg, received in bag.read_messages(topics=topics):
            recording.add(topic, msg, received.to_sec())
    return recording.pairs(match_m)


def _bag_topics(path: str, types: dict[str, str], layout: Layout) -> list[str]:
    """The topics of the bag to read, checked against what live evaluation needs."""
    for topic, kind in ((WHERE_TOPIC, WHERE_TYPE), (PEOPLE_TOPIC, DETECTIONS_TYPE)):
        if topic not in types:
            raise ValueError(f"{path}: no {topic} topic ({kind}) in the bag (topics: "
                             f"{sorted(types)})")
    units = {m.group(1): topic for topic in types if (m := _DETECTOR.match(topic))}
    for topic in [WHERE_TOPIC, PEOPLE_TOPIC, *units.values()]:
        wrong = _expected_type(topic, types[topic])
        if wrong is not None:      # the first type of each topic; add() checks every message
            raise ValueError(f"{path}: {wrong}")
    unknown = sorted(set(units) - set(layout.sensor_ids))
    if unknown:
        raise ValueError(f"{path}: {[units[s] for s in unknown]} in the bag, but the layout "
                         f"{layout.source} has no sensor {unknown} (sensors: "
                         f"{layout.sensor_ids}): wrong layout?")
    if not units:
        raise ValueError(f"{path}: no unit topic {[detector_topic(s) for s in layout.sensor_ids]}"
                         f" in the bag: without them nobody knows whom the units saw")
    missing = [detector_topic(s) for s in layout.sensor_ids if s not in units]
    if missing:
        print(f"where_eval: {path}: no {missing} in the bag: those units count as silent",
              file=sys.stderr)
    return [WHERE_TOPIC, PEOPLE_TOPIC, *units.values()]


def record_live(seconds: float, layout: Layout | str | os.PathLike | None = None,
                match_m: float = MATCH_M) -> Pairs:
    """The scored frames of ``seconds`` of a running PSN (the master of ROS_MASTER_URI).

    Subscribes to /where, /sim/people and every unit's detector as an anonymous node;
    progress on stderr; Ctrl-C stops early and scores what came. ``layout`` defaults to the
    calibration on the parameter server at /psn (where psn.launch loads it). ValueError when
    there is no master, no calibration, or nothing came on /where or /sim/people.
    """
    import rosgraph
    import rospy

    from where_pkg.msg import DetectionArray, WhereArray
    from where_pkg.ros.common import init_node, layout_from_param

    if not (isinstance(seconds, (int, float)) and math.isfinite(seconds) and seconds > 0):
        raise ValueError(f"--seconds: must be a positive number, got {seconds!r}")
    uri = rosgraph.get_master_uri()
    if not rosgraph.is_master_online():
        raise ValueError(f"no ROS master at {uri}: start the PSN first (roslaunch where_pkg "
                         f"psn.launch)")
    init_node("where_eval", anonymous=True, disable_signals=True)
    if layout is None:
        layout = layout_from_param(rospy.get_param("/psn", None), "/psn")
    layout = as_layout(layout, "live")
    recording = RunRecording(layout, f"live ({uri})")
    lock = threading.Lock()

    def take(msg, topic):
        received = rospy.get_time()
        with lock:
            recording.add(topic, msg, received)

    subs = [rospy.Subscriber(WHERE_TOPIC, WhereArray, take, WHERE_TOPIC, queue_size=1000),
            rospy.Subscriber(PEOPLE_TOPIC, DetectionArray, take, PEOPLE_TOPIC,
                             queue_size=1000)]
    subs += [rospy.Subscriber(detector_topic(s), DetectionArray, take, detector_topic(s),
                              queue_size=1000) for s in layout.sensor_ids]
    start = time.monotonic()
    try:
        while (elapsed := time.monotonic() - start) < seconds and not rospy.is_shutdown():
            with lock:
                got = len(recording.where)
            print(f"\rwhere_eval: recording {elapsed:4.0f}/{seconds:.0f} s, {got} "
                  f"{WHERE_TOPIC}", end="", file=sys.stderr, flush=True)
            time.sleep(min(PROGRESS_EVERY_S, max(seconds - elapsed, 0.0)))
    except KeyboardInterrupt:
        print("\nwhere_eval: interrupted: scoring what came", end="", file=sys.stderr)
    finally:
        for sub in subs:
            sub.unregister()
        print(file=sys.stderr)
    with lock:
        return recording.pairs(match_m)


def score_pairs(pairs: Sequence[tuple[Sequence[FusedHuman], TruthFrame]],
                gate: float = DEFAULT_GATE) -> RunResult:
    """The run's figures (where_pkg.evaluation.metrics.RunScorer) over the scored frames."""
    scorer = RunScorer(gate)
    for fused, truth in pairs:
        scorer.add(fused, truth)
    return scorer.result()


def _cell(value: Any) -> str:
    if isinstance(value, float):
        return "nan" if math.isnan(value) else f"{value:.3f}"
    return str(value)


def result_table(run: str, result: RunResult) -> str:
    """A one-row Markdown table of the run's figures (where_pkg.evaluation.metrics.METRICS)."""
    values = result.to_dict()
    heads = ["run", "frames"] + [head for _, head in METRICS]
    row = [run, str(result.frames)] + [_cell(values[key]) for key, _ in METRICS]
    return "\n".join(["| " + " | ".join(heads) + " |",
                      "|---|" + "---:|" * (len(heads) - 1),
                      "| " + " | ".join(row) + " |"])


def write_result_csv(path: str, run: str, result: RunResult) -> None:
    """The run's figures as a CSV file of one row (``run`` first, then every field)."""
    values = result.to_dict()
    with open(path, "w", newline="", encoding="utf-8") as handle:
        writer = csv.DictWriter(handle, ["run", *values])
        writer.writeheader()
        writer.writerow({"run": run, **values})


def _report(run: str, csv_name: str, pairs: Pairs, args: argparse.Namespace) -> int:
    result = score_pairs(pairs, args.gate)
    print(result_table(run, result))
    if getattr(args, "out", None):
        os.makedirs(args.out, exist_ok=True)
        path = os.path.join(args.out, csv_name)
        write_result_csv(path, run, result)
        print(f"where_eval: wrote {path}", file=sys.stderr)
    return 0


def bag_command(args: argparse.Namespace) -> int:
    """``where_eval bag FILE --layout L [--gate M] [--out DIR]``: score a bag; 2 on a bad
    bag or layout, with the message on stderr."""
    try:
        pairs = read_bag(args.bag, args.layout)
        stem = os.path.splitext(os.path.basename(args.bag))[0]
        return _report(os.path.basename(args.bag), f"bag_{stem}.csv", pairs, args)
    except ValueError as err:
        return refused("where_eval", err)


def live_command(args: argparse.Namespace) -> int:
    """``where_eval live --seconds N [--layout L] [--gate M] [--out DIR]``: score a running
    PSN; 2 when there is nothing to score, with the reason on stderr."""
    try:
        pairs = record_live(args.seconds, args.layout)
        return _report("live", "live.csv", pairs, args)
    except ValueError as err:
        return refused("where_eval", err)
