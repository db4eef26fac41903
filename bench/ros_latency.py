"""Latency and CPU of the where_fusion node under load, with a real roscore.

A driver (this process) publishes synthetic detections for U units at 30 Hz each (phases
staggered) to a real where_fusion node and listens to /where: a crowd walking at 0.3-1 m/s
(bouncing off the floor's edges; each unit names a person the same from frame to frame),
for --warm-up seconds first (where learns from every frame for its first 300), then for
--seconds measured. Reported:
- fusion latency inside the node: receipt of a unit's message to publish of /where
  (the node's own figures in /diagnostics over its last 300 fusions, as they stand at
  the end: with --seconds >= 10, only measured frames);
- end to end: capture stamp of the newest detections to /where received by the driver;
- /where rate, and the share of /where messages whose stamp is not later than the one
  before (a repeat of frames already fused); CPU of the node and of the driver (share of
  one core).
``--flood HZ``: each unit count is run again with a flood besides: a process of its own
publishing the first unit's frame (fresh stamps) on its topic at HZ, beyond the node's
~max_rate; the flood's cost is the node's CPU with it less without it.
Every figure is the median over --repeats runs, each with a roscore (on a free port) and a
where_fusion of its own.

Run: tools/env.sh python3 bench/ros_latency.py [--seconds 10] [--warm-up 11] [--units 4 16]
     [--repeats 3] [--flood 1000]
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import replace

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from bench_common import add_repeats, median_runs, wait_for  # noqa: E402
from fusion_speed import hall_layout, spaced_points, synthetic_detections  # noqa: E402
from soak import fusion_system  # noqa: E402
from where_pkg.layout import load_layout  # noqa: E402
from where_pkg.ros.common import cpu_seconds, free_port  # noqa: E402

RATE_HZ = 30.0
NODE_ARGS = os.environ.get("WHERE_FUSION_ARGS", "_image_rate:=10").split()
COLUMNS = ("where_rate", "repeats", "node_p50", "node_p99", "e2e_p50", "e2e_p99", "cpu_node",
           "cpu_driver")


def layout_for(units: int):
    if units == 4:
        return load_layout(os.path.join(ROOT, "config", "paper.yaml")), (0.6, 4.4), (-2.4, 2.4)
    columns = units // 2
    return hall_layout(columns), (0.0, 2.5 * (columns - 1)), (0.6, 4.4)


#: Frames of the walk, played forwards and backwards (no one jumps at the turn).
WALK_FRAMES = 300


def walk(rng, people: int, xs, ys, count: int) -> list[np.ndarray]:
    """``count`` frames (30 Hz) of ``people`` walking at 0.3-1 m/s in the box xs by ys,
    turning back at its edges; they start at least 0.45 m apart."""
    position = np.array(spaced_points(rng, people, xs, ys))
    heading = rng.uniform(0, 2 * np.pi, people)
    velocity = rng.uniform(0.3, 1.0, people)[:, None] / RATE_HZ * np.column_stack(
        [np.cos(heading), np.sin(heading)])
    low, high = np.array([xs[0], ys[0]]), np.array([xs[1], ys[1]])
    frames = []
    for _ in range(count):
        frames.append(position.copy())
        position = position + velocity
        out = (position < low) | (position > high)
        velocity[out] *= -1.0
        position = np.clip(position, low, high)
    return frames


def walk_frame(frames: list, k: int):
    """Frame ``k`` of the walk played forwards, backwards, forwards ..."""
    cycle = k % (2 * len(frames) - 2)
    return frames[cycle if cycle < len(frames) else 2 * len(frames) - 2 - cycle]


def inside_image(roi, size):
    """(x, y, w, h) cut to an image of ``size`` (width, height)."""
    x, y, w, h = roi
    return (x, y, min(w, size[0] - x), min(h, size[1] - y))


def flood(topic: str, sensor: str, hz: float, seconds: float, people: int) -> None:
    """Publish one unit's frame on ``topic`` at ``hz`` for ``seconds`` (a node of its own)."""
    import rospy
    from where_pkg.msg import DetectionArray
    from where_pkg.ros.convert import detections_to_msg

    layout, xs, ys = layout_for(4)
    rng = np.random.default_rng(5)
    frame = [replace(d, roi=inside_image(d.roi, layout.sensors[d.sensor].image_size))
             for d in synthetic_detections(layout, spaced_points(rng, people, xs, ys), rng)
             if d.sensor == "id1"]
    rospy.init_node("flood", anonymous=True, disable_signals=True)
    pub = rospy.Publisher(topic, DetectionArray, queue_size=100, tcp_nodelay=True)
    wait_for(lambda: pub.get_num_connections() > 0, f"a subscriber of {topic}")
    start, k = time.time(), 0
    while time.time() - start < seconds:
        pause = start + k / hz - time.time()
        if pause > 0:
            time.sleep(pause)
        pub.publish(detections_to_msg(sensor, f"{sensor}_optical_frame",
                                      rospy.Time.from_sec(time.time()), frame))
        k += 1
    print(json.dumps({"flood_sent": k, "flood_rate": k / (time.time() - start)}))


