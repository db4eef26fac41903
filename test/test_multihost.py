"""The PSN across hosts: master and four units each in a network namespace of its own, with
the multi-host launch files; /where checked against the truth through a cut link, a killed
unit, a restarted where_fusion and a rogue publisher (run as a script, this file is the
observer node).

Hosts (test/netns.py): the master (roslaunch master.launch: roscore, the simulated world,
where_fusion with docs/deploy.md's admission settings, and this file's observer) and
id1..id4 (roslaunch unit.launch each), on one bridge, addresses on 10.231.0.0/24 only inside
the namespaces, TCP's retransmission timeout capped there as docs/deploy.md recommends.
Every process runs as ``ip netns exec NS tools/env.sh ...`` with ROS_MASTER_URI and ROS_IP
for its host. The recovery times after each fault are printed (``pytest -s``) and asserted
with the bounds below, each with its reason; docs/deploy.md has the figures.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import subprocess
import threading
import time

import numpy as np
import pytest

from where_pkg.live.admission import LiveConfig

from conftest import ROOT
from netns import Network, NetnsError, cannot_make_namespaces, remove_orphans

ENV_SH = os.path.join(ROOT, "tools", "env.sh")
SENSORS = ("id1", "id2", "id3", "id4")     # config/paper.yaml, the paper's layout
VICTIM = "id2"
SCENARIO = "paper_walk.yaml"
OK, WARN = 0, 1                             # diagnostic_msgs/DiagnosticStatus levels
MAX_AGE = LiveConfig.max_age               # where_fusion's ~max_age (its default here)
MAX_SKEW = LiveConfig.max_skew             # and its ~max_skew
#: Share of /where with the true count in a 2-4 s window. psn_checks asks 95 % over 12 s;
#: in 90 s of this PSN undisturbed, 97 % of all and at least 89 % of every 2 s window were.
MIN_AGREE = 0.85
#: The issue's bar: seconds from a repair (a link back, a restarted node registered) to a
#: correct /where; asserted with TOLERANCE_S more, the 2-core machine being shared.
BAR_S, TOLERANCE_S = 1.0, 1.0
#: The TCP retransmission cap docs/deploy.md recommends (Linux >= 6.15; 1000 ms is its least).
RTO_MAX, RTO_MAX_S = ("net.ipv4.tcp_rto_max_ms", "1000"), 1.0
#: where_fusion's admission settings, as docs/deploy.md suggests them (fusion_params).
FUSION_PARAMS = {"allowed_publishers": ["/{sensor}/where_unit"], "max_rate": 60}
#: A busy machine (loads of 10-15 seen) holds messages up to about this long, seconds.
LAG_S = 1.0
MAX_GAP_S = 1.5           # longest pause of /where while a unit is gone (it stops: the outage)
WINDOW_S = 3.0            # s of /where judged after each recovery
LINK_CUT_S = 3.0          # long enough for a 1 Hz /diagnostics to show the unit stale
UNIT_RESPAWN_S = 2.0      # unit.launch respawn_delay: a 2 s+ outage to judge /where in

pytestmark = pytest.mark.skipif(shutil.which("roslaunch") is None or
                                not os.path.isfile(os.path.join(ROOT, ".ws", "devel",
                                                                "setup.bash")),
                                reason="ROS or the catkin workspace (make setup) missing")


# -- the observer node, run inside the master's namespace -----------------------------------

def observe(period: float = 0.05) -> None:
    """Print JSON lines on stdout: each /where (count, truth, sensors in its provenance, age
    of its stamp), each unit detector frame (stamp age), each /diagnostics (unit levels and
    drops), and each change of where_fusion's or a unit's registration with the master.

    The truth is where_pkg.ros.common.TruthWatcher's (the rostests'), of the frames the
    /where names as fused (``units``, ``unit_stamps``; a unit gone stale is not named).
    Chosen so, not by what arrived here last, the truth does not drift when this node falls
    behind on a busy machine.
    """
    import rosgraph
    import rospy
    from diagnostic_msgs.msg import DiagnosticArray

    from where_pkg.layout import layout_from_dict
    from where_pkg.msg import WhereArray
    from where_pkg.ros.common import TruthWatcher

    master = rosgraph.Master("/multihost_observer")
    while True:                        # the master host's roslaunch may still be starting
        try:
            layout = layout_from_dict(master.getParam("/psn"))
            break
        except (OSError, rosgraph.MasterError):
            time.sleep(0.2)
    rospy.init_node("multihost_observer")
    max_age = rospy.get_param("/where_fusion/max_age", LiveConfig.max_age)
    out_lock = threading.Lock()

    def emit(kind: str, **fields) -> None:
        line = json.dumps({"k": kind, "t": time.monotonic(), **fields})
        with out_lock:
            print(line, flush=True)

    def on_unit(msg, sid: str) -> None:
        emit("unit", s=sid, n=len(msg.humans), age=rospy.get_time() - msg.header.stamp.to_sec())

    truth = TruthWatcher(layout, on_unit=on_unit)

    def on_where(msg) -> None:
        stamp = msg.header.stamp.to_sec()
        used = {h.human.sensor for h in msg.humans} | {
            d.sensor for h in msg.humans for d in h.merged}
        emit("where", n=len(msg.humans), truth=truth.truth_count(msg), used=sorted(used),
             age=rospy.get_time() - stamp)

    def on_diagnostics(msg) -> None:
        units = [s for s in msg.status if s.name.startswith("where_fusion: unit")]
        if units:
            emit("diag", levels={s.hardware_id: int(s.level) for s in units},
                 dropped={s.hardware_id: {v.key: v.value for v in s.values
                                          if v.key.startswith("dropped_")} for s in units},
                 skew={s.hardware_id: next((v.value for v in s.values
                                            if v.key == "clock_skew_s"), "unknown")
                       for s in units})

    rospy.Subscriber("/where", WhereArray, on_where, queue_size=200)
    rospy.Subscriber("/diagnostics", DiagnosticArray, on_diagnostics, queue_size=20)
    names = ["/where_fusion"] + [f"/{sid}/where_unit" for sid in layout.sensor_ids]
    known: dict[str, str | None] = {}
    emit("ready", sensors=list(layout.sensor_ids), max_age=max_age)
    while not rospy.is_shutdown():
        for name in names:
            try:
                uri = master.lookupNode(name)
            except rosgraph.MasterError:
                uri = None
            except OSError:
                continue
            if known.get(name, "") != uri:
                known[name] = uri
                emit("node", name=name, uri=uri)
        time.sleep(period)


# -- the test side ----------------------------------------------------------------------------

class Records:
    """The observer's JSON lines, read by a thread as they come."""

    def __init__(self, stream):
        self.rows: list[dict] = []
        self.lock = threading.Lock()
        self.thread = threading.Thread(target=self._read, args=(stream,), daemon=True)
        self.thread.start()

    def _read(self, stream) -> None:
        for line in stream:
            try:
                row = json.loads(line)
            except ValueError:
                continue                    # rospy's own output on stdout
            with self.lock:
                self.rows.append(row)

    def of(self, kind: str, start: float = -np.inf, end: float = np.inf) -> list[dict]:
        with self.lock:
            return [r for r in self.rows if r["k"] == kind and start <= r["t"] <= end]

    def wait(self, kind: str, test, timeout: float, what: str, after: float = -np.inf) -> dict:
        """The first row of ``kind`` after ``after`` for which ``test(row)`` holds."""
        deadline = time.monotonic() + timeout
        while True:
            for row in self.of(kind, after):
                if test(row):
                    return row
            assert time.monotonic() < deadline, f"{what}: not within {timeout:.0f} s"
            time.sleep(0.05)


