# What one PSN unit detected in one depth frame (topic `detector`).
std_msgs/Header header            # stamp: capture time of the depth frame; frame_id: the unit's optical frame
string sensor                     # id of the unit, as in the calibration
Human[] humans                    # every human found in the frame (may be empty: nobody in view)
