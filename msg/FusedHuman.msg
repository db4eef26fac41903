# One person after fusion: the detection WHERE kept and the redundant ones it replaced.
Human human                       # the kept detection; position: the person's, psn frame (metres)
Human[] merged                    # detections of the same person by other units, as received (their own frames)
