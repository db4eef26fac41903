"""where_unit: one PSN unit, finding people and publishing them on ``detector``.

Run one per sensor, in the sensor's namespace (``/id1/where_unit`` publishes
``/id1/detector``); ``where_units`` starts one per sensor of the layout.

Sources (``~source``):

- ``sim``, ``~sim_mode:=depth`` (default): the unit renders the depth image a Kinect v1 would
  see of the simulated world (``/sim/people``: everyone's joints) from its *true* pose (the
  calibrated pose perturbed by the scenario's calibration error exactly as the offline
  simulator draws it from the scenario seed), in the scenario's room and furniture, and runs
  the depth human detector on it. Before the first frame it learns the background from
  ``~background_frames`` renderings of the empty room (the room before anyone came in).
- ``sim``, ``~sim_mode:=detections``: the light detection-level simulator: the unit observes
  the world's torso points with the scenario's detector model (visibility, occlusion, noise,
  misses, false positives), no images.
- ``openni2``: a real sensor through libOpenNI2 (``~device``: a URI, empty for the first one
  found) or a recording (``~oni``: a ``.oni`` file, played frame by frame at ``~rate``,
  ``~loop`` to start it again at its end). When neither parameter is set the unit takes its
  sensor's ``device`` or ``oni`` entry from the calibration. No device, a bad URI, a missing
  or corrupt file: the unit exits with code 2 and says which (where_units then ends the
  PSN; a unit that crashes is restarted). The unit places people with the device's or
  recording's field of view, says so at start, and warns when the calibration's differs by
  more than 1 degree on an axis.

:ROS Parameters:
    ~sensor (str, required): the unit's id in the calibration.
    ~source (str, default ``sim``): ``sim`` or ``openni2``.
    ~sim_mode (str, default ``depth``): source sim: ``depth`` or ``detections``.
    ~rate (float, Hz): frames per second. Source sim: at most this many (default 30); the
        unit takes each new world frame as it comes, so every unit sees the same instants
        and none is a frame period old when taken. The recording's frame rate for ``~oni``;
        a device publishes every frame it delivers (``~rate`` not allowed).
    ~layout_ns (str, default ``/psn``): where the layout (calibration) is on the parameter
        server, e.g. ``rosparam load config/paper.yaml /psn``.
    ~scenario (str, source sim): the scenario file (people, room, furniture, error model,
        seed); default: the global ``/sim/scenario``. Resolved as by ``where_sim_world``.
    ~depth_size (list [w, h], source sim depth, default [320, 240]): the resolution the unit
        captures at (the Kinect v1's 320x240 depth mode: four units, their renderer and
        detector fit on a 2-core machine at 30 Hz; 640x480 also works, for fewer units).
    ~background_frames (int): empty-room frames learned before the first frame. Source sim
        depth: renderings of the empty room (default 30). Source openni2: the first frames
        of the device or recording, taken as the empty room and not published (default 0:
        none; without ``~background_oni`` either, the detector learns the background as
        the frames come, the farther stable reading at each pixel).
    ~background_oni (str, source openni2): a recording of the empty room, at the unit's
        resolution; the unit learns its background from it (up to 300 frames) before the
        first frame. Default: the sensor's ``background_oni`` in the calibration, if any.
        Looked up as ``~oni`` is.
    ~device (str, source openni2): the device URI; "" = the first device found.
    ~oni (str, source openni2): a ``.oni`` recording; relative names are looked up in
        ``~oni_dir``, then the working directory, then the package's ``config/``.
    ~oni_dir (str, default ""): where relative ``~oni`` names are looked up first.
    ~loop (bool, default false): ``~oni``: start again at the end of the recording;
        otherwise the unit reports the end once and publishes nothing more.
    ~playback_start, ~playback_origin, ~playback_speed, ~playback_length (floats, set by
        where_units for a recorded PSN): play ``~oni`` on the PSN's clock
        (``where_pkg.openni.playback.PlaybackClock``) instead of at ``~rate``: the frame
        recorded at time t plays, and is stamped, at ``playback_start + (t -
        playback_origin) / playback_speed``; one the unit is more than a frame late for is
        skipped and counted (``skipped_late`` in /diagnostics).
    ~publish_depth (bool, default false): also publish the depth frames (for viewing and
        rosbag).
    ~detector (dict, default {}): depth detector settings
        (``where_pkg.depth.detector.detector_config``).

:ROS Subscribers:
    /sim/people (where_pkg/DetectionArray): source sim: the world's ground truth.

:ROS Publishers:
    detector (where_pkg/DetectionArray): one message per frame: ``header.stamp`` the
        frame's capture time (sim: the world frame's stamp; openni2: when it was read),
        ``header.frame_id`` ``<sensor>_optical_frame``, ``sensor`` the unit's id, positions
        (torso centre) in the optical frame (metres), ROIs in the calibration's image
        (``image_size``, pixels, scaled from the capture resolution); an empty array when
        nobody is seen. Source sim publishes nothing before the first world frame nor while
        the latest one is more than 1 s old (the world is gone).
    depth/image_raw (sensor_msgs/Image, ``16UC1``, millimetres, 0 = no reading) and
        depth/camera_info (sensor_msgs/CameraInfo): with ``~publish_depth``.
    /diagnostics (diagnostic_msgs/DiagnosticArray, 1 Hz): ``where_unit <sensor>``: frames
        published, bad frames dropped, and the p50/p99 of each stage of a frame, ms:
        ``capture_age`` (the frame's age when the unit takes it: source sim, since the
        world published it), ``grab`` (render or read), ``detect`` (detection and
        tracking), ``publish``.
"""
from __future__ import annotations

