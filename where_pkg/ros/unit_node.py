"""where_unit: one PSN unit, detecting people and publishing them on ``detector``.

Run one per sensor, in the sensor's namespace (``/id1/where_unit`` publishes
``/id1/detector``); ``where_units`` starts one per sensor of the layout.

Source ``sim``: the unit watches the simulated world (``/sim/people``) through its *true*
pose, the calibrated pose perturbed by the scenario's calibration error exactly as the
offline simulator draws it from the scenario seed, with the scenario's detector model
(visibility, occlusion by nearer people, noise, misses, false positives, track names p01,
p02, ... kept while the person stays in view). Everyone's body radius is the scenario body
model's mean (the world does not publish radii). A person who jumps more than 0.5 m between
two observed frames (the world restarted its loop) is someone new and gets a new name.

:ROS Parameters:
    ~sensor (str, required): the unit's id in the calibration.
    ~source (str, default ``sim``): where detections come from; only ``sim`` exists yet.
    ~rate (float, Hz, default 30): frames per second published on ``detector``.
    ~layout_ns (str, default ``/psn``): where the layout (calibration) is on the parameter
        server, e.g. ``rosparam load config/paper.yaml /psn``.
    ~scenario (str, source sim): the scenario file (detector model, error model, seed);
        default: the global ``/sim/scenario``. Resolved as by ``where_sim_world``.

:ROS Subscribers:
    /sim/people (where_pkg/DetectionArray): source sim: the world's ground truth.

:ROS Publishers:
    detector (where_pkg/DetectionArray): at ``~rate``, what the unit sees in the latest
        world frame: ``header.stamp`` that frame's stamp (capture time), ``header.frame_id``
        ``<sensor>_optical_frame``, ``sensor`` the unit's id, positions in the optical
        frame (metres), ROIs in the unit's image (pixels); an empty array when nobody is
        seen. Nothing is published before the first world frame, nor while the latest one
        is more than 1 s old (the world is gone: the unit has nothing to report).
"""
from __future__ import annotations

import math
import sys
import threading
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np
import rospy

from where_pkg.layout import ConfigError, Layout
from where_pkg.msg import DetectionArray
from where_pkg.ros.common import layout_from_param, spin_at
from where_pkg.ros.convert import detections_from_msg, detections_to_msg
from where_pkg.sim.single import UnitObserver, layout_differences, load_named_scenario
from where_pkg.sim.single import people_from_detections

#: Sources a unit can take its detections from.
SOURCES = ("sim",)
#: Sources planned but not built yet (a clearer message than "unknown").
PLANNED_SOURCES = ("openni2",)
#: The world's ground-truth topic (absolute: one world for all units' namespaces).
PEOPLE_TOPIC = "/sim/people"
#: Global parameter naming the scenario when ``~scenario`` is not set.
SCENARIO_PARAM = "/sim/scenario"
#: A world frame older than this is not observed any more, seconds.
STALE_S = 1.0
_DEFAULTS = {"source": "sim", "rate": 30.0, "layout_ns": "/psn"}
_KEYS = {"sensor", "scenario"} | set(_DEFAULTS)


@dataclass(frozen=True)
class UnitConfig:
    """A unit's validated parameters."""

    sensor: str
    source: str = "sim"
    rate: float = 30.0
    layout_ns: str = "/psn"
    scenario: str | None = None

    @property
    def frame_id(self) -> str:
        """The unit's optical frame: ``<sensor>_optical_frame``."""
        return f"{self.sensor}_optical_frame"


