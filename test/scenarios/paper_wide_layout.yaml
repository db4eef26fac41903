# The paper's four-Kinect PSN (config/paper.yaml) with a 70-degree horizontal FOV
# (Kinect v2-class). With a Kinect v1's 57 degrees no floor point lies in three of these
# four views, yet the paper's Fig. 8 shows 9 detections of 4 people; the Fig. 8 and 9
# scenes use this wider view so that such a frame can exist.
frame_id: psn
sensors:
  id1: {position: [0.0, 1.5, 1.0], orientation: [0, 0, 0], fov: [70.0, 60.0]}
  id2: {position: [0.0, -1.5, 1.0], orientation: [0, 0, 0], fov: [70.0, 60.0]}
  id3: {position: [5.0, 1.5, 1.0], orientation: [0, 0, 180], fov: [70.0, 60.0]}
  id4: {position: [5.0, -1.5, 1.0], orientation: [0, 0, 180], fov: [70.0, 60.0]}
fusion:
  method: where
  distance_threshold: 0.5
