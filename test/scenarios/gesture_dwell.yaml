# rostest test_gestures_dwell.test: in the overlap of id1 and id2 of the paper layout, a
# person walks into a zone (a disc of 0.6 m round (3.0, 0.0)), stands in it for 5 s and
# walks on; a walker goes to and fro 0.8 m beside the zone without stopping. The world loops
# every 20 s: one stay per loop.
description: paper layout, one person standing 5 s in a zone, a walker passing beside it
layout: paper.yaml
room: {x: [0.5, 4.5], y: [-2.5, 2.5]}
people:
  scripted:
    - path: [[0.0, 4.2, -1.8], [5.0, 3.0, 0.0], [10.0, 3.0, 0.0], [15.0, 4.2, -1.8],
             [20.0, 4.2, -1.8]]
      height: 1.72
    - path: [[0.0, 2.2, -2.0], [8.0, 2.2, 2.0], [16.0, 2.2, -2.0], [20.0, 2.2, -2.0]]
      height: 1.80
calibration_error: {translation: 0.03, rotation: 0.5}
duration: 20.0
rate: 30.0
seed: 13