def correct(row: dict) -> bool:
    return row["truth"] is not None and row["n"] == row["truth"]


def agreement(rows: list[dict]) -> float:
    judged = [r for r in rows if r["truth"] is not None]
    assert len(judged) >= 10, f"too few judged /where messages: {len(judged)}"
    return float(np.mean([correct(r) for r in judged]))


def all_ok(row: dict) -> bool:
    return all(row["levels"].get(s) == OK for s in SENSORS)


class Psn:
    """The five hosts and their processes; ``records`` is the observer's output."""

    def __init__(self, net, tmp_path):
        self.net, self.logs = net, tmp_path
        self.master = net.add_host("master", 1)
        self.units = {sid: net.add_host(sid, 11 + k) for k, sid in enumerate(SENSORS)}
        self.records: Records | None = None
        # Set inside the namespaces only, before any socket is made (sockets copy it).
        self.rto_capped = os.path.exists("/proc/sys/" + RTO_MAX[0].replace(".", "/"))
        if self.rto_capped:
            for host in net.hosts.values():
                net.sysctl(host, *RTO_MAX)

    def env(self, host) -> dict[str, str]:
        env = {k: v for k, v in os.environ.items() if k != "ROS_HOSTNAME"}
        env.update(ROS_MASTER_URI=f"http://{self.master.address}:11311", ROS_IP=host.address,
                   ROS_HOME=str(self.logs / "ros_home"), PYTHONUNBUFFERED="1")
        return env

    def start(self, host, *argv: str, log: str | None = None) -> subprocess.Popen:
        with open(self.logs / f"{log or host.name}.log", "w") as out:   # the child's copy
            return self.net.popen(host, [ENV_SH, *argv], self.env(host), stdout=out,
                                  stderr=subprocess.STDOUT)

    def start_all(self) -> None:
        quick = ("--sigint-timeout", "3", "--sigterm-timeout", "1")
        fusion = self.logs / "fusion.yaml"      # docs/deploy.md's example
        fusion.write_text(json.dumps(FUSION_PARAMS))
        self.start(self.master, "roslaunch", *quick, "where_pkg", "master.launch",
                   "world:=true", "sim_mode:=detections", f"scenario:={SCENARIO}",
                   f"fusion_params:={fusion}")
        for sid, host in self.units.items():
            self.start(host, "roslaunch", "--wait", *quick, "where_pkg", "unit.launch",
                       f"sensor:={sid}", "source:=sim", "sim_mode:=detections",
                       f"respawn_delay:={UNIT_RESPAWN_S}")
        with open(self.logs / "observer.log", "w") as errors:
            observer = self.net.popen(self.master, [ENV_SH, "python3",
                                                    os.path.abspath(__file__), "--observe"],
                                      self.env(self.master), stdout=subprocess.PIPE,
                                      text=True, stderr=errors)
        self.records = Records(observer.stdout)

    def pid(self, host, node_name: str) -> int:
        pids = self.net.find(host, f"__name:={node_name}")
        assert len(pids) == 1, f"{node_name} in {host.name}: processes {pids}"
        return pids[0]

    def log_tails(self, lines: int = 15) -> str:
        out = []
        for path in sorted(self.logs.glob("*.log")):
            text = path.read_text(errors="replace").splitlines()[-lines:]
            out.append(f"--- {path.name}\n" + "\n".join(text))
        return "\n".join(out)


