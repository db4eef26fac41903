"""where_fusion: the WHERE fusion node, every unit's ``detector`` in, one set of people out.

:ROS Parameters:
    ``~layout_ns`` (str, ``/psn``): where the PSN layout YAML is on the parameter server
    (``rosparam load config/paper.yaml /psn``); its sensors are the units.
    ``~method`` (str, the layout's ``fusion.method``): fusion rule (where, paper, distance).
    ``~threshold`` (float, the layout's ``fusion.distance_threshold``): Td, metres.
    ``~max_age`` (float, 0.5): a unit silent longer than this (s) is left out and stale.
    ``~max_future`` (float, 0.5): a stamp (corrected for clock skew) further ahead of now
    (s) is refused.
    ``~rate_window`` (float, 2.0): seconds over which each unit's rate is measured.
    ``~max_rate`` (float, 120): most messages per second taken from one unit (a token
    bucket holding one second's worth); more are dropped and counted as ``flood``, and the
    unit is reported "flooding" (WARN). 0: no limit.
    ``~max_skew`` (float, 0.05): a unit whose clock is more than this (s) off the other
    units' (estimated from its stamps against their arrival, median over ``~skew_window``)
    is reported (WARN) and, with ``~correct_skew``, its stamps are shifted by the estimate
    before anything uses them (docs/method.md, "Clock skew").
    ``~skew_window`` (float, 5.0): seconds of stamps behind each unit's skew estimate.
    ``~max_wait`` (float, 0.05): the longest a fusion waits, after the first new frame of a
    set, for every live unit's (a late unit is not waited for longer).
    ``~idle_rate`` (float, 1): Hz of the empty /where while no unit is live.
    ``~correct_skew`` (bool, true): correct skewed units' stamps (false: only report).
    ``~allowed_publishers`` (list of str, []): node names allowed to publish on the units'
    topics (checked against each message's connection header ``callerid``; ``{sensor}``
    stands for the unit's id, e.g. ``/{sensor}/where_unit``; a name without a leading
    ``/`` is taken from the root). Empty: anyone (ROS 1 has no authentication; see
    docs/deploy.md). Messages of other publishers are dropped and counted as ``publisher``.
    ``~detector_topic`` (str, ``/{sensor}/detector``): each unit's topic, ``{sensor}``
    replaced by its id.
    ``~image_rate`` (float, 10): most Hz of ``/where/image`` (0: never).
    ``~markers_rate`` (float, 10): most Hz of ``/where/markers``. Both are drawn only while
    someone subscribes (RViz, rqt_image_view, rosbag record): at 16 units and 32 people
    the markers take about 11 ms a message.
    ``~image_width`` (int, 640): pixels of the top view (64..4096).
    ``~tracking`` (dict, {}): settings of the global tracker that names each fused human
    (where_pkg.tracking.global_tracker.GlobalTrackerConfig: ``gate`` m, ``gate_growth`` m/s,
    ``birth_frames``, ``birth_gap`` s, ``death_s`` s, ``accel`` m/s per sqrt(s) (process
    noise), ``noise`` m (the least measurement noise; a larger one is learnt, on
    /diagnostics as ``tracking_noise_m``), ``max_speed``, ``detect_prob``, ``new_density``,
    ``unit_swap``, ``merge_error``, ``heights`` (bool, true: each person's height is
    evidence of who they are), ``lag`` s (how long a name may still be revised)).
    Every parameter is validated at start: a bad value stops the node with exit code 2 and
    a message naming it. An unknown key is ignored with a warning that names the nearest
    known one and the ``rosparam delete`` that clears it (a mistyped ``_key:=value`` stays
    on the parameter server, and refusing it would stop every later run too).
:Live tuning (dynamic_reconfigure, server ``/where_fusion/reconfigure``):
    ``method``, ``threshold``, ``gate`` (where's association gate) and ``max_age`` can be
    changed while it runs (``rosrun dynamic_reconfigure dynparam set
    /where_fusion/reconfigure method paper``, or rqt_reconfigure where installed). A bad
    value is refused with a warning and the settings in force are kept; a changed rule
    starts afresh (what ``where`` learnt of the units is learnt again). Tuning lasts for
    the run: the node starts from its parameters and layout, not from an earlier tuning.
:ROS Subscribers:
    each unit's ``detector`` (where_pkg/DetectionArray, taken raw: its stamp, frame and
    sensor are read off its first bytes, its humans decoded only once it is admitted). A
    message is used whole or dropped whole: from a publisher not allowed, beyond
    ``~max_rate``, naming another or an unknown sensor or another frame, later than the
    unit's frames usually are by more than ``~max_age`` (a backlog after an outage:
    ``stale``), with a bad or future stamp, of another message type, or with a malformed
    human (a NaN, infinite or huge coordinate, a confidence outside 0..1, joints without
    names, an empty or repeated name, a box outside the image, a point behind the sensor).
    Drops are counted per unit and reason and logged (at most once per 5 s per unit and
    reason, naming the field and value).
:ROS Publishers:
    ``where`` (where_pkg/WhereArray; fused once per set of new frames: when every live
    unit has delivered one since the last /where, or ~max_wait after the first (a flooding
    unit's frames wait for the other units'); stamps strictly increasing; an empty one at
    ~idle_rate while no unit is live; each human with
    its global name w01, w02, ... ("" until its track is confirmed) and velocity; stamped
    with the newest skew-corrected capture time fused; ``units`` and ``unit_stamps`` name
    the frame of each unit it fused, by the unit's own stamp),
    ``where/markers`` (visualization_msgs/MarkerArray: people and their global names, placed
    so that close ones do not overlap; the detections each replaced, tied to it; a panel of
    who came from which unit; each person's trail over the last 3 s while they are on
    /where; each sensor's name and its named view),
    ``where/image`` (sensor_msgs/Image, rgb8 top view: kept humans green with their global
    name, the detections they replaced yellow, sensor names and views, a legend and a 1 m
    scale bar), ``/diagnostics``
    (diagnostic_msgs/DiagnosticArray, per unit: rate, incoming rate, age, received, dropped
    in all and by reason (``dropped_<reason>``), clock skew estimate ``clock_skew_s`` (its
    clock ahead of the others', s) and ``stamp_delay_s`` (median arrival - stamp); level
    ERROR never heard from, WARN stale, flooding or skewed; and for the fusion: latency,
    fusions, ``stamp_delay_s`` of the PSN, fusion errors, and the p50/p99 of each stage,
    ms: ``set_wait`` (a set's first frame to its last), ``queue`` (to the fusion thread),
    ``fuse`` (rule and global tracker), ``publish`` (building and sending /where),
    ``after`` (once /where is out: markers, the top view, the learning the rule put off)),
    and the calibration on tf
    (static: psn -> <id>_link -> <id>_optical_frame).
"""
from __future__ import annotations

