"""psn.launch on a simulated PSN: CPU of each node, /where rate and end-to-end latency.

Starts ``roslaunch where_pkg psn.launch`` (own master on a free port) with a scenario,
lets it settle, then for ``--seconds``: samples every node's CPU (from /proc, through the
pid each node reports to the master) and measures, for each /where message received here,
the time since its capture stamp.

Also counts each unit's ``detector`` messages: a unit that falls behind its 30 Hz shows
here first.

Run: tools/env.sh python3 bench/psn_cpu.py [--seconds 20] [--scenario FILE]
         [--sim-mode depth|detections] [--depth-size 320x240]
"""
from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import time
import xmlrpc.client

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.realpath(__file__)))
sys.path.insert(0, ROOT)

from where_pkg.ros.common import cpu_seconds, free_port  # noqa: E402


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


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument("--scenario", default=os.path.join(ROOT, "config", "scenarios",
                                                           "paper_crowd.yaml"))
    parser.add_argument("--sim-mode", choices=("depth", "detections"), default="depth",
                        help="the units' simulation (default: depth, as psn.launch)")
    parser.add_argument("--depth-size", default="320x240",
                        help="sim depth capture resolution WxH (default: 320x240)")
    args = parser.parse_args(argv)
    width, height = (int(v) for v in args.depth_size.lower().split("x"))
    port = free_port()
    os.environ["ROS_MASTER_URI"] = f"http://127.0.0.1:{port}"
    launch = subprocess.Popen(["roslaunch", "-p", str(port), "where_pkg", "psn.launch",
                               f"scenario:={args.scenario}", f"sim_mode:={args.sim_mode}",
                               f"depth_size:=[{width}, {height}]"], stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        import rospy
        from where_pkg.msg import DetectionArray, WhereArray
        from where_pkg.sim.single import load_named_scenario

        time.sleep(8.0)
        rospy.init_node("psn_cpu", disable_signals=True)
        latency = []
        rospy.Subscriber("/where", WhereArray,
                         lambda m: latency.append(time.time() - m.header.stamp.to_sec()),
                         queue_size=500, tcp_nodelay=True)
        sensors = load_named_scenario(args.scenario).layout.sensor_ids
        unit_frames = {sid: 0 for sid in sensors}

        def count(_msg, sid):
            unit_frames[sid] += 1

        for sid in sensors:
            rospy.Subscriber(f"/{sid}/detector", DetectionArray, count, sid, queue_size=100)
        time.sleep(2.0)
        pids = node_pids()
        before = {n: cpu_seconds(p) for n, p in pids.items()}
        latency.clear()
        unit_frames.update({sid: 0 for sid in sensors})
        start = time.time()
        time.sleep(args.seconds)
        elapsed = time.time() - start
        after = {n: cpu_seconds(p) for n, p in pids.items()}
        ms = np.array(latency) * 1000.0
        frames = dict(unit_frames)
        print(f"{os.cpu_count()} cores; {time.strftime('%Y-%m-%d')}; psn.launch with "
              f"{os.path.relpath(args.scenario, ROOT)}, sim_mode {args.sim_mode}"
              f"{f', {width}x{height}' if args.sim_mode == 'depth' else ''}; "
              f"{args.seconds:.0f} s")
        print("detector rates: " + ", ".join(f"{sid} {n / elapsed:.1f} Hz"
                                             for sid, n in frames.items()))
        print(f"/where: {len(ms) / elapsed:.1f} Hz; capture stamp to /where received: "
              f"p50 {np.median(ms):.2f} ms, p99 {np.percentile(ms, 99):.2f} ms\n")
        print("| node | CPU (share of one core) |")
        print("|---|---:|")
        for name in sorted(pids):
            if name not in ("/psn_cpu", "/rosout"):
                print(f"| {name} | {100 * (after[name] - before[name]) / elapsed:.0f} % |")
        return 0
    finally:
        os.killpg(launch.pid, signal.SIGINT)
        try:
            launch.wait(timeout=20)
        except subprocess.TimeoutExpired:
            os.killpg(launch.pid, signal.SIGKILL)


if __name__ == "__main__":
    sys.exit(main())