import os
import sys
import threading
import time
from dataclasses import dataclass
from typing import Any, Callable, Literal, Mapping

import rospy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from sensor_msgs.msg import CameraInfo, Image

from where_pkg.depth.camera import Intrinsics
from where_pkg.depth.detector import DetectorConfig, detector_config
from where_pkg.depth.unit import DepthUnit, SimDepthCamera
from where_pkg.config import ConfigError, find_file, parse_settings, refused, setting, settings_keys
from where_pkg.layout import Layout
from where_pkg.live.stages import StageTimes
from where_pkg.openni.playback import PlaybackClock, wait_until_due
from where_pkg.paths import CONFIG_DIR
from where_pkg.msg import DetectionArray
from where_pkg.ros.common import (exit_on_help, init_node, layout_from_param, rate_hz,
                                  read_private_params, refuse_unknown_params, spin_at)
from where_pkg.heap import freeze_start_up
from where_pkg.ros.convert import (camera_info_to_msg, depth_to_image_msg,
                                   detections_from_msg, detections_to_msg)
from where_pkg.sim.scenario import Scenario
from where_pkg.sim.single import UnitObserver, layout_differences, load_named_scenario
from where_pkg.sim.single import bodies_from_detections, people_from_detections

#: Sources a unit can take its frames from.
SOURCES = ("sim", "openni2")
#: How source sim makes its detections.
SIM_MODES = ("depth", "detections")
#: The world's ground-truth topic (absolute: one world for all units' namespaces).
PEOPLE_TOPIC = "/sim/people"
#: Global parameter naming the scenario when ``~scenario`` is not set.
SCENARIO_PARAM = "/sim/scenario"
#: A world frame older than this is not observed any more, seconds.
STALE_S = 1.0
#: Longest wait for the next world frame before a unit looks again (and sees shutdown), s.
WORLD_WAIT_S = 0.5
#: Source sim's default rate, Hz.
SIM_RATE = 30.0
#: The stages of a unit's frame, timed and reported in /diagnostics (unit_node_status).
UNIT_STAGES = ("capture_age", "grab", "detect", "publish")
#: Source sim depth's default capture resolution: the Kinect v1's QVGA depth mode.
SIM_DEPTH_SIZE = (320, 240)


def _sensor_id(value: Any, key: str) -> str:
    if not isinstance(value, str) or not value.strip():
        raise ConfigError(f"{key}: must be a sensor id, got {value!r}")
    return value


