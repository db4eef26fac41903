"""where_eval: score the fusion methods against ground truth, without a roscore.

  where_eval run [SUITE]        a suite of simulated scenarios x methods (config/eval/)
  where_eval bag BAG            a recorded ROS run: /where against /sim/people
  where_eval live               the same, live, on a running master
  where_eval kinectmultitrack   real two-Kinect skeleton logs (KinectMultiTrack CSV)
  where_eval wildtrack DIR      a multi-camera dataset in the Wildtrack/MultiviewX format

Each prints a Markdown table on stdout; ``--out DIR`` also writes CSV (and PNG plots for
suites). Exit status: 0 done, 2 bad input (the message names it).
"""
from __future__ import annotations

import argparse
import os
import sys
import time

from ..config import ConfigError, refused
from ..evaluation.scoring import DEFAULT_GATE

DEFAULT_OUT = "eval_out"


def _add_run(sub) -> None:
    from ..evaluation.suite import DEFAULT_SUITE
    p = sub.add_parser("run", help="score a suite of simulated scenarios",
                       description="Simulate every run of a suite, fuse the same frames with "
                                   "every method, score them, and report. Methods: the "
                                   "fusion rules, and where_oracle (where told the "
                                   "scenario's true error model, simulation only).")
    p.add_argument("suite", nargs="?", default=DEFAULT_SUITE,
                   help="suite file (default: config/eval/default.yaml; names are also "
                        "looked up in config/eval/)")
    p.add_argument("--out", default=DEFAULT_OUT,
                   help=f"folder for the CSV, the Markdown and the plots (default: "
                        f"{DEFAULT_OUT}/)")
    p.add_argument("--seeds", type=int, nargs="+", help="override the suite's seeds")
    p.add_argument("--duration", type=float, help="override the seconds per run")
    p.add_argument("--jobs", type=int, default=None,
                   help="worker processes (default: one per core)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(command=run_command)


def run_command(args) -> int:
    """``where_eval run``."""
    from ..evaluation.report import markdown, plot_sweeps, write_csv
    from ..evaluation.runner import ProgressBar, run_suite
    from ..evaluation.suite import load_suite

    if args.jobs is not None and args.jobs < 1:
        raise ConfigError(f"--jobs: need at least 1, got {args.jobs}")
    suite = load_suite(args.suite, seeds=args.seeds, duration=args.duration)
    started = time.monotonic()
    progress = None if args.quiet else ProgressBar(f"{suite.name}: {len(suite.runs)} runs")
    rows = run_suite(suite, jobs=args.jobs, progress=progress)
    text = markdown(suite, rows)
    os.makedirs(args.out, exist_ok=True)
    write_csv(rows, os.path.join(args.out, f"{suite.name}.csv"))
    with open(os.path.join(args.out, f"{suite.name}.md"), "w", encoding="utf-8") as handle:
        handle.write(text)
    plots = plot_sweeps(suite, rows, args.out)
    sys.stdout.write(text)
    if not args.quiet:
        print(f"where_eval: {len(suite.runs)} runs x {len(suite.methods)} methods in "
              f"{time.monotonic() - started:.0f} s; wrote {args.out}/{suite.name}.csv, "
              f".md and {len(plots)} plot(s)", file=sys.stderr)
    return 0


def _add_recorded(sub) -> None:
    p = sub.add_parser("bag", help="score a rosbag of /where against /sim/people",
                       description="Score a recorded ROS run: each /where message against "
                                   "/sim/people, who was seen judged from the units' "
                                   "/<sensor>/detector messages in the bag.")
    p.add_argument("bag", help="the .bag file (record /where, /sim/people and every "
                               "/<sensor>/detector)")
    _recorded_options(p, layout_required=True)
    p.set_defaults(command=_bag)
    p = sub.add_parser("live", help="score a running PSN for a while",
                       description="Subscribe to /where, /sim/people and the units on a "
                                   "running master, then score what came.")
    p.add_argument("--seconds", type=float, default=20.0, help="how long (default 20)")
    _recorded_options(p, layout_required=False)
    p.set_defaults(command=_live)


def _recorded_options(p, layout_required: bool) -> None:
    p.add_argument("--layout", required=layout_required,
                   help="the PSN layout file (or a name in config/)"
                        + ("" if layout_required else "; default: /psn on the parameter "
                                                      "server"))
    p.add_argument("--gate", type=float, default=DEFAULT_GATE,
                   help=f"floor-plane match gate, m (default {DEFAULT_GATE})")
    p.add_argument("--out", help="also write the figures as CSV into this folder")


def _bag(args) -> int:
    from ..ros.eval_live import bag_command
    return bag_command(args)


def _live(args) -> int:
    if not args.seconds > 0:
        raise ConfigError(f"--seconds: need a positive number, got {args.seconds}")
    from ..ros.eval_live import live_command
    return live_command(args)


def _add_wildtrack(sub) -> None:
    p = sub.add_parser("wildtrack", help="score a Wildtrack/MultiviewX-format dataset",
                       description="Read calibrations/ and annotations_positions/ of a "
                                   "Wildtrack-format dataset; each visible box becomes a "
                                   "detection of its camera (floor point under the box's "
                                   "bottom centre, with depth-like noise); the annotated "
                                   "floor points are the truth.")
    p.add_argument("root", help="the dataset folder")
    p.add_argument("--format", choices=("wildtrack", "multiviewx"), default="wildtrack",
                   help="wildtrack: tvec in cm, 480-wide grid from (-3, -9) m; multiviewx: "
                        "tvec in m, 1000-wide grid from (0, 0) (default wildtrack)")
    p.add_argument("--depth-noise", type=float, default=0.0015,
                   help="sigma along the ray = this * z^2, m (default 0.0015, Kinect-like)")
    p.add_argument("--lateral-noise", type=float, default=0.03,
                   help="sigma across the ray, m (default 0.03)")
    p.add_argument("--seed", type=int, default=0, help="noise seed (default 0)")
    p.add_argument("--max-frames", type=int, help="only the first N annotated frames")
    p.add_argument("--methods", nargs="+", help="fusion methods (default: all)")
    p.add_argument("--gate", type=float, default=DEFAULT_GATE,
                   help=f"floor-plane match gate, m (default {DEFAULT_GATE})")
    p.add_argument("--out", help="also write the figures as CSV into this folder")
    p.set_defaults(command=wildtrack_command)


def wildtrack_command(args) -> int:
    """``where_eval wildtrack``."""
    from ..datasets import MULTIVIEWX_GRID, WILDTRACK_GRID, DetectionNoise, read_wildtrack
    multiviewx = args.format == "multiviewx"
    noise = DetectionNoise(depth=args.depth_noise, lateral=args.lateral_noise)
    dataset = read_wildtrack(args.root, unit="m" if multiviewx else "cm",
                             grid=MULTIVIEWX_GRID if multiviewx else WILDTRACK_GRID,
                             noise=noise, seed=args.seed, max_frames=args.max_frames)
    print(f"where_eval: {dataset.name}: {len(dataset.frames)} frames, "
          f"{len(dataset.layout.sensor_ids)} cameras, {dataset.skipped} boxes skipped",
          file=sys.stderr)
    return _report_rows(dataset.name, dataset.layout, dataset.frames, args)


def _add_kinectmultitrack(sub) -> None:
    p = sub.add_parser("kinectmultitrack", help="score real two-Kinect skeleton logs",
                       description="Read KinectMultiTrack CSV logs (one or two people seen by "
                                   "two Kinect v2 sensors; torso joint as the detection) and "
                                   "score each method's count against the true count.")
    p.add_argument("paths", nargs="+", help="CSV files or folders (searched recursively)")
    p.add_argument("--torso", default="SpineMid", help="joint used as the detection "
                                                       "(default SpineMid)")
    p.add_argument("--by-scenario", action="store_true",
                   help="also one line per scenario of each file")
    p.add_argument("--methods", nargs="+", help="fusion methods (default: all)")
    p.add_argument("--out", help="also write the figures as CSV into this folder")
    p.set_defaults(command=kinectmultitrack_command)


def kinectmultitrack_command(args) -> int:
    """``where_eval kinectmultitrack``: a line per study (and scenario), count exact and MAE
    per method."""
    import csv

    from ..datasets import read_studies, read_study, score_study
    from ..evaluation.suite import default_methods

    methods = args.methods or default_methods()
    studies = []
    for path in args.paths:
        if os.path.isdir(path):
            studies += read_studies(path, torso=args.torso)
        else:
            studies.append(read_study(path, torso=args.torso))
    head = ["study", "config", "scenarios", "frames", "true 1 / 2"] + [
        f"{m} exact / MAE" for m in methods]
    lines = ["| " + " | ".join(head) + " |", "|---|---:|---|---:|---:|" + "---:|" * len(methods)]
    records = []
    for k, study in enumerate(studies):
        print(f"where_eval: {k + 1}/{len(studies)} {study.name}", file=sys.stderr)
        parts = [study]
        if args.by_scenario and len(study.scenarios) > 1:
            parts += [study.only(s) for s in study.scenarios]
        for part in parts:
            scores = score_study(part, methods)
            scenarios = ",".join(str(s) for s in part.scenarios)
            cells = [study.name, str(study.config), scenarios, str(len(part.frames)),
                     f"{part.true_counts.count(1)} / {part.true_counts.count(2)}"]
            cells += [f"{100 * scores[m].exact:.1f} % / {scores[m].mae:.3f}" for m in methods]
            lines.append("| " + " | ".join(cells) + " |")
            records += [{"study": study.name, "config": study.config, "scenarios": scenarios,
                         "method": m, **scores[m].to_dict()} for m in methods]
    sys.stdout.write("\n".join(lines) + "\n")
    if args.out:
        os.makedirs(args.out, exist_ok=True)
        with open(os.path.join(args.out, "kinectmultitrack.csv"), "w", newline="") as handle:
            writer = csv.DictWriter(handle, list(records[0]))
            writer.writeheader()
            writer.writerows(records)
    return 0


def _report_rows(name: str, layout, frames, args) -> int:
    """Score recorded frames with every method; the table on stdout, CSV with --out."""
    from ..evaluation.report import base_table, write_csv
    from ..evaluation.runner import score_frames
    from ..evaluation.suite import default_methods

    methods = args.methods or default_methods()
    rows = score_frames(layout, frames, methods, args.gate,
                        identity={"group": "base", "case": name, "x": None, "seed": None})
    sys.stdout.write(base_table(rows) + "\n")
    if args.out:
        os.makedirs(args.out, exist_ok=True)
        write_csv(rows, os.path.join(args.out, f"{name}.csv"))
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="where_eval", description=__doc__.split("\n\n")[0].split(": ", 1)[1],
        epilog=__doc__.split("\n\n", 1)[1], formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="name", metavar="COMMAND")
    _add_run(sub)
    _add_recorded(sub)
    _add_kinectmultitrack(sub)
    _add_wildtrack(sub)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "command", None):
        parser.print_help(sys.stderr)
        return 2
    try:
        return args.command(args)
    except (ConfigError, ValueError, OSError) as err:
        return refused("where_eval", err)


if __name__ == "__main__":
    sys.exit(main())
