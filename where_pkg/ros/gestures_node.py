"""where_gestures: gesture events of the people on /where, from the configured evaluators.

Each /where message is one frame for the gesture engine (where_pkg.gestures.GestureEngine):
every named person's psn position, velocity, ROI and joints go into their track, and every
evaluator decides on it. People are keyed by their global name (FusedHuman.name); unnamed
people (name "", before the global tracker has confirmed them) are not evaluated. An
evaluator that raises or returns garbage is disabled and logged once; the others, and the
node, keep going.

:ROS Parameters:
    ``~config`` (str, the package's ``config/gestures/default.yaml``): the gesture configuration
    file (``evaluators: {name: settings}``; see where_pkg.gestures.registry).
    ``~evaluators`` (dict, unset): the evaluators inline, in place of the file's (the
    parameter server drops empty mappings: write ``raise_hand: {type: raise_hand}``, not
    ``raise_hand: {}``).
    ``~layout_ns`` (str, ``/psn``): the PSN layout on the parameter server, to resolve sensor
    ids (an approach ``target: id1``); only needed by such evaluators.
    ``~window`` (float, 3.0): seconds of each person's history kept (at least what the
    evaluators need).
    ``~forget_after`` (float, 2.0): a person off /where this long (s) is forgotten.
:ROS Subscribers:
    ``where`` (where_pkg/WhereArray).
:ROS Publishers:
    ``where/gestures`` (where_pkg/Gesture): one message per gesture occurrence, decided on
    the /where message whose stamp it carries.
    ``/diagnostics`` (diagnostic_msgs/DiagnosticArray, 1 Hz): one status per evaluator,
    ``where_gestures: evaluator <name>``: OK while it runs, ERROR with the reason once it
    has been disabled.

A bad configuration stops the node at start with exit status 2, naming the file or
parameter, the evaluator and the setting.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import rospy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus

from where_pkg.gestures import (DEFAULT_CONFIG, GestureEngine, load_evaluators,
                                read_gesture_config)
from where_pkg.config import ConfigError, parse_settings, refused, setting, settings_keys
from where_pkg.msg import Gesture, WhereArray
from where_pkg.ros.common import exit_on_help, init_node, layout_from_param, read_private_params
from where_pkg.heap import freeze_start_up
from where_pkg.ros.convert import gesture_to_msg, records_from_where_msg


# -- the node -------------------------------------------------------------------------------------
class GesturesNode:
    """Feeds the gesture engine from /where and publishes its events; callbacks stay short."""

    def __init__(self, engine: GestureEngine):
        self.engine = engine
        self.pub = rospy.Publisher("where/gestures", Gesture, queue_size=50)
        self.sub = rospy.Subscriber("where", WhereArray, self.on_where, queue_size=20,
                                    tcp_nodelay=True)
        self.diagnostics = rospy.Publisher("/diagnostics", DiagnosticArray, queue_size=5)
        self.names = list(engine.active)
        self.timer = rospy.Timer(rospy.Duration(1.0), self.publish_diagnostics)
        rospy.loginfo("where_gestures: evaluators %s", ", ".join(engine.active))

    def publish_diagnostics(self, _event=None) -> None:
        """Each evaluator's state: running, or disabled and why."""
        out = DiagnosticArray()
        out.header.stamp = rospy.Time.now()
        disabled = dict(self.engine.disabled)
        for name in self.names:
            status = DiagnosticStatus(name=f"where_gestures: evaluator {name}",
                                      hardware_id="where_gestures")
            if name in disabled:
                status.level, status.message = DiagnosticStatus.ERROR, f"disabled: {disabled[name]}"
            else:
                status.level, status.message = DiagnosticStatus.OK, "running"
            out.status.append(status)
        self.diagnostics.publish(out)

    def on_where(self, msg: WhereArray) -> None:
        stamp = msg.header.stamp
        for event in self.engine.update(stamp.to_sec(), records_from_where_msg(msg)):
            self.pub.publish(gesture_to_msg(event, stamp, msg.header.frame_id or "psn"))
            rospy.loginfo("where_gestures: %s by %s (%.2f s, confidence %.2f)", event.gesture,
                          event.person, event.end - event.start, event.confidence)


@dataclass(frozen=True)
class GesturesNodeConfig:
    """The node's private parameters: where the layout is, the evaluators (inline, or a
    file; None: the package's gestures.yaml), and the engine's window and memory."""

    layout_ns: str = "/psn"
    evaluators: Any = None          # a mapping, read by load_evaluators
    config: str | None = None       # a gesture file, when no ~evaluators
    window: float = setting(3.0, above=0.0, unit="s")
    forget_after: float = setting(2.0, above=0.0, unit="s")


#: Every private parameter the node reads.
PARAM_KEYS = settings_keys(GesturesNodeConfig)


def build_engine(params: dict, get_param=rospy.get_param) -> GestureEngine:
    """The engine of the node's private parameters ``params``; ConfigError naming the bad
    parameter, file, evaluator or setting."""
    config = parse_settings(GesturesNodeConfig, params, "~")
    raw = get_param(config.layout_ns, None) if config.layout_ns else None
    layout = layout_from_param(raw, config.layout_ns) if raw is not None else None
    if config.evaluators is not None:
        evaluators, source = config.evaluators, "~evaluators"
    else:
        path = config.config or str(DEFAULT_CONFIG)
        evaluators, source = read_gesture_config(path), str(path)
    return GestureEngine(load_evaluators(evaluators, layout, source), config.window,
                         config.forget_after)


def main(argv: Any = None) -> int:
    exit_on_help(__doc__)
    init_node("where_gestures")
    try:
        engine = build_engine(read_private_params(PARAM_KEYS))
    except ConfigError as err:
        return refused("where_gestures", err, rospy.logfatal)
    GesturesNode(engine)
    freeze_start_up()
    rospy.spin()
    return 0