import dataclasses
import math
import threading
import time
import traceback
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np
import rospy
import tf2_ros
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from dynamic_reconfigure.server import Server as ReconfigureServer
from geometry_msgs.msg import TransformStamped
from sensor_msgs.msg import Image
from visualization_msgs.msg import MarkerArray

from where_pkg.cfg import FusionConfig
from where_pkg.fusion import RULES
from where_pkg.fusion.where import kernels
from where_pkg.live.core import FusionCore
from where_pkg.live.stages import StageTimes
from where_pkg.geometry import OPTICAL_TO_BODY, rotation_to_quaternion
from where_pkg.tracking.global_tracker import GlobalTrackerConfig, global_tracker_config
from where_pkg.config import ConfigError, parse_settings, refused, setting, settings_keys
from where_pkg.live.admission import LiveConfig, UnitHealth, body_frame, optical_frame
from where_pkg.msg import DetectionArray, WhereArray
from where_pkg.visualisation.top_view import TopView
from where_pkg.ros.common import (exit_on_help, init_node, layout_from_param, read_private_params,
                                  refuse_unknown_params)
from where_pkg.heap import freeze_start_up
from where_pkg.detections import DetectionError
from where_pkg.ros.convert import (detection_array_from_bytes, detections_from_msg, frame_of,
                                   where_to_msg)
from where_pkg.ros.markers import where_markers

#: The stages of a fusion, timed and reported in /diagnostics: the set's wait for its last
#: frame (from the first), its wait for the fusion thread, the fusion (rule and global
#: tracker), building and publishing /where; and the whole latency, from the arrival of the
#: newest frame fused to /where sent.
FUSION_STAGES = ("set_wait", "queue", "fuse", "publish", "after", "latency")
LOG_PERIOD = 5.0       # s: most one log line per unit and refusal reason in this time


