# The fused set of people in the PSN (topic /where).
std_msgs/Header header            # frame_id: psn; stamp: capture time of the newest detections fused
FusedHuman[] humans               # each person once
string method                     # name of the fusion rule that produced this set (where, paper, distance)
