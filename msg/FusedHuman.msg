# One person after fusion: the detection WHERE kept and the redundant ones it replaced.
string name                       # the person's global name (w01, w02, ...): kept while they stay in the PSN, across sensors; "" until the global tracker has confirmed them
uint32 track                      # the global tracker's id for the person's track, from their first frame on (tentative or named; never reused; 0: none)
geometry_msgs/Vector3 velocity    # psn frame, m/s, from the global tracker (zero while unnamed)
Human human                       # the kept detection; position: the person's, psn frame (metres); joints in psn too
Human[] merged                    # detections of the same person by other units, as received (their own frames)