def calibration_transforms(layout, stamp) -> list[TransformStamped]:
    """psn -> body -> optical frame of every sensor, for a static tf broadcaster."""
    out = []
    for sid in layout.sensor_ids:
        geo = layout.geometry(sid)
        for parent, child, translation, rotation in (
                (layout.frame_id, body_frame(sid), geo.position, geo.body_to_psn),
                (body_frame(sid), optical_frame(sid), np.zeros(3), OPTICAL_TO_BODY)):
            t = TransformStamped()
            t.header.stamp, t.header.frame_id, t.child_frame_id = stamp, parent, child
            t.transform.translation.x, t.transform.translation.y, t.transform.translation.z = (
                float(v) for v in translation)
            q = t.transform.rotation
            q.x, q.y, q.z, q.w = rotation_to_quaternion(rotation)
            out.append(t)
    return out


def take_message(core: FusionCore, unit: str, msg, now: float) -> str | None:
    """Hand a message that came on ``unit``'s topic at ``now``, as it came (a rospy.AnyMsg:
    its bytes and connection header), to the core; the refusal (counted) or None. Its
    stamp, frame and sensor are read off its first bytes; its humans are decoded only if
    it is admitted (a flood is refused before anything of it is decoded)."""
    header = getattr(msg, "_connection_header", None) or {}
    md5sum = header.get("md5sum", DetectionArray._md5sum)
    if md5sum not in ("*", DetectionArray._md5sum):
        return core.live.drop(unit, f"bad_detection: a {header.get('type', '?')} message on "
                                    f"the topic, not a {DetectionArray._type}")
    buff = msg._buff
    try:
        stamp, frame_id, sensor = frame_of(buff)
    except DetectionError as err:
        return core.live.drop(unit, f"bad_detection: {err}")
    decoded: list[DetectionArray] = []

    def array() -> DetectionArray:
        if not decoded:
            decoded.append(detection_array_from_bytes(buff))
        return decoded[0]

    return core.take(unit, sensor, frame_id, stamp, lambda: detections_from_msg(array()), now,
                     header.get("callerid"), lambda: {(unit, h.name): h for h in array().humans})


def where_message(core: FusionCore, humans, stamp: float, received,
                  fused_frames: Mapping[str, float] | None = None) -> WhereArray:
    """The /where message of a fusion: ``humans`` named, stamped ``stamp``; ``received``
    the units' humans as they came (their ROIs and names are copied); ``fused_frames``:
    the stamp of each unit's frame fused, by unit id (none: no unit was live)."""
    return where_to_msg(humans, rospy.Time.from_sec(stamp), core.method, core.layout.frame_id,
                        received, fused_frames)


