"""Message round-trips, core <-> msg, without a master."""
import io

import numpy as np
import pytest
import rospy

from where_pkg.depth.camera import Intrinsics
from where_pkg.detections import Detection, FusedHuman
from where_pkg.gestures.core import GestureEvent
from where_pkg.ros.convert import (camera_info_to_msg, depth_from_image_msg, depth_to_image_msg,
                                   detections_from_msg, detections_to_msg, fused_frames_from_msg,
                                   fused_from_msg,
                                   gesture_from_msg, gesture_to_msg, human_from_msg, human_to_msg,
                                   where_to_msg)
from where_pkg.msg import WhereArray

DET = Detection("id1", "p03", (0.25, -0.5, 2.75), (120.0, 40.0, 60.0, 200.0), 0.75,
                ((0.25, -1.1, 2.7),), ("head",))


def test_human_round_trip():
    assert human_from_msg(human_to_msg(DET)) == DET


def test_gesture_round_trip():
    event = GestureEvent("alice", "wave", 0.75, 12.5, 14.25)
    msg = gesture_to_msg(event, rospy.Time.from_sec(14.5), "psn")
    assert msg.header.frame_id == "psn" and msg.header.stamp.to_sec() == 14.5
    assert gesture_from_msg(msg) == event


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


def test_where_array_names_the_unit_frames_it_fused():
    frames = {"id2": 10.033333, "id1": 1734567890.123456}
    msg = where_to_msg([], rospy.Time(11), "where", fused_frames=frames)
    assert msg.units == ["id2", "id1"]
    buff = io.BytesIO()
    msg.serialize(buff)
    back = WhereArray().deserialize(buff.getvalue())
    assert fused_frames_from_msg(back) == pytest.approx(frames, abs=1e-6)
    # Naming none (an idle /where, or one built without them): not said.
    assert fused_frames_from_msg(where_to_msg([], rospy.Time(11), "where")) is None
    back.unit_stamps.pop()
    with pytest.raises(ValueError, match="2 units but 1 unit_stamps"):
        fused_frames_from_msg(back)


def test_negative_roi_is_clipped_not_wrapped():
    det = Detection("id1", "p01", (0.0, 0.0, 1.0), (-3.0, 5.0, 10.0, 10.0))
    assert human_to_msg(det).roi.x_offset == 0


def test_depth_image_round_trip():
    depth = np.random.default_rng(3).integers(0, 65536, (240, 320)).astype(np.uint16)
    msg = depth_to_image_msg(depth, rospy.Time(4), "id2_optical_frame")
    assert (msg.encoding, msg.width, msg.height, msg.step, msg.is_bigendian) == (
        "16UC1", 320, 240, 640, 0)
    assert msg.header.frame_id == "id2_optical_frame"
    assert np.array_equal(depth_from_image_msg(msg), depth)
    msg.encoding = "32FC1"
    with pytest.raises(ValueError, match="encoding '32FC1'"):
        depth_from_image_msg(msg)


def test_camera_info_projects_as_the_intrinsics_do():
    """A point lands on the same pixel through CameraInfo's K (ROS: pixel centres at whole
    coordinates) as through Intrinsics (pixel i's centre at i + 0.5)."""
    intrinsics = Intrinsics.from_fov((57.0, 43.0), (320, 240))
    k = np.array(camera_info_to_msg(intrinsics, rospy.Time(1), "f").K).reshape(3, 3)
    point = np.array([0.3, -0.2, 2.5])
    u_ros, v_ros, w = k @ point
    u, v = intrinsics.project(point)
    assert (u_ros / w, v_ros / w) == pytest.approx((u - 0.5, v - 0.5))


def test_where_array_carries_global_name_track_velocity_and_psn_joints():
    named = FusedHuman(DET, (2.0, 1.0, 1.1), (), joints=((2.0, 1.1, 1.7),), name="w07",
                       velocity=(0.5, -0.25, 0.0), track=12)
    unjointed = FusedHuman(DET, (3.0, 1.0, 1.1), track=13)   # joints not put in psn: none
    msg = where_to_msg([named, unjointed], rospy.Time(3), "where")
    first, second = msg.humans
    assert first.name == "w07" and (first.velocity.x, first.velocity.y) == (0.5, -0.25)
    assert [(j.x, j.y, j.z) for j in first.human.joints] == [(2.0, 1.1, 1.7)]
    assert first.human.joint_names == ["head"]
    assert second.name == "" and second.human.joints == [] and second.human.joint_names == []
    assert (first.track, second.track) == (12, 13)
    assert [(h.name, h.track) for h in fused_from_msg(msg)] == [("w07", 12), ("", 13)]