def unavailable(reason: str) -> None:
    """Skip where namespaces cannot be made, but fail under CI=true: CI runs as root on a
    machine that can, and a skip there would hide a broken test."""
    if os.environ.get("CI") == "true":
        pytest.fail(f"CI=true and the multi-host test cannot run: {reason}")
    pytest.skip(reason)


@pytest.fixture
def psn(tmp_path, request):
    """The hosts with master.launch, four unit.launch and the observer running; every
    process and namespace removed afterwards, also when the test or this fixture fails."""
    reason = cannot_make_namespaces()
    if reason:
        unavailable(reason)
    remove_orphans()
    try:
        net = Network()
    except NetnsError as err:
        unavailable(f"cannot build the test network: {err}")
    request.addfinalizer(net.close)          # even if what follows fails

    def interrupt(signum, _frame):
        raise KeyboardInterrupt(f"signal {signum}")   # pytest then runs the finalizers

    previous = signal.signal(signal.SIGTERM, interrupt)   # a CI time-out, kill PID
    try:
        psn = Psn(net, tmp_path)
        psn.start_all()
        yield psn
    finally:
        net.close()
        signal.signal(signal.SIGTERM, previous)


def settle(psn: Psn, timeout: float = 90.0) -> None:
    """Wait until every unit is live in where_fusion's diagnostics and /where is judged."""
    rec = psn.records
    rec.wait("ready", lambda r: True, timeout, "observer ready")
    rec.wait("diag", all_ok, timeout, "all four units live in /diagnostics")
    rec.wait("where", correct, 20, "a correct /where")


