"""The ``approach`` gesture on scenes no test uses: does /where's version agree with the truth's?

Each scene is drawn at random in the paper layout: an *approacher* stands 1.5 s, then walks
straight at unit id1 (0.5, 0.8 or 1.2 m/s) from 3.2-4.2 m out and stops 1.2 m before it;
a *passer* walks a straight line through the room, heading 55, 65 or 80 degrees off the
direction to id1 at the line's middle (earlier on that line they may well close on id1).
The light simulator reports them with ``--noise`` of floor-plane error; ``where`` fuses,
the global tracker names them, and the approach evaluator (its defaults, target id1) runs
on /where as ``where_gestures`` would. What it *should* say is the same evaluator run on
the true torso positions. Printed per person: how many scenes gave as many events as the
truth, more, or fewer, and the events in all.

Run: tools/env.sh python3 bench/approach_scenes.py [--scenes 24] [--noise 0.05] [--seed 11]
"""
from __future__ import annotations

import argparse
import math
import os
import sys

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from where_pkg.fusion import Fuser  # noqa: E402
from where_pkg.gestures import GestureEngine, PersonRecord, load_evaluators  # noqa: E402
from where_pkg.sim import Simulation, scenario_from_dict  # noqa: E402
from where_pkg.tracking.global_tracker import GlobalTracker, GlobalTrackerConfig  # noqa: E402

TARGET = np.array([0.0, 1.5])          # id1 of config/paper.yaml
ROOM = {"x": [0.5, 4.5], "y": [-2.5, 2.5]}
PEOPLE = ("approacher", "passer")


def scene(rng: np.random.Generator, noise: float, seed: int) -> dict:
    """One random scene (scenario dict): h01 the approacher, h02 the passer."""
    speed = float(rng.choice([0.5, 0.8, 1.2]))
    start = np.array([rng.uniform(3.2, 4.2), rng.uniform(-1.8, 1.8)])
    towards = (TARGET - start) / np.linalg.norm(TARGET - start)
    stop = TARGET - 1.2 * towards
    walk = float(np.linalg.norm(stop - start)) / speed
    middle = np.array([rng.uniform(2.0, 3.8), rng.uniform(-1.5, 1.5)])
    to_target = (TARGET - middle) / np.linalg.norm(TARGET - middle)
    turn = math.radians(float(rng.choice([55.0, 65.0, 80.0]))) * float(rng.choice([-1, 1]))
    heading = np.array([to_target[0] * math.cos(turn) - to_target[1] * math.sin(turn),
                        to_target[0] * math.sin(turn) + to_target[1] * math.cos(turn)])
    pace = float(rng.uniform(0.6, 1.0))
    low, high = [ROOM["x"][0] + 0.1, ROOM["y"][0] + 0.1], [ROOM["x"][1] - 0.1, ROOM["y"][1] - 0.1]
    first = np.clip(middle - 3.0 * pace * heading, low, high).tolist()
    last = np.clip(middle + 3.0 * pace * heading, low, high).tolist()
    passing = math.dist(first, last) / pace
    start, stop = start.tolist(), stop.tolist()
    return {"layout": "paper.yaml", "room": ROOM, "position_noise": noise,
            "duration": 9.0, "rate": 30.0, "seed": seed,
            "people": {"scripted": [
                {"path": [[0.0, *start], [1.5, *start], [1.5 + walk, *stop], [9.0, *stop]],
                 "height": float(rng.uniform(1.55, 1.9))},
                {"path": [[0.0, *first], [1.0, *first], [1.0 + passing, *last],
                          [9.0, *last]],
                 "height": float(rng.uniform(1.55, 1.9))}]}}


def engine(layout) -> GestureEngine:
    return GestureEngine(load_evaluators({"approach": {"target": "id1"}}, layout))


def events_on_truth(frames, layout) -> dict[str, int]:
    """Events per true person, the evaluator given their true torso positions."""
    gestures, found = engine(layout), {"h01": 0, "h02": 0}
    for frame in frames:
        records = [PersonRecord(p.id, tuple(p.torso)) for p in frame.people]
        for event in gestures.update(frame.stamp, records):
            found[event.person] += 1
    return found


def events_on_where(frames, layout) -> dict[str, int]:
    """Events per true person (the one nearest the named person at the event), the
    evaluator given /where as where_fusion makes it."""
    fuser, tracker = Fuser(layout), GlobalTracker(GlobalTrackerConfig())
    gestures, found = engine(layout), {"h01": 0, "h02": 0}
    for frame in frames:
        named = tracker.update(frame.stamp, fuser.fuse(frame.detections, stamp=frame.stamp))
        for event in gestures.update(frame.stamp, named):
            where = next(h for h in named if h.name == event.person).position[:2]
            floor = np.array([p.floor[:2] for p in frame.people])
            nearest = int(np.argmin(np.hypot(*(floor - np.asarray(where)).T)))
            found[frame.people[nearest].id] += 1
    return found


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenes", type=int, default=24, help="random scenes (default 24)")
    parser.add_argument("--noise", type=float, default=0.05,
                        help="floor-plane noise of each report, metres (default 0.05)")
    parser.add_argument("--seed", type=int, default=11, help="draws the scenes (default 11)")
    args = parser.parse_args(argv)
    if args.scenes < 1 or not 0.0 <= args.noise <= 1.0:
        parser.error(f"--scenes must be >= 1 and --noise in [0, 1], got {args.scenes}, "
                     f"{args.noise}")
    rng = np.random.default_rng(args.seed)
    tally = {who: [] for who in PEOPLE}
    for k in range(args.scenes):
        scenario = scenario_from_dict(scene(rng, args.noise, k), source=f"scene {k}",
                                      base_dir=os.path.join(ROOT, "config"))
        frames = Simulation(scenario).run()
        due = events_on_truth(frames, scenario.layout)
        got = events_on_where(frames, scenario.layout)
        for who, pid in zip(PEOPLE, ("h01", "h02")):
            tally[who].append((got[pid], due[pid]))
        print(f"scene {k + 1}/{args.scenes}", file=sys.stderr, flush=True)
    print(f"approach on {args.scenes} random scenes, noise {args.noise} m (seed {args.seed})")
    print("| person | as on the truth | more | fewer | events on /where | on the truth |")
    print("|---|---:|---:|---:|---:|---:|")
    for who in PEOPLE:
        got, due = np.array(tally[who]).T
        print(f"| {who} | {int(np.sum(got == due))} | {int(np.sum(got > due))} | "
              f"{int(np.sum(got < due))} | {int(got.sum())} | {int(due.sum())} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
