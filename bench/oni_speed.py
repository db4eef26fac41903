#!/usr/bin/env python3
"""How fast .oni depth recordings are written (where_pkg.openni.oni_file) and played
(libOpenNI2), frames/s.

Run: tools/env.sh python3 bench/oni_speed.py [--frames 300] [--size 640 480] [--repeats 3]
"""
from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from bench_common import add_repeats  # noqa: E402
from where_pkg.openni.oni_file import OniWriter, read_oni_header  # noqa: E402
from where_pkg.openni.source import open_oni  # noqa: E402

STEPS = (("write", "write (`OniWriter`)"), ("check", "check the structure (`read_oni_header`)"),
         ("read", "read through libOpenNI2 (`open_oni`: open, check, play, copy out)"))


def one_run(path: str, frames: np.ndarray) -> dict[str, float]:
    """Frames/s of each step, once: write the file, check it, play it back."""
    count, height, width = frames.shape
    rates = {}
    if os.path.exists(path):
        os.unlink(path)     # each run writes a new file, as a recording does
    started = time.perf_counter()
    with OniWriter(path, width, height) as writer:
        for frame in frames:
            writer.write(frame)
    rates["write"] = count / (time.perf_counter() - started)
    started = time.perf_counter()
    read_oni_header(path)
    rates["check"] = count / (time.perf_counter() - started)
    started = time.perf_counter()
    with open_oni(path) as source:
        played = sum(1 for _ in source.frames())
    rates["read"] = played / (time.perf_counter() - started)
    if played != count:
        raise RuntimeError(f"{path}: libOpenNI2 played {played} frames of the {count} written")
    return rates


def main() -> int:
    parser = argparse.ArgumentParser(
        description="Write N random depth frames with OniWriter, check the file's structure, "
                    "then read every frame back through libOpenNI2 (manual playback, one "
                    "copy per frame) and print the rate of each step. The file goes to a "
                    "temporary folder (default: $TMPDIR), so the figures include that "
                    "disk's speed; the frames are drawn once, before timing.")
    parser.add_argument("--frames", type=int, default=300, help="frames (default: 300)")
    parser.add_argument("--size", type=int, nargs=2, default=(640, 480), metavar=("W", "H"),
                        help="frame size (default: 640 480)")
    add_repeats(parser, "runs (write, check and read each time)")
    parser.add_argument("--repeat", type=int, dest="repeats", help=argparse.SUPPRESS)
    parser.add_argument("--dir", help="folder for the temporary file")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    if args.frames < 1 or min(args.size) < 1 or args.repeats < 1:
        parser.error("need --frames, --size and --repeats >= 1")
    width, height = args.size
    rng = np.random.default_rng(args.seed)
    frames = rng.integers(0, 10000, size=(args.frames, height, width), dtype=np.uint16)
    with tempfile.TemporaryDirectory(dir=args.dir) as folder:
        path = os.path.join(folder, "bench.oni")
        runs = [one_run(path, frames) for _ in range(args.repeats)]
        size_mb = os.path.getsize(path) / 1e6
    print(f"{args.frames} frames {width}x{height} ({size_mb:.1f} MB, in the page cache after "
          f"the write); median and best of {args.repeats} run(s):\n")
    print("| step | frames/s median | best |")
    print("|---|---:|---:|")
    for key, label in STEPS:
        rates = [run[key] for run in runs]
        print(f"| {label} | {statistics.median(rates):,.0f} | {max(rates):,.0f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
