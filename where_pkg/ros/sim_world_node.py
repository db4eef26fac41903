"""where_sim_world: the simulated world of a PSN, people walking, their ground truth published.

The scenario's people (the simulator's ``Crowd``, seeded from the scenario) are stepped one
frame per tick of ``~rate``, in real time. Frame k of a loop is the scenario's frame k (at
the scenario's rate, exactly the people of the offline ``where_sim``); its header stamp is
the ROS time at which it is published, the capture time for the units that observe it.
When the scenario's duration is over, the world starts the scenario again (everyone jumps
back to their start, same ids): scripted people stop at the end of their paths, so looping
is what keeps a demo going. Units treat a person who jumps as someone new.

With ``~truth`` the node plays a recorded scene's ground truth instead (``truth.jsonl`` of
``where_record_oni --scenario``), on the clock the recordings play on: it waits for
where_units' ``~playback_clock`` and publishes the truth of recording time t when the units
show their frames of time t, stamped alike, skipping (and counting) a frame it is late
for; ``where_eval live`` then scores a played recording as it scores a live one
(``psn.launch source:=openni2 truth:=DIR/truth.jsonl``).

:ROS Parameters:
    ~scenario (str): the scenario YAML file: absolute, relative to the working directory,
        or a name in the package's ``config/scenarios/``. Default: the global ``/sim/scenario``.
    ~rate (float, Hz): frames per second. Default: the scenario's ``rate``.
    ~truth (str): a recording's truth file to play instead of a scenario (see above).
    ~clock (str, default ``/where_units/playback_clock``): with ``~truth``, the parameter
        holding the recordings' clock; ``~clock_wait`` (float, s, default 30) how long to
        wait for it to be set. ``~layout_ns`` (default ``/psn``): with ``~truth``, the
        calibration whose frame the truth is stamped in.

:ROS Publishers:
    people (where_pkg/DetectionArray): the ground truth, one frame per tick. Launched as
        ``/sim/world`` this is ``/sim/people``. ``header.frame_id`` the layout's global frame
        (``psn``), ``header.stamp`` the frame's simulated capture time (ROS time now),
        ``sensor`` ``sim``; one Human per person: ``name`` the person id (h01, ...),
        ``position`` the floor point under them (z = 0), ``joints`` every joint of
        ``where_pkg.sim.body.JOINT_NAMES`` (head = top of the head, torso = torso centre,
        hands, elbows, knees, feet ...), psn metres, with ``joint_names`` those names (units
        render the articulated bodies from them); ``roi`` zero.
"""
from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from typing import Any, Mapping

import rospy

from where_pkg.config import ConfigError, parse_settings, refused, setting, settings_keys
from where_pkg.msg import DetectionArray
from where_pkg.openni.playback import PlaybackClock, clock_from_param, schedule, wait_until_due
from where_pkg.records import RecordError, read_truth
from where_pkg.ros.common import (exit_on_help, init_node, layout_from_param,
                                  read_private_params, refuse_unknown_params, spin_at)
from where_pkg.heap import freeze_start_up
from where_pkg.ros.convert import detections_to_msg
from where_pkg.sim import Scenario
from where_pkg.sim.single import (WORLD_SENSOR, World, load_named_scenario, truth_detections,
                                  world_detections)

#: Global parameter naming the scenario when ``~scenario`` is not set (psn.launch sets it).
SCENARIO_PARAM = "/sim/scenario"


@dataclass(frozen=True)
class WorldParams:
    """The node's private parameters: the scenario file (None: ``/sim/scenario``) and the
    rate (None: the scenario's)."""

    scenario: Any = None
    rate: float | None = setting(None, above=0.0, unit="Hz")
    truth: str | None = None
    clock: str = "/where_units/playback_clock"
    clock_wait: float = setting(30.0, above=0.0, unit="s")
    layout_ns: str = "/psn"


_KEYS = settings_keys(WorldParams)


def world_config(params: Mapping[str, Any], default_scenario: Any = None
                 ) -> tuple[Scenario, float]:
    """The scenario and the rate from the node's private parameters; ConfigError naming the
    parameter and the value if one is bad."""
    refuse_unknown_params(params, _KEYS)
    own = parse_settings(WorldParams, params, "~")
    value = own.scenario if own.scenario is not None else default_scenario
    if value is None:
        raise ConfigError(f"~scenario: not set, and no {SCENARIO_PARAM} either; give a scenario "
                          f"file")
    scenario = load_named_scenario(value, "~scenario")
    return scenario, own.rate if own.rate is not None else scenario.rate