def check_outage(rec: Records, t_fault: float, t_repair: float) -> dict:
    """While VICTIM is gone: /where goes on, without VICTIM, right for what the others see,
    and /diagnostics shows VICTIM stale and the others live; the longest /where gap and the
    share right."""
    rows = rec.of("where", t_fault, t_repair)
    gaps = np.diff([t_fault] + [r["t"] for r in rows] + [t_repair])
    # psn_checks allows 0.5 s on a quiet machine; here a busy one (arrival here).
    assert gaps.max() < MAX_GAP_S, f"/where stopped for {gaps.max():.2f} s while {VICTIM} " \
                                   f"was gone"
    # Once VICTIM's last frame aged out at the fusion, which takes it late when busy.
    settled = [r for r in rows if r["t"] > t_fault + MAX_AGE + LAG_S]
    assert not [r for r in settled if VICTIM in r["used"]], f"{VICTIM} still fused"
    agree = agreement(settled)
    assert agree >= MIN_AGREE, f"/where count right in {agree:.1%} without {VICTIM}"
    others = [s for s in SENSORS if s != VICTIM]

    def victim_stale(row: dict) -> bool:
        levels = row["levels"]
        return levels.get(VICTIM) == WARN and all(levels.get(s) == OK for s in others)

    assert [d for d in rec.of("diag", t_fault, t_repair) if victim_stale(d)], \
        f"{VICTIM} never stale (others live) in /diagnostics: {rec.of('diag', t_fault)}"
    return {"gap_s": float(gaps.max()), "agree_without": agree}


def check_back(rec: Records, t_repair: float) -> dict:
    """VICTIM back after ``t_repair``: seconds to its first fresh frame at the master, to
    the first correct /where after it; /where right and VICTIM fused and live afterwards."""
    fresh = rec.wait("unit", lambda r: r["s"] == VICTIM and r["age"] < MAX_AGE, 20,
                     f"a fresh frame of {VICTIM}", after=t_repair)
    ok = rec.wait("where", correct, 10, "a correct /where", after=fresh["t"])
    rec.wait("diag", all_ok, 5, f"{VICTIM} live again in /diagnostics", after=ok["t"])
    window = (ok["t"], ok["t"] + WINDOW_S)
    while time.monotonic() < window[1]:
        time.sleep(0.1)
    agree = agreement(rec.of("where", *window))
    assert agree >= MIN_AGREE, f"/where count right in {agree:.1%} after {VICTIM} came back"
    if any(r["n"] for r in rec.of("unit", *window) if r["s"] == VICTIM):
        assert any(VICTIM in r["used"] for r in rec.of("where", *window)), \
            f"{VICTIM} saw people but is not in /where's provenance"
    return {"fresh_s": fresh["t"] - t_repair, "correct_s": ok["t"] - t_repair,
            "agree": agree}


