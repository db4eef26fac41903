"""The fusion node's work without ROS: admission, the fusion rule, global names, trails and
live tuning, over plain data (the node converts its messages)."""
from __future__ import annotations

import dataclasses
from typing import Callable, Mapping

from ..detections import FusedHuman
from ..fusion import Fuser
from ..layout import layout_from_dict
from .admission import Detections, LiveConfig, LiveFusion
from ..tracking.global_tracker import GlobalTracker, GlobalTrackerConfig, Trails

#: Seconds of each named person's positions kept as a trail (for /where/markers).
TRAIL_S = 3.0


class FusionCore:
    """What the fusion node does, without ROS: admission of unit frames into the live
    fusion, one fusion step (rule, global tracker, trails) and live tuning. The node
    (ros/fusion_node.py) builds one in ``main``, hands it its messages' fields and locks
    around ``take`` and ``frames``; ``fuse`` runs on its fusion thread."""

    def __init__(self, layout, live_config: LiveConfig,
                 tracking: GlobalTrackerConfig = GlobalTrackerConfig()):
        self.layout = layout
        self.live = LiveFusion(layout, live_config)
        self.tracker = GlobalTracker(tracking)
        self.trails = Trails(TRAIL_S)
        self.received: dict[str, dict] = {}   # unit -> its latest humans, as received

    @property
    def method(self) -> str:
        """The rule fusing now (live tuning may change it)."""
        return self.layout.fusion.method

    def tuning(self) -> dict:
        """The settings live tuning may change, as they are now."""
        return {"method": self.method, "threshold": self.layout.fusion.distance_threshold,
                "gate": self.layout.fusion.rule_options("where").gate,
                "max_age": self.live.config.max_age}

    def retune(self, method: str, threshold: float, gate: float, max_age: float) -> None:
        """Fuse from now on with these settings (dynamic_reconfigure); ConfigError naming the
        bad one, the old settings kept. A changed rule starts afresh: what ``where`` learnt
        of the units is learnt again."""
        data = self.layout.to_dict()
        fusion = data["fusion"]
        fusion["method"], fusion["distance_threshold"] = method, threshold
        if gate != self.tuning()["gate"]:
            fusion["where"] = dict(fusion.get("where", {}), gate=gate)
        layout = layout_from_dict(data, source="reconfigure")
        live_config = LiveConfig.from_params({**dataclasses.asdict(self.live.config),
                                              "max_age": max_age}, "reconfigure: ")
        if layout.fusion != self.layout.fusion:
            self.live.fuser = Fuser(layout)
            self.layout = layout
        self.live.config = live_config

    def take(self, unit: str, sensor: str, frame_id: str, stamp: float,
             detections: Detections, now: float, publisher: str | None = None,
             humans: Callable[[], Mapping] | None = None) -> str | None:
        """Check and keep a frame that came on ``unit``'s topic at ``now`` (its fields, as
        ``LiveFusion.accept`` takes them); the refusal (counted) or None. ``humans``: what
        to keep of the accepted frame's humans for the output, by (unit, name)."""
        reason = self.live.accept(unit, sensor, frame_id, stamp, detections, now,
                                  publisher=publisher)
        if reason is None:
            self.received[unit] = humans() if humans is not None else {}
        return reason

    def frames(self, now: float):
        """(stamp, detections, received humans, ids of the units, their frames' own stamps)
        of the live units' latest frames."""
        return self._with_received(*self.live.frames(now))

    def take_set(self, now: float):
        """``frames`` of a complete set of new frames (``LiveFusion.due``), which starts the
        next set; None when it holds nothing newer than the last (``LiveFusion.take_set``)."""
        taken = self.live.take_set(now)
        return None if taken is None else self._with_received(*taken)

    def _with_received(self, stamp, detections, used, unit_stamps):
        received = {}
        for sid in used:
            received.update(self.received.get(sid, {}))
        return stamp, detections, received, used, unit_stamps

    def fuse(self, now: float, stamp: float | None, detections, used=None
             ) -> tuple[list[FusedHuman], float]:
        """Fuse ``frames``' result: the named humans and the stamp of /where (the newest
        frame's, else ``now``). ``used``: the live units (a silent or cut-off unit is no
        witness of anyone's absence)."""
        humans = self.live.fuser.fuse(detections, used, stamp)
        # The tracker and trails belong to the fusion thread: no lock held while naming.
        stamp = now if stamp is None else stamp
        humans = self.tracker.update(stamp, humans)
        self.trails.update(stamp, humans, self.tracker.active_names)
        return humans, stamp

    def settle(self) -> None:
        """The learning the rule put off until /where is out (``Fuser.settle``), on the
        fusion thread."""
        self.live.fuser.settle()
