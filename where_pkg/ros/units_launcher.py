"""where_units: starts one ``where_unit`` per sensor of the layout, stops them on shutdown.

roslaunch XML cannot loop over a parameter, so a PSN of any size would otherwise need one
``<node>`` per sensor in the launch file. This node reads the layout from the parameter
server, checks it, and starts ``where_unit`` as ``<ns>/<id>/where_unit`` for every sensor id
(``<ns>`` this node's namespace, ``/`` in psn.launch), through roslaunch's Python API
(``roslaunch.scriptapi.ROSLaunch`` with ``roslaunch.core.Node``), and watches them: a unit
that dies is started again after ``~respawn_delay``, but a unit that refuses to run (exit
code 2: a device or recording it cannot open, a bad parameter) stops this node with exit
code 2, and so ends psn.launch (where_units is required there), the unit's message above
in the output: a fatal problem is not respawned for ever. Each unit's private parameters
(``sensor`` and those forwarded below) are set on the parameter server before it starts.
When this node shuts down (Ctrl-C, roslaunch or rostest ending) it stops every unit.

A bad layout, source or rate stops this node at start-up (exit code 2), before any unit is
started, so that a configuration error is reported once and not respawned for ever.

:ROS Parameters:
    ~layout_ns (str, default ``/psn``): where the layout is; its ``sensors`` give the ids.
    ~source (str, default ``sim``), ~sim_mode, ~rate, ~scenario, ~depth_size,
        ~background_frames, ~background_oni, ~oni_dir, ~loop, ~publish_depth, ~detector:
        when set, forwarded
        to every unit as its parameter of the same name (see ``where_pkg.ros.unit_node``);
        ``~layout_ns`` is forwarded too. Each openni2 unit takes its ``device`` or ``oni``
        from its sensor's entry in the layout.
    ~respawn_delay (float, s, default 1.0): wait before restarting a unit that died.
    ~playback_speed (float, default 1.0), ~start_offset (float, s, default 0),
        ~start_lead (float, s, default 3): openni2 units playing ``.oni`` recordings play
        them on one clock (``where_pkg.openni.playback``): the recordings' earliest frame
        plus ``~start_offset`` plays ``~start_lead`` seconds after this node starts them,
        at ``~playback_speed`` times the recorded pace; each unit stamps a frame with the
        time it plays at, and skips (and counts, ``skipped_late`` in its /diagnostics) a
        frame it is too late for. Recordings made together (``where_record_oni``) share
        one time base. This node then sets ``~playback_clock`` to that clock (``start``
        wall seconds, ``origin`` recording seconds, ``speed``, ``length`` s, ``loop``):
        ``where_sim_world _truth:=...`` plays the recording's truth on it, and anything
        can turn a stamp into recording time, ``origin + (stamp - start) * speed``.
    ~output (str, default ``screen``): where the units' output goes, ``screen`` or ``log``.

:ROS Subscribers:
    none

:ROS Publishers:
    none (the units publish ``<id>/detector``)
"""
from __future__ import annotations

import dataclasses
import sys
import time
from dataclasses import dataclass
from typing import Any, Literal, Mapping

import rosgraph.names
import roslaunch.core
import roslaunch.scriptapi
import rospy

from where_pkg.config import (REFUSED_EXIT, ConfigError, parse_settings, refused, setting,
                              settings_keys)
from where_pkg.openni.oni_file import OniFormatError, read_oni_header
from where_pkg.openni.playback import (SHARED_CLOCK_SPREAD_S, PlaybackClock, origins,
                                       playback_clock, shared_clock)
from where_pkg.ros.common import (exit_on_help, init_node, layout_from_param, read_private_params,
                                  refuse_unknown_params)
from where_pkg.ros.unit_node import (SCENARIO_PARAM, empty_room_target, openni_target,
                                     unit_config)
from where_pkg.sim.single import load_named_scenario

#: How often the units' processes are looked at, seconds.
SUPERVISE_PERIOD_S = 0.2
#: A unit found dead is reported this long after, unless the PSN is shutting down by then:
#: Ctrl-C reaches the units and where_units together, and the units often go first.
SHUTDOWN_GRACE_S = 0.5
#: Where this node leaves the recordings' clock once it has started the units.
PLAYBACK_CLOCK_PARAM = "~playback_clock"
#: The node each sensor gets, and its name inside the sensor's namespace.
PACKAGE, UNIT_TYPE, UNIT_NAME = "where_pkg", "where_unit", "where_unit"
#: Unit parameters this node passes on to every unit when they are set here.
_FORWARDED = ("source", "sim_mode", "rate", "layout_ns", "scenario", "depth_size",
              "background_frames", "background_oni", "oni_dir", "loop", "publish_depth",
              "detector")