def _name(value: Any, key: str) -> str | None:
    if value is not None and (not isinstance(value, str) or not value):
        raise ConfigError(f"{key}: must be a non-empty name, got {value!r}")
    return value


def _rate(value: Any, key: str) -> float | None:
    return None if value is None else rate_hz(value, key)


@dataclass(frozen=True)
class UnitConfig:
    """A unit's validated parameters (``unit_config`` reads them)."""

    sensor: str = setting(parse=_sensor_id)       # required: the unit's id in the calibration
    source: Literal["sim", "openni2"] = "sim"
    rate: float | None = setting(SIM_RATE, parse=_rate)   # None: the source's own
    layout_ns: str = setting("/psn", parse=_name)
    scenario: str | None = setting(None, parse=_name)
    sim_mode: Literal["depth", "detections"] = "depth"
    depth_size: tuple[int, int] = setting(SIM_DEPTH_SIZE, minimum=1, unit="pixels")
    background_frames: int = setting(30, minimum=0)   # openni2: 0 unless given
    background_oni: str | None = setting(None, parse=_name)
    # Set by where_units for a recorded PSN (openni.playback.PlaybackClock): recording
    # time playback_origin plays at wall time playback_start, at playback_speed.
    playback_start: float | None = None
    playback_origin: float = 0.0
    playback_speed: float = setting(1.0, above=0.0)
    playback_length: float | None = setting(None, above=0.0, unit="s")
    device: str | None = None                    # "": the first device found
    oni: str | None = setting(None, parse=_name)
    oni_dir: str = ""
    loop: bool = False
    publish_depth: bool = False
    detector: DetectorConfig = setting(default_factory=DetectorConfig, parse=detector_config)

    def validate(self, where: str) -> None:
        if self.source == "sim" and self.scenario is None:
            raise ConfigError(f"{where}scenario: source 'sim' needs a scenario file; set "
                              f"~scenario or {SCENARIO_PARAM}")
        if self.device is not None and self.oni is not None:
            raise ConfigError(f"{where}device {self.device!r} and {where}oni {self.oni!r}: "
                              f"give one, not both")

    @property
    def frame_id(self) -> str:
        """The unit's optical frame: ``<sensor>_optical_frame``."""
        return f"{self.sensor}_optical_frame"


def unit_config(params: Mapping[str, Any], default_scenario: Any = None) -> UnitConfig:
    """A UnitConfig from the node's private parameters (``rospy.get_param('~')``), the
    scenario defaulting to ``default_scenario`` (``/sim/scenario``) and the rate to the
    simulator's for source sim, the source's own else; ConfigError naming the parameter
    and the value if one is bad."""
    if not isinstance(params, Mapping):
        raise ConfigError(f"~: private parameters must be a mapping, got {params!r}")
    refuse_unknown_params(params, settings_keys(UnitConfig))
    values = {"scenario": default_scenario, **params}
    if "rate" not in params and params.get("source") == "openni2":
        values["rate"] = None
    if "background_frames" not in params and params.get("source") == "openni2":
        values["background_frames"] = 0      # no lead-in taken for the empty room unless asked
    config = parse_settings(UnitConfig, values, "~")
    if config.source == "openni2" and config.device is not None and "rate" in params:
        raise ConfigError(f"~rate: a device delivers frames at its own rate; ~rate "
                          f"{config.rate!r} is for ~oni recordings")
    return config


