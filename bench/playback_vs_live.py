"""A recorded PSN played back against the live simulation of the same scene (issue 17).

The scenario is recorded with ``where_record_oni --scenario`` (one ``.oni`` per sensor, the
truth, the calibration), then run four ways, each with a roscore of its own and scored by
``where_eval live`` for ``--seconds`` after ``--warm-up`` seconds (the units learn their
backgrounds):

- *live*: ``psn.launch scenario:=S`` (simulated depth units at the recording's size);
- *played*: ``psn.launch source:=openni2 config:=DIR/layout.yaml truth:=DIR/truth.jsonl
  loop:=true``: the units play the recordings on one clock, the truth on /sim/people;
- each again with ``--busy`` processes spinning (default 2: both cores of this machine).

``where_eval live`` scores /where against the people the units report (/sim/people and the
units' detectors), the same way in all four runs.

A played recording is one draw of the scene's noise and timing, played the same way every
time; a live run draws afresh. ``--seeds`` gives several scenes (the scenario with each
seed: other walks), each recorded and run four ways, and the median of played less live.

Run: tools/env.sh python3 bench/playback_vs_live.py [--scenario FILE] [--seconds 40]
     [--seeds 1 2 3]
"""
from __future__ import annotations

import argparse
import csv
import multiprocessing
import os
import subprocess
import sys
import tempfile
import statistics
import time

import yaml

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from bench_common import master_up, stop_launch, wait_for  # noqa: E402
from where_pkg.ros.common import free_port  # noqa: E402
from where_pkg.sim.scenario import load_scenario  # noqa: E402

SHOWN = (("count_exact_rate", "count exact"), ("moda", "MODA"), ("idf1", "IDF1"),
         ("rmse", "RMSE m"))


def spin() -> None:
    """A busy loop (the load of the loaded runs)."""
    while True:
        pass


