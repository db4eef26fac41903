"""Name switches of the per-unit depth tracker: how often a unit's name passes to another person.

Each sensor of a scenario is rendered as a simulated Kinect v1 (where_pkg.depth.unit) at the
chosen size, after 30 frames of the empty room; its DepthUnit names the people frame by frame.
A detection is matched to the true person whose torso lies nearest (skipped when the two
nearest are within 0.2 m of each other, i.e. ambiguous); a *switch* is a name whose person
changes. Each switch is printed with the least distance between the two people in the second
before it: below ``--contact`` (0.4 m) the simulated bodies interpenetrate and no tracker
can tell them apart, so only the others are counted as switches without contact. Also
printed: the names given (more names for the same people means tracks broken into pieces),
and the switches per minute of unit time (frames / rate summed over the sensors).

Run: tools/env.sh python3 bench/unit_names.py [scenario.yaml ...] [--size 320 240]
     [--contact 0.4] [--quiet]
"""
from __future__ import annotations

import argparse
import os
import sys

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from where_pkg.depth.unit import DepthUnit, SimDepthCamera  # noqa: E402
from where_pkg.sim.body import BodyPose  # noqa: E402
from where_pkg.sim.single import World, load_named_scenario  # noqa: E402

SCENARIOS = ("paper_crowd.yaml", "ring6_crowd.yaml", "depth_room.yaml")
#: Detections whose two nearest people are closer than this to one another's distance (m)
#: are not attributed to anyone.
AMBIGUOUS = 0.2
#: Frames of the empty room the units learn before the people come.
BACKGROUND_FRAMES = 30


def unit_switches(scenario, sensor: str, size: tuple[int, int], quiet: bool
                  ) -> tuple[list[float], int, int]:
    """One sensor's run: the least distance (m) before each switch, names given, frames."""
    layout = scenario.layout
    cam = SimDepthCamera(scenario, sensor, layout, size)
    unit = DepthUnit(sensor, layout.geometry(sensor), cam.intrinsics)
    unit.learn_background([cam.render([]) for _ in range(BACKGROUND_FRAMES)])
    world = World(scenario)
    owner: dict[str, tuple[int, int]] = {}
    history: list[np.ndarray] = []
    switches: list[float] = []
    names: set[str] = set()
    rate = scenario.rate
    for k in range(scenario.n_frames):
        frame = world.step()
        history.append(frame.torso[:, :2].copy())
        found = unit.process(cam.render([BodyPose.from_joints(j) for j in frame.joints]),
                             k / rate)
        for det in found:
            names.add(det.name)
            p = cam.geometry.to_psn(np.array(det.position))[:2]
            dist = np.hypot(*(frame.torso[:, :2] - p).T)
            order = np.argsort(dist)
            if len(order) > 1 and dist[order[1]] - dist[order[0]] < AMBIGUOUS:
                continue
            person = int(order[0])
            if det.name in owner and owner[det.name][0] != person:
                before = owner[det.name][0]
                since = max(0, owner[det.name][1] - int(rate))
                least = min(float(np.hypot(*(h[before] - h[person])))
                            for h in history[since:k + 1])
                switches.append(least)
                if not quiet:
                    print(f"  {sensor} frame {k}: {det.name} {frame.ids[before]} -> "
                          f"{frame.ids[person]}; least distance in the last 1 s {least:.2f} m")
            owner[det.name] = (person, k)
    return switches, len(names), scenario.n_frames


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter,
                                     epilog=__doc__.split("\n\n", 1)[1])
    parser.add_argument("scenarios", nargs="*", default=list(SCENARIOS),
                        help=f"scenario files (default: {' '.join(SCENARIOS)})")
    parser.add_argument("--size", type=int, nargs=2, default=(320, 240),
                        metavar=("W", "H"), help="capture size (default 320 240)")
    parser.add_argument("--contact", type=float, default=0.4,
                        help="least distance (m) below which a switch is a contact")
    parser.add_argument("--quiet", action="store_true", help="only the table")
    args = parser.parse_args(argv)
    rows = []
    for name in args.scenarios:
        scenario = load_named_scenario(name)
        if not args.quiet:
            print(f"{name}:")
        least: list[float] = []
        names = frames = 0
        for sensor in scenario.layout.sensor_ids:
            s, n, f = unit_switches(scenario, sensor, tuple(args.size), args.quiet)
            least += s
            names += n
            frames += f
        minutes = frames / scenario.rate / 60.0
        free = sum(d >= args.contact for d in least)
        rows.append((name, len(least), free, free / minutes, names, minutes))
    print(f"\n| scenario | switches | without contact (>= {args.contact} m) | per unit-minute "
          f"| names given | unit-minutes |")
    print("|---|---|---|---|---|---|")
    for name, total, free, rate, names, minutes in rows:
        print(f"| {name} | {total} | {free} | {rate:.2f} | {names} | {minutes:.1f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