def openni_target(config: UnitConfig, layout: Layout) -> tuple[str, str | None, float | None]:
    """What an openni2 unit opens: ("device", uri or None, None) or ("oni", path, rate),
    from its parameters, else its sensor's ``device`` / ``oni`` / ``rate`` in the layout;
    ConfigError naming the value if a file is missing or an entry is bad."""
    extra = layout.sensors[config.sensor].extra
    where = f"{config.layout_ns}/sensors/{config.sensor}"
    device, oni, rate = config.device, config.oni, config.rate
    if device is None and oni is None:
        device, oni = extra.get("device"), extra.get("oni")
        for key, value in (("device", device), ("oni", oni)):
            if value is not None and not isinstance(value, str):
                raise ConfigError(f"{where}/{key}: must be text, got {value!r}")
        if device is not None and oni is not None:
            raise ConfigError(f"{where}: device {device!r} and oni {oni!r}: give one")
        if rate is None and oni is not None and "rate" in extra:
            rate = rate_hz(extra["rate"], f"{where}/rate")
    if oni is None:
        return "device", device or None, None
    folders = [config.oni_dir] if config.oni_dir else []
    path = find_file(oni, folders + ["", CONFIG_DIR], "~oni", "recording")
    return "oni", os.path.abspath(path), rate


def empty_room_target(config: UnitConfig, layout: Layout) -> str | None:
    """The recording of the empty room an openni2 unit learns its background from:
    ``~background_oni``, else its sensor's ``background_oni`` in the layout (None: none),
    looked up as ``~oni`` is; ConfigError naming the value if it is missing."""
    name, key = config.background_oni, "~background_oni"
    if name is None:
        name = layout.sensors[config.sensor].extra.get("background_oni")
        key = f"{config.layout_ns}/sensors/{config.sensor}/background_oni"
        if name is not None and (not isinstance(name, str) or not name):
            raise ConfigError(f"{key}: must be a file name, got {name!r}")
    if name is None:
        return None
    folders = [config.oni_dir] if config.oni_dir else []
    return os.path.abspath(find_file(name, folders + ["", CONFIG_DIR], key,
                                     "empty-room recording"))


class UnitNode:
    """Publishes a unit's detections (and, if asked, its depth frames) frame by frame.

    ``take`` returns the next (stamp, capture) or None when there is none this time (a
    device or recording: it reads the frame; source sim: it waits for the next world frame);
    ``render(capture)``, if given, makes the frame of it (source sim depth: the depth image;
    None: the capture is the frame, and the take is the grab); ``detect(frame, stamp
    seconds)`` turns the frame into detections: a depth image, or for source sim detections
    the world's people, observed without an image.
    """

    def __init__(self, config: UnitConfig, take: Callable[[], tuple[Any, Any] | None],
                 detect: Callable[[Any, float], list], intrinsics: Intrinsics | None = None,
                 render: Callable[[Any], Any] | None = None,
                 counts: Mapping[str, int] | None = None):
        self.config = config
        #: Counters of the source's, reported as they are (skipped_late: a recording's
        #: frames the unit was too late for on the PSN's clock).
        self.counts = counts if counts is not None else {}
        self.take = take
        self.render = render
        self.detect = detect
        self.intrinsics = intrinsics
        self.bad_frames = self.frames = 0
        self.stages = StageTimes(UNIT_STAGES)
        self.pub = rospy.Publisher("detector", DetectionArray, queue_size=5)
        self.diag_pub = rospy.Publisher("/diagnostics", DiagnosticArray, queue_size=10)
        self.image_pub = self.info_pub = None
        if config.publish_depth and intrinsics is not None:
            self.image_pub = rospy.Publisher("depth/image_raw", Image, queue_size=2)
            self.info_pub = rospy.Publisher("depth/camera_info", CameraInfo, queue_size=2)
            # The same for every frame but its stamp (publish serialises it at once).
            self.info = camera_info_to_msg(intrinsics, rospy.Time(), config.frame_id)

    def tick(self) -> None:
        """Take a frame, publish what the unit sees in it; time each stage."""
        began = time.perf_counter()
        got = self.take()
        if got is None:
            return
        stamp, frame = got
        taken, taken_at = time.perf_counter(), rospy.get_time()
        if self.render is not None:
            frame = self.render(frame)
        grabbed = time.perf_counter()
        if self.image_pub is not None:
            self.image_pub.publish(depth_to_image_msg(frame, stamp, self.config.frame_id))
            self.info.header.stamp = stamp
            self.info_pub.publish(self.info)
        shown = time.perf_counter()
        try:
            detections = self.detect(frame, stamp.to_sec())
        except ValueError as err:
            self.bad_frames += 1
            rospy.logwarn_throttle(5.0, "where_unit %s: dropped a bad frame (%d so far): %s",
                                   self.config.sensor, self.bad_frames, err)
            return
        detected = time.perf_counter()
        self.pub.publish(detections_to_msg(self.config.sensor, self.config.frame_id, stamp,
                                           detections))
        self.frames += 1
        # A recorded or live frame is stamped as it is read: no age when taken.
        self.stages.record(capture_age=max(taken_at - stamp.to_sec(), 0.0),
                           grab=grabbed - (began if self.render is None else taken),
                           detect=detected - shown, publish=time.perf_counter() - detected)

    def publish_diagnostics(self, _event=None) -> None:
        """The unit's /diagnostics entry: frames published and each stage's time."""
        out = DiagnosticArray()
        out.header.stamp = rospy.Time.now()
        out.status = [unit_node_status(self.config.sensor, self.frames, self.bad_frames,
                                       {**{k: str(v) for k, v in self.counts.items()},
                                        **self.stages.diagnostic_values()})]
        self.diag_pub.publish(out)


