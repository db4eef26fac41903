"""Message round-trips, core <-> msg, without a master."""
import rospy

from where_pkg.detections import Detection, FusedHuman
from where_pkg.ros.convert import (detections_from_msg, detections_to_msg, human_from_msg,
                                   human_to_msg, where_to_msg)

DET = Detection("id1", "p03", (0.25, -0.5, 2.75), (120.0, 40.0, 60.0, 200.0), 0.75,
                ((0.25, -1.1, 2.7),), ("head",))


def test_human_round_trip():
    assert human_from_msg(human_to_msg(DET)) == DET


def test_detection_array_round_trip():
    msg = detections_to_msg("id1", "id1_optical_frame", rospy.Time(12, 500), [DET, DET])
    assert msg.header.frame_id == "id1_optical_frame" and msg.header.stamp.nsecs == 500
    assert detections_from_msg(msg) == [DET, DET]


def test_where_array_keeps_provenance_as_received():
    other = Detection("id3", "p01", (0.0, 0.1, 2.0), (10.0, 20.0, 30.0, 90.0))
    received = {("id3", "p01"): human_to_msg(other)}
    msg = where_to_msg([FusedHuman(DET, (2.0, 1.0, 1.1), (other,))], rospy.Time(3), "where",
                       received=received)
    assert msg.header.frame_id == "psn" and msg.method == "where"
    kept = msg.humans[0].human
    assert (kept.position.x, kept.position.y, kept.position.z) == (2.0, 1.0, 1.1)
    assert kept.sensor == "id1" and kept.roi.width == 60
    assert msg.humans[0].merged[0] is received[("id3", "p01")]


def test_negative_roi_is_clipped_not_wrapped():
    det = Detection("id1", "p01", (0.0, 0.0, 1.0), (-3.0, 5.0, 10.0, 10.0))
    assert human_to_msg(det).roi.x_offset == 0
