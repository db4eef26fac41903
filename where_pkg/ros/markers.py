"""The RViz markers of ``/where/markers``, built from the fusion core's output.

What is drawn, by marker namespace:

- ``sensors``: each sensor's id, once, above it, in the sensor's colour; ``views``: its view
  at maximum depth, in that colour; ``view_names``: "<id> view" inside the view.
- ``people``: a cylinder per fused human; ``names``: only their global name (``?`` while
  unconfirmed), lifted clear of close neighbours' (``top_view.label_levels``), with a
  ``name_leaders`` line down to the head when lifted.
- ``provenance``: one text panel past the PSN's far (+x) side, a line per person: the kept
  unit/track and, after ``+``, the ones merged into it (it would not fit above close people).
- ``merged``: the detections a person replaced, as yellow spheres at their psn positions,
  with ``merged_links`` lines to the kept person.
- ``trails``: the recent path of each person on this frame; a person who left ``/where``
  loses their trail with them (their track may live on in the tracker for a while).

Every message starts with DELETEALL, so nothing stays from the frame before; people markers
carry a lifetime too, so they vanish when the fusion stops publishing.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np
import rospy
from geometry_msgs.msg import Point
from visualization_msgs.msg import Marker, MarkerArray

from where_pkg.detections import FusedHuman
from where_pkg.tracking.global_tracker import Trails, name_number
from where_pkg.layout import Layout
from where_pkg.visualisation.top_view import (KEPT, MERGED, floor_bounds, label_levels,
                                              label_order, merged_positions, sensor_colour,
                                              view_wedge)

BODY_M = (0.4, 1.7)        # person cylinder: diameter, height
NAME_M = 0.25              # height of a person's name, metres
NAME_Z = 1.95              # where a name sits when nothing is near (above the head)
CHAR_W = 0.6               # a character's width in RViz text, as a fraction of its height
LABEL_GAP = 0.05           # clearance kept between two names, metres
SENSOR_NAME_M = 0.3
VIEW_NAME_M = 0.2
PROVENANCE_M = 0.2
MERGED_M = 0.18            # sphere diameter of a replaced detection
BODY_ALPHA = 0.5           # see-through: replaced detections are often inside the body
UNNAMED_ID = 1000          # marker ids of unnamed people start here (named: their number)
WHITE = (255, 255, 255)


def where_markers(humans: Sequence[FusedHuman], layout: Layout, stamp, trails: Trails,
                  lifetime: float = 0.0) -> MarkerArray:
    """The whole ``/where/markers`` message for one fused frame: ``humans`` with their global
    names, ``trails`` (the core's) of those present, and the layout's sensors; everything in
    ``layout.frame_id`` stamped ``stamp``. ``lifetime``: seconds the people markers last
    if no message replaces them (0: no expiry)."""
    people = person_markers(humans, layout) + trail_markers(humans, trails)
    for item in people:
        item.lifetime = rospy.Duration(lifetime)
    drawn = sensor_markers(layout) + people
    for item in drawn:
        item.header.frame_id, item.header.stamp = layout.frame_id, stamp
    return MarkerArray(markers=[Marker(action=Marker.DELETEALL)] + drawn)


def sensor_markers(layout: Layout) -> list[Marker]:
    """Each sensor's name above it, its view wedge and the wedge's name, in its colour."""
    out = []
    for k, (sid, geo) in enumerate(zip(layout.sensor_ids, layout.geometries)):
        colour = sensor_colour(k)
        x, y, z = geo.position
        out.append(text_marker("sensors", k, sid, (x, y, z + 0.3), SENSOR_NAME_M, colour))
        left, right = view_wedge(geo)
        view = marker("views", k, Marker.LINE_LIST, colour, 0.8)
        view.scale.x = 0.02
        for a, b in ((geo.position, left), (geo.position, right), (left, right)):
            view.points += [point(a[0], a[1], 0.01), point(b[0], b[1], 0.01)]
        out.append(view)
        inside = geo.to_psn(np.array([0.0, 0.0, 0.35 * geo.depth_range[1]]))
        out.append(text_marker("view_names", k, f"{sid} view", (inside[0], inside[1], 0.05),
                               VIEW_NAME_M, colour))
    return out


def person_markers(humans: Sequence[FusedHuman], layout: Layout) -> list[Marker]:
    """Cylinders, stacked global names, the provenance panel and the replaced detections."""
    out, leaders = [], marker("name_leaders", 0, Marker.LINE_LIST, WHITE, 0.5)
    leaders.scale.x = 0.01
    spheres = marker("merged", 0, Marker.SPHERE_LIST, MERGED, 0.9)
    spheres.scale.x = spheres.scale.y = spheres.scale.z = MERGED_M
    links = marker("merged_links", 0, Marker.LINE_LIST, MERGED, 0.7)
    links.scale.x = 0.015
    heights = name_heights(humans)
    for k, (human, z) in enumerate(zip(humans, heights)):
        number = name_number(human.name)
        ident = UNNAMED_ID + k if number is None else number
        x, y, torso = human.position
        body = marker("people", ident, Marker.CYLINDER, KEPT, BODY_ALPHA)
        body.pose.position.x, body.pose.position.y, body.pose.position.z = x, y, BODY_M[1] / 2
        body.scale.x = body.scale.y = BODY_M[0]
        body.scale.z = BODY_M[1]
        out += [body, text_marker("names", ident, human.name or "?", (x, y, z), NAME_M, WHITE)]
        if z > NAME_Z:
            leaders.points += [point(x, y, BODY_M[1]), point(x, y, z - NAME_M / 2)]
        for psn in merged_positions(human, layout):
            spheres.points.append(point(*psn))
            links.points += [point(*psn), point(x, y, torso)]
    out += [m for m in (leaders, spheres, links) if m.points]
    if humans:
        out.append(provenance_marker(humans, layout))
    return out


def name_heights(humans: Sequence[FusedHuman]) -> list[float]:
    """The height of each person's name: NAME_Z, or lifted by whole lines where it would
    overlap a nearer-numbered person's name seen from any side."""
    order = sorted(range(len(humans)), key=lambda i: label_order(humans[i].name))
    levels = label_levels([(*humans[i].position[:2], NAME_Z) for i in order],
                          [label_width(humans[i].name or "?") / 2 for i in order],
                          NAME_M / 2, NAME_M + LABEL_GAP, LABEL_GAP)
    heights = [NAME_Z] * len(humans)
    for i, level in zip(order, levels):
        heights[i] = NAME_Z + level * (NAME_M + LABEL_GAP)
    return heights


def label_width(text: str, height: float = NAME_M) -> float:
    """About how wide RViz draws ``text`` of this height, metres."""
    return len(text) * CHAR_W * height


def provenance_text(human: FusedHuman) -> str:
    """``w02: id1/p05 + id3/p02``: the global name, the kept unit/track, the merged ones."""
    line = f"{human.name or '?'}: {human.kept.sensor}/{human.kept.name}"
    merged = ", ".join(f"{d.sensor}/{d.name}" for d in human.merged)
    return f"{line} + {merged}" if merged else line


def provenance_marker(humans: Sequence[FusedHuman], layout: Layout) -> Marker:
    """One text panel past the PSN's far (+x) side, where psn.rviz's camera looks: who is
    who, kept + merged detections."""
    low, high = floor_bounds(layout)
    lines = [provenance_text(h) for h in sorted(humans, key=lambda h: label_order(h.name))]
    anchor = (high[0] + 0.8, (low[1] + high[1]) / 2, 2.0)
    return text_marker("provenance", 0, "\n".join(["kept + merged"] + lines), anchor,
                       PROVENANCE_M, WHITE)


def trail_markers(humans: Sequence[FusedHuman], trails: Trails) -> list[Marker]:
    """A line strip along the trail of each named person in ``humans``. The tracker keeps a
    track (and the core its trail) for a while after the person was last fused; drawing it
    then would leave a trail where nobody is."""
    out = []
    for name in sorted({h.name for h in humans if h.name}):
        number, points = name_number(name), trails[name]
        if number is None or len(points) < 2:
            continue
        trail = marker("trails", number, Marker.LINE_STRIP, (0, 204, 77), 0.9)
        trail.scale.x = 0.04
        trail.points = [point(px, py, 0.02) for px, py in points]
        out.append(trail)
    return out


def marker(ns: str, ident: int, kind: int, colour, alpha: float = 1.0) -> Marker:
    """An ADD marker with an identity pose and an 8-bit RGB colour."""
    out = Marker(ns=ns, id=ident, type=kind, action=Marker.ADD)
    out.pose.orientation.w = 1.0
    out.color.r, out.color.g, out.color.b = (c / 255.0 for c in colour)
    out.color.a = alpha
    return out


def text_marker(ns: str, ident: int, text: str, xyz, height: float, colour) -> Marker:
    """A camera-facing text of ``height`` metres centred on ``xyz``."""
    out = marker(ns, ident, Marker.TEXT_VIEW_FACING, colour)
    out.pose.position.x, out.pose.position.y, out.pose.position.z = (float(v) for v in xyz)
    out.scale.z = height
    out.text = text
    return out


def point(x, y, z) -> Point:
    # Positional: half the cost of keywords in genpy, and a trail has thousands.
    return Point(float(x), float(y), float(z))