def unit_node_status(sensor: str, frames: int, bad_frames: int,
                     stage_values: Mapping[str, str]) -> DiagnosticStatus:
    """``where_unit <sensor>``: OK while frames are published (WARN before the first, and
    once a bad frame was dropped), with the stage times (``capture_age``: the frame's age
    when the unit took it; ``grab``: render or read; ``detect``: detection and tracking;
    ``publish``: building and sending the message; ``{stage}_p50_ms``/``_p99_ms``)."""
    status = DiagnosticStatus(name=f"where_unit {sensor}", hardware_id=sensor,
                              level=DiagnosticStatus.OK, message=f"{frames} frames published")
    if not frames:
        status.level, status.message = DiagnosticStatus.WARN, "no frame published yet"
    if bad_frames:
        status.level = DiagnosticStatus.WARN
        status.message += f"; {bad_frames} bad frames dropped (see the log)"
    values = {"frames": str(frames), "bad_frames": str(bad_frames), **stage_values}
    status.values = [KeyValue(key=k, value=v) for k, v in values.items()]
    return status


class WorldFollower:
    """Source sim: keeps the latest /sim/people frame and hands each new one out as it
    comes (a unit renders the world as it is, not up to a frame period later), at most
    ``rate`` a second, while it is fresh."""

    def __init__(self, sensor: str, convert: Callable[[list], Any], rate: float = SIM_RATE):
        self.sensor = sensor
        self.convert = convert
        #: Least stamp step between frames taken: a little under 1/rate, so that a world at
        #: that rate has every frame taken despite its jitter.
        self.min_step = 0.9 / (rate or SIM_RATE)
        self._new = threading.Condition()
        self._latest: tuple[Any, Any] | None = None
        self._taken: float | None = None      # stamp of the frame last handed out
        self.dropped = 0
        self.sub = rospy.Subscriber(PEOPLE_TOPIC, DetectionArray, self._on_people, queue_size=2)

    def _on_people(self, msg: DetectionArray) -> None:
        try:
            people = self.convert(detections_from_msg(msg))
        except ValueError as err:
            self.dropped += 1
            rospy.logwarn_throttle(5.0, "where_unit %s: dropped a %s message (%d so far): %s",
                                   self.sensor, PEOPLE_TOPIC, self.dropped, err)
            return
        with self._new:
            self._latest = (msg.header.stamp, people)
            self._new.notify_all()

    def next(self, timeout: float = WORLD_WAIT_S) -> tuple[Any, Any] | None:
        """(stamp, people) of the next world frame (``min_step`` after the last handed out),
        waiting up to ``timeout`` seconds for it; None if none came or it is stale."""
        deadline = time.monotonic() + timeout
        with self._new:
            while True:
                latest = self._latest
                fresh = latest is not None and is_next_world_frame(
                    latest[0].to_sec(), self._taken, self.min_step)
                if fresh:
                    self._taken = latest[0].to_sec()
                    break
                left = deadline - time.monotonic()
                if left <= 0.0:
                    break
                self._new.wait(left)
        if latest is None:
            rospy.loginfo_throttle(5.0, "where_unit %s: waiting for %s", self.sensor,
                                   PEOPLE_TOPIC)
            return None
        age = (rospy.Time.now() - latest[0]).to_sec()
        if age > STALE_S:
            rospy.logwarn_throttle(5.0, "where_unit %s: latest %s frame is %.1f s old; not "
                                   "publishing", self.sensor, PEOPLE_TOPIC, age)
            return None
        return latest if fresh else None


