#!/usr/bin/env python3
"""How fast .oni depth recordings are written (where_pkg.oni) and played (libOpenNI2), frames/s.

Run: tools/env.sh python3 bench/oni_speed.py [--frames 300] [--size 640 480]
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from where_pkg.oni import OniWriter, read_oni_header  # noqa: E402
from where_pkg.openni_source import open_oni  # noqa: E402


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
    parser.add_argument("--repeat", type=int, default=3,
                        help="runs; the best of them is reported (default: 3)")
    parser.add_argument("--dir", help="folder for the temporary file")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    width, height = args.size
    rng = np.random.default_rng(args.seed)
    frames = rng.integers(0, 10000, size=(args.frames, height, width), dtype=np.uint16)
    best = {"write": 0.0, "check": 0.0, "read": 0.0}
    with tempfile.TemporaryDirectory(dir=args.dir) as folder:
        path = os.path.join(folder, "bench.oni")
        for _ in range(args.repeat):
            started = time.perf_counter()
            with OniWriter(path, width, height) as writer:
                for frame in frames:
                    writer.write(frame)
            best["write"] = max(best["write"], args.frames / (time.perf_counter() - started))
            started = time.perf_counter()
            read_oni_header(path)
            best["check"] = max(best["check"], args.frames / (time.perf_counter() - started))
            started = time.perf_counter()
            with open_oni(path) as source:
                count = sum(1 for _ in source.frames())
            best["read"] = max(best["read"], count / (time.perf_counter() - started))
            assert count == args.frames, (count, args.frames)
        size_mb = os.path.getsize(path) / 1e6
    print(f"{args.frames} frames {width}x{height} ({size_mb:.1f} MB), best of {args.repeat}:")
    print(f"  write (OniWriter)              {best['write']:8.0f} frames/s")
    print(f"  check (read_oni_header)        {best['check']:8.0f} frames/s")
    print(f"  read (open_oni, libOpenNI2)    {best['read']:8.0f} frames/s  "
          f"(open + check + play + copy)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
