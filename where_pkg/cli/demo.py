"""``where_demo``: the main job of `make demo` — the paper's figures and a simulated walk,
fused by every method with the real commands, scored against the ground truth."""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
from typing import Sequence

from ..fusion import RULES, Fuser
from ..jsonl import parse_output
from ..paths import CONFIG_DIR, SCENE_DIR
from ..sim.scenes import load_scene
from ..evaluation.scoring import Scorer
from ..sim import read_truth

METHODS = ("where", "paper", "distance")
#: The commands the demo shows, and the modules that are they (run with this interpreter,
#: so the demo works from a checkout and an install space alike).
COMMANDS = {"where_sim": "where_pkg.cli.sim", "where_fuse": "where_pkg.cli.fuse"}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="where_demo",
        description="Fuse the paper's figure scenes with every method, then simulate a walk "
                    "in the paper's PSN with where_sim, fuse it with where_fuse and score "
                    "the result against the ground truth.")
    parser.add_argument("--scenario", default=os.path.join(CONFIG_DIR, "scenarios",
                                                           "paper_walk.yaml"),
                        help="simulation scenario (default: the package's "
                             "config/scenarios/paper_walk.yaml)")
    parser.add_argument("--config", default=os.path.join(CONFIG_DIR, "paper.yaml"),
                        help="layout the fusion uses (default: the package's config/paper.yaml)")
    parser.add_argument("--out", default=os.path.join("out", "demo"),
                        help="folder for the files it writes (default: out/demo in the "
                             "current directory)")
    return parser


def figures() -> None:
    print(f"The paper's figures ({SCENE_DIR}/fig*.yaml): humans kept per method\n")
    print("| scene | detections | " + " | ".join(METHODS) + " | the paper says |")
    print("|---|---:|" + "---:|" * len(METHODS) + "---|")
    for name in sorted(f for f in os.listdir(SCENE_DIR) if f.startswith("fig")):
        scene = load_scene(os.path.join(SCENE_DIR, name))
        counts = [len(Fuser(scene.layout.with_fusion(m)).fuse(scene.detections))
                  for m in METHODS]
        said = ", ".join(f"{m} {c}" for m, c in sorted(scene.expected_count.items()))
        print(f"| {name[:-5]} | {len(scene.detections)} | "
              + " | ".join(map(str, counts)) + f" | {said} |")


def run(command: str, *args: str) -> None:
    """Show ``command args`` as a user would type it, and run it."""
    print("$ " + " ".join((command, *args)), flush=True)
    subprocess.run([sys.executable, "-m", COMMANDS[command], *args], check=True)


def simulated_walk(args) -> None:
    out = os.path.abspath(args.out)
    os.makedirs(out, exist_ok=True)
    detections = os.path.join(out, "detections.jsonl")
    truth = os.path.join(out, "truth.jsonl")
    scenario, config = os.path.abspath(args.scenario), os.path.abspath(args.config)
    print(f"\nA simulated walk ({scenario}), with the commands:\n")
    run("where_sim", "--scenario", scenario, "-o", detections, "--truth", truth)
    outputs = {}
    for method in METHODS:
        outputs[method] = os.path.join(out, f"where_{method}.jsonl")
        run("where_fuse", "--config", config, "--method", method, detections,
            "-o", outputs[method])
    print("\n| method | frames | count exact | MODA | false merges | duplicates | RMSE m |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for method, path in outputs.items():
        scorer = Scorer()
        with open(truth, encoding="utf-8") as t, open(path, encoding="utf-8") as f:
            for truth_frame, line in zip(read_truth(t, truth), f):
                scorer.add(parse_output(line)[1], truth_frame)
        r = scorer.result()
        print(f"| {method} | {r.frames} | {100 * r.count_exact_rate:.1f} % | {r.moda:.4f} | "
              f"{r.false_merges} | {r.duplicates} | {r.rmse:.3f} |")
    print(f"\nFiles: {out}/ (detections, truth, one output per "
          "method). One output line:")
    with open(outputs["where"], encoding="utf-8") as f:
        busiest = max(f, key=lambda line: line.count('"merged":[{'))
    print(busiest.strip()[:600])


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    assert set(METHODS) <= set(RULES)
    figures()
    try:
        simulated_walk(args)
    except subprocess.CalledProcessError as err:
        print(f"where_demo: a step failed (exit {err.returncode}): {' '.join(err.cmd)}",
              file=sys.stderr)
        return 1
    return 0