@dataclass(frozen=True)
class LauncherParams:
    """The launcher's own parameters (the units' are checked by ``unit_config``)."""

    layout_ns: str = "/psn"
    respawn_delay: float = setting(1.0, minimum=0.0, unit="s")
    output: Literal["screen", "log"] = "screen"
    # A recorded PSN (openni2 units playing .oni files) plays on one clock:
    playback_speed: float = setting(1.0, above=0.0, maximum=100.0)   # x the recorded pace
    start_offset: float = setting(0.0, minimum=0.0, unit="s")       # into the recordings
    start_lead: float = setting(3.0, minimum=0.0, maximum=60.0, unit="s")   # to open them


_KEYS = settings_keys(LauncherParams) | set(_FORWARDED)


@dataclass(frozen=True)
class LauncherConfig:
    """What to start: one unit per sensor id, with these unit parameters."""

    sensors: tuple[str, ...]
    unit_params: Mapping[str, Any]
    respawn_delay: float = 1.0
    output: str = "screen"
    #: The recorded PSN's clock, its start to be set when the units start (None: no
    #: recording is played), and each recorded unit's origin on it.
    playback: PlaybackClock | None = None
    start_lead: float = 3.0
    origins: Mapping[str, float] = dataclasses.field(default_factory=dict)
    shared_clock: bool = True       # False: each recording on its device's own clock

    def started_at(self, now: float) -> "LauncherConfig":
        """The units' parameters with the recordings' clock starting ``start_lead`` s after
        ``now`` (wall seconds), every unit told the same start."""
        if self.playback is None:
            return self
        clock = dataclasses.replace(self.playback, start=now + self.start_lead)
        # Each recorded unit's playback_origin is its own (unit_nodes, from ``origins``).
        params = {**self.unit_params, "playback_start": clock.start,
                  "playback_speed": clock.speed, "playback_length": clock.length}
        return dataclasses.replace(self, unit_params=params, playback=clock)


def launcher_config(params: Mapping[str, Any], layout_value: Any,
                    default_scenario: Any = None) -> LauncherConfig:
    """Validate the launcher's private parameters, the layout (``layout_value`` as read
    from ``~layout_ns``, None if missing) and, for source sim, the scenario (``~scenario``,
    else ``default_scenario``); ConfigError naming the parameter and value."""
    refuse_unknown_params(params, _KEYS)
    own = parse_settings(LauncherParams, {k: v for k, v in params.items()
                                          if k in settings_keys(LauncherParams)}, "~")
    # Every unit is told the layout's namespace and its source, the defaults included.
    unit_params = {"layout_ns": own.layout_ns, "source": "sim",
                   **{k: params[k] for k in _FORWARDED if k in params}}
    layout = layout_from_param(layout_value, own.layout_ns)
    recordings, recorded = [], []
    for sid in layout.sensor_ids:
        # Each unit would check this too; doing it here reports a bad value once.
        unit = unit_config({**unit_params, "sensor": sid}, default_scenario)
        if unit.source == "openni2":
            kind, target, _ = openni_target(unit, layout)  # a missing recording: named here
            empty_room_target(unit, layout)
            if kind == "oni":
                recordings.append(read_oni_header(target))
                recorded.append(sid)
    if unit.source == "sim":
        load_named_scenario(unit.scenario, "~scenario")
    playback = (playback_clock(recordings, 0.0, own.start_offset, own.playback_speed)
                if recordings else None)
    starts = dict(zip(recorded, origins(recordings, own.start_offset)))
    return LauncherConfig(tuple(layout.sensor_ids), unit_params, own.respawn_delay, own.output,
                          playback, own.start_lead, starts,
                          not recordings or shared_clock(recordings))


def unit_nodes(config: LauncherConfig, namespace: str
               ) -> list[tuple[roslaunch.core.Node, dict[str, Any]]]:
    """The roslaunch Node of each unit, with the parameters to set for it (full names)."""
    out = []
    for sid in config.sensors:
        ns = rosgraph.names.ns_join(namespace, sid)
        # Not roslaunch's respawn: supervise() restarts a unit, unless it refused to run.
        node = roslaunch.core.Node(PACKAGE, UNIT_TYPE, name=UNIT_NAME, namespace=ns,
                                   output=config.output)
        private = rosgraph.names.ns_join(ns, UNIT_NAME)
        params = {**config.unit_params, "sensor": sid}
        if sid in config.origins:
            params["playback_origin"] = config.origins[sid]
        out.append((node, {rosgraph.names.ns_join(private, k): v for k, v in params.items()}))
    return out