def scored_run(launch_args: list[str], warm_up: float, seconds: float, busy: int,
               out: str) -> dict[str, float]:
    """One run of psn.launch with ``launch_args`` on a master of its own, ``busy`` busy
    processes from the start; the figures of ``where_eval live`` after ``warm_up`` s."""
    port = free_port()
    env = {**os.environ, "ROS_MASTER_URI": f"http://127.0.0.1:{port}"}
    loads = [multiprocessing.Process(target=spin, daemon=True) for _ in range(busy)]
    for load in loads:
        load.start()
    launch = subprocess.Popen(["roslaunch", "-p", str(port), "where_pkg", "psn.launch",
                               *launch_args], env=env, stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        wait_for(lambda: launch.poll() is not None or master_up(env["ROS_MASTER_URI"]),
                 f"the master of psn.launch on port {port}")
        time.sleep(warm_up)
        if launch.poll() is not None:
            raise RuntimeError(f"psn.launch {' '.join(launch_args)} exited with "
                               f"{launch.returncode}")
        done = subprocess.run(["where_eval", "live", "--seconds", str(seconds), "--out", out],
                              env=env, capture_output=True, text=True)
        if done.returncode != 0:
            raise RuntimeError(f"where_eval live failed: {done.stderr[-2000:]}")
        with open(os.path.join(out, "live.csv"), encoding="utf-8") as stream:
            row = next(csv.DictReader(stream))
        return {key: float(row[key]) for key, _ in SHOWN}
    finally:
        stop_launch(launch)
        for load in loads:
            load.terminate()
            load.join()


def seeded_scenario(path: str, seed: int, folder: str) -> str:
    """A copy of the scenario file with another ``seed``, its layout written inline (the
    copy lives elsewhere than the file names it)."""
    with open(path, encoding="utf-8") as stream:
        data = yaml.safe_load(stream)
    data["seed"] = seed
    data["layout"] = load_scenario(path).layout.to_dict()
    out = os.path.join(folder, f"seed{seed}.yaml")
    with open(out, "w", encoding="utf-8") as stream:
        yaml.safe_dump(data, stream, sort_keys=False)
    return out


def four_runs(scenario: str, args: argparse.Namespace, tmp: str) -> dict[str, dict]:
    """The scene recorded, then live, played and both loaded: each run's figures."""
    width, height = (int(v) for v in args.size.lower().split("x"))
    rec = os.path.join(tmp, "rec")
    # The recording covers the warm-up and the scoring; played, it loops like the world.
    duration = args.warm_up + args.seconds + 5.0
    print(f"recording {os.path.basename(scenario)} ({duration:g} s, {width}x{height}) ...",
          file=sys.stderr, flush=True)
    subprocess.run(["where_record_oni", "--scenario", scenario, "-o", rec, "--size",
                    f"{width}x{height}", "--duration", str(duration), "--quiet"], check=True)
    live = [f"scenario:={scenario}", f"depth_size:=[{width}, {height}]"]
    played = ["source:=openni2", f"config:={rec}/layout.yaml", f"oni_dir:={rec}",
              f"truth:={rec}/truth.jsonl", "loop:=true"]
    runs = {}
    for name, launch_args, busy in (("live", live, 0), ("played", played, 0),
                                    (f"live, {args.busy} busy loops", live, args.busy),
                                    (f"played, {args.busy} busy loops", played, args.busy)):
        print(f"{name} ...", file=sys.stderr, flush=True)
        out = os.path.join(tmp, name.replace(" ", "_").replace(",", ""))
        runs[name] = scored_run(launch_args, args.warm_up, args.seconds, busy, out)
    return runs


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default=os.path.join(ROOT, "config", "scenarios",
                                                           "paper_crowd.yaml"),
                        help="the scene (default: config/scenarios/paper_crowd.yaml)")
    parser.add_argument("--seconds", type=float, default=40.0,
                        help="seconds scored in each run (default: 40)")
    parser.add_argument("--warm-up", type=float, default=10.0,
                        help="seconds from the launch to the scoring (default: 10)")
    parser.add_argument("--busy", type=int, default=2,
                        help="busy processes in the loaded runs (default: 2)")
    parser.add_argument("--size", default="320x240",
                        help="capture resolution WxH of both (default: 320x240)")
    parser.add_argument("--seeds", type=int, nargs="+", default=None, metavar="SEED",
                        help="scenes: the scenario with each of these seeds (default: the "
                             "scenario's own)")
    args = parser.parse_args(argv)
    for name in ("seconds", "warm_up"):
        if getattr(args, name) <= 0:
            parser.error(f"--{name.replace('_', '-')} must be > 0, got {getattr(args, name)}")
    if args.busy < 0:
        parser.error(f"--busy must be >= 0, got {args.busy}")
    size = args.size.lower().split("x")
    if len(size) != 2 or not all(part.isdigit() and int(part) > 0 for part in size):
        parser.error(f"--size must be WxH, got {args.size!r}")
    scenario = os.path.abspath(args.scenario)
    runs = {}
    with tempfile.TemporaryDirectory(prefix="where_playback_") as tmp:
        for seed in args.seeds or [None]:
            scene = scenario if seed is None else seeded_scenario(scenario, seed, tmp)
            folder = os.path.join(tmp, f"scene{seed}")
            os.makedirs(folder)
            runs[seed] = four_runs(scene, args, folder)
    print(f"{os.cpu_count()} cores; {time.strftime('%Y-%m-%d')}; "
          f"{os.path.relpath(scenario, ROOT)} at {args.size}; {args.seconds:g} s scored "
          f"by where_eval live after {args.warm_up:g} s, one run each\n")
    print("| scene | run | " + " | ".join(label for _, label in SHOWN) + " |")
    print("|---|---|" + "---:|" * len(SHOWN))
    for seed, scene_runs in runs.items():
        for name, figures in scene_runs.items():
            print(f"| {'as given' if seed is None else f'seed {seed}'} | {name} | "
                  + " | ".join(f"{figures[key]:.3f}" for key, _ in SHOWN) + " |")
    for loaded in ("", f", {args.busy} busy loops"):
        gaps = [r[f"played{loaded}"]["count_exact_rate"] - r[f"live{loaded}"]["count_exact_rate"]
                for r in runs.values()]
        print(f"\nplayed less live{loaded}, count exact: median {statistics.median(gaps):+.3f} "
              f"over {len(gaps)} scene(s) ({', '.join(f'{g:+.3f}' for g in gaps)})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