def is_next_world_frame(stamp: float, taken: float | None, min_step: float) -> bool:
    """Whether a world frame stamped ``stamp`` is the next to take, ``taken`` being the stamp
    of the last taken (None: none yet): at least ``min_step`` after it, or earlier than it
    (the world started again); never the same frame twice."""
    return taken is None or stamp >= taken + min_step or stamp < taken


def sim_detections_unit(config: UnitConfig, layout: Layout, scenario: Scenario) -> UnitNode:
    """Source sim, mode detections: the light observer of the world's torso points."""
    observer = UnitObserver(scenario, config.sensor, layout)
    world = WorldFollower(config.sensor, people_from_detections, config.rate)

    def detect(people, _stamp):
        return observer.observe(*people)[0]

    return UnitNode(config, world.next, detect, render=lambda people: people)


def sim_depth_unit(config: UnitConfig, layout: Layout, scenario: Scenario) -> UnitNode:
    """Source sim, mode depth: render the world from the true pose, detect people in it."""
    camera = SimDepthCamera(scenario, config.sensor, layout, config.depth_size)
    unit = DepthUnit(config.sensor, layout.geometry(config.sensor), camera.intrinsics,
                     config.detector)
    if config.background_frames:
        unit.learn_background([camera.render([]) for _ in range(config.background_frames)])
    world = WorldFollower(config.sensor, bodies_from_detections, config.rate)
    return UnitNode(config, world.next, unit.process, camera.intrinsics, camera.render)


def openni_unit(config: UnitConfig, layout: Layout) -> tuple[UnitNode, float | None]:
    """Source openni2: a device or a recording through libOpenNI2, and the rate to tick at
    (None: as fast as the device delivers)."""
    from where_pkg.openni.source import open_device, open_oni

    kind, target, rate = openni_target(config, layout)
    empty_room = empty_room_target(config, layout)
    source = open_oni(target, loop=config.loop) if kind == "oni" else open_device(target)
    rospy.on_shutdown(source.close)
    unit = DepthUnit(config.sensor, layout.geometry(config.sensor), source.intrinsics,
                     config.detector)
    learn_empty_room(unit, source, empty_room, config)
    ended = []
    counts = {"skipped_late": 0}
    clock = playback_clock_of(config) if kind == "oni" else None
    period = 1.0 / (rate or source.fps or SIM_RATE)

    def read():
        frame = source.read()
        if frame is None and not ended:
            ended.append(True)
            rospy.loginfo("where_unit %s: end of recording %s (~loop false); nothing more "
                          "to publish", config.sensor, source.uri)
        return frame

    def take():
        frame = read()
        return None if frame is None else (rospy.Time.now(), frame.depth)

    def take_on_clock():
        # Each frame at its recorded time on the common clock, stamped with it; one the
        # unit is too late for is skipped (counted), not shown late.
        while (frame := read()) is not None:
            due = clock.due(frame.timestamp, frame.loop)
            if due is None:
                continue                              # before the start offset
            if not wait_until_due(due, period):
                counts["skipped_late"] += 1
                continue
            return rospy.Time.from_sec(due), frame.depth
        return None

    rospy.loginfo("where_unit %s: %s %s, %dx%d at %.1f fps", config.sensor, kind,
                  source.uri, source.intrinsics.width, source.intrinsics.height, source.fps)
    fov, differs = unit.field_of_view("the recording's" if kind == "oni" else "the device's")
    (rospy.logwarn if differs else rospy.loginfo)("where_unit %s: %s", config.sensor, fov)
    node = UnitNode(config, take if clock is None else take_on_clock, unit.process,
                    source.intrinsics, counts=counts)
    if clock is not None:
        rospy.loginfo("where_unit %s: playing on the PSN's clock: recording time %.3f s at "
                      "%.3f, %g x", config.sensor, clock.origin, clock.start, clock.speed)
        return node, None
    if kind == "device":
        return node, None
    return node, rate or source.fps


