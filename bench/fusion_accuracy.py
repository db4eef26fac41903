"""Fusion accuracy on simulated crowds: every method on every crowd scenario, one table.

Run: tools/env.sh python3 bench/fusion_accuracy.py [--duration S] [--seeds N]
     [--calibration-error M DEG] [SCENARIO ...]
Default: config/scenarios/*_crowd.yaml and *_border.yaml, 60 s each, seeds 1..3.
"""
from __future__ import annotations

import argparse
import glob
import os
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from where_pkg.fusion import Fuser  # noqa: E402
from where_pkg.scoring import Scorer  # noqa: E402
from where_pkg.layout import read_yaml  # noqa: E402
from where_pkg.sim import Simulation, load_scenario, scenario_from_dict  # noqa: E402

METHODS = ("where", "paper", "distance")


def evaluate(scenario, methods=METHODS):
    """Score every method on one simulated run (the same frames for each)."""
    frames = Simulation(scenario).run()
    results = {}
    for method in methods:
        fuser, scorer = Fuser(scenario.layout.with_fusion(method)), Scorer()
        for frame in frames:
            scorer.add(fuser.fuse(frame.detections), frame)
        results[method] = scorer.result()
    return results


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenarios", nargs="*", help="scenario files (default: the crowds)")
    parser.add_argument("--duration", type=float, default=60.0, help="seconds per run")
    parser.add_argument("--seeds", type=int, default=3, help="runs per scenario (seeds 1..N)")
    parser.add_argument("--calibration-error", type=float, nargs=2, metavar=("M", "DEG"),
                        help="override every scenario's calibration error (sigma: metres "
                             "per axis, degrees of yaw)")
    args = parser.parse_args(argv)
    paths = args.scenarios or sorted(
        glob.glob(os.path.join(ROOT, "config", "scenarios", "*_crowd.yaml"))
        + glob.glob(os.path.join(ROOT, "config", "scenarios", "*_border.yaml")))
    print("| scenario | seed | method | frames | count exact | count MAE | MODA | "
          "false merges | duplicates | RMSE m |")
    print("|---|---:|---|---:|---:|---:|---:|---:|---:|---:|")
    started = time.monotonic()
    for path in paths:
        base = load_scenario(path)
        if args.calibration_error:
            data = read_yaml(path, "scenario")
            data["calibration_error"] = dict(zip(("translation", "rotation"),
                                                 args.calibration_error))
            base = scenario_from_dict(data, source=path, base_dir=os.path.dirname(path))
        for seed in range(1, args.seeds + 1):
            scenario = base.with_overrides(seed=seed, duration=args.duration)
            for method, r in evaluate(scenario).items():
                print(f"| {os.path.basename(path)[:-5]} | {seed} | {method} | {r.frames} | "
                      f"{100 * r.count_exact_rate:.1f} % | {r.count_mae:.3f} | {r.moda:.4f} | "
                      f"{r.false_merges} | {r.duplicates} | {r.rmse:.3f} |", flush=True)
    print(f"\n({time.monotonic() - started:.0f} s)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
