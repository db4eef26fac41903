# Two people touching in the image but 1 m apart in depth (the nearer one hides part of the
# farther one): two detections.
description: two people 1 m apart along the view, overlapping in the image
sensor: k1
size: [320, 240]
frames: 20
learn_frames: 5
scenario:
  layout: {sensors: {k1: {position: [0.0, 0.0, 1.0], orientation: [0, 0, 0]}}}
  room: {x: [0.8, 4.5], y: [-1.8, 1.8]}
  people:
    - {at: [2.0, 0.05], heading: 180, height: 1.7}
    - {at: [3.0, -0.35], heading: 180, height: 1.8}
  seed: 1
expect: {count: 2}
