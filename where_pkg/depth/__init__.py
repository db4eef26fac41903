"""From depth images to people: the camera model, simulated Kinect depth, the detector."""
