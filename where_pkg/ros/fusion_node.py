"""where_fusion: the WHERE fusion node, every unit's ``detector`` in, one set of people out.

:ROS Parameters:
    ``~layout_ns`` (str, ``/psn``): where the PSN layout YAML is on the parameter server
    (``rosparam load config/paper.yaml /psn``); its sensors are the units.
    ``~method`` (str, the layout's ``fusion.method``): fusion rule (where, paper, distance).
    ``~threshold`` (float, the layout's ``fusion.distance_threshold``): Td, metres.
    ``~max_age`` (float, 0.5): a unit silent longer than this (s) is left out and stale.
    ``~max_future`` (float, 0.5): a stamp further ahead of now (s) is refused.
    ``~detector_topic`` (str, ``/{sensor}/detector``): each unit's topic, ``{sensor}``
    replaced by its id.
    ``~image_rate`` (float, 10): most Hz of ``/where/image`` (0: never).
    ``~markers_rate`` (float, 10): most Hz of ``/where/markers``.
    ``~image_width`` (int, 640): pixels of the top view.
    ``~tracking`` (dict, {}): settings of the global tracker that names each fused human
    (where_pkg.global_tracking.GlobalTrackerConfig: ``gate`` m, ``gate_growth`` m/s,
    ``birth_frames``, ``death_s`` s, ``accel`` m/s per sqrt(s) (process noise), ``noise`` m
    (measurement noise), ``max_speed``, ``detect_prob``, ``new_density``, ``unit_swap``,
    ``merge_error``); validated at start (a bad key or value: exit 2 naming it).
:ROS Subscribers:
    each unit's ``detector`` (where_pkg/DetectionArray).
:ROS Publishers:
    ``where`` (where_pkg/WhereArray; fused each time new frames arrived, each human with
    its global name w01, w02, ... ("" until its track is confirmed) and velocity),
    ``where/markers`` (visualization_msgs/MarkerArray: people, their global names, the kept
    unit detection, each named person's trail over the last 3 s, each sensor's view),
    ``where/image`` (sensor_msgs/Image, rgb8 top view: kept humans green with the number of
    their global name, redundant ones yellow), ``/diagnostics``
    (diagnostic_msgs/DiagnosticArray, per unit: rate, age, received, dropped by reason,
    fusion latency), and the calibration on tf (static: psn -> <id>_link ->
    <id>_optical_frame).
"""
from __future__ import annotations

import sys
import threading
import time

import numpy as np
import rospy
import tf2_ros
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Point, TransformStamped
from sensor_msgs.msg import Image
from visualization_msgs.msg import Marker, MarkerArray

from where_pkg.geometry import OPTICAL_TO_BODY, rotation_to_quaternion
from where_pkg.global_tracking import (GlobalTracker, GlobalTrackerConfig, Trails,
                                       global_tracker_config, name_number)
from where_pkg.layout import ConfigError
from where_pkg.live import LiveConfig, LiveFusion, body_frame, optical_frame
from where_pkg.msg import DetectionArray, WhereArray
from where_pkg.render import TopView, view_wedge
from where_pkg.ros.common import exit_on_help, layout_from_param
from where_pkg.ros.convert import detections_from_msg, where_to_msg

LATENCY_WINDOW = 300   # fusions kept for the latency figures in diagnostics
TRAIL_S = 3.0          # seconds of each named person's positions drawn as a trail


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


