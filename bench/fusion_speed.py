"""Fusion core speed: frames/s for a 4-sensor frame of 20 detections, and scaling with the
number of detections in one frame (a hall of facing sensor rows). Prints a Markdown table.

Run: tools/env.sh python3 bench/fusion_speed.py [--repeats 5]
"""
from __future__ import annotations

import argparse
import dataclasses
import os
import platform
import statistics
import sys
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from where_pkg.detections import Detection, to_batch  # noqa: E402
from where_pkg.fusion import Fuser, build_rule  # noqa: E402
from where_pkg.layout import layout_from_dict, load_layout  # noqa: E402

METHODS = ("where", "paper", "distance")


def synthetic_detections(layout, floor_points, rng, limit=None):
    """Each person is detected by every sensor whose view holds them, with 5 cm noise."""
    detections, counters = [], {}
    for x, y in floor_points:
        torso = np.array([x, y, 1.1])
        for sid in layout.sensor_ids:
            geo = layout.geometry(sid)
            if not geo.in_view(torso, vertical=False):
                continue
            counters[sid] = counters.get(sid, 0) + 1
            optical = geo.to_optical(torso + rng.normal(0, 0.05, 3))
            width = 120.0 / max(optical[2], 0.5)
            detections.append(Detection(sid, f"p{counters[sid]:03d}", tuple(optical),
                                        (100.0, 50.0, width, 3 * width)))
    rng.shuffle(detections)
    return detections[:limit] if limit else detections


def spaced_points(rng, count, x_range, y_range, spacing=0.45):
    points = []
    while len(points) < count:
        p = rng.uniform([x_range[0], y_range[0]], [x_range[1], y_range[1]])
        if all(np.hypot(*(p - q)) >= spacing for q in points):
            points.append(p)
    return points


def hall_layout(columns: int):
    """Two rows of sensors 5 m apart facing each other, one pair every 2.5 m."""
    sensors = {}
    for i in range(columns):
        sensors[f"a{i:02d}"] = {"position": [2.5 * i, 0.0, 1.2], "orientation": [0, 0, 90]}
        sensors[f"b{i:02d}"] = {"position": [2.5 * i, 5.0, 1.2], "orientation": [0, 0, -90]}
    return layout_from_dict({"sensors": sensors})


def time_calls(call, min_seconds=0.3):
    """Median seconds per call over batches lasting at least min_seconds."""
    call()
    count, start = 0, time.perf_counter()
    while time.perf_counter() - start < min_seconds:
        call()
        count += 1
    return (time.perf_counter() - start) / count


def median_of(repeats, fn):
    return statistics.median(fn() for _ in range(repeats))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5, help="runs per figure (median)")
    args = parser.parse_args(argv)
    rng = np.random.default_rng(7)
    cpu = next((line.split(":", 1)[1].strip() for line in open("/proc/cpuinfo")
                if line.startswith("model name")), platform.processor())
    print(f"machine: {os.cpu_count()} cores, {cpu}; python {platform.python_version()}; "
          f"numpy {np.__version__}; {time.strftime('%Y-%m-%d')}")
    print(f"figures: median of {args.repeats} runs\n")

    paper = load_layout(os.path.join(ROOT, "config", "paper.yaml"))
    frame = []
    while len(frame) < 20:
        frame = synthetic_detections(paper, spaced_points(rng, 16, (0.6, 4.4), (-2.4, 2.4)),
                                     rng, limit=20)
    print("## Four-sensor frame of 20 detections (paper layout)\n")
    print("| method | core frames/s (psn batch in) | frames/s incl. conversion |")
    print("|---|---:|---:|")
    for method in METHODS:
        layout = paper.with_fusion(method)
        rule, batch, fuser = build_rule(layout), to_batch(frame, layout), Fuser(layout)
        # A fresh batch per call: the per-frame canonical order is part of the work.
        core = median_of(args.repeats,
                         lambda: time_calls(lambda: rule.fuse(dataclasses.replace(batch))))
        full = median_of(args.repeats, lambda: time_calls(lambda: fuser.fuse(frame)))
        print(f"| {method} | {1 / core:,.0f} | {1 / full:,.0f} |")

    print("\n## One frame of n detections (hall: two facing rows of sensors)\n")
    print("| sensors | detections | " + " | ".join(f"{m} ms" for m in METHODS) + " |")
    print("|---:|---:|" + "---:|" * len(METHODS))
    sizes, times = [], {m: [] for m in METHODS}
    for columns in (2, 4, 8, 16, 32, 64):
        length = 2.5 * (columns - 1)
        people = spaced_points(rng, int(8.5 * columns), (0.0, length), (0.6, 4.4))
        dets = synthetic_detections(hall_layout(columns), people, rng)
        layout = hall_layout(columns)
        row = []
        for method in METHODS:
            lay = layout.with_fusion(method)
            rule, batch = build_rule(lay), to_batch(dets, lay)
            seconds = median_of(args.repeats, lambda: time_calls(
                lambda: rule.fuse(dataclasses.replace(batch)), 0.2))
            times[method].append(seconds)
            row.append(f"{1000 * seconds:.2f}")
        sizes.append(len(dets))
        print(f"| {2 * columns} | {len(dets)} | " + " | ".join(row) + " |")
    print("\nscaling exponent k in time ~ n^k (least squares on log-log, whole range):")
    for method in METHODS:
        slope = np.polyfit(np.log(sizes), np.log(times[method]), 1)[0]
        print(f"- {method}: k = {slope:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
