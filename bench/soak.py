"""Load and soak of where_fusion: N simulated units x R Hz x P walking people for D seconds.

A real roscore (free port) and a real where_fusion; the units are publisher processes of
their own (the load must not share a GIL with the node nor with the measuring process), each
running the detection-level simulator (where_pkg.sim: walkers, occlusion, misses, false
positives, calibration error) on a hall of facing sensor pairs (bench/fusion_speed.py's
hall_layout), so that fusion has real overlaps to resolve. The units' slots are staggered
over the frame period, as free-running units are; each stamps its frame when it publishes.

This process (the monitor) measures, after a warm-up:
- /where rate; the latency of every unit frame: from its stamp (its publish time) to the
  receipt here of the first /where as new (stamped with a frame at least as late), p50 /
  p99 / max, and the age of each /where (receipt - its stamp, its newest frame's); the
  first is the one to judge: while the node is busy a frame waits, and the /where that
  finally comes is stamped with the newest frame of all, young whatever the wait;
- the node's own latency (receipt of a unit message to publish of /where) from
  /diagnostics (its last 300 fusions, sampled every second: median of the p50s, median and
  worst of the p99s);
- the node's RSS after the warm-up, every ``--rss-every`` seconds and at the end (growth %);
- messages published (by the unit processes) vs fused (the node's ``received``) vs dropped
  (its ``dropped_<reason>`` counters) vs lost on the way (rospy queues overflowing);
- CPU of the node, of the units and of the whole machine (other load shares it).
``--burst``: one unit floods at ``--burst-rate`` Hz (1 kHz) for ``--burst-seconds`` from a
process of its own; reported for that stretch: the others' worst age and lowest rate in
diagnostics, how many units /where carries, the flood unit's diagnostics (level, message,
counters) and the rate it reached. Progress on stderr; a Markdown table on stdout.

Run: tools/env.sh python3 bench/soak.py [--seconds 600] [--units 16] [--rate 30]
     [--people 20] [--burst] [--json out.json]
"""
from __future__ import annotations

import argparse
import collections
import contextlib
import json
import math
import os
import shlex
import shutil
import struct
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field

import numpy as np
import yaml

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from bench_common import master_up, wait_for  # noqa: E402
from fusion_speed import hall_layout  # noqa: E402
from where_pkg.ros.common import cpu_seconds, free_port  # noqa: E402

#: Seconds the unit processes get to start, build the simulation and connect.
READY_TIMEOUT_S = 60.0
#: Seconds after the load stops for the last /where and /diagnostics to come in.
SETTLE_S = 2.0
#: A unit slot this late (in periods) is skipped, not sent late in a burst: a real unit that
#: falls behind publishes its next frame, not a backlog.
MAX_LATE_PERIODS = 1.0
#: A flood catches up this far (s) after its process paused (stepping the simulation), so
#: that it reaches its rate; beyond, it skips.
FLOOD_CATCH_UP_S = 0.05
UNIT_STATUS = "where_fusion: unit "
FUSION_STATUS = "where_fusion: fusion"


@dataclass(frozen=True)
class SoakConfig:
    """What one soak run does (times in seconds from the start of the load)."""

    units: int = 16
    rate: float = 30.0
    people: int = 20
    seconds: float = 600.0
    warmup: float = 10.0
    rss_every: float = 60.0
    publishers: int = 1
    seed: int = 1
    burst: bool = False
    burst_rate: float = 1000.0
    burst_seconds: float = 10.0
    burst_at: float | None = None     # into the measured stretch; None: its middle
    node_args: tuple[str, ...] = ("_image_rate:=10",)
    node_command: tuple[str, ...] = ("rosrun", "where_pkg", "where_fusion")
    profile: str | None = None        # py-spy's flame graph of the node, measured stretch
    nice: int = 0                     # niceness of the node and the units (< 0: root)

    @property
    def end(self) -> float:
        return self.warmup + self.seconds

    @property
    def burst_window(self) -> tuple[float, float] | None:
        """(start, end) of the flood from the start of the load, or None."""
        if not self.burst:
            return None
        at = 0.5 * (self.seconds - self.burst_seconds) if self.burst_at is None \
            else self.burst_at
        start = self.warmup + max(at, 0.0)
        return start, min(start + self.burst_seconds, self.end)


