# An empty room with furniture (chair, table, a tall box) that is part of the learned
# background: no detections, learned or not (without learning, the first frame is the
# background).
description: an empty furnished room
sensor: k1
size: [320, 240]
frames: 60
learn_frames: 5
scenario:
  layout: {sensors: {k1: {position: [0.0, 0.0, 1.0], orientation: [0, 0, 0]}}}
  room: {x: [0.8, 4.5], y: [-1.8, 1.8]}
  people: []
  furniture:
    - {kind: chair, at: [2.0, 0.4], yaw: 30}
    - {kind: table, at: [3.2, -0.6]}
    - {kind: box, at: [1.6, -0.5], size: [0.5, 0.4, 1.5]}
  seed: 3
expect: {count: 0}
