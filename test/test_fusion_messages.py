"""The fusion node's message builders, as pure functions on plain data: /diagnostics entries
(units and fusion), the calibration on tf and /where. No master needed."""
from __future__ import annotations

import io

import pytest
from diagnostic_msgs.msg import DiagnosticStatus

from where_pkg.detections import Detection
from where_pkg.live.core import FusionCore
from where_pkg.live.admission import LiveConfig, UnitHealth
from where_pkg.ros.fusion_node import (calibration_transforms, fusion_status, unit_status,
                                       where_message)


def values(status: DiagnosticStatus) -> dict[str, str]:
    return {kv.key: kv.value for kv in status.values}


def health(**changes) -> UnitHealth:
    base = dict(sensor="id1", live=True, rate=30.0, age=0.02, received=300, dropped={})
    return UnitHealth(**{**base, **changes})


@pytest.mark.parametrize("changes, level, words", [
    ({}, DiagnosticStatus.OK, ["live"]),
    ({"age": None, "live": False, "rate": 0.0, "received": 0, "dropped": {"publisher": 4}},
     DiagnosticStatus.ERROR, ["never heard from", "4 messages refused"]),
    ({"age": 2.5, "live": False}, DiagnosticStatus.WARN, ["stale: silent for 2.5 s"]),
    ({"flooding": True, "incoming_rate": 900.0, "dropped": {"flood": 870}},
     DiagnosticStatus.WARN, ["flooding at 900 Hz", "~max_rate 120 Hz"]),
    ({"skew": -0.2, "skewed": True}, DiagnosticStatus.WARN,
     ["clock 200 ms behind", "stamps corrected"]),
])
def test_a_units_status_says_what_is_wrong(changes, level, words):
    status = unit_status(health(**changes), LiveConfig())
    assert status.level == level and status.hardware_id == "id1"
    for word in words:
        assert word in status.message
    assert values(status)["received"] == str(health(**changes).received)


def test_a_units_status_carries_what_the_rule_learnt_and_the_drops_by_reason():
    status = unit_status(health(dropped={"bad_detection": 2, "flood": 1}), LiveConfig(),
                         {"offset_m": "0.031", "noise_m": "0.05"})
    got = values(status)
    dropped = (got["dropped"], got["dropped_bad_detection"], got["dropped_flood"])
    assert dropped == ("3", "2", "1")
    assert (got["learnt_offset_m"], got["learnt_noise_m"]) == ("0.031", "0.05")
    assert got["clock_skew_s"] == "unknown" and got["stamp_delay_s"] == "unknown"


def fusion_times(latencies=()):
    from where_pkg.live.stages import StageTimes
    from where_pkg.ros.fusion_node import FUSION_STAGES

    times = StageTimes(FUSION_STAGES)
    for latency in latencies:
        times.record(latency=latency)
    return times


def test_the_fusion_status_is_an_error_once_a_fusion_failed():
    quiet = fusion_status("where", 0, None, fusion_times())
    assert quiet.level == DiagnosticStatus.OK and quiet.message == "method where"
    assert values(quiet) == {"fusion_errors": "0", "stamp_delay_s": "unknown"}
    failed = fusion_status("paper", 2, 0.031, fusion_times([0.001, 0.002, 0.003]))
    assert failed.level == DiagnosticStatus.ERROR and "2 fusions failed" in failed.message
    got = values(failed)
    figures = (got["latency_p50_ms"], got["fusions"], got["stamp_delay_s"])
    assert figures == ("2.000", "3", "0.0310")


def test_the_calibration_on_tf_is_psn_to_link_to_optical_for_every_sensor(paper_layout):
    import rospy
    transforms = calibration_transforms(paper_layout, rospy.Time(0))
    assert len(transforms) == 2 * len(paper_layout.sensor_ids)
    pairs = {(t.header.frame_id, t.child_frame_id) for t in transforms}
    for sid in paper_layout.sensor_ids:
        assert ("psn", f"{sid}_link") in pairs and (f"{sid}_link", f"{sid}_optical_frame") in pairs
    first = transforms[0].transform.translation
    assert (first.x, first.y, first.z) == tuple(paper_layout.geometry("id1").position)


def test_where_is_built_from_the_core_and_can_be_sent(paper_layout):
    core = FusionCore(paper_layout, LiveConfig())
    seen = Detection("id1", "p01", (0.0, 0.0, 2.5), (100, 50, 80, 300))
    humans, stamp = core.fuse(10.0, 9.98, [seen], ["id1"])
    out = where_message(core, humans, stamp, {})
    assert out.header.frame_id == "psn" and out.header.stamp.to_sec() == pytest.approx(9.98)
    assert len(out.humans) == 1
    out.serialize(io.BytesIO())


def test_the_fusion_status_gives_each_stage_time():
    stages = fusion_times([0.004])
    stages.record(set_wait=0.012, queue=0.0002)
    stages.record(fuse=0.003, publish=0.0005)
    got = values(fusion_status("where", 0, 0.02, stages))
    assert (got["set_wait_p50_ms"], got["queue_p99_ms"]) == ("12.000", "0.200")
    assert (got["fuse_p50_ms"], got["publish_p50_ms"]) == ("3.000", "0.500")
    assert got["latency_p50_ms"] == "4.000"