def unit_config(params: Mapping[str, Any], default_scenario: Any = None) -> UnitConfig:
    """A UnitConfig from the node's private parameters (``rospy.get_param('~')``);
    ConfigError naming the parameter and the value if one is bad."""
    if not isinstance(params, Mapping):
        raise ConfigError(f"~: private parameters must be a mapping, got {params!r}")
    unknown = set(params) - _KEYS
    if unknown:
        raise ConfigError(f"unknown parameter(s) {sorted('~' + k for k in unknown)} "
                          f"(known: {sorted('~' + k for k in _KEYS)})")
    values = {**_DEFAULTS, **params}
    sensor = values.get("sensor")
    if sensor is None:
        raise ConfigError("~sensor: required (the unit's id in the calibration), not set")
    if not isinstance(sensor, str) or not sensor.strip():
        raise ConfigError(f"~sensor: must be a sensor id, got {sensor!r}")
    source = values["source"]
    if source in PLANNED_SOURCES:
        raise ConfigError(f"~source: {source!r} is not available yet (available: {list(SOURCES)})")
    if source not in SOURCES:
        raise ConfigError(f"~source: unknown source {source!r} (available: {list(SOURCES)})")
    rate = values["rate"]
    if (isinstance(rate, bool) or not isinstance(rate, (int, float)) or not math.isfinite(rate)
            or rate <= 0.0):
        raise ConfigError(f"~rate: must be a positive number of Hz, got {rate!r}")
    layout_ns = values["layout_ns"]
    if not isinstance(layout_ns, str) or not layout_ns:
        raise ConfigError(f"~layout_ns: must be a parameter namespace, got {layout_ns!r}")
    scenario = values.get("scenario", default_scenario)
    if source == "sim" and scenario is None:
        raise ConfigError(f"~scenario: source 'sim' needs a scenario file; set ~scenario or "
                          f"{SCENARIO_PARAM}")
    if scenario is not None and (not isinstance(scenario, str) or not scenario):
        raise ConfigError(f"~scenario: must be a scenario file name, got {scenario!r}")
    return UnitConfig(sensor, source, float(rate), layout_ns, scenario)


def sim_observer(config: UnitConfig, layout: Layout) -> tuple[UnitObserver, list[str]]:
    """The unit's observer of the simulated world, and how the scenario's layout differs
    from the calibration (then the true poses are not the offline simulator's)."""
    scenario = load_named_scenario(config.scenario, "~scenario")
    return (UnitObserver(scenario, config.sensor, layout),
            layout_differences(scenario.layout, layout))


class SimUnitNode:
    """A unit of source ``sim``: keeps the latest world frame, observes it at its rate."""

    def __init__(self, config: UnitConfig, observer: UnitObserver):
        self.config = config
        self.observer = observer
        self._lock = threading.Lock()
        self._latest: tuple[Any, list[str], np.ndarray, np.ndarray] | None = None
        self.dropped = 0
        self.pub = rospy.Publisher("detector", DetectionArray, queue_size=5)
        self.sub = rospy.Subscriber(PEOPLE_TOPIC, DetectionArray, self._on_people, queue_size=2)

    def _on_people(self, msg: DetectionArray) -> None:
        try:
            ids, torso, height = people_from_detections(detections_from_msg(msg))
        except ValueError as err:
            self.dropped += 1
            rospy.logwarn_throttle(5.0, "where_unit %s: dropped a %s message (%d so far): %s",
                                   self.config.sensor, PEOPLE_TOPIC, self.dropped, err)
            return
        with self._lock:
            self._latest = (msg.header.stamp, ids, torso, height)

    def tick(self) -> None:
        """Observe the latest world frame and publish what the unit sees."""
        with self._lock:
            latest = self._latest
        if latest is None:
            rospy.loginfo_throttle(5.0, "where_unit %s: waiting for %s", self.config.sensor,
                                   PEOPLE_TOPIC)
            return
        stamp, ids, torso, height = latest
        age = (rospy.Time.now() - stamp).to_sec()
        if age > STALE_S:
            rospy.logwarn_throttle(5.0, "where_unit %s: latest %s frame is %.1f s old; not "
                                   "publishing", self.config.sensor, PEOPLE_TOPIC, age)
            return
        detections, _ = self.observer.observe(ids, torso, height)
        self.pub.publish(detections_to_msg(self.config.sensor, self.config.frame_id, stamp,
                                           detections))

    def spin(self) -> None:
        """Tick at the configured rate until shut down."""
        spin_at(self.config.rate, self.tick)


def main() -> int:
    """Run the node; 2 on a bad parameter or calibration."""
    rospy.init_node("where_unit")
    try:
        config = unit_config(rospy.get_param("~", {}), rospy.get_param(SCENARIO_PARAM, None))
        layout = layout_from_param(rospy.get_param(config.layout_ns, None), config.layout_ns,
                                   config.sensor)
        observer, differences = sim_observer(config, layout)
    except ConfigError as err:
        rospy.logfatal("where_unit %s: %s", rospy.get_name(), err)
        return 2
    if differences:
        rospy.logwarn("where_unit %s: the scenario's layout differs from the calibration at %s "
                      "(%s); true poses are drawn from the calibration", config.sensor,
                      config.layout_ns, "; ".join(differences))
    rospy.loginfo("where_unit %s: source %s, %.1f Hz, scenario %s, publishing %s",
                  config.sensor, config.source, config.rate, config.scenario,
                  rospy.resolve_name("detector"))
    SimUnitNode(config, observer).spin()
    return 0


if __name__ == "__main__":
    sys.exit(main())
