"""Depth renderer speed: ms per simulated Kinect frame (640x480 and 320x240) with a crowd.

Frames come from a scenario's world (8 walkers by default, paper_crowd.yaml), rendered from
one sensor's true pose. Besides the scenario's own crowd (not everyone is in one sensor's
view), it renders a close crowd: the same 8 bodies moved to stand in front of the sensor,
all in view. Prints a Markdown table of the median and 90th percentile per frame: the full
``render`` (noise included), ``ideal`` alone, and rebuilding the bodies from their joints
(what a unit does with each /sim/people message, ``BodyPose.many``). Each figure is the
median over --repeats passes over the same frames.

Run: tools/env.sh python3 bench/depth_render_speed.py [--frames 200] [--scenario NAME]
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
from where_pkg.depth.camera import Intrinsics  # noqa: E402
from where_pkg.sim.kinect import DepthRenderer, StaticScene  # noqa: E402
from where_pkg.sim.body import BodyPose  # noqa: E402
from where_pkg.sim.single import World, depth_rng, load_named_scenario, true_geometry  # noqa

SIZES = ((640, 480), (320, 240))


def crowd_joints(scenario, frames: int) -> list[np.ndarray]:
    """(n, 16, 3) joints of the scenario's people, frame by frame."""
    world = World(scenario)
    return [world.step().joints for _ in range(frames)]


def in_front(joints: np.ndarray, geometry, depth=(1.5, 4.0)) -> np.ndarray:
    """The same bodies moved onto a grid in front of the sensor (all in its view)."""
    n = len(joints)
    forward = geometry.body_to_psn[:, 0] * [1.0, 1.0, 0.0]
    forward /= np.linalg.norm(forward)
    left = np.array([-forward[1], forward[0], 0.0])
    out = joints.copy()
    for i in range(n):
        row, col = divmod(i, 4)
        dist = depth[0] + (depth[1] - depth[0]) * row / max((n - 1) // 4, 1)
        spot = geometry.position * [1.0, 1.0, 0.0] + dist * forward + (
            (col - 1.5) * 0.3 * dist * np.tan(np.radians(geometry.fov[0] / 2.0)) * left)
        floor = joints[i, 2] * [1.0, 1.0, 0.0]
        out[i] = joints[i] - floor + spot
    return out


def timed(fn, items, repeats: int) -> dict[str, float]:
    """Median and p90 ms per call of ``fn`` over ``items``: medians over ``repeats`` passes."""
    runs = []
    for _ in range(repeats):
        times = []
        for item in items:
            start = time.perf_counter()
            fn(item)
            times.append((time.perf_counter() - start) * 1e3)
        runs.append(spread(times))
    return median_runs(runs)


def summary(times: dict[str, float]) -> str:
    return f"{times['median']:.2f} | {times['p90']:.2f}"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenario", default="paper_crowd.yaml",
                        help="scenario file or name in config/scenarios (default: %(default)s)")
    parser.add_argument("--sensor", default="id1", help="sensor rendered (default: %(default)s)")
    parser.add_argument("--frames", type=int, default=200, help="frames timed (default: 200)")
    add_repeats(parser, "passes over the frames")
    args = parser.parse_args(argv)
    scenario = load_named_scenario(args.scenario, "--scenario")
    geometry = true_geometry(scenario, args.sensor)
    scene = StaticScene.from_scenario(scenario)
    joints = crowd_joints(scenario, args.frames)
    crowds = {"scenario crowd": joints, "all in front": [in_front(j, geometry) for j in joints]}
    print(f"{platform.processor() or platform.machine()}, numpy {np.__version__}, "
          f"{args.frames} frames, scenario {args.scenario}, sensor {args.sensor}, "
          f"{len(joints[0])} people; median of {args.repeats} pass(es)\n")
    print("| image | crowd | people visible (mean) | render ms median | p90 "
          "| ideal ms median | p90 |")
    print("|---|---|---|---|---|---|---|")
    for size in SIZES:
        intrinsics = Intrinsics.from_geometry(geometry, size)
        renderer = DepthRenderer(geometry, intrinsics, scene,
                                 rng=depth_rng(scenario, args.sensor))
        for name, frames in crowds.items():
            bodies = [BodyPose.many(frame) for frame in frames]
            seen = np.mean([len(set(np.unique(renderer.ideal(b)[1])) - {-1})
                            for b in bodies[::10]])
            render = timed(renderer.render, bodies, args.repeats)
            ideal = timed(renderer.ideal, bodies, args.repeats)
            print(f"| {size[0]}x{size[1]} | {name} | {seen:.1f} | {summary(render)} "
                  f"| {summary(ideal)} |")
    rebuild = timed(BodyPose.many, joints, args.repeats)
    print(f"\nBodyPose.many (the bodies of all {len(joints[0])} people from their joints): "
          f"{summary(rebuild)} ms (median | p90)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
