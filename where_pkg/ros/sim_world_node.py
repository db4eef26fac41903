"""where_sim_world: the simulated world of a PSN, people walking, their ground truth published.

The scenario's people (the simulator's ``Crowd``, seeded from the scenario) are stepped one
frame per tick of ``~rate``, in real time. Frame k of a loop is the scenario's frame k (at
the scenario's rate, exactly the people of the offline ``where_sim``); its header stamp is
the ROS time at which it is published, the capture time for the units that observe it.
When the scenario's duration is over, the world starts the scenario again (everyone jumps
back to their start, same ids): scripted people stop at the end of their paths, so looping
is what keeps a demo going. Units treat a person who jumps as someone new.

:ROS Parameters:
    ~scenario (str): the scenario YAML file: absolute, relative to the working directory,
        or a name in the package's ``config/scenarios/``. Default: the global ``/sim/scenario``.
    ~rate (float, Hz): frames per second. Default: the scenario's ``rate``.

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
from dataclasses import dataclass
from typing import Any, Mapping

import rospy

from where_pkg.config import ConfigError, parse_settings, refused, setting, settings_keys
from where_pkg.msg import DetectionArray
from where_pkg.ros.common import (exit_on_help, init_node, read_private_params,
                                  refuse_unknown_params, spin_at)
from where_pkg.ros.convert import detections_to_msg
from where_pkg.sim import Scenario
from where_pkg.sim.single import WORLD_SENSOR, World, load_named_scenario, world_detections

#: Global parameter naming the scenario when ``~scenario`` is not set (psn.launch sets it).
SCENARIO_PARAM = "/sim/scenario"


@dataclass(frozen=True)
class WorldParams:
    """The node's private parameters: the scenario file (None: ``/sim/scenario``) and the
    rate (None: the scenario's)."""

    scenario: Any = None
    rate: float | None = setting(None, above=0.0, unit="Hz")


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


def main() -> int:
    """Run the node; 2 on a bad scenario or parameter."""
    exit_on_help(__doc__)
    init_node("where_sim_world")
    try:
        scenario, rate = world_config(read_private_params(_KEYS),
                                      rospy.get_param(SCENARIO_PARAM, None))
        world = World(scenario, rate)   # places the walkers: a room too full fails here
    except ConfigError as err:
        return refused("where_sim_world", err, rospy.logfatal)
    rospy.loginfo("where_sim_world: %s, %d people, %.1f Hz, %.1f s a loop", scenario.source,
                  scenario.n_people, rate, world.n_frames / rate)
    SimWorldNode(world, scenario.layout.frame_id).spin()
    return 0


if __name__ == "__main__":
    sys.exit(main())
