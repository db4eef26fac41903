# The paper's PSN: four Kinect v1 units. id1,id2 and id3,id4 are parallel pairs 3 m apart;
# id1,id3 and id2,id4 face each other 5 m apart. The psn origin is between id1 and id2, on
# the floor; x points from id1/id2 towards id3/id4, z up.
frame_id: psn
sensors:
  id1:
    position: [0.0, 1.5, 1.0]   # metres, body origin in psn
    orientation: [0, 0, 0]      # roll, pitch, yaw, degrees
    fov: [57.0, 43.0]           # Kinect v1 horizontal, vertical (degrees)
    range: [0.5, 4.5]           # metres along the optical axis
    image_size: [640, 480]
  id2:
    position: [0.0, -1.5, 1.0]
    orientation: [0, 0, 0]
    fov: [57.0, 43.0]
    range: [0.5, 4.5]
    image_size: [640, 480]
  id3:
    position: [5.0, 1.5, 1.0]
    orientation: [0, 0, 180]
    fov: [57.0, 43.0]
    range: [0.5, 4.5]
    image_size: [640, 480]
  id4:
    position: [5.0, -1.5, 1.0]
    orientation: [0, 0, 180]
    fov: [57.0, 43.0]
    range: [0.5, 4.5]
    image_size: [640, 480]
fusion:
  method: where
  distance_threshold: 0.5       # Td of the paper, metres (paper and distance rules)
