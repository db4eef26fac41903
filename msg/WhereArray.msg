# The fused set of people in the PSN (topic /where).
std_msgs/Header header            # frame_id: psn; stamp: capture time of the newest detections fused
FusedHuman[] humans               # each person once
string method                     # name of the fusion rule that produced this set (where, paper, distance)
string[] units                    # the units whose latest frames this set fused (live within ~max_age); empty: no unit is live
time[] unit_stamps                # one per entry of units: that frame's stamp, as the unit stamped it (its header.stamp)
