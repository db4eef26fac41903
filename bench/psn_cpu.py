"""psn.launch on a simulated PSN: CPU of each node, /where rate and end-to-end latency,
and the latency budget: the time of each stage from capture to /where.

Starts ``roslaunch where_pkg psn.launch`` (own master on a free port) with a scenario,
lets it settle, then for ``--seconds``: samples every node's CPU (from /proc, through the
pid each node reports to the master) and measures, for each /where message received here,
the time since its capture stamp. The budget comes from the nodes' own stage times in
/diagnostics at the end of each window (each over its last 300 frames or fusions; for
the units the median over the units): a unit's capture age, grab (render), detect
(detection and tracking) and publish; the transport to the fusion node (its median
arrival less stamp, less the unit's stages); the fusion's set wait, queue, fuse and
publish; and the capture-to-/where time measured here.

Also counts each unit's ``detector`` messages: a unit that falls behind its 30 Hz shows
here first.

Every figure is the median over --repeats windows of --seconds, one after the other in the
same launch (starting psn.launch takes longer than a window).

Run: tools/env.sh python3 bench/psn_cpu.py [--seconds 20] [--scenario FILE]
         [--sim-mode depth|detections] [--depth-size 320x240] [--repeats 3]
"""
from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import time
import xmlrpc.client

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.realpath(__file__)))
sys.path.insert(0, ROOT)
sys.path.insert(0, os.path.dirname(os.path.realpath(__file__)))

from bench_common import add_repeats, master_up, median_runs, stop_launch, wait_for  # noqa: E402
from where_pkg.ros.common import cpu_seconds, free_port  # noqa: E402

SETTLE_S = 3.0      # after the first messages: the nodes' start-up transients pass
FUSION = "where_fusion: fusion"


def node_pids() -> dict[str, int]:
    import rosgraph
    import rosnode

    master = rosgraph.Master("/psn_cpu")
    out = {}
    for name in rosnode.get_node_names():
        uri = rosnode.get_api_uri(master, name, skip_cache=True)
        if uri:
            code, _, pid = xmlrpc.client.ServerProxy(uri).getPid("/psn_cpu")
            if code == 1:
                out[name] = pid
    return out


#: The budget's rows: (name, label, status name or "units", key), in pipeline order.
BUDGET = (("capture_age", "capture age (the world frame's age when the unit takes it)",
           "units", "capture_age"),
          ("grab", "grab (render the depth frame)", "units", "grab"),
          ("detect", "detect (detection and tracking)", "units", "detect"),
          ("unit_publish", "publish (the unit's message)", "units", "publish"),
          ("transport", "transport to where_fusion", "", ""),
          ("set_wait", "set wait (the set's first frame to its last)", FUSION, "set_wait"),
          ("queue", "queue (to the fusion thread)", FUSION, "queue"),
          ("fuse", "fuse (rule and global tracker)", FUSION, "fuse"),
          ("where_publish", "publish /where", FUSION, "publish"))
#: The stages a frame that completes a set goes through (the set wait is its first
#: frame's): their p50s add up to about the capture-to-/where time measured here.
NEWEST_FRAME = ("capture_age", "grab", "detect", "unit_publish", "transport", "queue",
                "fuse", "where_publish")


def budget(diagnostics: dict[str, dict[str, str]], sensors) -> dict[str, float]:
    """The budget's figures (``<key> p50`` / ``p99``, ms) from the latest status of each
    node; NaN where a node has not reported the stage."""
    def number(status: str, key: str) -> float:
        try:
            return float(diagnostics.get(status, {})[key])
        except (KeyError, ValueError):
            return math.nan

    out = {}
    for name, _, source, key in BUDGET:
        for q in ("p50", "p99"):
            if source == "units":
                value = float(np.nanmedian([number(f"where_unit {sid}", f"{key}_{q}_ms")
                                            for sid in sensors]))
            elif source == FUSION:
                value = number(FUSION, f"{key}_{q}_ms")
            else:
                continue
            out[f"{name} {q}"] = value
    # Median arrival less stamp at the fusion node, less the unit's own stages (p50s).
    delay = np.nanmedian([number(f"where_fusion: unit {sid}", "stamp_delay_s") * 1000.0
                          for sid in sensors])
    unit_part = sum(out[f"{k} p50"] for k in ("capture_age", "grab", "detect", "unit_publish"))
    out["transport p50"] = float(delay - unit_part)
    out["transport p99"] = math.nan
    return out


