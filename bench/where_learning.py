"""What ``where`` learns of its units, how fast, and what the learning costs per frame.

Convergence: the paper layout's crowd with every unit's reports scattered by an isotropic
noise of a known sigma (the layout declares nothing, the rule starts from its 0.05 m prior),
as a stream at 30 Hz and as independent snapshots (people placed afresh, no unit names that
persist); the printed sigma is the median over units of the learnt along- and across-ray
sigma at each unit's typical range, after t seconds. Cost: median time per frame of the
same stream fused with learning on and off (``learn_errors``, ``self_calibration``) and
judging on and off (``reject_false``), once warmed up (the first 10 s, when every frame
teaches, are not timed).

Run: tools/env.sh python3 bench/where_learning.py [--repeats 3]
"""
from __future__ import annotations

import argparse
import os
import statistics
import sys
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from where_pkg.fusion import Fuser  # noqa: E402
from where_pkg.layout import layout_from_dict  # noqa: E402
from where_pkg.sim import Simulation, load_scenario, scenario_from_dict  # noqa: E402

SCENARIO = os.path.join(ROOT, "config", "scenarios", "paper_crowd.yaml")
CHECKPOINTS_S = (0.5, 1.0, 2.0, 5.0, 10.0)


def frames(noise: float, snapshot: bool, duration: float, seed: int = 1):
    data = dict(load_scenario(SCENARIO).data)
    data.update({"declare": False, "surface_bias": 0.0, "lateral_noise": 0.0,
                 "position_noise": noise, "snapshot": snapshot, "duration": duration,
                 "seed": seed})
    scenario = scenario_from_dict(data, source=f"{SCENARIO} (noise {noise})",
                                  base_dir=os.path.dirname(SCENARIO))
    return scenario, Simulation(scenario).run()


def with_options(layout, **options):
    data = layout.with_fusion("where").to_dict()
    data["fusion"]["where"] = options
    return layout_from_dict(data)


def learnt_sigma(fuser: Fuser) -> float:
    report = fuser.report()
    return statistics.median(0.5 * (v["sigma_along_m"] + v["sigma_across_m"])
                             for v in report.values())


def convergence(noise: float, snapshot: bool) -> list[float]:
    scenario, run = frames(noise, snapshot, max(CHECKPOINTS_S))
    fuser = Fuser(with_options(scenario.layout))
    out, marks = [], [int(round(t * scenario.rate)) for t in CHECKPOINTS_S]
    for k, frame in enumerate(run, start=1):
        fuser.fuse(frame.detections)
        if k in marks:
            out.append(learnt_sigma(fuser))
    return out


def per_frame_ms(layout, run, repeats: int, warm_up: int, **options) -> float:
    """Median time per frame of ``run`` after its first ``warm_up`` frames (not timed)."""
    times = []
    for _ in range(repeats):
        fuser = Fuser(with_options(layout, **options))
        for frame in run[:warm_up]:
            fuser.fuse(frame.detections)
        start = time.perf_counter()
        for frame in run[warm_up:]:
            fuser.fuse(frame.detections)
        times.append((time.perf_counter() - start) / (len(run) - warm_up) * 1000.0)
    return statistics.median(times)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=3, help="runs per cost figure")
    args = parser.parse_args(argv)
    print("| true sigma (m) | frames | " + " | ".join(f"{t:g} s" for t in CHECKPOINTS_S) + " |")
    print("|---|---|" + "---|" * len(CHECKPOINTS_S))
    for noise in (0.05, 0.1, 0.15, 0.2):
        for snapshot in (False, True):
            sigmas = convergence(noise, snapshot)
            print(f"| {noise:g} | {'snapshots' if snapshot else 'stream'} | "
                  + " | ".join(f"{s:.3f}" for s in sigmas) + " |")
    scenario, run = frames(0.05, False, 30.0)
    layout = scenario.layout
    warm_up = int(round(10.0 * scenario.rate))
    costs = {}
    for name, options in (("on", {}), ("no_errors", {"learn_errors": False}),
                          ("no_judging", {"reject_false": False}),
                          ("no_learning", {"learn_errors": False, "self_calibration": False}),
                          ("off", {"learn_errors": False, "self_calibration": False,
                                   "reject_false": False})):
        costs[name] = per_frame_ms(layout, run, args.repeats, warm_up, **options)
    on, no_errors, off = costs["on"], costs["no_errors"], costs["off"]
    no_judging = costs["no_judging"]
    n = np.mean([len(f.detections) for f in run])
    print(f"\nper frame after 10 s of warm-up, paper crowd, {n:.1f} detections a frame "
          f"(median of {args.repeats}):")
    print(f"- all learning and judging on: {on:.3f} ms")
    print(f"- error model off: {no_errors:.3f} ms (the error model adds "
          f"{100 * (on / no_errors - 1):+.1f} %)")
    print(f"- false reports and jumps not judged: {no_judging:.3f} ms (judging adds "
          f"{100 * (on / no_judging - 1):+.1f} %)")
    no_learning = costs["no_learning"]
    print(f"- error model and offsets off, judging on: {no_learning:.3f} ms (learning adds "
          f"{100 * (on / no_learning - 1):+.1f} %)")
    print(f"- all learning and judging off: {off:.3f} ms (together they add "
          f"{100 * (on / off - 1):+.1f} %)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
