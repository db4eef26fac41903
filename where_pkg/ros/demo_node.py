"""``where_psn_demo``: the main job of `make demo` — psn.launch on a simulated PSN, watched.

It starts ``roslaunch where_pkg psn.launch`` (with its own master on a free port), prints a
live status line each second (units up, detections/s, humans kept and removed, fusion
latency, count accuracy against /sim/people), stops after ``--duration`` seconds (or the
``DURATION`` environment variable) or on Ctrl-C, and leaves a snapshot of /where/image and
a summary.
"""
from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import threading
import time

import numpy as np

from where_pkg.paths import CONFIG_DIR


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="where_psn_demo",
        description="Run psn.launch on a simulated PSN and watch /where: units, detections/s, "
                    "humans kept and removed, fusion latency, count accuracy.")
    parser.add_argument("--duration", type=float,
                        default=float(os.environ.get("DURATION", "20")),
                        help="seconds to run (default: $DURATION or 20)")
    parser.add_argument("--config", default=os.path.join(CONFIG_DIR, "paper.yaml"),
                        help="PSN layout (default: the package's config/paper.yaml)")
    parser.add_argument("--scenario", default=os.path.join(CONFIG_DIR, "scenarios",
                                                           "paper_walk.yaml"),
                        help="simulated people (default: the package's "
                             "config/scenarios/paper_walk.yaml)")
    parser.add_argument("--method", default="where", help="fusion rule (default: where)")
    parser.add_argument("--out", default=os.path.join("out", "demo"),
                        help="folder for the snapshot (default: out/demo in the current "
                             "directory)")
    return parser


class Monitor:
    """Listens to the PSN and keeps the figures the status line and summary show."""

    def __init__(self):
        import rospy
        from diagnostic_msgs.msg import DiagnosticArray
        from sensor_msgs.msg import Image

        from where_pkg.layout import layout_from_dict
        from where_pkg.msg import WhereArray
        from where_pkg.ros.common import TruthWatcher

        self.layout = layout_from_dict(rospy.get_param("/psn"))
        self.lock = threading.Lock()
        self.image = None
        self.detections = 0
        self.kept = self.removed = 0
        self.where = self.right = self.judged = 0
        self.units_up, self.latency = 0, ""
        self.truth = TruthWatcher(self.layout, on_unit=self.on_unit)
        rospy.Subscriber("/where", WhereArray, self.on_where, queue_size=200)
        rospy.Subscriber("/where/image", Image, self.on_image, queue_size=2)
        rospy.Subscriber("/diagnostics", DiagnosticArray, self.on_diagnostics)

    def on_unit(self, msg, sid):
        with self.lock:
            self.detections += len(msg.humans)

    def on_where(self, msg):
        truth = self.truth.truth_count(msg)
        with self.lock:
            self.where += 1
            self.kept = len(msg.humans)
            self.removed = sum(len(h.merged) for h in msg.humans)
            if truth is not None:
                self.judged += 1
                self.right += truth == self.kept

    def on_image(self, msg):
        with self.lock:
            self.image = np.frombuffer(msg.data, np.uint8).reshape(msg.height, msg.width, 3)

    def on_diagnostics(self, msg):
        with self.lock:
            self.units_up = sum(1 for s in msg.status
                                if s.name.startswith("where_fusion: unit") and s.level == 0)
            for status in msg.status:
                v = {kv.key: kv.value for kv in status.values}
                # The fusion's status has no latency until it has fused a frame.
                if status.name == "where_fusion: fusion" and "latency_p50_ms" in v:
                    self.latency = (f"fusion latency p50 {v['latency_p50_ms']} ms "
                                    f"p99 {v.get('latency_p99_ms', '-')} ms")

    def status(self, elapsed: float, detections_per_s: float) -> str:
        with self.lock:
            share = f"{100 * self.right / self.judged:.1f} %" if self.judged else "-"
            return (f"{elapsed:5.1f} s | units {self.units_up}/{len(self.layout.sensor_ids)} "
                    f"up | {detections_per_s:5.0f} detections/s | kept {self.kept}, removed "
                    f"{self.removed} | {self.latency or 'fusion latency -'} | count right "
                    f"{share}")


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    from where_pkg.ros.common import free_port, init_node

    port = free_port()
    os.environ["ROS_MASTER_URI"] = f"http://127.0.0.1:{port}"
    print(f"where_psn_demo: own ROS master at {os.environ['ROS_MASTER_URI']}; layout "
          f"{os.path.abspath(args.config)}", flush=True)
    launch = subprocess.Popen(
        ["roslaunch", "-p", str(port), "where_pkg", "psn.launch",
         f"config:={args.config}", f"scenario:={args.scenario}", f"method:={args.method}"],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, start_new_session=True)
    stop = threading.Event()
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    try:
        import rosgraph
        import rospy

        deadline = time.monotonic() + 30
        while not rosgraph.is_master_online() or not rospy.has_param("/psn"):
            if launch.poll() is not None or time.monotonic() > deadline:
                print(f"where_psn_demo: psn.launch did not start:\n{launch.stderr.read()}",
                      file=sys.stderr)
                return 1
            time.sleep(0.3)
        init_node("where_demo_monitor", disable_signals=True)
        monitor = Monitor()
        print(f"where_psn_demo: psn.launch running ({args.method}, "
              f"{os.path.abspath(args.scenario)}); {args.duration:.0f} s, Ctrl-C stops")
        start, last_count, last_time = time.monotonic(), 0, time.monotonic()
        while not stop.wait(1.0):
            now = time.monotonic()
            with monitor.lock:
                count = monitor.detections
            print(monitor.status(now - start, (count - last_count) / (now - last_time)),
                  flush=True)
            last_count, last_time = count, now
            if now - start >= args.duration or launch.poll() is not None:
                break
        return summarise(monitor, args.out)
    finally:
        if launch.poll() is None:
            os.killpg(launch.pid, signal.SIGINT)
            try:
                launch.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(launch.pid, signal.SIGKILL)


def summarise(monitor: Monitor, out: str) -> int:
    from PIL import Image as PilImage

    os.makedirs(out, exist_ok=True)
    with monitor.lock:
        image, judged, right, where = monitor.image, monitor.judged, monitor.right, monitor.where
    print(f"\nsummary: {where} /where messages; the count equals the people seen by at least "
          f"one unit in {right} of {judged} judged ({100 * right / max(judged, 1):.1f} %)")
    if image is not None:
        path = os.path.join(out, "where_image.png")
        PilImage.fromarray(image).save(path)
        print(f"snapshot of /where/image: {os.path.abspath(path)}")
    return 0 if where else 1