def run(units: int, seconds: float, people: int, flood_hz: float = 0.0,
        warm_up: float = 11.0) -> dict:
    import rospy
    from diagnostic_msgs.msg import DiagnosticArray
    from where_pkg.msg import DetectionArray, WhereArray
    from where_pkg.ros.convert import detections_to_msg

    layout, xs, ys = layout_for(units)
    rng = np.random.default_rng(3)
    crowd = people if units == 4 else people * units // 4
    frames = []
    for floor in walk(rng, crowd, xs, ys, WALK_FRAMES):
        # Boxes inside the image: a unit's frame with one outside is refused whole.
        dets = [replace(d, roi=inside_image(d.roi, layout.sensors[d.sensor].image_size))
                for d in synthetic_detections(layout, floor, rng, stable_names=True)]
        frames.append({sid: [d for d in dets if d.sensor == sid] for sid in layout.sensor_ids})
    port = free_port()
    env = dict(os.environ, ROS_MASTER_URI=f"http://127.0.0.1:{port}")
    os.environ["ROS_MASTER_URI"] = env["ROS_MASTER_URI"]
    with tempfile.TemporaryDirectory() as tmp, fusion_system(
            layout, ["rosrun", "where_pkg", "where_fusion", *NODE_ARGS], env,
            os.path.join(tmp, "where_fusion.out")) as node:
        rospy.init_node("latency_driver", anonymous=True, disable_signals=True)
        pubs = {sid: rospy.Publisher(f"/{sid}/detector", DetectionArray, queue_size=10,
                                     tcp_nodelay=True) for sid in layout.sensor_ids}
        end_to_end, node_p50, node_p99, stamps, sets = [], [], [], [], {}

        def on_where(msg):
            end_to_end.append(time.time() - msg.header.stamp.to_sec())
            stamps.append(msg.header.stamp.to_sec())

        def on_diag(msg):
            for status in msg.status:
                if status.name == "where_fusion: fusion" and status.values:
                    values = {kv.key: float(kv.value) for kv in status.values
                              if kv.key.startswith("latency")}
                    node_p50.append(values["latency_p50_ms"])
                    node_p99.append(values["latency_p99_ms"])
                    sets.update({kv.key: int(kv.value) for kv in status.values
                                 if kv.key.startswith("sets_")})

        where_sub = rospy.Subscriber("/where", WhereArray, on_where, queue_size=100,
                                     tcp_nodelay=True)
        rospy.Subscriber("/diagnostics", DiagnosticArray, on_diag)
        wait_for(lambda: node.poll() is not None or (
            where_sub.get_num_connections() > 0
            and all(p.get_num_connections() > 0 for p in pubs.values())),
            "where_fusion's connections")
        if node.poll() is not None:
            raise RuntimeError(f"where_fusion exited with {node.returncode}")
        flooder = None
        if flood_hz > 0:
            first = layout.sensor_ids[0]
            flooder = subprocess.Popen(
                [sys.executable, __file__, "--flood-process", f"/{first}/detector", first,
                 str(flood_hz), str(warm_up + seconds + 1.0), str(people)], env=env,
                stdout=subprocess.PIPE, text=True)
            wait_for(lambda: pubs[first].get_num_connections() > 0, "the flood's connection")
        time.sleep(0.5)
        slot = 1.0 / (RATE_HZ * units)
        order = list(layout.sensor_ids)
        start = time.time()
        k = 0

        def publish_until(end: float) -> None:
            nonlocal k
            while time.time() < end:
                due = start + k * slot
                pause = due - time.time()
                if pause > 0:
                    time.sleep(pause)
                sid = order[k % units]
                frame = walk_frame(frames, k // units)
                pubs[sid].publish(detections_to_msg(sid, f"{sid}_optical_frame",
                                                    rospy.Time.from_sec(time.time()),
                                                    frame[sid]))
                k += 1

        publish_until(start + warm_up)
        for figures in (end_to_end, node_p50, node_p99, stamps):
            figures.clear()
        measured, published = time.time(), k
        cpu_node0, cpu_self0 = cpu_seconds(node.pid), cpu_seconds(os.getpid())
        publish_until(measured + seconds)
        elapsed = time.time() - measured
        cpu_node = (cpu_seconds(node.pid) - cpu_node0) / elapsed
        cpu_self = (cpu_seconds(os.getpid()) - cpu_self0) / elapsed
        time.sleep(0.5)   # the last /where messages in flight
        flooded = {}
        if flooder is not None:
            out, _ = flooder.communicate(timeout=30)
            flooded = json.loads(out.strip().splitlines()[-1])
        rospy.signal_shutdown("done")
        e2e = np.array(end_to_end) * 1000.0
        repeats = float(np.mean(np.diff(stamps) <= 0.0)) if len(stamps) > 1 else float("nan")
        return {"units": units, "people": crowd, "published": k - published,
                "where_rate": len(end_to_end) / elapsed, "repeats": repeats, **sets,
                "node_p50": node_p50[-1] if node_p50 else float("nan"),
                "node_p99": node_p99[-1] if node_p99 else float("nan"),
                "e2e_p50": float(np.median(e2e)), "e2e_p99": float(np.percentile(e2e, 99)),
                "cpu_node": cpu_node, "cpu_driver": cpu_self, **flooded}


def one_run(units: int, seconds: float, people: int, flood_hz: float, warm_up: float) -> dict:
    """A run in a process of its own: rospy allows one init_node per process."""
    out = subprocess.run([sys.executable, __file__, "--one", str(units), str(seconds),
                          str(people), str(flood_hz), str(warm_up)], capture_output=True,
                         text=True)
    if out.returncode != 0:
        raise RuntimeError(out.stderr[-3000:])
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=10.0,
                        help="measured load per run, after the warm-up (default: 10; at least "
                             "10 for the node's figures to hold measured frames only)")
    parser.add_argument("--warm-up", type=float, default=11.0, metavar="S",
                        help="load before the measuring starts (default: 11; where learns "
                             "from every frame of its first 10 s)")
    parser.add_argument("--units", type=int, nargs="+", default=[4, 16],
                        help="unit counts (4 = the paper's layout, more = a hall)")
    parser.add_argument("--people", type=int, default=8, help="people per four units")
    parser.add_argument("--flood", type=float, default=0.0, metavar="HZ",
                        help="also run each unit count with a flood at HZ on the first "
                             "unit's topic, and report its cost (default: no flood)")
    add_repeats(parser, "runs (roscore and node started afresh each time)")
    args = parser.parse_args(argv)
    if args.seconds <= 0 or min(args.units) < 2 or any(u % 2 for u in args.units if u != 4):
        parser.error("need --seconds > 0 and --units 4 or even numbers (a hall of pairs)")
    if args.warm_up < 0:
        parser.error(f"--warm-up: must be >= 0 s, got {args.warm_up:g}")
    if args.flood < 0:
        parser.error(f"--flood: must be >= 0 Hz, got {args.flood:g}")
    print(f"{os.cpu_count()} cores; {time.strftime('%Y-%m-%d')}; {args.seconds:g} s measured "
          f"per run after {args.warm_up:g} s of warm-up, {RATE_HZ:.0f} Hz per unit, a walking "
          f"crowd; median of {args.repeats} run(s)\n")
    print("| units | people | flood Hz | /where Hz | repeated stamps | node latency p50 ms "
          "| node p99 ms | end-to-end p50 ms | e2e p99 ms | node CPU | driver CPU |")
    print("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    costs = []
    floods = [0.0] + ([args.flood] if args.flood > 0 else [])
    for units in args.units:
        runs: dict[float, list] = {hz: [] for hz in floods}
        try:
            for _ in range(args.repeats):
                for hz in floods:     # in turn: a flood run and its plain twin see one machine
                    runs[hz].append(one_run(units, args.seconds, args.people, hz,
                                            args.warm_up))
        except RuntimeError as err:
            print(err, file=sys.stderr)
            return 1
        for hz in floods:
            figures = [{k: run[k] for k in COLUMNS} for run in runs[hz]]
            r = {**runs[hz][0], **median_runs(figures)}
            sent = f"{r['flood_rate']:.0f}" if hz else "-"
            print(f"| {r['units']} | {r['people']} | {sent} | {r['where_rate']:.1f} | "
                  f"{100 * r['repeats']:.0f} % | {r['node_p50']:.2f} | "
                  f"{r['node_p99']:.2f} | {r['e2e_p50']:.2f} | {r['e2e_p99']:.2f} | "
                  f"{100 * r['cpu_node']:.0f} % | {100 * r['cpu_driver']:.0f} % |", flush=True)
        if args.flood > 0:
            extra = [f["cpu_node"] - p["cpu_node"] for p, f in zip(runs[0.0], runs[args.flood])]
            costs.append((units, float(np.median(extra)), min(extra), max(extra)))
    for units, median, low, high in costs:
        print(f"\nflood of {args.flood:g} Hz beside {units} units: the node's CPU "
              f"{100 * median:+.1f} % of a core (median of {args.repeats} pairs; "
              f"{100 * low:+.1f} to {100 * high:+.1f})")
    return 0


if __name__ == "__main__":
    if len(sys.argv) == 7 and sys.argv[1] == "--one":
        result = run(int(sys.argv[2]), float(sys.argv[3]), int(sys.argv[4]),
                     float(sys.argv[5]), float(sys.argv[6]))
        print(json.dumps(result))
        sys.exit(0)
    if len(sys.argv) == 7 and sys.argv[1] == "--flood-process":
        flood(sys.argv[2], sys.argv[3], float(sys.argv[4]), float(sys.argv[5]),
              int(sys.argv[6]))
        sys.exit(0)
    sys.exit(main())