def main() -> int:
    """Start the units, wait for shutdown, stop them; 2 on a bad parameter or layout."""
    exit_on_help(__doc__)
    init_node("where_units")
    # An earlier run's clock is not this one's (where_sim_world _truth:= waits for it).
    if rospy.has_param(PLAYBACK_CLOCK_PARAM):
        rospy.delete_param(PLAYBACK_CLOCK_PARAM)
    params = read_private_params(_KEYS)
    layout_ns = params.get("layout_ns", LauncherParams.layout_ns)
    try:
        if not isinstance(layout_ns, str) or not layout_ns:
            raise ConfigError(f"~layout_ns: must be a parameter namespace, got {layout_ns!r}")
        config = launcher_config(params, rospy.get_param(layout_ns, None),
                                 rospy.get_param(SCENARIO_PARAM, None)).started_at(time.time())
    except (ConfigError, OniFormatError) as err:
        return refused("where_units", err, rospy.logfatal)
    if not config.shared_clock:
        rospy.logwarn("where_units: the recordings' first frames are more than %g s apart "
                      "(each on its device's own clock): they start together, aligned at "
                      "their first frames", SHARED_CLOCK_SPREAD_S)
    if config.playback is not None:
        rospy.set_param(PLAYBACK_CLOCK_PARAM, config.playback.to_param(
            bool(config.unit_params.get("loop", False))))
    launch = roslaunch.scriptapi.ROSLaunch()
    launch.start()
    processes: list[list] = []
    try:
        for node, unit_params in unit_nodes(config, rospy.get_namespace()):
            # A unit's parameters are exactly these: an earlier launch's (a device, a rate)
            # must not stay under its name and stop it.
            private = rosgraph.names.ns_join(node.namespace, node.name)
            if rospy.has_param(private):
                rospy.delete_param(private)
            for name, value in unit_params.items():
                rospy.set_param(name, value)
            processes.append([node, launch.launch(node), None, False])
            rospy.loginfo("where_units: started %s", rosgraph.names.ns_join(node.namespace,
                                                                            node.name))
        return supervise(launch, processes, config.respawn_delay)
    finally:
        rospy.loginfo("where_units: stopping %d units", len(config.sensors))
        launch.stop()


def unit_verdict(exit_code: int | None) -> str:
    """What to do with a unit that ended with ``exit_code``: ``refused`` (2: it cannot run
    with what it was given, and would refuse again) or ``restart`` (a crash, a kill)."""
    return "refused" if exit_code == REFUSED_EXIT else "restart"


def supervise(launch, processes: list[list], respawn_delay: float) -> int:
    """Until shutdown: restart a unit that died ``respawn_delay`` s after it died; 2 (and a
    fatal message) when one refused to run. ``processes``: [node, process, died at (None:
    alive), reported]."""
    while not rospy.is_shutdown():
        for entry in processes:
            node, process, died, _ = entry
            if process.is_alive():
                continue
            name = rosgraph.names.ns_join(node.namespace, node.name)
            if unit_verdict(process.exit_code) == "refused":
                rospy.logfatal("where_units: %s refused to run (exit code %d; its message is "
                               "above); stopping the PSN", name, process.exit_code)
                return REFUSED_EXIT
            now = time.monotonic()
            if died is None:
                entry[2] = died = now
            if not entry[3] and now - died >= min(SHUTDOWN_GRACE_S, respawn_delay):
                entry[3] = True
                rospy.logwarn("where_units: %s died (%s); restarting it in %g s", name,
                              process.get_exit_description(), respawn_delay)
            if now - died >= respawn_delay:             # reported by now (above)
                try:
                    entry[1:] = [launch.launch(node), None, False]
                except roslaunch.core.RLException:   # the old one not yet forgotten: again
                    continue
                rospy.loginfo("where_units: restarted %s", name)
        try:
            rospy.sleep(SUPERVISE_PERIOD_S)
        except rospy.ROSInterruptException:
            break
    return 0


if __name__ == "__main__":
    sys.exit(main())
