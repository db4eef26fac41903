# rostest test_gestures.test: in the overlap of id1 and id2 of the paper layout, a person
# stands facing the units and raises the right arm for 2 s; a walker goes to and fro behind
# without raising anything. The world loops every 20 s: one raise per loop.
description: paper layout, one person raising the right arm in the overlap of id1 and id2
layout: paper.yaml
room: {x: [0.5, 4.5], y: [-2.5, 2.5]}
people:
  scripted:
    - {at: [3.2, 0.0], heading: 180, height: 1.75,
       gestures: [{arm: right, t: [8.0, 10.0]}]}
    - path: [[0.0, 4.1, -1.8], [6.0, 4.1, 1.8], [12.0, 4.1, -1.8], [18.0, 4.1, 1.8]]
      height: 1.7
calibration_error: {translation: 0.03, rotation: 0.5}
duration: 20.0
rate: 30.0
seed: 11
