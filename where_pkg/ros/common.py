"""Pieces the where_pkg nodes and ROS tools share: node start-up (core logging to rosout),
the layout and private parameters from the parameter server, a fixed-rate loop, a free port
and a process's CPU time (for tools that start their own master), and a watcher of the
simulated truth that judges /where counts."""
from __future__ import annotations

import collections
import difflib
import logging
import math
import os
import signal
import socket
import sys
import threading
from typing import Any, Callable, Collection, Mapping

from where_pkg.config import ConfigError
from where_pkg.layout import Layout, layout_from_dict
from where_pkg.evaluation.live_truth import MATCH_M, SAME_STAMP_S, seen_count


def rate_hz(value: Any, key: str) -> float:
    """``value`` as a rate in Hz; ConfigError naming ``key`` unless a positive finite number."""
    if (isinstance(value, bool) or not isinstance(value, (int, float))
            or not math.isfinite(value) or value <= 0.0):
        raise ConfigError(f"{key}: must be a positive number of Hz, got {value!r}")
    return float(value)


def exit_on_help(doc: str, argv: list[str] | None = None) -> None:
    """With ``-h`` or ``--help`` among a node's command-line arguments (ROS remappings
    aside), print its docstring (parameters, topics) and exit 0, before any master is
    contacted: a node otherwise waits for one and never says what it is."""
    args = [a for a in (sys.argv if argv is None else argv)[1:] if ":=" not in a]
    if "-h" in args or "--help" in args:
        print(doc.strip())
        raise SystemExit(0)


class _RosoutHandler(logging.Handler):
    """The core's log records (warnings and worse) to rosout."""

    def __init__(self):
        super().__init__(logging.WARNING)

    def emit(self, record: logging.LogRecord) -> None:
        import rospy

        text = self.format(record)
        (rospy.logerr if record.levelno >= logging.ERROR else rospy.logwarn)("%s", text)


def init_node(name: str, **kwargs) -> None:
    """``rospy.init_node``, with the core's logging (the ``where_pkg`` loggers: a detector's
    warning, a disabled gesture evaluator) sent to rosout too: rospy forwards only its own
    loggers' records, so these would reach neither /rosout nor the node's log file.

    Ctrl-C and SIGTERM shut the node down from a thread of its own, not inside the signal
    handler: rospy's handler shuts down on the main thread wherever the signal lands, and
    when that is inside ``publish`` it waits for the lock the interrupted call holds, for
    ever (a unit left running after its launch ended, seen in CI)."""
    import rospy

    own_handlers = "disable_signals" not in kwargs   # a caller's choice is kept
    kwargs.setdefault("disable_signals", True)
    rospy.init_node(name, **kwargs)
    if own_handlers and threading.current_thread() is threading.main_thread():
        for signum in (signal.SIGINT, signal.SIGTERM):
            signal.signal(signum, _shutdown_elsewhere)
    core = logging.getLogger("where_pkg")
    if not any(isinstance(h, _RosoutHandler) for h in core.handlers):
        core.addHandler(_RosoutHandler())


def _shutdown_elsewhere(signum, _frame) -> None:
    """A signal handler: rospy's shutdown on another thread (see :func:`init_node`)."""
    import rospy

    threading.Thread(target=rospy.signal_shutdown, args=(f"signal-{signum}",),
                     daemon=True).start()


def known_params(params: Any, known: Collection[str], node: str) -> tuple[Any, str | None]:
    """The private parameters of ``params`` that the node ``node`` (its resolved name) knows,
    and a warning naming the others, or None.

    Unknown ones are ignored, not refused: a mistyped ``_key:=value`` stays on the parameter
    server after the run, and a refusal would stop every later run too. The warning names
    the nearest known parameter and the ``rosparam delete`` that clears each. ``params``
    that is not a mapping is returned as it is, for the node's own check to report."""
    if not isinstance(params, Mapping):
        return params, None
    unknown = sorted(str(k) for k in params if k not in known)
    if not unknown:
        return dict(params), None
    base = node.rstrip("/")
    named = []
    for key in unknown:
        near = difflib.get_close_matches(key, sorted(known), n=1)
        named.append(f"~{key}" + (f" (did you mean ~{near[0]}?)" if near else ""))
    warning = (f"{base}: ignoring unknown parameter(s) {', '.join(named)}; known: "
               f"{sorted('~' + k for k in known)}. They stay on the parameter server; clear "
               f"them with: " + "; ".join(f"rosparam delete {base}/{k}" for k in unknown))
    return {k: v for k, v in params.items() if k in known}, warning


def refuse_unknown_params(params: Mapping, known: Collection[str]) -> None:
    """ConfigError naming a node's private parameters (``~name``) that are not ``known``: for
    the mappings a node's config function is handed directly (the node itself reads only
    the known ones, :func:`known_params`)."""
    unknown = sorted(str(k) for k in params if k not in known)
    if unknown:
        raise ConfigError(f"unknown parameter(s) {['~' + k for k in unknown]} "
                          f"(known: {sorted('~' + str(k) for k in known)})")