def measure(seconds: float, pids: dict[str, int], latency: list[float],
            unit_frames: dict[str, int], diagnostics: dict, sensors
            ) -> dict[str, float]:
    """One window of ``seconds``: each node's CPU share, each unit's rate, /where figures,
    and the budget at its end."""
    before = {n: cpu_seconds(p) for n, p in pids.items()}
    latency.clear()
    unit_frames.update({sid: 0 for sid in unit_frames})
    start = time.time()
    time.sleep(seconds)
    elapsed = time.time() - start
    after = {n: cpu_seconds(p) for n, p in pids.items()}
    ms = np.array(latency) * 1000.0
    out = {f"rate {sid}": n / elapsed for sid, n in unit_frames.items()}
    out.update({f"cpu {n}": (after[n] - before[n]) / elapsed for n in pids})
    out.update({"where_rate": len(ms) / elapsed,
                "p50": float(np.median(ms)) if len(ms) else float("nan"),
                "p99": float(np.percentile(ms, 99)) if len(ms) else float("nan")})
    out.update(budget(diagnostics, sensors))
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=20.0,
                        help="length of one measurement window (default: 20)")
    parser.add_argument("--scenario", default=os.path.join(ROOT, "config", "scenarios",
                                                           "paper_crowd.yaml"))
    parser.add_argument("--sim-mode", choices=("depth", "detections"), default="depth",
                        help="the units' simulation (default: depth, as psn.launch)")
    parser.add_argument("--depth-size", default="320x240",
                        help="sim depth capture resolution WxH (default: 320x240)")
    add_repeats(parser, "measurement windows, one after the other in one launch")
    args = parser.parse_args(argv)
    width, height = (int(v) for v in args.depth_size.lower().split("x"))
    if args.seconds <= 0:
        parser.error(f"--seconds must be > 0, got {args.seconds}")
    port = free_port()
    os.environ["ROS_MASTER_URI"] = f"http://127.0.0.1:{port}"
    launch = subprocess.Popen(["roslaunch", "-p", str(port), "where_pkg", "psn.launch",
                               f"scenario:={args.scenario}", f"sim_mode:={args.sim_mode}",
                               f"depth_size:=[{width}, {height}]"], stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        import rospy
        from diagnostic_msgs.msg import DiagnosticArray
        from where_pkg.msg import DetectionArray, WhereArray
        from where_pkg.sim.single import load_named_scenario

        sensors = load_named_scenario(args.scenario).layout.sensor_ids
        wait_for(lambda: launch.poll() is not None or master_up(os.environ["ROS_MASTER_URI"]),
                 f"the master of psn.launch on port {port}")
        rospy.init_node("psn_cpu", disable_signals=True)
        latency = []
        rospy.Subscriber("/where", WhereArray,
                         lambda m: latency.append(time.time() - m.header.stamp.to_sec()),
                         queue_size=500, tcp_nodelay=True)
        unit_frames = {sid: 0 for sid in sensors}

        def count(_msg, sid):
            unit_frames[sid] += 1

        for sid in sensors:
            rospy.Subscriber(f"/{sid}/detector", DetectionArray, count, sid, queue_size=100)
        diagnostics: dict[str, dict[str, str]] = {}

        def keep(msg):
            for status in msg.status:
                diagnostics[status.name] = {kv.key: kv.value for kv in status.values}

        rospy.Subscriber("/diagnostics", DiagnosticArray, keep, queue_size=50)
        # Up when every unit and the fusion publish; then a few seconds to settle.
        wait_for(lambda: launch.poll() is not None or (
            latency and all(unit_frames.values())), "psn.launch's units and /where", 60.0)
        if launch.poll() is not None:
            raise RuntimeError(f"roslaunch psn.launch exited with {launch.returncode}")
        time.sleep(SETTLE_S)
        pids = node_pids()
        windows = [measure(args.seconds, pids, latency, unit_frames, diagnostics, sensors)
                   for _ in range(args.repeats)]
        r = median_runs(windows)
        print(f"{os.cpu_count()} cores; {time.strftime('%Y-%m-%d')}; psn.launch with "
              f"{os.path.relpath(args.scenario, ROOT)}, sim_mode {args.sim_mode}"
              f"{f', {width}x{height}' if args.sim_mode == 'depth' else ''}; median of "
              f"{args.repeats} window(s) of {args.seconds:g} s\n")
        print("- detector rates: " + ", ".join(f"{sid} {r[f'rate {sid}']:.1f} Hz"
                                               for sid in sensors))
        print(f"- /where: {r['where_rate']:.1f} Hz; capture stamp to /where received: "
              f"p50 {r['p50']:.2f} ms, p99 {r['p99']:.2f} ms\n")
        print("| node | CPU (share of one core) |")
        print("|---|---:|")
        for name in sorted(pids):
            if name not in ("/psn_cpu", "/rosout"):
                print(f"| {name} | {100 * r[f'cpu {name}']:.0f} % |")
        print("\nLatency budget, capture to /where (the nodes' own stage times):\n")
        print("| stage | p50 ms | p99 ms |")
        print("|---|---:|---:|")
        for name, label, _, _ in BUDGET:
            p99 = r[f"{name} p99"]
            print(f"| {label} | {r[f'{name} p50']:.2f} | "
                  f"{'-' if math.isnan(p99) else f'{p99:.2f}'} |")
        total = sum(r[f"{name} p50"] for name in NEWEST_FRAME)
        print(f"| the newest frame of a set: its stages' p50s added (all but the set "
              f"wait) | {total:.2f} | |")
        print(f"| capture stamp to /where received here | {r['p50']:.2f} | {r['p99']:.2f} |")
        return 0
    finally:
        stop_launch(launch)


if __name__ == "__main__":
    sys.exit(main())
