# One gesture of one person on /where, decided by a gesture evaluator (topic /where/gestures).
std_msgs/Header header            # frame_id: psn; stamp: the /where message the event was decided on
string person                     # the person's global name on /where (FusedHuman.name)
string gesture                    # the evaluator's name: raise_hand, wave, dwell, approach, or a plug-in's
float32 confidence                # 0..1
time start                        # when the gesture began (capture time)
time end                          # when it ended, or the latest evidence of it
