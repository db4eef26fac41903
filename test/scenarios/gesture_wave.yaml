# rostest test_gestures_wave.test: in the overlap of id1 and id2 of the paper layout, a person
# stands facing the units and waves the right forearm (2 Hz) for 3 s; a walker goes to and
# fro behind without a gesture. The world loops every 20 s: one wave per loop. (Another
# place, height and walker than gesture_raise.yaml.)
description: paper layout, one person waving the right forearm in the overlap of id1 and id2
layout: paper.yaml
room: {x: [0.5, 4.5], y: [-2.5, 2.5]}
people:
  scripted:
    - {at: [3.4, 0.3], heading: 190, height: 1.68,
       gestures: [{arm: right, t: [8.0, 11.0], kind: wave}]}
    - path: [[0.0, 4.2, 1.8], [6.0, 4.2, -1.6], [12.0, 4.2, 1.8], [18.0, 4.2, -1.6]]
      height: 1.82
calibration_error: {translation: 0.03, rotation: 0.5}
duration: 20.0
rate: 30.0
seed: 12
