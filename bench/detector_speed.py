"""Depth detector speed: ms per frame of HumanDetector.detect at 640x480 and 320x240.

Frames are simulated Kinect v1 depth (where_pkg.sim.kinect) of random walkers in front of
one sensor at the paper's mounting (1 m high, level), rendered beforehand; the detector has
learned the empty room. The figure is the whole ``detect`` call: background model,
foreground points, floor grid, pieces, estimates, tracking and the background update. Wall
time per frame and the process's CPU time per frame (less disturbed by other processes on
the machine) are given as median and 90th percentile. BLAS runs on one thread (its idle
worker threads would otherwise spin on the second core after the renderer's calls and be
counted as the detector's CPU time): the figures are for one core. Each figure is the
median over --repeats passes over the same frames, each with a new detector. Prints a
Markdown table.

Run: tools/env.sh python3 bench/detector_speed.py [--frames 200] [--people 4 8] [--repeats 3]
"""
from __future__ import annotations

import argparse
import os
import platform
import sys
import time

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")    # before numpy loads BLAS: one core

import numpy as np  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from bench_common import add_repeats, median_runs, spread  # noqa: E402
from where_pkg.depth.camera import Intrinsics  # noqa: E402
from where_pkg.depth.detector import DetectorConfig, HumanDetector  # noqa: E402
from where_pkg.sim.kinect import DepthRenderer, KinectModel, StaticScene  # noqa: E402
from where_pkg.sim.body import BodyPose  # noqa: E402
from where_pkg.sim.scenario import scenario_from_dict  # noqa: E402
from where_pkg.sim.single import World, true_geometry  # noqa: E402

SIZES = ((640, 480), (320, 240))
SENSOR = "k1"


def scene(people: int, seed: int, frames: int) -> dict:
    """Walkers where a level sensor 1 m high sees most of them (0.8-4.5 m ahead)."""
    return {"layout": {"sensors": {SENSOR: {"position": [0.0, 0.0, 1.0],
                                            "orientation": [0, 0, 0]}}},
            "room": {"x": [1.0, 4.5], "y": [-1.6, 1.6]}, "people": people,
            "duration": frames / 30.0 + 1.0, "seed": seed}


def measure(people: int, size: tuple[int, int], frames: int, seed: int,
            config: DetectorConfig, repeats: int) -> dict:
    """Per-frame wall and CPU ms of detect (medians over the passes), people found per frame."""
    scenario = scenario_from_dict(scene(people, seed, frames))
    truth = true_geometry(scenario, SENSOR)
    intr = Intrinsics.from_geometry(truth, size)
    renderer = DepthRenderer(truth, intr, StaticScene.from_scenario(scenario), KinectModel(),
                             np.random.default_rng(seed))
    world = World(scenario)
    depth = [renderer.render([BodyPose.from_joints(j) for j in world.step().joints])
             for _ in range(frames)]
    empty = [renderer.render([]) for _ in range(5)]
    runs = []
    for _ in range(repeats):
        detector = HumanDetector(intr, truth, config, SENSOR)
        detector.learn_background(empty)
        wall, cpu, found = [], [], []
        for frame in depth:
            w0, c0 = time.perf_counter(), time.process_time()
            out = detector.detect(frame)
            cpu.append(time.process_time() - c0)
            wall.append(time.perf_counter() - w0)
            found.append(len(out))
        # The first frames warm caches and the tracker up; leave them out.
        skip = min(10, frames // 10)
        w, c = spread(np.array(wall[skip:]) * 1e3), spread(np.array(cpu[skip:]) * 1e3)
        runs.append({"wall": w["median"], "wall_p90": w["p90"], "cpu": c["median"],
                     "cpu_p90": c["p90"], "found": float(np.mean(found))})
    return {**median_runs(runs), "step": detector.step}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=200, help="frames per figure")
    parser.add_argument("--people", type=int, nargs="+", default=[4, 8],
                        help="walkers in the scene (one figure each)")
    parser.add_argument("--seed", type=int, default=3, help="scenario and noise seed")
    parser.add_argument("--sample-width", type=int, default=DetectorConfig.sample_width,
                        help="the detector's working-grid columns")
    add_repeats(parser, "passes over the frames")
    args = parser.parse_args(argv)
    if args.frames < 20 or min(args.people) < 0:
        parser.error("need --frames >= 20 and --people >= 0")
    config = DetectorConfig(sample_width=args.sample_width)
    print(f"HumanDetector.detect, {args.frames} frames, seed {args.seed}, "
          f"{platform.python_implementation()} {platform.python_version()}, "
          f"numpy {np.__version__}, {platform.machine()}; median of {args.repeats} pass(es)\n")
    print("| image | step | walkers | found/frame | wall median ms | wall p90 ms "
          "| CPU median ms | CPU p90 ms |")
    print("|---|---|---|---|---|---|---|---|")
    for size in SIZES:
        for people in args.people:
            r = measure(people, size, args.frames, args.seed, config, args.repeats)
            print(f"| {size[0]}x{size[1]} | {r['step']} | {people} | {r['found']:.1f} "
                  f"| {r['wall']:.2f} | {r['wall_p90']:.2f} | {r['cpu']:.2f} "
                  f"| {r['cpu_p90']:.2f} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
