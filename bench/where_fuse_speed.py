"""`where_fuse` end to end: wall time of the command on a simulated detections file, frames/s.

The detections come from ``where_sim`` on a scenario (default: paper_crowd.yaml, 60 s at
30 Hz); each method's ``where_fuse`` run is timed as a whole process (interpreter start-up,
reading and parsing the JSON lines, fusing, writing), and so is its run on an empty input, the
fixed start-up cost. Every figure is the median of --repeats runs.

Run: tools/env.sh python3 bench/where_fuse_speed.py [--scenario paper_crowd.yaml]
         [--duration S] [--repeats 3] [--methods where paper distance]
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

import yaml

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from bench_common import add_repeats  # noqa: E402
from where_pkg.fusion import RULES  # noqa: E402
from where_pkg.sim.single import load_named_scenario, resolve_scenario  # noqa: E402


def command(name: str) -> list[str]:
    """The project's command ``name`` run by this interpreter (what tools/env.sh runs)."""
    return [sys.executable, os.path.join(ROOT, "scripts", name)]


def wall_seconds(argv: list[str], env: dict[str, str]) -> float:
    """Wall time of one run of ``argv``; its stderr in the error if it fails."""
    start = time.perf_counter()
    out = subprocess.run(argv, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                         text=True)
    seconds = time.perf_counter() - start
    if out.returncode != 0:
        raise RuntimeError(f"{' '.join(argv)} failed ({out.returncode}): {out.stderr.strip()}")
    return seconds


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenario", default="paper_crowd.yaml",
                        help="scenario file or name in config/scenarios (default: %(default)s)")
    parser.add_argument("--duration", type=float,
                        help="seconds simulated (default: the scenario's)")
    parser.add_argument("--methods", nargs="+", default=["where", "paper", "distance"],
                        choices=sorted(RULES), help="fusion rules timed (default: all three)")
    add_repeats(parser)
    args = parser.parse_args(argv)
    if args.duration is not None and args.duration <= 0:
        parser.error(f"--duration must be > 0, got {args.duration}")
    scenario_path = str(resolve_scenario(args.scenario, "--scenario"))
    layout = load_named_scenario(scenario_path).layout
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [ROOT] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]))
    with tempfile.TemporaryDirectory() as folder:
        config = layout.source
        if not os.path.isfile(config):      # an inline or random layout: write it out
            config = os.path.join(folder, "layout.yaml")
            with open(config, "w") as handle:
                yaml.safe_dump(layout.to_dict(), handle)
        shown_config = os.path.relpath(config, ROOT) if config == layout.source else "LAYOUT"
        detections = os.path.join(folder, "det.jsonl")
        empty = os.path.join(folder, "empty.jsonl")
        output = os.path.join(folder, "out.jsonl")
        open(empty, "w").close()
        sim = command("where_sim") + ["--scenario", scenario_path, "-o", detections, "--quiet"]
        if args.duration is not None:
            sim += ["--duration", str(args.duration)]
        wall_seconds(sim, env)
        with open(detections) as handle:
            lines = [json.loads(line) for line in handle if line.strip()]
        frames, count = len(lines), sum(len(line["detections"]) for line in lines)

        def fuse(method: str, source: str) -> list[float]:
            argv = command("where_fuse") + ["--config", config, "--method", method, source,
                                            "-o", output, "--quiet"]
            return [wall_seconds(argv, env) for _ in range(args.repeats)]

        fuse(args.methods[0], empty)        # warm-up: the interpreter's files into the cache
        # Each method's own start-up: only where loads its compiled kernels.
        rows = [(m, statistics.median(fuse(m, empty)), statistics.median(fuse(m, detections)))
                for m in args.methods]
    print(f"`where_sim --scenario {os.path.relpath(scenario_path, ROOT)} -o det.jsonl`: "
          f"{frames:,} frames, {count:,} detections; `where_fuse --config {shown_config} "
          f"--method M det.jsonl -o out.jsonl --quiet` timed as a whole, interpreter start-up "
          f"included (*start-up*: the same on an empty input); median of {args.repeats} "
          f"run(s)\n")
    print("| method | start-up | wall time | frames/s incl. start-up | frames/s less start-up |")
    print("|---|---:|---:|---:|---:|")
    for method, startup, seconds in rows:
        net = seconds - startup         # not above 0 for a tiny input on a noisy machine
        print(f"| {method} | {startup:.2f} s | {seconds:.2f} s | {frames / seconds:,.0f} | "
              f"{f'{frames / net:,.0f}' if net > 0 else '-'} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