def check_backlog(rec: Records, t_cut: float, t_repair: float) -> dict:
    """After a link is back, VICTIM's frames queued during the cut reach the master late:
    where_fusion refuses as stale those that arrive more than ~max_age later than VICTIM's
    frames usually do (if the observer saw any so late, by the same measure: its age less
    VICTIM's median age before the cut, which a loaded machine makes a few tenths of a
    second), and they never pass for a skewed clock (VICTIM's clock_skew_s stays within
    ~max_skew)."""
    usual = float(np.median([r["age"] for r in rec.of("unit", end=t_cut) if r["s"] == VICTIM]))
    late = [r for r in rec.of("unit", t_repair)
            if r["s"] == VICTIM and r["age"] - usual > MAX_AGE + 0.2]
    rows = rec.of("diag", t_repair)
    skews = [float(r["skew"][VICTIM]) for r in rows
             if r.get("skew", {}).get(VICTIM, "unknown") != "unknown"]
    assert skews and max(abs(v) for v in skews) < MAX_SKEW, \
        f"{VICTIM}'s backlog moved its clock estimate: {skews}"
    stale = max((int(r["dropped"].get(VICTIM, {}).get("dropped_stale", 0)) for r in rows),
                default=0)
    if late:
        assert stale > 0, f"{len(late)} frames of {VICTIM} over ~max_age late, none refused"
    return {"late_frames": len(late), "stale_refused": stale,
            "max_skew_s": max(abs(v) for v in skews)}


def link_bound(outage_s: float, capped: bool) -> float:
    """The longest wait after a repaired link that TCP explains. A segment lost while the
    link was down is sent again after 0.2 s, then after twice as long each time: the first
    try after the repair can come about the outage itself later, unless the retransmission
    timeout is capped (RTO_MAX: a try every second at least, the bar). The unit's frames and,
    source sim, the world's /sim/people to the unit back off alike, in parallel."""
    return (RTO_MAX_S if capped else outage_s) + TOLERANCE_S


@pytest.mark.netns
def test_psn_across_hosts(psn):
    """/where right across the hosts, through each fault in turn (module docstring)."""
    rec = psn.records
    try:
        settle(psn)
        figures = {}

        # 1. /where across the hosts.
        start = time.monotonic()
        time.sleep(4.0)
        rows = rec.of("where", start)
        figures["baseline"] = {"agree": agreement(rows), "where_hz": len(rows) / 4.0}
        assert figures["baseline"]["agree"] >= MIN_AGREE, figures
        seeing = {r["s"] for r in rec.of("unit", start) if r["n"]}
        fused = {s for r in rows for s in r["used"]}
        assert seeing <= fused, f"units {sorted(seeing - fused)} saw people, not in /where"
        assert len(fused) >= 3, f"only {sorted(fused)} in /where's provenance"

        # 2. VICTIM's link cut at the switch, restored.
        host = psn.units[VICTIM]
        t_cut = time.monotonic()
        psn.net.unplug(host)
        time.sleep(LINK_CUT_S)
        t_plug = time.monotonic()
        psn.net.plug(host)
        figures["link"] = {"rto_capped": psn.rto_capped, **check_outage(rec, t_cut, t_plug),
                           **check_back(rec, t_plug), **check_backlog(rec, t_cut, t_plug)}
        assert figures["link"]["correct_s"] <= link_bound(LINK_CUT_S, psn.rto_capped), figures

        # 3. VICTIM's where_unit killed; unit.launch respawns it.
        t_kill = time.monotonic()
        os.kill(psn.pid(host, "where_unit"), signal.SIGKILL)
        up = rec.wait("node", lambda r: r["name"] == f"/{VICTIM}/where_unit" and r["uri"],
                      30, f"/{VICTIM}/where_unit respawned", after=t_kill)
        figures["unit"] = {"up_s": up["t"] - t_kill, **check_outage(rec, t_kill, up["t"]),
                           **check_back(rec, up["t"])}
        assert figures["unit"]["correct_s"] <= BAR_S + TOLERANCE_S, figures

        # 4. where_fusion killed; master.launch respawns it.
        t_kill = time.monotonic()
        os.kill(psn.pid(psn.master, "where_fusion"), signal.SIGKILL)
        up = rec.wait("node", lambda r: r["name"] == "/where_fusion" and r["uri"], 30,
                      "where_fusion respawned", after=t_kill)
        first = rec.wait("where", lambda r: True, 10, "a /where from the new where_fusion",
                         after=up["t"])
        ok = rec.wait("where", correct, 10, "a correct /where after the restart",
                      after=up["t"])
        live = rec.wait("diag", all_ok, 5, "all units live after the restart", after=ok["t"])
        time.sleep(max(0.0, live["t"] + WINDOW_S - time.monotonic()))
        agree = agreement(rec.of("where", live["t"], live["t"] + WINDOW_S))
        figures["fusion"] = {"up_s": up["t"] - t_kill, "first_s": first["t"] - up["t"],
                             "correct_s": ok["t"] - up["t"], "agree": agree}
        assert agree >= MIN_AGREE, figures
        assert figures["fusion"]["correct_s"] <= BAR_S + TOLERANCE_S, figures
        # The allow-list took every unit across the hosts, by the name its host gave it.
        refused = {sid: d for row in rec.of("diag") for sid, d in row["dropped"].items()
                   if int(d.get("dropped_publisher", 0))}
        assert not refused, f"units refused by ~allowed_publishers: {refused}"

        # 5. Another host publishes on id1's topic: refused (publisher), id1 itself goes on.
        t_rogue = time.monotonic()
        rogue = psn.start(psn.units["id3"], "rostopic", "pub", "-r", "20", "/id1/detector",
                          "where_pkg/DetectionArray", "{sensor: id1}", log="rogue")
        refused = rec.wait("diag", lambda r: int(r["dropped"].get("id1", {}).get(
            "dropped_publisher", 0)) > 0, 30, "the rogue publisher refused", after=t_rogue)
        rogue.send_signal(signal.SIGINT)
        assert all_ok(refused), f"a unit not live while refusing the rogue: {refused}"
        print("multihost figures:", json.dumps({
            fault: {k: round(v, 3) if isinstance(v, float) else v for k, v in row.items()}
            for fault, row in figures.items()}))
    except AssertionError:
        print(psn.log_tails())
        raise


