"""``where_sim``: simulate a scenario's unit detections (``where_fuse`` input) and ground truth."""
from __future__ import annotations

import argparse
import json
import sys
import time
from contextlib import ExitStack
from typing import IO, Sequence

import yaml

from ..config import ConfigError, refused
from ..sim import Simulation, detections_to_json, truth_to_json
from ..sim.single import load_named_scenario

PROGRESS_EVERY_S = 2.0


def build_parser() -> argparse.ArgumentParser:
    """The command line of ``where_sim``."""
    parser = argparse.ArgumentParser(
        prog="where_sim",
        description="Simulate people walking in a PSN and what each unit detects, with "
                    "calibration error, depth noise, occlusion, misses and false positives. "
                    "Writes one frame per line, the input format of where_fuse.",
        epilog='Detections line: {"stamp": 0.0, "detections": [{"sensor": "id1", "name": '
               '"p01", "position": [x, y, z], "roi": [x, y, w, h]}]} (optical frame). '
               'Truth line: {"stamp": 0.0, "people": [{"id": "h01", "floor": [x, y, 0], '
               '"torso": [x, y, z], "seen_by": ["id1"]}], "sources": [{"sensor": "id1", '
               '"name": "p01", "person": "h01"}]} (psn). Scenario keys: see '
               "where_pkg/sim/scenario.py and config/scenarios/.")
    parser.add_argument("--scenario", required=True,
                        help="scenario YAML file, or the name of one in the package's "
                             "config/scenarios/ (e.g. paper_walk.yaml)")
    parser.add_argument("-o", "--output", default="-",
                        help="detections, JSON lines (default: stdout)")
    parser.add_argument("--truth", metavar="FILE", help="also write the ground truth here")
    parser.add_argument("--seed", type=int, help="random seed (default: the scenario's)")
    parser.add_argument("--duration", type=float, metavar="S",
                        help="seconds to simulate (default: the scenario's)")
    parser.add_argument("--layout-out", metavar="FILE",
                        help="also write the layout simulated with (its sensors' measurement "
                             "declared unless the scenario says declare: false), for where_fuse")
    parser.add_argument("--quiet", action="store_true", help="no progress or summary on stderr")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``where_sim``; 0 on success, 2 on a bad scenario or an unwritable output."""
    args = build_parser().parse_args(argv)
    try:
        scenario = load_named_scenario(args.scenario, "--scenario").with_overrides(
            args.seed, args.duration)
    except ConfigError as err:
        return refused("where_sim", err)
    with ExitStack() as stack:
        try:
            sink = (sys.stdout if args.output == "-"
                    else stack.enter_context(open(args.output, "w", encoding="utf-8")))
            truth = (stack.enter_context(open(args.truth, "w", encoding="utf-8"))
                     if args.truth else None)
            if args.layout_out:
                with open(args.layout_out, "w", encoding="utf-8") as handle:
                    write_layout(scenario, handle)
        except OSError as err:
            return refused("where_sim", f"cannot write {err.filename}: {err.strerror}")
        started = time.monotonic()
        try:
            detections = run(Simulation(scenario), sink, truth, args.quiet)
        except ConfigError as err:
            return refused("where_sim", err)
    if not args.quiet:
        print(f"where_sim: {scenario.n_frames} frames, {detections} detections of "
              f"{scenario.n_people} people by {len(scenario.layout.sensor_ids)} units "
              f"in {time.monotonic() - started:.1f} s", file=sys.stderr)
    return 0


def write_layout(scenario, stream: IO[str]) -> None:
    """The scenario's layout as YAML (``where_fuse --config`` reads it)."""
    stream.write(f"# The layout where_sim simulated {scenario.source} with.\n")
    yaml.safe_dump(scenario.layout.to_dict(), stream, sort_keys=False)


def run(sim: Simulation, sink: IO[str], truth: IO[str] | None, quiet: bool = False) -> int:
    """Write the run's frames (and truth); returns the number of detections."""
    count = 0
    last_report = time.monotonic()
    for k, frame in enumerate(sim.frames(), start=1):
        sink.write(json.dumps(detections_to_json(frame)) + "\n")
        if truth is not None:
            truth.write(json.dumps(truth_to_json(frame)) + "\n")
        count += len(frame.detections)
        if not quiet and sys.stderr.isatty() and time.monotonic() - last_report > PROGRESS_EVERY_S:
            last_report = time.monotonic()
            print(f"where_sim: {k}/{sim.n_frames} frames ...", file=sys.stderr)
    return count


if __name__ == "__main__":   # python3 -m where_pkg.cli.sim (where_demo runs it so)
    sys.exit(main())