def soak_layout(units: int):
    """The hall of ``units`` sensors (pairs facing across 5 m, a pair every 2.5 m)."""
    return hall_layout(units // 2)


def soak_scenario(config: SoakConfig):
    """The simulated PSN: walkers in the hall, with a real detector's errors; the same in
    every unit process (same seed), so each publishes its part of one world."""
    from where_pkg.sim import scenario_from_dict

    return scenario_from_dict({
        "layout": soak_layout(config.units).to_dict(), "people": config.people,
        "calibration_error": {"translation": 0.05, "rotation": 1.0}, "miss_rate": 0.05,
        "false_positive_rate": 0.02, "rate": config.rate, "seed": config.seed,
        "duration": config.end + 10.0}, source="bench/soak.py")


# -- the unit processes ----------------------------------------------------------------------
def run_units(config: SoakConfig, units: list[str], flood: str | None) -> dict:
    """Publish ``units``' detections on their ``detector`` topics until the load ends; the
    ``flood`` unit publishes at ``burst_rate`` during the burst. Handshake on stdio: prints
    "ready" once every topic is connected, reads "go <t0>" (the load's start, epoch s), and
    at the end prints the counts as JSON."""
    import rospy
    from where_pkg.msg import DetectionArray
    from where_pkg.ros.convert import detections_to_msg
    from where_pkg.sim import Simulation

    scenario = soak_scenario(config)
    ids = scenario.layout.sensor_ids
    frames = Simulation(scenario).frames()
    rospy.init_node("soak_units", anonymous=True, disable_signals=True)
    pubs = {sid: rospy.Publisher(f"/{sid}/detector", DetectionArray, tcp_nodelay=True,
                                 queue_size=100 if sid == flood else 10) for sid in units}
    # Two subscribers each: where_fusion and the monitor (which times every frame).
    wait_for(lambda: all(p.get_num_connections() >= 2 for p in pubs.values()),
             f"where_fusion's and the monitor's subscriptions to {units}", READY_TIMEOUT_S)
    print("ready", flush=True)
    t0 = float(sys.stdin.readline().split()[1])
    period = 1.0 / config.rate
    window = config.burst_window
    flood_start, flood_end = (t0 + window[0], t0 + window[1]) if window and flood else (
        math.inf, math.inf)
    # Unit i of the layout publishes at i / (rate * units) into each frame period.
    due = {sid: t0 + ids.index(sid) * period / len(ids) for sid in units}
    published = dict.fromkeys(units, 0)
    in_burst = skipped = 0
    frame_index, current = -1, {}
    cpu0 = cpu_seconds(os.getpid())
    end = t0 + config.end
    while True:
        sid = min(due, key=due.get)
        when = due[sid]
        if when >= end:
            break
        pause = when - time.time()
        if pause > 0:
            time.sleep(pause)
        wanted = int((when - t0) // period)
        while frame_index < wanted:            # the world moves on, one step per frame
            frame = next(frames)
            frame_index += 1
            current = {s: [d for d in frame.detections if d.sensor == s] for s in units}
        stamp = time.time()
        pubs[sid].publish(detections_to_msg(sid, f"{sid}_optical_frame",
                                            rospy.Time.from_sec(stamp), current[sid]))
        published[sid] += 1
        flooding = sid == flood and flood_start <= when < flood_end
        in_burst += flooding
        step = 1.0 / config.burst_rate if flooding else period
        nxt = when + step
        if sid == flood and when < flood_start <= nxt:
            nxt = flood_start
        now = time.time()
        if nxt < now - (FLOOD_CATCH_UP_S if flooding else MAX_LATE_PERIODS * step):
            late = int((now - nxt) // step)
            skipped += late if not flooding else 0
            nxt += late * step
        due[sid] = nxt
    cpu = cpu_seconds(os.getpid()) - cpu0
    time.sleep(0.5)                           # let the last messages leave
    rospy.signal_shutdown("load done")
    return {"published": published, "burst_published": in_burst, "skipped": skipped,
            "cpu_s": cpu}


# -- the monitor -----------------------------------------------------------------------------
@dataclass
class Observations:
    """What the monitor hears, stamped with its receipt time (epoch s)."""

    lock: threading.Lock = field(default_factory=threading.Lock)
    where: list = field(default_factory=list)       # (receipt, its stamp, units carried)
    frames: list = field(default_factory=list)      # (stamp, unit) of every unit message
    fusion: list = field(default_factory=list)      # (receipt, node p50 ms, node p99 ms)
    units: list = field(default_factory=list)       # (receipt, sensor, level, msg, values)
    latest: dict = field(default_factory=dict)      # sensor -> values of the last status
    views: dict = field(default_factory=lambda: {"markers": [], "image": []})   # receipts

    def on_view(self, _msg, which: str) -> None:
        with self.lock:
            self.views[which].append(time.time())

    def on_where(self, msg) -> None:
        now = time.time()
        carried = {h.human.sensor for h in msg.humans}
        carried.update(d.sensor for h in msg.humans for d in h.merged)
        with self.lock:
            self.where.append((now, msg.header.stamp.to_sec(), len(carried)))

    def on_frame(self, msg, unit: str) -> None:
        # The stamp straight from the bytes (std_msgs/Header: seq, secs, nsecs first):
        # reading 480 messages a second whole would load this process for nothing.
        secs, nsecs = struct.unpack_from("<II", msg._buff, 4)
        with self.lock:
            self.frames.append((secs + 1e-9 * nsecs, unit))

    def on_diagnostics(self, msg) -> None:
        now = time.time()
        with self.lock:
            for status in msg.status:
                values = {kv.key: kv.value for kv in status.values}
                if status.name == FUSION_STATUS:
                    if "latency_p50_ms" in values:
                        self.fusion.append((now, float(values["latency_p50_ms"]),
                                            float(values["latency_p99_ms"])))
                elif status.name.startswith(UNIT_STATUS):
                    sensor = status.name[len(UNIT_STATUS):]
                    self.units.append((now, sensor, int(status.level), status.message,
                                       values))
                    self.latest[sensor] = values


def rss_kib(pid: int) -> int:
    """Resident set size of a process, KiB (VmRSS of /proc/<pid>/status)."""
    with open(f"/proc/{pid}/status") as handle:
        for line in handle:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    raise RuntimeError(f"no VmRSS for pid {pid}")


def machine_cpu() -> tuple[float, float]:
    """(busy, total) CPU seconds of the whole machine so far (/proc/stat)."""
    with open("/proc/stat") as handle:
        ticks = [int(v) for v in handle.readline().split()[1:]]
    idle = ticks[3] + ticks[4]
    hz = os.sysconf("SC_CLK_TCK")
    return (sum(ticks) - idle) / hz, sum(ticks) / hz


def log(text: str) -> None:
    print(f"soak: {text}", file=sys.stderr, flush=True)


def split_units(ids: list[str], config: SoakConfig) -> list[tuple[list[str], str | None]]:
    """The unit processes: (units, flood unit or None) each; the flooding unit alone in its
    own process, the others dealt round-robin over ``publishers`` processes."""
    flood = ids[0] if config.burst else None
    rest = [s for s in ids if s != flood]
    groups = [(rest[k::config.publishers], None) for k in range(config.publishers)]
    groups = [g for g in groups if g[0]]
    return groups + ([([flood], flood)] if flood else [])


def start_units(config: SoakConfig, units: list[str], flood: str | None,
                env: dict) -> subprocess.Popen:
    args = [sys.executable, os.path.abspath(__file__), "--units-process",
            json.dumps({"config": config_to_json(config), "units": units, "flood": flood})]
    return subprocess.Popen(args, env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                            text=True)


def read_line(proc: subprocess.Popen, wanted) -> str:
    """The first line of a unit process's stdout that ``wanted`` accepts (others, e.g. a
    library's chatter, are passed to stderr); RuntimeError if it ends first."""
    for line in proc.stdout:
        line = line.strip()
        if wanted(line):
            return line
        print(line, file=sys.stderr)
    raise RuntimeError(f"a unit process ended (exit {proc.wait()}) before saying what was "
                       f"expected")


def config_to_json(config: SoakConfig) -> dict:
    out = dict(config.__dict__)
    out["node_args"], out["node_command"] = list(config.node_args), list(config.node_command)
    return out


def config_from_json(data: dict) -> SoakConfig:
    return SoakConfig(**{**data, "node_args": tuple(data["node_args"]),
                         "node_command": tuple(data["node_command"])})


@contextlib.contextmanager
def fusion_system(layout, node_command, env: dict, log_path: str):
    """A roscore on a free port with the layout at /psn and a where_fusion node (its
    output to ``log_path``); yields the node's process. Everything is stopped on the way
    out, also on errors."""
    processes = [subprocess.Popen(["roscore", "-p", env["ROS_MASTER_URI"].rsplit(":", 1)[1]],
                                  env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        wait_for(lambda: master_up(env["ROS_MASTER_URI"]), f"roscore at {env['ROS_MASTER_URI']}")
        with tempfile.NamedTemporaryFile("w", suffix=".yaml", delete=False) as handle:
            yaml.safe_dump(layout.to_dict(), handle)
        try:
            subprocess.run(["rosparam", "load", handle.name, "/psn"], env=env, check=True)
        finally:
            os.unlink(handle.name)
        with open(log_path, "w") as output:
            # A file, not a pipe: a pipe nobody reads for ten minutes fills and blocks it.
            node = subprocess.Popen(list(node_command), env=env, stdout=output,
                                    stderr=subprocess.STDOUT)
        processes.append(node)
        yield node
    finally:
        stop(processes[::-1])


def tail(path: str, chars: int = 3000) -> str:
    """The end of a log file."""
    with open(path, errors="replace") as handle:
        return handle.read()[-chars:]


def stop(processes) -> None:
    for process in processes:
        if process.poll() is None:
            process.terminate()
    for process in processes:
        try:
            process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()


def frame_latencies(where: list, frames: list, low: float, high: float,
                    skip: str | None = None) -> np.ndarray:
    """Milliseconds from each unit frame stamped in [low, high) (but ``skip``'s) to the
    receipt of the first /where stamped at least as late: when /where first holds news that
    fresh. A /where is stamped with the newest frame it fused, so this is the frame's own
    latency if it was fused, and the wait for anything as new if it was dropped or lost;
    frames no /where caught up with are left out."""
    if not where:
        return np.zeros(0)
    receipt = np.array([w[0] for w in where])
    newest = np.maximum.accumulate(np.array([w[1] for w in where]))
    stamps = np.array([t for t, unit in frames if low <= t < high and unit != skip])
    k = np.searchsorted(newest, stamps, side="left")
    caught = k < len(newest)
    return (receipt[k[caught]] - stamps[caught]) * 1000.0


def percentiles(values, *qs) -> list[float]:
    values = np.asarray(values, dtype=float)
    return [float(np.percentile(values, q)) if len(values) else math.nan for q in qs]


def run(config: SoakConfig) -> dict:
    """One soak: start everything, drive the load, measure; the figures as a dict. ROS
    logs go to a ROS_HOME of the run's own, removed at the end."""
    with tempfile.TemporaryDirectory(prefix="where_soak_", ignore_cleanup_errors=True) as home:
        return _run(config, home)


def _run(config: SoakConfig, home: str) -> dict:
    layout = soak_layout(config.units)
    ids = list(layout.sensor_ids)
    port = free_port()
    env = dict(os.environ, ROS_MASTER_URI=f"http://127.0.0.1:{port}", ROS_HOME=home)
    # rospy reads them when this process becomes a node.
    os.environ.update(ROS_MASTER_URI=env["ROS_MASTER_URI"], ROS_HOME=home)
    obs = Observations()
    node_log = os.path.join(home, "where_fusion.out")
    try:
        return _drive(config, ids, layout, env, obs, node_log)
    except RuntimeError:
        log(f"where_fusion's output:\n{tail(node_log)}")
        raise


def _drive(config: SoakConfig, ids: list[str], layout, env: dict, obs: Observations,
           node_log: str) -> dict:
    import rospy
    from diagnostic_msgs.msg import DiagnosticArray
    from where_pkg.msg import WhereArray

    command = (*config.node_command, *config.node_args)
    with fusion_system(layout, command, env, node_log) as node:
        rospy.init_node("soak_monitor", anonymous=True, disable_signals=True)
        where_sub = rospy.Subscriber("/where", WhereArray, obs.on_where, queue_size=1000,
                                     tcp_nodelay=True)
        rospy.Subscriber("/diagnostics", DiagnosticArray, obs.on_diagnostics, queue_size=50)
        for sid in ids:
            rospy.Subscriber(f"/{sid}/detector", rospy.AnyMsg, obs.on_frame, sid,
                             queue_size=100, tcp_nodelay=True)
        # Counted, not read (AnyMsg): they are drawn for people to look at, and must keep up.
        for which in ("markers", "image"):
            rospy.Subscriber(f"/where/{which}", rospy.AnyMsg, obs.on_view, which, queue_size=5)
        wait_for(lambda: node.poll() is not None or where_sub.get_num_connections() > 0,
                 "where_fusion's /where")
        if node.poll() is not None:
            raise RuntimeError(f"where_fusion exited with {node.returncode}")
        groups = split_units(ids, config)
        log(f"{config.units} units x {config.rate:g} Hz x {config.people} people, "
            f"{len(groups)} unit process(es), node pid {node.pid}")
        procs = [start_units(config, units, flood, env) for units, flood in groups]
        if config.nice:
            # On a machine shared with other work: what the node can do, not what is left.
            for pid in [node.pid] + [proc.pid for proc in procs]:
                os.setpriority(os.PRIO_PROCESS, pid, config.nice)
        try:
            for proc in procs:
                read_line(proc, lambda line: line == "ready")
            t0 = time.time() + 0.5
            for proc in procs:
                proc.stdin.write(f"go {t0!r}\n")
                proc.stdin.flush()
            figures = measure(config, node, procs, obs, t0, ids[0] if config.burst else None)
            results = [json.loads(read_line(proc, lambda line: line.startswith("{")))
                       for proc in procs]
        finally:
            stop(procs)
        time.sleep(SETTLE_S)                 # the last diagnostics (every 1 s)
        if node.poll() is not None:
            raise RuntimeError(f"where_fusion died during the soak (exit {node.returncode})")
        rospy.signal_shutdown("soak done")
    if not obs.where:
        raise RuntimeError("no /where message arrived during the soak")
    figures.update(counts(obs, results, ids))
    if config.burst:
        figures["burst"] = burst_figures(config, obs, results, figures["t0"], ids[0])
    return figures


def measure(config: SoakConfig, node, procs, obs: Observations, t0: float,
            flood: str | None) -> dict:
    """Follow the run to its end: RSS and progress every ``rss_every`` s after the warm-up;
    the timed figures over the measured stretch (the flooding unit's frames not timed: the
    node drops most of them by design)."""
    start = t0 + config.warmup
    _sleep_until(start, node)
    rss = [(0.0, rss_kib(node.pid))]
    cpu_node0 = cpu_seconds(node.pid)
    busy0, total0 = machine_cpu()
    load0 = os.getloadavg()[0]
    log(f"warm-up done; RSS {rss[0][1] / 1024:.1f} MiB; measuring {config.seconds:g} s")
    end = start + config.seconds
    spy = None if config.profile is None else subprocess.Popen(
        ["py-spy", "record", "--pid", str(node.pid), "--threads", "--idle", "--rate", "200",
         "--duration", str(int(config.seconds)), "--output", config.profile, "--format",
         "raw" if config.profile.endswith(".txt") else "flamegraph"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    k = 1
    while True:
        due = min(start + k * config.rss_every, end)
        _sleep_until(due, node)
        rss.append((due - start, rss_kib(node.pid)))
        with obs.lock:
            where, frames = list(obs.where), list(obs.frames)
            p99 = obs.fusion[-1][2] if obs.fusion else math.nan
        recent = sum(w[0] >= due - config.rss_every for w in where)
        latency = percentiles(frame_latencies(where, frames, due - config.rss_every, due - 0.5,
                                              flood), 50, 99)
        log(f"t+{due - start:5.0f} s: RSS {rss[-1][1] / 1024:.1f} MiB, /where "
            f"{recent / config.rss_every:.1f} Hz, frame -> /where p50 {latency[0]:.1f} p99 "
            f"{latency[1]:.1f} ms, node p99 {p99:.1f} ms, load {os.getloadavg()[0]:.2f}")
        if due >= end:
            break
        k += 1
    elapsed = time.time() - start
    cpu_node = (cpu_seconds(node.pid) - cpu_node0) / elapsed
    if spy is not None:
        spy.wait()
    busy1, total1 = machine_cpu()
    with obs.lock:
        every = list(obs.where)
        frames = list(obs.frames)
        where = [w for w in every if start <= w[0] <= end]
        fusion = [f for f in obs.fusion if start <= f[0] <= end]
        views = {k: sum(start <= t <= end for t in v) / config.seconds
                 for k, v in obs.views.items()}
    age = [(w[0] - w[1]) * 1000.0 for w in where]
    latency = frame_latencies(every, frames, start, end - 0.5, flood)
    node_p50 = [f[1] for f in fusion]
    node_p99 = [f[2] for f in fusion]
    return {"t0": t0, "where_hz": len(where) / config.seconds,
            **dict(zip(("latency_p50_ms", "latency_p99_ms", "latency_max_ms"),
                       percentiles(latency, 50, 99, 100))),
            "frames_timed": len(latency),
            **dict(zip(("age_p50_ms", "age_p99_ms", "age_max_ms"),
                       percentiles(age, 50, 99, 100))),
            "node_p50_ms": float(np.median(node_p50)) if node_p50 else math.nan,
            "node_p99_ms": float(np.median(node_p99)) if node_p99 else math.nan,
            "node_p99_worst_ms": max(node_p99, default=math.nan),
            "markers_hz": views["markers"], "image_hz": views["image"],
            "rss_mib": [(t, kib / 1024.0) for t, kib in rss],
            "rss_growth_pct": 100.0 * (rss[-1][1] - rss[0][1]) / rss[0][1],
            "cpu_node": cpu_node, "cpu_machine": (busy1 - busy0) / (total1 - total0),
            "cores": os.cpu_count(), "load_start": load0, "load_end": os.getloadavg()[0],
            "measured_s": config.seconds}


def _sleep_until(when: float, node) -> None:
    while time.time() < when:
        if node.poll() is not None:
            raise RuntimeError(f"where_fusion exited with {node.returncode} during the soak")
        time.sleep(min(1.0, max(when - time.time(), 0.0)))


def counts(obs: Observations, results: list[dict], ids: list[str]) -> dict:
    """Published (unit processes) vs fused and dropped (the node's last diagnostics)."""
    published = {s: n for r in results for s, n in r["published"].items()}
    with obs.lock:
        latest = dict(obs.latest)
    missing = [s for s in ids if s not in latest]
    if missing:
        raise RuntimeError(f"no diagnostics from where_fusion for units {missing}")
    received = sum(int(latest[s]["received"]) for s in ids)
    dropped: dict[str, int] = {}
    for s in ids:
        for key, value in latest[s].items():
            if key.startswith("dropped_"):
                dropped[key[len("dropped_"):]] = dropped.get(key[len("dropped_"):], 0) \
                    + int(value)
    total = sum(published.values())
    return {"published": total, "fused": received, "dropped": sum(dropped.values()),
            "dropped_by_reason": dropped,
            "lost": total - received - sum(dropped.values()),
            "skipped_slots": sum(r["skipped"] for r in results),
            "cpu_units_s": sum(r["cpu_s"] for r in results)}


def burst_figures(config: SoakConfig, obs: Observations, results: list[dict], t0: float,
                  flood: str) -> dict:
    """The flood's stretch: did the others still reach /where, and what the node said.

    Diagnostics measure rates over a window (2 s by default), so their samples from 1 s
    into the flood to its end are the ones that describe it.
    """
    start, end = (t0 + t for t in config.burst_window)
    with obs.lock:
        samples = [u for u in obs.units if start + 1.0 <= u[0] <= end + 0.5]
        every, frames = list(obs.where), list(obs.frames)
        where = [w for w in every if start <= w[0] <= end]
        before = [w for w in every if t0 + config.warmup <= w[0] < start]
    others = [u for u in samples if u[1] != flood]
    mine = [u for u in samples if u[1] == flood]
    ages = [float(u[4]["age_s"]) for u in others]
    rates = [float(u[4]["rate_hz"]) for u in others]
    levels = {0: "OK", 1: "WARN", 2: "ERROR", 3: "STALE"}
    seen = collections.Counter(levels.get(u[2], str(u[2])) for u in mine)
    sent = sum(r["burst_published"] for r in results)
    return {"unit": flood, "seconds": end - start, "rate_sent": sent / max(end - start, 1e-9),
            "published": sent, "others_age_max_s": max(ages, default=math.nan),
            "others_rate_min_hz": min(rates, default=math.nan),
            "where_hz": len(where) / max(end - start, 1e-9),
            "others_latency_p99_ms": percentiles(frame_latencies(every, frames, start,
                                                                 end - 0.5, flood), 99)[0],
            "units_carried": float(np.mean([w[2] for w in where])) if where else math.nan,
            "units_carried_before": float(np.mean([w[2] for w in before])) if before
            else math.nan,
            "flood_levels": dict(seen), "flood_message": mine[-1][3] if mine else "",
            "flood_values": mine[-1][4] if mine else {}}


# -- the report ------------------------------------------------------------------------------
def report(config: SoakConfig, f: dict) -> str:
    """The figures as Markdown."""
    rss = f["rss_mib"]
    reasons = ", ".join(f"{k} {v}" for k, v in sorted(f["dropped_by_reason"].items())
                        if v) or "none"
    rows = [
        ("load", f"{config.units} units x {config.rate:g} Hz x {config.people} people, "
                 f"{config.seconds:g} s measured after {config.warmup:g} s warm-up"),
        ("/where rate", f"{f['where_hz']:.1f} Hz"),
        ("/where/markers and /where/image rates",
         f"{f['markers_hz']:.1f} / {f['image_hz']:.1f} Hz"),
        ("frame -> /where latency p50 / p99 / max (a unit frame's stamp, its publish time, "
         "to the receipt here of the first /where as new)",
         f"{f['latency_p50_ms']:.1f} / {f['latency_p99_ms']:.1f} / {f['latency_max_ms']:.1f} ms"
         f" ({f['frames_timed']} frames)"),
        ("/where age p50 / p99 / max (receipt - its stamp, the newest frame it fused)",
         f"{f['age_p50_ms']:.1f} / {f['age_p99_ms']:.1f} / {f['age_max_ms']:.1f} ms"),
        ("node latency p50 / p99 (diagnostics; p99: median / worst of its samples)",
         f"{f['node_p50_ms']:.1f} / {f['node_p99_ms']:.1f} (worst {f['node_p99_worst_ms']:.1f})"
         f" ms"),
        ("where_fusion RSS start / end / growth",
         f"{rss[0][1]:.1f} / {rss[-1][1]:.1f} MiB / {f['rss_growth_pct']:+.1f} %"),
        ("RSS every " + (f"{config.rss_every:g} s"),
         ", ".join(f"{m:.1f}" for _, m in rss) + " MiB"),
        ("messages published / fused / dropped / lost on the way",
         f"{f['published']} / {f['fused']} / {f['dropped']} / {f['lost']}"),
        ("dropped by reason", reasons),
        ("unit slots skipped (publishers behind)", str(f["skipped_slots"])),
        ("CPU: node / units / whole machine",
         f"{100 * f['cpu_node']:.0f} % of a core / "
         f"{100 * f['cpu_units_s'] / (config.end):.0f} % of a core / "
         f"{100 * f['cpu_machine']:.0f} % of {f['cores']} cores"),
        ("load average (1 min) start / end", f"{f['load_start']:.2f} / {f['load_end']:.2f}"
         + (f" (node and units at nice {config.nice})" if config.nice else "")),
    ]
    out = ["| figure | value |", "|---|---|"] + [f"| {k} | {v} |" for k, v in rows]
    b = f.get("burst")
    if b:
        out += ["", f"Burst: unit {b['unit']} floods for {b['seconds']:g} s", "",
                "| figure | value |", "|---|---|"] + [f"| {k} | {v} |" for k, v in (
                    ("flood rate reached", f"{b['rate_sent']:.0f} Hz ({b['published']} "
                                           f"messages)"),
                    ("other units: worst age / lowest rate in diagnostics",
                     f"{b['others_age_max_s']:.3f} s / {b['others_rate_min_hz']:.1f} Hz"),
                    ("/where rate during the flood", f"{b['where_hz']:.1f} Hz"),
                    ("other units' frame -> /where p99 during the flood",
                     f"{b['others_latency_p99_ms']:.1f} ms"),
                    ("units carried per /where, before / during",
                     f"{b['units_carried_before']:.1f} / {b['units_carried']:.1f}"),
                    ("flood unit's diagnostics (levels of its samples; the last message)",
                     ", ".join(f"{k} x{v}" for k, v in sorted(b["flood_levels"].items()))
                     + f"; {b['flood_message']!r}"),
                    ("flood unit's counters", ", ".join(
                        f"{k} {v}" for k, v in sorted(b["flood_values"].items())) or "none"))]
    return "\n".join(out)


class _HelpFormatter(argparse.ArgumentDefaultsHelpFormatter,
                     argparse.RawDescriptionHelpFormatter):
    """--help shows the module docstring as written and every default."""


def parse_args(argv=None) -> tuple[SoakConfig, str | None]:
    """The run's config and the --json path, from the command line."""
    d = SoakConfig()
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=_HelpFormatter)
    parser.add_argument("--units", type=int, default=d.units,
                        help="simulated units, even (a hall of facing pairs)")
    parser.add_argument("--rate", type=float, default=d.rate, help="Hz per unit")
    parser.add_argument("--people", type=int, default=d.people, help="walkers")
    parser.add_argument("--seconds", type=float, default=d.seconds,
                        help="measured duration after the warm-up")
    parser.add_argument("--warmup", type=float, default=d.warmup,
                        help="seconds of load before measuring")
    parser.add_argument("--rss-every", type=float, default=d.rss_every,
                        help="seconds between RSS samples (and progress lines)")
    parser.add_argument("--publishers", type=int, default=d.publishers,
                        help="processes the (non-flooding) units are spread over")
    parser.add_argument("--seed", type=int, default=d.seed, help="of the simulated walks")
    parser.add_argument("--burst", action="store_true",
                        help="one unit floods at --burst-rate for --burst-seconds")
    parser.add_argument("--burst-rate", type=float, default=d.burst_rate, help="Hz")
    parser.add_argument("--burst-seconds", type=float, default=d.burst_seconds, help="s")
    parser.add_argument("--burst-at", type=float, default=None,
                        help="flood start, seconds into the measured stretch (None: so "
                             "that it is centred)")
    parser.add_argument("--node-args", default=" ".join(d.node_args),
                        help="where_fusion's arguments")
    parser.add_argument("--node-command", default=" ".join(d.node_command),
                        help="how to start the node, e.g. a variant of it to compare")
    parser.add_argument("--profile", metavar="FILE",
                        help="record the node with py-spy (on PATH) over the measured "
                             "stretch, all threads, idle too: a flame graph (.svg) or "
                             "collapsed stacks (.txt)")
    parser.add_argument("--nice", type=int, default=d.nice,
                        help="niceness of the node and the unit processes; negative (root "
                             "only) puts them ahead of other load on a shared machine")
    parser.add_argument("--json", help="also write the figures to this file")
    args = parser.parse_args(argv)
    if args.units < 2 or args.units % 2:
        parser.error(f"--units: an even number >= 2, got {args.units}")
    for key in ("rate", "seconds", "rss_every", "burst_rate", "burst_seconds"):
        if not getattr(args, key) > 0:
            parser.error(f"--{key.replace('_', '-')}: must be > 0, got {getattr(args, key)}")
    if args.warmup < 0 or args.people < 0 or args.publishers < 1:
        parser.error("--warmup and --people must be >= 0, --publishers >= 1")
    if args.burst and args.burst_seconds > args.seconds:
        parser.error("--burst-seconds: longer than --seconds")
    config = SoakConfig(args.units, args.rate, args.people, args.seconds, args.warmup,
                        args.rss_every, args.publishers, args.seed, args.burst,
                        args.burst_rate, args.burst_seconds, args.burst_at,
                        tuple(shlex.split(args.node_args)), tuple(shlex.split(args.node_command)),
                        args.profile, args.nice)
    if args.profile and shutil.which("py-spy") is None:
        parser.error("--profile: py-spy is not on PATH (pip install py-spy)")
    return config, args.json


def main(argv=None) -> int:
    config, json_path = parse_args(argv)
    figures = run(config)
    print(f"{os.cpu_count()} cores; {time.strftime('%Y-%m-%d %H:%M')}\n")
    print(report(config, figures))
    if json_path:
        with open(json_path, "w") as handle:
            json.dump({"config": config_to_json(config), **figures}, handle, indent=1)
    return 0


if __name__ == "__main__":
    if len(sys.argv) == 3 and sys.argv[1] == "--units-process":
        spec = json.loads(sys.argv[2])
        result = run_units(config_from_json(spec["config"]), spec["units"], spec["flood"])
        print(json.dumps(result), flush=True)
        sys.exit(0)
    sys.exit(main())
