"""Global tracker speed: ms per fused frame (median, p99) with 20 people in the paper's PSN.

The fused humans come from the detection-level simulator (20 random walkers, fused with the
layout's rule beforehand, not timed). As in where_fusion, the tracker runs once per unit
message: each 30 Hz simulated frame becomes one fused set per unit, each with that unit's
new detections and the others' previous ones, stamped a quarter frame apart (~120 sets/s).
Each figure is the median over --repeats passes over the stream, each with a new tracker.

Run: tools/env.sh python3 bench/tracking_speed.py [--people 20] [--seconds 30] [--seed 0]
     [--layout paper_wide_layout.yaml] [--repeats 3]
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
from where_pkg.fusion import Fuser  # noqa: E402
from where_pkg.tracking.global_tracker import GlobalTracker, global_tracker_config  # noqa: E402
from where_pkg.sim import Simulation, scenario_from_dict  # noqa: E402

WARMUP = 60   # fused sets not timed (tracks being born)


def fused_stream(people: int, seconds: float, seed: int, layout: str):
    """(stamp, fused humans) as where_fusion would track them, one per unit message."""
    scenario = scenario_from_dict({
        "layout": layout, "room": {"x": [0.5, 4.5], "y": [-2.5, 2.5]},
        "people": people, "min_spacing": 0.45, "miss_rate": 0.05, "duration": seconds,
        "calibration_error": {"translation": 0.05, "rotation": 1.0}, "seed": seed},
        source="bench", base_dir=os.path.join(ROOT, "test", "scenarios"))
    fuser = Fuser(scenario.layout)
    sensors = scenario.layout.sensor_ids
    latest = {sid: [] for sid in sensors}
    out = []
    for frame in Simulation(scenario).frames():
        for k, sid in enumerate(sensors):
            latest[sid] = [d for d in frame.detections if d.sensor == sid]
            stamp = frame.stamp + k / (len(sensors) * scenario.rate)
            out.append((stamp, fuser.fuse([d for s in sensors for d in latest[s]])))
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--people", type=int, default=20, help="random walkers (20)")
    parser.add_argument("--seconds", type=float, default=30.0, help="simulated time (30)")
    parser.add_argument("--seed", type=int, default=0, help="simulation seed (0)")
    parser.add_argument("--layout", default="paper.yaml",
                        help="layout file (paper.yaml; paper_wide_layout.yaml, the 70-degree "
                             "views, sees more of the people at once)")
    add_repeats(parser, "passes over the stream")
    args = parser.parse_args(argv)
    stream = fused_stream(args.people, args.seconds, args.seed, args.layout)
    if len(stream) <= WARMUP:
        parser.error(f"--seconds {args.seconds:g} gives {len(stream)} fused sets, "
                     f"need more than the {WARMUP} of warm-up")
    runs = []
    for _ in range(args.repeats):
        tracker = GlobalTracker(global_tracker_config({}))
        times = []
        for stamp, humans in stream:
            start = time.perf_counter()
            tracker.update(stamp, humans)
            times.append(time.perf_counter() - start)
        runs.append(spread(np.array(times[WARMUP:]) * 1e3))
    ms = median_runs(runs)
    sizes = [len(h) for _, h in stream[WARMUP:]]
    print(f"Global tracker speed ({platform.processor() or platform.machine()}, "
          f"python {platform.python_version()}): {args.layout}, {args.people} walkers, "
          f"{len(sizes)} fused sets timed (~{len(stream) / args.seconds:.0f}/s), "
          f"{np.mean(sizes):.1f} fused humans per set on average, {tracker.count} names; "
          f"median of {args.repeats} pass(es)\n")
    print("| ms per fused set | median | p99 | max |")
    print("|---|---|---|---|")
    print(f"| GlobalTracker.update | {ms['median']:.3f} | {ms['p99']:.3f} | {ms['max']:.3f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