class FusionNode:
    """Holds the live fusion, its publishers and subscribers; callbacks stay short."""

    def __init__(self, layout, live_config: LiveConfig, params: dict):
        self.layout = layout
        self.live = LiveFusion(layout, live_config)
        self.tracker = GlobalTracker(params.get("tracking", GlobalTrackerConfig()))
        self.trails = Trails(TRAIL_S)
        self.method = layout.fusion.method
        self.latencies: list[float] = []
        self.received: dict[str, dict] = {}   # unit -> its latest humans, as received
        self.changed = threading.Condition()   # guards live, received, waiting_since
        self.waiting_since: float | None = None   # first unfused arrival (perf_counter)
        self.markers_period = 1.0 / params["markers_rate"]
        self.last_markers = 0.0
        self.where_pub = rospy.Publisher("where", WhereArray, queue_size=10)
        self.marker_pub = rospy.Publisher("where/markers", MarkerArray, queue_size=2)
        self.image_pub = rospy.Publisher("where/image", Image, queue_size=2)
        self.diag_pub = rospy.Publisher("/diagnostics", DiagnosticArray, queue_size=10)
        self.image_period = 1.0 / params["image_rate"] if params["image_rate"] > 0 else None
        self.view = TopView(layout, params["image_width"]) if self.image_period else None
        self.last_image = 0.0
        self.tf = tf2_ros.StaticTransformBroadcaster()
        self.tf.sendTransform(calibration_transforms(layout, rospy.Time.now()))
        self.subs = [rospy.Subscriber(params["detector_topic"].format(sensor=sid),
                                      DetectionArray, self.on_detections, callback_args=sid,
                                      queue_size=5, tcp_nodelay=True)
                     for sid in layout.sensor_ids]
        self.diag_timer = rospy.Timer(rospy.Duration(1.0), self.publish_diagnostics)
        self.worker = threading.Thread(target=self.fuse_forever, name="where_fusion",
                                       daemon=True)
        self.worker.start()
        rospy.loginfo("where_fusion: %d units, method %s", len(self.subs), self.method)

    def on_detections(self, msg: DetectionArray, unit: str) -> None:
        """Check and keep a unit's frame, and wake the fusion thread."""
        arrived = time.perf_counter()
        detections = detections_from_msg(msg)
        with self.changed:
            reason = self.live.accept(unit, msg.sensor, msg.header.frame_id,
                                      msg.header.stamp.to_sec(), detections, rospy.get_time())
            if reason is None:
                self.received[unit] = {(unit, h.name): h for h in msg.humans}
                if self.waiting_since is None:
                    self.waiting_since = arrived
                self.changed.notify()
        if reason is not None:
            rospy.logwarn_throttle(5.0, "where_fusion: dropped a message on %s's topic: %s",
                                   unit, reason)

    def fuse_forever(self) -> None:
        """Fuse whenever new frames arrived: at once when idle; under load, one fusion takes
        every frame that came in during the previous one (no fixed-rate lag, no backlog)."""
        while not rospy.is_shutdown():
            with self.changed:
                while self.waiting_since is None:
                    if not self.changed.wait(timeout=0.5) and rospy.is_shutdown():
                        return
                arrived, self.waiting_since = self.waiting_since, None
                now = rospy.get_time()
                stamp, humans, used = self.live.fuse(now)
                received = {}
                for sid in used:
                    received.update(self.received.get(sid, {}))
            # The tracker and trails belong to this thread: no lock held while naming.
            stamp = now if stamp is None else stamp
            humans = self.tracker.update(stamp, humans)
            self.trails.update(stamp, humans, self.tracker.active_names)
            out = where_to_msg(humans, rospy.Time.from_sec(stamp), self.method,
                               self.layout.frame_id, received)
            self.where_pub.publish(out)
            self.latencies.append(time.perf_counter() - arrived)
            del self.latencies[:-LATENCY_WINDOW]
            if now - self.last_markers >= self.markers_period:
                self.last_markers = now
                self.publish_markers(humans, out.header.stamp)
            if self.view is not None and now - self.last_image >= self.image_period:
                self.last_image = now
                self.publish_image(humans, out.header.stamp)

    def publish_markers(self, humans, stamp) -> None:
        markers = MarkerArray()
        clear = Marker(action=Marker.DELETEALL)
        markers.markers.append(clear)
        for k, human in enumerate(humans):
            x, y, _ = human.position
            # A named person keeps one marker id (their number) from frame to frame.
            number = name_number(human.name)
            k = 1000 + k if number is None else number
            body = Marker(ns="people", id=k, type=Marker.CYLINDER, action=Marker.ADD)
            body.header.frame_id, body.header.stamp = self.layout.frame_id, stamp
            body.pose.position.x, body.pose.position.y, body.pose.position.z = x, y, 0.85
            body.pose.orientation.w = 1.0
            body.scale.x, body.scale.y, body.scale.z = 0.4, 0.4, 1.7
            body.color.g, body.color.a = 0.8, 0.7
            label = Marker(ns="names", id=k, type=Marker.TEXT_VIEW_FACING, action=Marker.ADD)
            label.header = body.header
            label.pose.position.x, label.pose.position.y, label.pose.position.z = x, y, 1.95
            label.pose.orientation.w = 1.0
            label.scale.z = 0.25
            label.color.r = label.color.g = label.color.b = label.color.a = 1.0
            label.text = f"{human.name or '?'}: {human.kept.sensor}/{human.kept.name}"
            markers.markers += [body, label]
        for name in self.trails.points:
            number, points = name_number(name), self.trails[name]
            if number is None or len(points) < 2:
                continue
            trail = Marker(ns="trails", id=number, type=Marker.LINE_STRIP, action=Marker.ADD)
            trail.header.frame_id, trail.header.stamp = self.layout.frame_id, stamp
            trail.pose.orientation.w = 1.0
            trail.scale.x = 0.04
            trail.color.g, trail.color.b, trail.color.a = 0.8, 0.3, 0.9
            trail.points = [Point(x=px, y=py, z=0.02) for px, py in points]
            markers.markers.append(trail)
        for k, sid in enumerate(self.layout.sensor_ids):
            geo = self.layout.geometry(sid)
            view = Marker(ns="views", id=k, type=Marker.LINE_LIST, action=Marker.ADD)
            view.header.frame_id, view.header.stamp = self.layout.frame_id, stamp
            view.pose.orientation.w = 1.0
            view.scale.x = 0.02
            view.color.b, view.color.g, view.color.a = 1.0, 0.5, 0.8
            left, right = view_wedge(geo)
            origin = geo.position
            for a, b in ((origin, left), (origin, right), (left, right)):
                view.points += [Point(x=a[0], y=a[1], z=0.01), Point(x=b[0], y=b[1], z=0.01)]
            markers.markers.append(view)
        self.marker_pub.publish(markers)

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
        out = DiagnosticArray()
        out.header.stamp = rospy.Time.now()
        latency = np.array(self.latencies) * 1000.0
        for unit in health:
            status = DiagnosticStatus(name=f"where_fusion: unit {unit.sensor}",
                                      hardware_id=unit.sensor)
            if unit.age is None:
                status.level, status.message = DiagnosticStatus.ERROR, "never heard from"
            elif not unit.live:
                status.level = DiagnosticStatus.WARN
                status.message = f"stale: silent for {unit.age:.1f} s, left out of fusion"
            else:
                status.level, status.message = DiagnosticStatus.OK, "live"
            values = {"rate_hz": f"{unit.rate:.1f}",
                      "age_s": "inf" if unit.age is None else f"{unit.age:.3f}",
                      "received": str(unit.received),
                      "dropped": str(sum(unit.dropped.values()))}
            values.update({f"dropped_{k}": str(v) for k, v in sorted(unit.dropped.items())})
            status.values = [KeyValue(key=k, value=v) for k, v in values.items()]
            out.status.append(status)
        fusion = DiagnosticStatus(name="where_fusion: fusion", level=DiagnosticStatus.OK,
                                  message=f"method {self.method}")
        if len(latency):
            fusion.values = [KeyValue(key="latency_p50_ms", value=f"{np.median(latency):.3f}"),
                             KeyValue(key="latency_p99_ms",
                                      value=f"{np.percentile(latency, 99):.3f}"),
                             KeyValue(key="fusions", value=str(len(latency)))]
        out.status.append(fusion)
        self.diag_pub.publish(out)