def read_private_params(known: Collection[str]) -> Any:
    """This node's private parameters that it knows (:func:`known_params`); the unknown
    ones are logged as a warning and left out."""
    import rospy

    params, warning = known_params(rospy.get_param("~", {}), known, rospy.get_name())
    if warning:
        rospy.logwarn(warning)
    return params


def layout_from_param(value: Any, layout_ns: str, sensor: str | None = None) -> Layout:
    """The layout read from the parameter server (``value``, None if missing) at
    ``layout_ns``; ConfigError naming what is wrong, e.g. a sensor not in it."""
    if value is None:
        raise ConfigError(f"~layout_ns: no calibration at {layout_ns!r} on the parameter "
                          f"server; load one, e.g. rosparam load config/paper.yaml {layout_ns}")
    layout = layout_from_dict(value, source=f"parameter {layout_ns}")
    if sensor is not None and sensor not in layout.sensors:
        raise ConfigError(f"~sensor: {sensor!r} is not in the calibration at {layout_ns} "
                          f"(sensors: {layout.sensor_ids})")
    return layout


def free_port() -> int:
    """A free TCP port on loopback, for a master of one's own."""
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def cpu_seconds(pid: int) -> float:
    """User + system CPU seconds a process has used so far (from /proc)."""
    with open(f"/proc/{pid}/stat") as handle:
        fields = handle.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def spin_at(rate_hz: float, step: Callable[[], None]) -> None:
    """Call ``step`` at ``rate_hz`` until ROS shuts down. A publish that races the shutdown
    ends the loop quietly: rospy closes the topics in its pre-shutdown hooks, before
    ``is_shutdown`` turns true (``is_shutdown_requested`` already is)."""
    import rospy

    rate = rospy.Rate(rate_hz)
    while not rospy.is_shutdown():
        try:
            step()
        except rospy.ROSException:
            if rospy.core.is_shutdown_requested():
                break
            raise
        try:
            rate.sleep()
        except rospy.ROSInterruptException:
            break


class TruthWatcher:
    """Follows /sim/people and every unit's ``detector`` to judge a /where count: the
    people at least one unit reported in the frame the /where fused (it names them), else in
    its latest frame (where_pkg.evaluation.live_truth.seen_count)."""

    HISTORY = 300   # /sim/people frames kept, by stamp
    UNIT_HISTORY = 90   # frames kept per unit (3 s at 30 Hz), to find the one a /where names

    def __init__(self, layout: Layout, match_m: float = MATCH_M, on_unit=None):
        import rospy
        from where_pkg.msg import DetectionArray

        self.layout, self.match_m, self.on_unit_extra = layout, match_m, on_unit
        self.lock = threading.Lock()
        self.people: dict[float, dict] = {}
        self.recent: dict[str, collections.deque] = {}
        rospy.Subscriber("/sim/people", DetectionArray, self.on_people, queue_size=50)
        for sid in layout.sensor_ids:
            rospy.Subscriber(f"/{sid}/detector", DetectionArray, self.on_unit, sid,
                             queue_size=50)

    def on_people(self, msg) -> None:
        with self.lock:
            self.people[round(msg.header.stamp.to_sec(), 6)] = {
                h.name: (h.position.x, h.position.y) for h in msg.humans}
            while len(self.people) > self.HISTORY:
                self.people.pop(next(iter(self.people)))

    def on_unit(self, msg, sid: str) -> None:
        with self.lock:
            self.recent.setdefault(sid, collections.deque(maxlen=self.UNIT_HISTORY)).append(msg)
        if self.on_unit_extra is not None:
            self.on_unit_extra(msg, sid)

    def truth_count(self, where=None) -> int | None:
        """The count ``where`` (a /where message; None: one now) should have; None while the
        truth is not known. The units' frames are those it names (``units``,
        ``unit_stamps``), or, where it names none or one not received here yet, each unit's
        latest."""
        from where_pkg.ros.convert import detections_from_msg, fused_frames_from_msg

        fused = None if where is None else fused_frames_from_msg(where)
        with self.lock:
            chosen = []
            for sid, recent in self.recent.items():
                if fused is not None and sid not in fused:
                    continue          # the fusion held no live frame of it
                named = None if fused is None else next(
                    (m for m in reversed(recent)
                     if abs(m.header.stamp.to_sec() - fused[sid]) <= SAME_STAMP_S), None)
                chosen.append((sid, recent[-1] if named is None else named))
            frames = [(sid, round(m.header.stamp.to_sec(), 6), detections_from_msg(m))
                      for sid, m in chosen]
            return seen_count(frames, self.people, self.layout, self.match_m)