class FusionNode:
    """Wires a fusion core (built in ``main``) to topics, tf, timers and its fusion thread;
    callbacks stay short."""

    def __init__(self, core: FusionCore, params: FusionNodeConfig):
        layout = self.layout = core.layout
        self.core = core
        self.live = core.live
        self.stages = StageTimes(FUSION_STAGES)
        self.changed = threading.Condition()   # guards core's units, newest_arrival, logged
        self.newest_arrival = 0.0    # perf_counter of the newest frame taken
        #: A complete set, taken by the callback that completed it: (arrival, now, frames).
        self.ready: tuple | None = None
        self.superseded = 0          # sets replaced by a newer one before they were fused
        self.idle_period = 1.0 / params.idle_rate
        self.last_where = -math.inf  # rospy time of the last /where
        self.logged: dict[tuple[str, str], list] = {}   # (unit, reason) -> [time, unlogged]
        self.fusion_errors = 0
        self.markers_period = 1.0 / params.markers_rate
        self.last_markers = 0.0
        self.where_pub = rospy.Publisher("where", WhereArray, queue_size=10)
        self.marker_pub = rospy.Publisher("where/markers", MarkerArray, queue_size=2)
        self.image_pub = rospy.Publisher("where/image", Image, queue_size=2)
        self.diag_pub = rospy.Publisher("/diagnostics", DiagnosticArray, queue_size=10)
        self.image_period = 1.0 / params.image_rate if params.image_rate > 0 else None
        self.view = TopView(layout, params.image_width) if self.image_period else None
        self.last_image = 0.0
        self.tf = tf2_ros.StaticTransformBroadcaster()
        self.tf.sendTransform(calibration_transforms(layout, rospy.Time.now()))
        # One small queue per unit: a unit that floods fills its own, not the others'.
        # Raw messages (rospy.AnyMsg): take_message decodes only what admission takes.
        self.subs = [rospy.Subscriber(params.detector_topic.format(sensor=sid),
                                      rospy.AnyMsg, self.on_detections, callback_args=sid,
                                      queue_size=5, tcp_nodelay=True)
                     for sid in layout.sensor_ids]
        self.diag_timer = rospy.Timer(rospy.Duration(1.0), self.publish_diagnostics)
        # Live tuning lasts for the run: what an earlier run tuned is not this one's start.
        if rospy.has_param(RECONFIGURE_NS):
            rospy.delete_param(RECONFIGURE_NS)
        self.tuned = False
        self.reconfigure = ReconfigureServer(FusionConfig, self.on_reconfigure,
                                             namespace=RECONFIGURE_NS)
        self.worker = threading.Thread(target=self.fuse_forever, name="where_fusion",
                                       daemon=True)
        self.worker.start()
        rospy.loginfo("where_fusion: %d units, method %s (%s)", len(self.subs),
                      self.core.method, kernels.describe())

    def on_reconfigure(self, config, _level):
        """dynamic_reconfigure: apply the requested settings, or keep the old ones and say
        why; either way answer with the settings in force. The first call, made by the
        server at start-up with the .cfg defaults, only reports the node's own."""
        if self.tuned:
            try:
                with self.changed:
                    self.core.retune(config["method"], config["threshold"], config["gate"],
                                     config["max_age"])
                rospy.loginfo("where_fusion: reconfigured to %s", self.core.tuning())
            except ConfigError as err:
                rospy.logwarn("where_fusion: reconfigure refused, settings kept: %s", err)
        self.tuned = True
        for key, value in self.core.tuning().items():
            config[key] = value
        return config

    def on_detections(self, msg: rospy.AnyMsg, unit: str) -> None:
        """Check and keep a unit's frame, and wake the fusion thread."""
        arrived = time.perf_counter()
        with self.changed:
            now = rospy.get_time()
            reason = take_message(self.core, unit, msg, now)
            if reason is None:
                self.newest_arrival = arrived
                # The set is taken as its last frame completes it: a frame of the next round
                # arriving before the fusion thread wakes belongs to the next set.
                if self.live.due(now):
                    frames, waited = self._take_set(now)
                    if frames is not None:
                        self.superseded += self.ready is not None
                        self.ready = (arrived, now, frames, waited, time.perf_counter())
                        self.changed.notify()
                return
            report = self.refusal_report(unit, reason, arrived)
        if report:
            rospy.logwarn("where_fusion: dropped a message on %s's topic: %s", unit, report)

    def refusal_report(self, unit: str, reason: str, now: float) -> str | None:
        """What to log of a dropped message: at most one line every LOG_PERIOD s per unit and
        reason, with the number dropped since (a flood of bad messages must not flood the
        log too); None to stay quiet."""
        kind = reason.split(":", 1)[0]
        entry = self.logged.setdefault((unit, kind), [-math.inf, 0])
        if now - entry[0] < LOG_PERIOD:
            entry[1] += 1
            return None
        more = f" ({entry[1]} more since the last report)" if entry[1] else ""
        entry[0], entry[1] = now, 0
        return reason[:300] + more

    def fuse_forever(self) -> None:
        """One fusion per set of new frames (``LiveFusion.due``): once every live unit has
        delivered a frame since the last /where, or ``~max_wait`` after the first of them;
        so /where comes at the units' rate, its stamps only growing. While no unit is live,
        an empty /where every 1/``~idle_rate`` s. Callbacks only wait for the copy of the
        latest frames, not for the fusion."""
        while not rospy.is_shutdown():
            with self.changed:
                taken = self._wait_for_set()
                if taken is None:
                    return
                arrived, now, frames, waited, taken_at = taken
            try:
                if frames is None:
                    self.publish_idle(now)
                    continue
                self.stages.record(set_wait=waited, queue=time.perf_counter() - taken_at)
                self.fuse_and_publish(arrived, now, *frames)
            except Exception:   # noqa: BLE001 (reported, counted, shown as ERROR)
                if self._closing():   # Ctrl-C closed the topics under this fusion
                    return
                # Admission refuses whatever is known to make a fusion fail; should something
                # still get through, the thread must not die with /where silent: report it
                # (diagnostics ERROR, the traceback in the log) and fuse the next frames.
                self.fusion_errors += 1
                rospy.logerr_throttle(LOG_PERIOD, "where_fusion: fusion failed (%d so far):\n%s",
                                      self.fusion_errors, traceback.format_exc())

    def _wait_for_set(self):
        """(arrival of the newest frame, now, the set's frames or None for an idle /where,
        seconds the set waited for its last frame, perf_counter when it was taken), under
        the lock; None at shutdown."""
        while not rospy.is_shutdown():
            if self.ready is not None:
                ready, self.ready = self.ready, None
                return ready
            now = rospy.get_time()
            if self.live.due(now):          # by ~max_wait: a unit is late
                frames, waited = self._take_set(now)
                if frames is not None:
                    return self.newest_arrival, now, frames, waited, time.perf_counter()
                continue
            timeout = 0.5
            if not self.live.live_units(now):
                idle_left = self.last_where + self.idle_period - now
                if idle_left <= 0.0:
                    return self.newest_arrival, now, None, 0.0, time.perf_counter()
                timeout = min(timeout, idle_left)
            wait = self.live.wait_left(now)
            if wait is not None:
                timeout = min(timeout, wait)
            self.changed.wait(timeout=max(timeout, 0.001))
        return None

    def _take_set(self, now: float):
        """The due set's frames (None: nothing newer, ``FusionCore.take_set``) and how long
        it waited for its last frame after its first, under the lock."""
        waited = now - self.live.pending_since
        return self.core.take_set(now), waited

    def publish_idle(self, now: float) -> None:
        """An empty /where, stamped now: no unit is live ("no data", at ~idle_rate; an
        empty /where at the units' rate means they see nobody)."""
        with self.changed:
            self.live.last_stamp = max(self.live.last_stamp or now, now)
        self.last_where = now
        self.where_pub.publish(where_message(self.core, [], now, {}))

    def _closing(self) -> bool:
        """Whether the node is going down: rospy says so, or /where's topic is closed (a
        launch's end can close it before rospy's flag is seen from this thread)."""
        impl = getattr(self.where_pub, "impl", None)
        return (rospy.is_shutdown() or rospy.core.is_shutdown_requested() or impl is None
                or impl.closed)

    def fuse_and_publish(self, arrived: float, now: float, stamp, detections, received,
                         used, unit_stamps) -> None:
        """One fusion of the frames taken under the lock: /where naming the frames fused,
        markers and the top view when due and subscribed, then the learning the rule put
        off."""
        started = time.perf_counter()
        humans, stamp = self.core.fuse(now, stamp, detections, used)
        fused = time.perf_counter()
        out = where_message(self.core, humans, stamp, received, dict(zip(used, unit_stamps)))
        self.where_pub.publish(out)
        self.last_where = now
        published = time.perf_counter()
        self.stages.record(fuse=fused - started, publish=published - fused,
                           latency=published - arrived)
        if (now - self.last_markers >= self.markers_period
                and self.marker_pub.get_num_connections()):
            self.last_markers = now
            self.publish_markers(humans, out.header.stamp)
        if (self.view is not None and now - self.last_image >= self.image_period
                and self.image_pub.get_num_connections()):
            self.last_image = now
            self.publish_image(humans, out.header.stamp)
        self.core.settle()
        self.stages.record(after=time.perf_counter() - published)

    def publish_markers(self, humans, stamp) -> None:
        # A lifetime of a few periods: people vanish from RViz if the fusion stops.
        self.marker_pub.publish(where_markers(humans, self.layout, stamp, self.core.trails,
                                              lifetime=3 * self.markers_period))

    def publish_image(self, humans, stamp) -> None:
        pixels = self.view.draw(humans)
        image = Image(height=pixels.shape[0], width=pixels.shape[1], encoding="rgb8",
                      is_bigendian=0, step=pixels.shape[1] * 3, data=pixels.tobytes())
        image.header.stamp, image.header.frame_id = stamp, self.layout.frame_id
        self.image_pub.publish(image)

    def publish_diagnostics(self, _event=None) -> None:
        now = rospy.get_time()
        with self.changed:
            health = self.live.health(now)
            delay = self.live.stamp_delay(now)
            learnt = self.live.fuser.report()
        out = DiagnosticArray()
        out.header.stamp = rospy.Time.now()
        out.status = [unit_status(unit, self.live.config, learnt.get(unit.sensor))
                      for unit in health]
        counts = {"sets_superseded": self.superseded, "sets_not_newer": self.live.not_newer,
                  "name_revisions": self.core.tracker.revisions,
                  "tracking_noise_m": f"{self.core.tracker.noise:.3f}"}
        out.status.append(fusion_status(self.core.method, self.fusion_errors, delay,
                                        self.stages, counts))
        self.diag_pub.publish(out)


