"""Gesture engine speed: milliseconds per /where frame with 20 people and every built-in
evaluator of config/gestures/default.yaml (median, p99, max), and the /where message conversion.

The people are a simulated crowd in the paper layout (16 random walkers and 4 scripted
people who raise a hand, wave, dwell in the zone and approach id1), all named, with the
joints the depth detector reports (the head; a hand only when it is away from the body:
more than 0.4 m from the body axis or above the head) in psn, 5 mm noise.

Each figure is the median over --repeats passes over the same frames (a new engine each).

Run: tools/env.sh python3 bench/gestures_speed.py [--people 20] [--seconds 30] [--rate 30]
         [--repeats 3]
"""
from __future__ import annotations

import argparse
import os
import platform
import sys
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from bench_common import add_repeats, median_runs, spread  # noqa: E402
from where_pkg.gestures import (GestureEngine, PersonRecord, load_evaluators,  # noqa: E402
                                read_gesture_config)
from where_pkg.layout import load_layout  # noqa: E402
from where_pkg.sim.body import JOINT  # noqa: E402
from where_pkg.sim.scenario import scenario_from_dict  # noqa: E402
from where_pkg.sim.single import World  # noqa: E402

SCRIPTED = [
    {"at": [3.3, 0.0], "heading": 180, "gestures": [{"arm": "right", "t": [2.0, 6.0]}]},
    {"at": [2.2, 1.9], "heading": 180,
     "gestures": [{"arm": "left", "t": [1.0, 20.0], "kind": "wave"}]},
    {"path": [[0.0, 1.0, -2.2], [2.0, 2.5, 0.0], [12.0, 2.5, 0.0], [14.0, 4.0, 2.2]]},
    {"path": [[0.0, 4.2, 0.3], [4.0, 1.0, 1.4], [8.0, 4.2, 0.3], [12.0, 1.0, 1.4]]},
]
HAND_AWAY_M = 0.4


def frames(people: int, seconds: float, rate: float, seed: int):
    """(stamp, records) of a simulated crowd, joints as the depth detector reports them."""
    scenario = scenario_from_dict({
        "layout": "paper.yaml", "room": {"x": [0.5, 4.5], "y": [-2.5, 2.5]},
        "people": {"walkers": max(people - len(SCRIPTED), 0),
                   "scripted": SCRIPTED[:people]},
        "min_spacing": 0.4, "duration": seconds, "rate": rate, "seed": seed},
        source="bench", base_dir=os.path.join(ROOT, "config"))
    rng = np.random.default_rng(seed)
    world = World(scenario)
    for _ in range(world.n_frames):
        f = world.step()
        records = []
        for pid, torso, joints in zip(f.ids, f.torso, f.joints):
            head = joints[JOINT["head"]]
            seen = {"head": head}
            for hand in ("left_hand", "right_hand"):
                p = joints[JOINT[hand]]
                if np.hypot(*(p[:2] - torso[:2])) > HAND_AWAY_M or p[2] > head[2]:
                    seen[hand] = p
            records.append(PersonRecord(
                f"w{pid[1:]}", tuple(torso + rng.normal(0, 0.005, 3)), None,
                (100.0, 50.0, 60.0, 180.0),
                {k: tuple(v + rng.normal(0, 0.005, 3)) for k, v in seen.items()}))
        yield f.time, records


def where_messages(all_frames):
    """The frames as WhereArray messages (needs the built where_pkg messages)."""
    from geometry_msgs.msg import Point, Vector3
    from where_pkg.msg import FusedHuman, Human, WhereArray

    out = []
    for _, records in all_frames:
        msg = WhereArray(method="where")
        for r in records:
            human = Human(name="p01", sensor="id1", position=Point(*r.position),
                          joints=[Point(*v) for v in r.joints.values()],
                          joint_names=list(r.joints))
            msg.humans.append(FusedHuman(name=r.name, velocity=Vector3(0.5, 0.0, 0.0),
                                         human=human))
        out.append(msg)
    return out


def row(label: str, ms: dict[str, float]) -> str:
    return f"| {label} | {ms['median']:.3f} | {ms['p99']:.3f} | {ms['max']:.3f} |"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--people", type=int, default=20, help="people in every frame")
    parser.add_argument("--seconds", type=float, default=30.0, help="simulated seconds")
    parser.add_argument("--rate", type=float, default=30.0, help="/where frames per second")
    parser.add_argument("--window", type=float, default=3.0, help="engine window, s")
    parser.add_argument("--seed", type=int, default=0)
    add_repeats(parser, "passes over the frames")
    args = parser.parse_args(argv)
    skip = int(args.rate)                   # the first second fills the windows
    layout = load_layout(os.path.join(ROOT, "config", "paper.yaml"))
    all_frames = list(frames(args.people, args.seconds, args.rate, args.seed))
    if len(all_frames) <= skip:
        parser.error(f"--seconds {args.seconds:g} must be more than the 1 s of warm-up")
    config = read_gesture_config()
    runs = []
    for _ in range(args.repeats):
        # New evaluators too: they keep per-person state, which a pass must start without.
        engine = GestureEngine(load_evaluators(config, layout), args.window)
        times, events = [], 0
        for stamp, records in all_frames:
            start = time.perf_counter()
            events += len(engine.update(stamp, records))
            times.append(time.perf_counter() - start)
        runs.append(spread(np.array(times[skip:]) * 1000.0))
    print(f"gesture engine, {args.people} people, evaluators {', '.join(engine.active)}; "
          f"{len(all_frames) - skip} frames at {args.rate:g} Hz after 1 s of warm-up, window "
          f"{engine.window:g} s, {events} events; Python {platform.python_version()}, "
          f"numpy {np.__version__}; median of {args.repeats} pass(es)\n")
    print("| ms per frame | median | p99 | max |")
    print("|---|---:|---:|---:|")
    print(row("`GestureEngine.update`", median_runs(runs)))
    try:
        messages = where_messages(all_frames)
    except ImportError as err:
        print(f"\n(no /where conversion figure: {err})")
        return 0
    from where_pkg.ros.convert import records_from_where_msg

    runs = []
    for _ in range(args.repeats):
        conv = []
        for msg in messages:
            start = time.perf_counter()
            records_from_where_msg(msg)
            conv.append(time.perf_counter() - start)
        runs.append(spread(np.array(conv) * 1000.0))
    print(row("`/where` message to records (`records_from_where_msg`)", median_runs(runs)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
