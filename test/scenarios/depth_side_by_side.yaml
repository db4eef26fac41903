# Two people standing side by side 0.5 m apart (centre to centre) at the same depth, at 2.5 m
# and, in a second pair, at 4 m: each pair must be two detections, not one.
description: two pairs of people 0.5 m apart at the same depth
sensor: k1
size: [320, 240]
frames: 20
learn_frames: 5
scenario:
  layout: {sensors: {k1: {position: [0.0, 0.0, 1.0], orientation: [0, 0, 0]}}}
  room: {x: [0.8, 4.5], y: [-1.8, 1.8]}
  people:
    - {at: [2.5, 0.95], heading: 180}
    - {at: [2.5, 0.45], heading: 180}
    - {at: [4.0, -0.55], heading: 180, height: 1.85}
    - {at: [4.0, -1.05], heading: 180, height: 1.6}
  seed: 1
expect: {count: 4}