def read_params() -> dict:
    """The node's private parameters, with defaults, checked."""
    params = rospy.get_param("~", {})
    out = {"layout_ns": params.get("layout_ns", "/psn"), "method": params.get("method") or None,
           "threshold": params.get("threshold"),
           "detector_topic": params.get("detector_topic", "/{sensor}/detector"),
           "image_rate": params.get("image_rate", 10.0),
           "markers_rate": params.get("markers_rate", 10.0),
           "image_width": params.get("image_width", 640),
           "tracking": global_tracker_config(params.get("tracking"), "~tracking")}
    if "{sensor}" not in str(out["detector_topic"]):
        raise ConfigError(f"~detector_topic: must contain {{sensor}}, got "
                          f"{out['detector_topic']!r}")
    for key, low in (("image_rate", 0.0), ("image_width", 64), ("markers_rate", 0.1)):
        value = out[key]
        if isinstance(value, bool) or not isinstance(value, (int, float)) or value < low:
            raise ConfigError(f"~{key}: must be a number >= {low}, got {value!r}")
    out["image_width"] = int(out["image_width"])
    out["live"] = LiveConfig.from_params(params)
    return out


def main(argv=None) -> int:
    exit_on_help(__doc__)
    rospy.init_node("where_fusion")
    try:
        params = read_params()
        layout = layout_from_param(rospy.get_param(params["layout_ns"], None),
                                   params["layout_ns"]).with_fusion(params["method"],
                                                                    params["threshold"])
    except ConfigError as err:
        rospy.logfatal("where_fusion: %s", err)
        print(f"where_fusion: {err}", file=sys.stderr)
        return 2
    FusionNode(layout, params["live"], params)
    rospy.spin()
    return 0
