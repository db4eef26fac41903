"""Exact-count share of where with self-calibration off and on, same simulated runs.

Run: tools/env.sh python3 bench/self_calibration.py
"""
import os
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from where_pkg.fusion import Fuser  # noqa: E402
from where_pkg.layout import layout_from_dict  # noqa: E402
from where_pkg.evaluation.scoring import Scorer  # noqa: E402
from where_pkg.sim import Simulation, load_scenario  # noqa: E402


def main() -> int:
    for name in ("ring6_crowd", "paper_crowd", "paper_border"):
        base = load_scenario(os.path.join(ROOT, "config", "scenarios", f"{name}.yaml"))
        for seed in (1, 2, 3):
            scenario = base.with_overrides(seed=seed, duration=60)
            frames = Simulation(scenario).run()
            shares = []
            for enabled in (False, True):
                data = scenario.layout.to_dict()
                data["fusion"] = {"method": "where", "where": {"self_calibration": enabled}}
                fuser, scorer = Fuser(layout_from_dict(data)), Scorer()
                for frame in frames:
                    scorer.add(fuser.fuse(frame.detections), frame)
                shares.append(f"{100 * scorer.result().count_exact_rate:.1f} %")
            print(f"{name} seed {seed}: self_calibration off / on: {' / '.join(shares)}",
                  flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