def fusion_status(method: str, fusion_errors: int, stamp_delay: float | None,
                  times: StageTimes, counts: Mapping[str, object] | None = None
                  ) -> DiagnosticStatus:
    """The fusion's /diagnostics entry: the method, fusions that failed (ERROR if any), the
    PSN's median stamp delay, ``counts`` (such as sets of frames not fused), and the times
    of the last fusions (``FUSION_STAGES``: each stage's and the latency's p50 and p99, and
    ``fusions``, how many are counted)."""
    fusion = DiagnosticStatus(name="where_fusion: fusion", level=DiagnosticStatus.OK,
                              message=f"method {method}")
    values = {"fusion_errors": str(fusion_errors),
              "stamp_delay_s": "unknown" if stamp_delay is None else f"{stamp_delay:.4f}"}
    values.update({k: str(v) for k, v in (counts or {}).items()})
    values.update(times.diagnostic_values())
    if times.count("latency"):
        values["fusions"] = str(times.count("latency"))
    if fusion_errors:
        fusion.level = DiagnosticStatus.ERROR
        fusion.message += f"; {fusion_errors} fusions failed (see the log)"
    fusion.values = [KeyValue(key=k, value=v) for k, v in values.items()]
    return fusion


def unit_status(unit: UnitHealth, config: LiveConfig,
                learnt: dict | None = None) -> DiagnosticStatus:
    """One unit's /diagnostics entry: ERROR never heard from; WARN stale, flooding or with a
    skewed clock (all that apply, in the message); OK live. ``learnt``: what the fusion rule
    learnt of the unit (``where``: its offsets and noise), as ``learnt_*`` values."""
    status = DiagnosticStatus(name=f"where_fusion: unit {unit.sensor}",
                              hardware_id=unit.sensor, level=DiagnosticStatus.OK)
    notes = []
    if unit.age is None:
        status.level = DiagnosticStatus.ERROR
        notes.append("never heard from")
    elif not unit.live:
        status.level = DiagnosticStatus.WARN
        notes.append(f"stale: silent for {unit.age:.1f} s, left out of fusion")
    else:
        notes.append("live")
    if unit.flooding:
        status.level = max(status.level, DiagnosticStatus.WARN)
        notes.append(f"flooding at {unit.incoming_rate:.0f} Hz (over ~max_rate "
                     f"{config.max_rate:g} Hz dropped)")
    if unit.skewed:
        status.level = max(status.level, DiagnosticStatus.WARN)
        side = "ahead of" if unit.skew > 0 else "behind"
        fix = "stamps corrected" if config.correct_skew else "not corrected"
        notes.append(f"clock {abs(unit.skew) * 1000:.0f} ms {side} the other units' "
                     f"(~max_skew {config.max_skew:g} s; {fix})")
    if unit.dropped and unit.age is None:
        notes.append(f"{sum(unit.dropped.values())} messages refused")
    status.message = "; ".join(notes)
    values = {"rate_hz": f"{unit.rate:.1f}",
              "incoming_hz": f"{unit.incoming_rate:.1f}",
              "age_s": "inf" if unit.age is None else f"{unit.age:.3f}",
              "received": str(unit.received),
              "dropped": str(sum(unit.dropped.values())),
              "clock_skew_s": "unknown" if unit.skew is None else f"{unit.skew:+.4f}",
              "stamp_delay_s": "unknown" if unit.delay is None else f"{unit.delay:.4f}"}
    values.update({f"dropped_{k}": str(v) for k, v in sorted(unit.dropped.items())})
    values.update({f"learnt_{k}": str(v) for k, v in (learnt or {}).items()})
    status.values = [KeyValue(key=k, value=v) for k, v in values.items()]
    return status


