# rostest test_gestures_approach.test: a person stands 4 m out in the paper layout, walks
# towards id1 (at (0, 1.5)) for 3 s, stops 1.1 m before it, and walks back more slowly;
# a walker crosses id1's view 3.5 m out, never heading within 45 degrees of it. The world
# loops every 20 s: one approach per loop.
description: paper layout, one person walking towards id1 and back, a walker crossing
layout: paper.yaml
room: {x: [0.5, 4.5], y: [-2.5, 2.5]}
people:
  scripted:
    - path: [[0.0, 4.0, 0.5], [6.0, 4.0, 0.5], [9.0, 1.1, 1.4], [12.0, 1.1, 1.4],
             [18.0, 4.0, 0.5], [20.0, 4.0, 0.5]]
      height: 1.66
    - path: [[0.0, 3.5, 0.1], [1.5, 3.5, -0.8], [6.5, 3.5, 2.2], [11.5, 3.5, -0.8],
             [16.5, 3.5, 2.2], [20.0, 3.5, 0.1]]
      height: 1.78
calibration_error: {translation: 0.03, rotation: 0.5}
duration: 20.0
rate: 30.0
seed: 14