class SimWorldNode:
    """Steps the world and publishes each frame on ``people``."""

    def __init__(self, world: World, frame_id: str):
        self.world = world
        self.frame_id = frame_id
        self.pub = rospy.Publisher("people", DetectionArray, queue_size=5)

    def publish_next(self) -> None:
        """Step the world one frame and publish it, stamped now."""
        frame = self.world.step()
        if frame.frame == 0 and frame.loop:
            rospy.loginfo("where_sim_world: loop %d starts (scenario restarted)", frame.loop)
        self.pub.publish(detections_to_msg(WORLD_SENSOR, self.frame_id, rospy.Time.now(),
                                           world_detections(frame)))

    def spin(self) -> None:
        """Publish at the world's rate until shut down."""
        spin_at(self.world.rate, self.publish_next)


def recorded_truth(path: str) -> list[tuple[float, list]]:
    """(stamp, the world's people) of every frame of a truth file; ConfigError naming the
    file and the problem (missing, a bad line, no frames, no heights)."""
    try:
        with open(path, encoding="utf-8") as stream:
            frames = list(read_truth(stream, path))
    except OSError as err:
        raise ConfigError(f"~truth: cannot read {path!r}: {err.strerror}") from err
    except RecordError as err:
        raise ConfigError(f"~truth: {err}") from err
    if not frames:
        raise ConfigError(f"~truth: {path!r} holds no frames")
    return [(f.stamp, truth_detections(f, f"~truth: {path}")) for f in frames]


def wait_for_clock(name: str, timeout: float) -> tuple[PlaybackClock, bool]:
    """The recordings' clock and loop flag once parameter ``name`` is set; ConfigError
    after ``timeout`` seconds without it."""
    deadline = time.monotonic() + timeout
    while not rospy.has_param(name):
        if time.monotonic() > deadline or rospy.is_shutdown():
            raise ConfigError(f"~clock: no playback clock at {name} after {timeout:g} s; "
                              f"where_units sets it when its units play .oni recordings "
                              f"(psn.launch source:=openni2)")
        time.sleep(0.1)
    return clock_from_param(rospy.get_param(name), f"~clock ({name})")


def play_truth(frames: list[tuple[float, list]], clock: PlaybackClock, loop: bool,
               frame_id: str) -> None:
    """Publish each truth frame on ``people`` at its time on the clock, stamped with it,
    until the recording ends (or shutdown); a frame more than a period late is skipped."""
    pub = rospy.Publisher("people", DetectionArray, queue_size=5)
    stamps = [stamp for stamp, _ in frames]
    period = (stamps[-1] - stamps[0]) / (len(stamps) - 1) if len(stamps) > 1 else 1 / 30
    skipped = 0
    for index, due in schedule(stamps, clock, loop):
        if not wait_until_due(due, period):
            skipped += 1
            continue
        if rospy.is_shutdown():
            return
        pub.publish(detections_to_msg(WORLD_SENSOR, frame_id, rospy.Time.from_sec(due),
                                      frames[index][1]))
    rospy.loginfo("where_sim_world: end of the recorded truth (%d frames skipped late); "
                  "nothing more to publish", skipped)
    rospy.spin()


def main() -> int:
    """Run the node; 2 on a bad scenario or parameter."""
    exit_on_help(__doc__)
    init_node("where_sim_world")
    params = read_private_params(_KEYS)
    if params.get("truth") is not None:
        return main_truth(params)
    try:
        scenario, rate = world_config(params, rospy.get_param(SCENARIO_PARAM, None))
        world = World(scenario, rate)   # places the walkers: a room too full fails here
    except ConfigError as err:
        return refused("where_sim_world", err, rospy.logfatal)
    rospy.loginfo("where_sim_world: %s, %d people, %.1f Hz, %.1f s a loop", scenario.source,
                  scenario.n_people, rate, world.n_frames / rate)
    node = SimWorldNode(world, scenario.layout.frame_id)
    freeze_start_up()
    node.spin()
    return 0


def main_truth(params: Mapping[str, Any]) -> int:
    """Play a recording's truth on the recordings' clock; 2 on a bad file or parameter."""
    try:
        own = parse_settings(WorldParams, params, "~")
        layout = layout_from_param(rospy.get_param(own.layout_ns, None), own.layout_ns)
        frames = recorded_truth(str(own.truth))
        clock, loop = wait_for_clock(own.clock, own.clock_wait)
    except ConfigError as err:
        return refused("where_sim_world", err, rospy.logfatal)
    rospy.loginfo("where_sim_world: playing the truth of %s (%d frames) on the recordings' "
                  "clock: recording time %.3f s at %.3f, %g x%s", own.truth, len(frames),
                  clock.origin, clock.start, clock.speed, ", looped" if loop else "")
    freeze_start_up()
    play_truth(frames, clock, loop, layout.frame_id)
    return 0


if __name__ == "__main__":
    sys.exit(main())