def _namespace(value: Any, key: str) -> str:
    if not isinstance(value, str) or not value.strip():
        raise ConfigError(f"{key}: must be a parameter namespace such as /psn, got {value!r}")
    return value


def _method(value: Any, key: str) -> str | None:
    # Checked here, not only by the layout, so that the error names ~method, not /psn.
    if value is None or value == "":
        return None
    if not isinstance(value, str) or value not in RULES:
        raise ConfigError(f"{key}: must be a fusion method name (known: {sorted(RULES)}), "
                          f"got {value!r}")
    return value


def _sensor_topic(value: Any, key: str) -> str:
    if not isinstance(value, str) or "{sensor}" not in value:
        raise ConfigError(f"{key}: must contain {{sensor}}, got {value!r}")
    try:
        value.format(sensor="id1")
    except (KeyError, IndexError, ValueError) as err:
        raise ConfigError(f"{key}: only {{sensor}} may be substituted, got {value!r} "
                          f"({err})") from err
    return value


@dataclass(frozen=True)
class FusionNodeConfig:
    """The node's private parameters, checked: where the layout is, the method and Td that
    override the layout's (None: the layout's), the units' topic, the image and marker
    rates, the global tracker, and (from the same namespace) the live admission settings."""

    layout_ns: str = setting("/psn", parse=_namespace)
    method: str | None = setting(None, parse=_method)
    threshold: float | None = setting(None, above=0.0, unit="m")
    detector_topic: str = setting("/{sensor}/detector", parse=_sensor_topic)
    image_rate: float = setting(10.0, minimum=0.0, maximum=1000.0, unit="Hz (0: no image)")
    markers_rate: float = setting(10.0, minimum=0.1, maximum=1000.0, unit="Hz")
    idle_rate: float = setting(1.0, above=0.0, maximum=100.0, unit="Hz")
    image_width: int = setting(640, minimum=64, maximum=4096, unit="pixels")
    tracking: GlobalTrackerConfig = setting(default_factory=GlobalTrackerConfig,
                                            parse=global_tracker_config)
    live: LiveConfig = setting(default_factory=LiveConfig)   # its keys are ~'s own


