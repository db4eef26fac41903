"""``where_fuse``: offline fusion of a JSON-lines file of unit detections (no roscore)."""
from __future__ import annotations

import argparse
import json
import sys
import time
from typing import IO, Sequence

from ..detections import DetectionError
from ..fusion import RULES, Fuser
from ..heap import freeze_start_up
from ..jsonl import FrameFormatError, format_output, parse_frame, stamp_of
from ..config import ConfigError, refused
from ..layout import named_layout

PROGRESS_EVERY_S = 2.0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="where_fuse",
        description="Fuse the humans detected by PSN units, one frame per input line, into "
                    "one set of people per frame (positions in the psn frame).",
        epilog='Input line: {"stamp": 0.0, "detections": [{"sensor": "id1", "name": "p01", '
               '"position": [x, y, z], "roi": [x, y, w, h]}]} with positions in the '
               "sensor's optical frame. A malformed line is reported with its number and "
               "gives an output frame with no humans and an \"error\" field.")
    parser.add_argument("input", nargs="?", default="-",
                        help="detections, JSON lines (default: standard input)")
    parser.add_argument("--config", required=True,
                        help="PSN layout YAML (calibration and fusion settings): a file, or "
                             "the name of one in the package's config/ (e.g. paper.yaml)")
    parser.add_argument("--method", choices=sorted(RULES),
                        help="fusion rule (default: the config's fusion.method)")
    parser.add_argument("--threshold", type=float, metavar="M",
                        help="distance threshold Td in metres for the paper and distance rules "
                             "(default: the config's fusion.distance_threshold)")
    parser.add_argument("-o", "--output", default="-", help="output file (default: stdout)")
    parser.add_argument("--quiet", action="store_true", help="no progress or summary on stderr")
    parser.add_argument("--report", metavar="FILE",
                        help="also write what the rule learnt of each unit (where: pairs, "
                             "offsets, bias, noise along and across its rays) as JSON to FILE "
                             "(- for stderr); the summary on stderr gives it in short anyway")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        layout = named_layout(args.config, "--config").with_fusion(args.method, args.threshold)
    except ConfigError as err:
        return refused("where_fuse", err)
    try:
        source = sys.stdin if args.input == "-" else open(args.input, encoding="utf-8")
    except OSError as err:
        return refused("where_fuse", f"cannot read {args.input}: {err.strerror}")
    try:
        sink = sys.stdout if args.output == "-" else open(args.output, "w", encoding="utf-8")
    except OSError as err:
        return refused("where_fuse", f"cannot write {args.output}: {err.strerror}")
    name = "<stdin>" if args.input == "-" else args.input
    fuser = Fuser(layout)
    freeze_start_up()
    with source, sink:
        frames, bad = fuse_stream(fuser, source, sink, name, quiet=args.quiet)
    learnt = fuser.report()
    if not args.quiet:
        print(f"where_fuse: {frames} frames fused with '{layout.fusion.method}', "
              f"{bad} malformed", file=sys.stderr)
        for sensor, v in learnt.items():
            print(f"where_fuse: learnt {sensor}: {v['pairs']} pairs, shift {v['shift_m']} m, "
                  f"turn {v['turn_deg']} deg, bias {v['bias_m']} m, lag {v['lag_frames']} "
                  f"frames, noise {v['sigma_along_m']} m along / {v['sigma_across_m']} m "
                  f"across at {v['range_m']} m{_widened(v)}, detects "
                  f"{v['detection_rate']:.0%} of people "
                  f"in view ({'a witness' if v['witness'] else 'not yet a witness'}), "
                  f"{v['rejected']} reports judged false, {v['held_jumps']} jumps held, "
                  f"people reported at {_band(v)}", file=sys.stderr)
    if args.report:
        text = json.dumps(learnt, indent=2, sort_keys=True)
        if args.report == "-":
            print(text, file=sys.stderr)
        else:
            try:
                with open(args.report, "w", encoding="utf-8") as handle:
                    handle.write(text + "\n")
            except OSError as err:
                return refused("where_fuse", f"cannot write {args.report}: {err.strerror}")
    return 0


def _widened(learnt: dict) -> str:
    """How much the steps of the unit's tracks and the reach of its lone pairs widened its
    noise, if at all."""
    along, across = learnt.get("widened_by_steps", (1.0, 1.0))
    near = learnt.get("widened_by_near_pairs", 1.0)
    parts = []
    if max(along, across) > 1.0:
        parts.append(f"x{along} along, x{across} across from its tracks' steps")
    if near > 1.0:
        parts.append(f"x{near} from how near its lone pairs had to be")
    return f" ({'; '.join(parts)})" if parts else ""


def _band(learnt: dict) -> str:
    """A unit's learnt band of report heights, as the summary line says it."""
    if learnt.get("height_m") is None:
        return "heights not learnt yet"
    return f"{learnt['height_m']} ± {learnt['height_spread_m']} m high"


def fuse_stream(fuser: Fuser, source: IO[str], sink: IO[str], name: str,
                quiet: bool = False) -> tuple[int, int]:
    """Fuse line by line; returns (frames, malformed). Blank lines are skipped."""
    frames = bad = 0
    last_report = time.monotonic()
    for number, line in enumerate(source, start=1):
        if not line.strip():
            continue
        frames += 1
        try:
            stamp, detections = parse_frame(line)
            humans = fuser.fuse(detections, stamp=stamp)
            out = format_output(stamp, humans, rejected=fuser.rejected)
        except (FrameFormatError, DetectionError) as err:
            bad += 1
            if not quiet:
                print(f"where_fuse: {name}:{number}: {err}; frame skipped", file=sys.stderr)
            out = format_output(stamp_of(line), [], error=f"line {number}: {err}")
        sink.write(out + "\n")
        if not quiet and sys.stderr.isatty() and time.monotonic() - last_report > PROGRESS_EVERY_S:
            last_report = time.monotonic()
            print(f"where_fuse: {frames} frames ...", file=sys.stderr)
    return frames, bad


if __name__ == "__main__":   # python3 -m where_pkg.cli.fuse (where_demo runs it so)
    sys.exit(main())
