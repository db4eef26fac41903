"""Fusion core speed: frames/s for a 4-sensor frame of 20 detections, and scaling with the
number of detections in one frame (a hall of facing sensor rows). Prints a Markdown table.
``where`` is timed twice: with its compiled kernels (numba), and as ``where (numpy)`` with
its numpy reference (kernels.py), when numba is installed.

Every figure is the median of --repeats runs, each run timing calls for at least 0.3 s
(0.2 s per hall size); the runs go round all the figures in turn.

Run: tools/env.sh python3 bench/fusion_speed.py [--repeats 5] [--columns 2 4 8 16 32 64]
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
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from bench_common import add_repeats  # noqa: E402
from where_pkg.detections import Detection, to_batch  # noqa: E402
from where_pkg.fusion import Fuser, build_rule  # noqa: E402
from where_pkg.fusion.where import kernels  # noqa: E402
from where_pkg.layout import layout_from_dict, load_layout  # noqa: E402

METHODS = ("where", "paper", "distance")
#: ``where`` with its numpy reference instead of its compiled kernels.
REFERENCE = "where (numpy)"


def synthetic_detections(layout, floor_points, rng, limit=None, stable_names=False):
    """Each person is detected by every sensor whose view holds them, with 5 cm noise.
    Each unit names them in the order it sees them, or, ``stable_names``, by their index
    in ``floor_points`` (a unit's tracks of a walking crowd)."""
    detections, counters = [], {}
    for person, (x, y) in enumerate(floor_points):
        torso = np.array([x, y, 1.1])
        for sid in layout.sensor_ids:
            geo = layout.geometry(sid)
            if not geo.in_view(torso, vertical=False):
                continue
            counters[sid] = counters.get(sid, 0) + 1
            optical = geo.to_optical(torso + rng.normal(0, 0.05, 3))
            width = 120.0 / max(optical[2], 0.5)
            name = f"p{person + 1 if stable_names else counters[sid]:03d}"
            detections.append(Detection(sid, name, tuple(optical),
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


def with_reference(call):
    """``call`` run with where's numpy reference, the compiled kernels restored after."""
    def run():
        kernels.use("numpy")
        try:
            return call()
        finally:
            kernels.use("compiled")
    return run


def time_calls(call, min_seconds=0.3):
    """Mean seconds per call over a batch of calls lasting at least min_seconds."""
    call()
    count, start = 0, time.perf_counter()
    while time.perf_counter() - start < min_seconds:
        call()
        count += 1
    return (time.perf_counter() - start) / count


def rule_of(method: str) -> str:
    return "where" if method == REFERENCE else method


def arithmetic(method: str, call):
    return with_reference(call) if method == REFERENCE else call


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_repeats(parser, default=5)
    parser.add_argument("--columns", type=int, nargs="+", default=[2, 4, 8, 16, 32, 64],
                        help="hall sizes timed, in sensor pairs (default: 2 4 8 16 32 64)")
    args = parser.parse_args(argv)
    if min(args.columns) < 1 or len(set(args.columns)) < 2:
        parser.error("--columns: at least two different hall sizes >= 1")
    methods = METHODS + ((REFERENCE,) if kernels.name() == "compiled" else ())
    rng = np.random.default_rng(7)
    cpu = next((line.split(":", 1)[1].strip() for line in open("/proc/cpuinfo")
                if line.startswith("model name")), platform.processor())
    print(f"machine: {os.cpu_count()} cores, {cpu}; python {platform.python_version()}; "
          f"numpy {np.__version__}; {time.strftime('%Y-%m-%d')}; "
          f"where's kernels: {kernels.name()};")
    print(f"figures: median of {args.repeats} run(s)\n")

    paper = load_layout(os.path.join(ROOT, "config", "paper.yaml"))
    frame = []
    while len(frame) < 20:
        frame = synthetic_detections(paper, spaced_points(rng, 16, (0.6, 4.4), (-2.4, 2.4)),
                                     rng, limit=20)
    cases = {}      # (table key, method) -> (call, seconds per timing)
    for method in methods:
        layout = paper.with_fusion(rule_of(method))
        rule, batch, fuser = build_rule(layout), to_batch(frame, layout), Fuser(layout)
        # A fresh batch per call: the per-frame canonical order is part of the work.
        cases["core", method] = (arithmetic(method, lambda r=rule, b=batch:
                                            r.fuse(dataclasses.replace(b))), 0.3)
        cases["full", method] = (arithmetic(method, lambda f=fuser: f.fuse(frame)), 0.3)
    sizes = []
    for columns in args.columns:
        length = 2.5 * (columns - 1)
        people = spaced_points(rng, int(8.5 * columns), (0.0, length), (0.6, 4.4))
        dets = synthetic_detections(hall_layout(columns), people, rng)
        layout = hall_layout(columns)
        for method in methods:
            lay = layout.with_fusion(rule_of(method))
            rule, batch = build_rule(lay), to_batch(dets, lay)
            cases[columns, method] = (arithmetic(method, lambda r=rule, b=batch:
                                                 r.fuse(dataclasses.replace(b))), 0.2)
        sizes.append(len(dets))
    # Rounds over all cases, not the repeats of one case back to back: a burst of load on
    # the machine then spoils one run of several figures, which the median drops.
    runs = {key: [] for key in cases}
    for _ in range(args.repeats):
        for key, (call, seconds) in cases.items():
            runs[key].append(time_calls(call, seconds))
    median = {key: statistics.median(values) for key, values in runs.items()}

    print("### Four-sensor frame of 20 detections (paper layout)\n")
    print("| method | core frames/s (psn batch in) | frames/s incl. conversion |")
    print("|---|---:|---:|")
    for method in methods:
        print(f"| {method} | {1 / median['core', method]:,.0f} | "
              f"{1 / median['full', method]:,.0f} |")
    print("\n### One frame of n detections (hall: two facing rows of sensors)\n")
    print("| sensors | detections | " + " | ".join(f"{m} ms" for m in methods) + " |")
    print("|---:|---:|" + "---:|" * len(methods))
    times = {m: [median[c, m] for c in args.columns] for m in methods}
    for k, columns in enumerate(args.columns):
        print(f"| {2 * columns} | {sizes[k]} | "
              + " | ".join(f"{1000 * times[m][k]:.2f}" for m in methods) + " |")
    print("\nscaling exponent k in time ~ n^k (least squares on log-log, whole range):")
    for method in methods:
        slope = np.polyfit(np.log(sizes), np.log(times[method]), 1)[0]
        print(f"- {method}: k = {slope:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