#: The node's own keys (the live settings' are beside them in ~).
NODE_KEYS = settings_keys(FusionNodeConfig) - {"live"}
#: Where the dynamic_reconfigure server keeps the live settings (under the node's name).
RECONFIGURE_NS = "~reconfigure"
#: Every private parameter the node reads (the server's namespace is its own).
PARAM_KEYS = NODE_KEYS | settings_keys(LiveConfig) | {RECONFIGURE_NS[1:]}


def params_from_dict(params: Mapping[str, Any]) -> FusionNodeConfig:
    """The node's settings from its private parameters (``rospy.get_param('~')``), with
    defaults; ConfigError naming the key (``~key``) and the value. The layout's method and
    threshold are checked again when the layout is read (``Layout.with_fusion``)."""
    if not isinstance(params, Mapping):
        raise ConfigError(f"~: private parameters must be a mapping, got {params!r}")
    refuse_unknown_params(params, PARAM_KEYS)
    config = parse_settings(FusionNodeConfig,
                            {k: v for k, v in params.items() if k in NODE_KEYS}, "~")
    return dataclasses.replace(config, live=LiveConfig.from_params(params))


def read_params() -> FusionNodeConfig:
    """The node's private parameters, with defaults, checked (``params_from_dict``)."""
    return params_from_dict(read_private_params(PARAM_KEYS))


def main(argv=None) -> int:
    exit_on_help(__doc__)
    init_node("where_fusion")
    try:
        params = read_params()
        layout = layout_from_param(rospy.get_param(params.layout_ns, None),
                                   params.layout_ns).with_fusion(params.method, params.threshold)
    except ConfigError as err:
        return refused("where_fusion", err, rospy.logfatal)
    FusionNode(FusionCore(layout, params.live, params.tracking), params)
    freeze_start_up()
    rospy.spin()
    return 0