def playback_clock_of(config: UnitConfig) -> PlaybackClock | None:
    """The recorded PSN's clock, when where_units gave one (``~playback_start``...)."""
    if config.playback_start is None:
        return None
    try:
        return PlaybackClock(config.playback_start, config.playback_origin,
                             config.playback_speed, config.playback_length)
    except ValueError as err:
        raise ConfigError(f"~playback: {err}") from err


def learn_empty_room(unit: DepthUnit, source, empty_room: str | None,
                     config: UnitConfig) -> None:
    """An openni2 unit's background before its first frame: from the empty-room
    recording, else from the source's first ``~background_frames`` frames (taken as the
    empty room, not published), else none (the detector learns it as frames come: the
    farther stable reading at each pixel)."""
    from where_pkg.openni.source import empty_room_frames, first_frames

    if empty_room is not None:
        frames = empty_room_frames(empty_room, source.intrinsics.size)
        what = f"{len(frames)} frames of {empty_room}"
    elif config.background_frames:
        frames = first_frames(source, config.background_frames,
                              "to learn the empty room from")
        what = f"the first {len(frames)} frames of {source.uri} (not published)"
    else:
        rospy.loginfo("where_unit %s: no empty room given (~background_oni or "
                      "~background_frames): the background is learnt as the frames come",
                      config.sensor)
        return
    unit.learn_background(frames)
    rospy.loginfo("where_unit %s: learnt the empty room from %s", config.sensor, what)


def build_unit(config: UnitConfig, layout: Layout) -> tuple[UnitNode, float | None]:
    """The unit node for the configured source and the rate it ticks at (None: as its
    frames come: a device, or source sim following the world)."""
    if config.source == "openni2":
        return openni_unit(config, layout)
    scenario = load_named_scenario(config.scenario, "~scenario")
    differences = layout_differences(scenario.layout, layout)
    if differences:
        rospy.logwarn("where_unit %s: the scenario's layout differs from the calibration at "
                      "%s (%s); true poses are drawn from the calibration", config.sensor,
                      config.layout_ns, "; ".join(differences))
    if config.sim_mode == "detections":
        return sim_detections_unit(config, layout, scenario), None
    return sim_depth_unit(config, layout, scenario), None


def main() -> int:
    """Run the node; 2 on a bad parameter, calibration, device or recording."""
    from where_pkg.openni.source import OpenNIError

    exit_on_help(__doc__)
    init_node("where_unit")
    try:
        config = unit_config(read_private_params(settings_keys(UnitConfig)),
                             rospy.get_param(SCENARIO_PARAM, None))
        layout = layout_from_param(rospy.get_param(config.layout_ns, None), config.layout_ns,
                                   config.sensor)
        node, rate = build_unit(config, layout)
    except (ConfigError, OpenNIError) as err:
        return refused(f"where_unit {rospy.get_name()}", err, rospy.logfatal)
    rospy.Timer(rospy.Duration(1.0), node.publish_diagnostics)
    rospy.loginfo("where_unit %s: source %s%s, %s, publishing %s", config.sensor, config.source,
                  f" ({config.sim_mode})" if config.source == "sim" else "",
                  (f"each world frame, at most {config.rate:.1f} Hz" if config.source == "sim"
                   else "device-paced" if rate is None else f"{rate:.1f} Hz"),
                  rospy.resolve_name("detector"))
    freeze_start_up()
    if rate is None:
        while not rospy.is_shutdown():
            node.tick()
    else:
        spin_at(rate, node.tick)
    return 0


if __name__ == "__main__":
    sys.exit(main())
