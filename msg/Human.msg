# One detected human, as a PSN unit saw it (on `detector`) or as WHERE kept it (on /where).
string name                       # unit-local track name such as p01 (on /where: the kept detection's name)
string sensor                     # id of the unit (sensor) that saw this human, as in the calibration
geometry_msgs/Point position      # torso centre, metres: the unit's optical frame on `detector`, psn frame on /where
sensor_msgs/RegionOfInterest roi  # bounding box in that unit's depth image, pixels (x_offset, y_offset, width, height)
float32 confidence                # detector confidence, 0..1 (1 when the source gives none)
geometry_msgs/Point[] joints      # body points (head, hands ...), metres, same frame as position; may be empty
string[] joint_names              # one name per entry of joints (e.g. head, left_hand)