def test_launch_files_parse(tmp_path):
    """The multi-host launch files load (roslaunch's own parser, no master): the nodes,
    their hosts and their respawn, the unit's calibration left to the parameter server."""
    import roslaunch.config
    import roslaunch.xmlloader

    def load(name, *args):
        config = roslaunch.config.ROSLaunchConfig()
        roslaunch.xmlloader.XmlLoader().load(os.path.join(ROOT, "launch", name), config,
                                             argv=["roslaunch", *args], verbose=False)
        return config

    unit = load("unit.launch", "sensor:=id3", "device:=1d27/0600@2/5")
    (node,) = unit.nodes
    assert (node.namespace, node.name, node.respawn) == ("/id3/", "where_unit", True)
    assert unit.params["/id3/where_unit/device"].value == "1d27/0600@2/5"
    assert unit.params["/id3/where_unit/source"].value == "openni2"
    assert not [k for k in unit.params if k.startswith("/psn")]
    fusion = tmp_path / "fusion.yaml"
    fusion.write_text(json.dumps(FUSION_PARAMS))
    master = load("master.launch", "world:=true", "sim_mode:=detections",
                  f"fusion_params:={fusion}")
    assert {n.name for n in master.nodes} == {"world", "where_fusion"}
    assert master.params["/where_fusion/max_rate"].value == FUSION_PARAMS["max_rate"]
    assert master.params["/sim/scenario"].value == SCENARIO
    assert "/psn/fusion/where/gate" not in master.params
    assert "/psn/sensors/id4/position" in master.params
    machines = load("psn_machines.launch")
    hosts = {n.namespace.strip("/") or n.name: n.machine_name for n in machines.nodes}
    assert hosts == {"where_fusion": None, "id1": "unit1", "id2": "unit2", "id3": "unit3",
                     "id4": "unit4"}
    assert all(machines.machines[f"unit{k}"].env_loader for k in range(1, 5))
    simulated = load("psn_machines.launch", "source:=sim")
    assert "world" in {n.name for n in simulated.nodes}
    assert simulated.params["/id2/where_unit/source"].value == "sim"


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--observe", action="store_true", help="run the observer node")
    if parser.parse_known_args()[0].observe:
        observe()
