# One tall person (1.94 m) walking 1.4 -> 0.8 m from a level sensor 1 m high: the image's top
# row cuts the body at 1.4-1.5 m, and the cut outline has a peak at each end, 0.4 m apart.
# One detection in every frame, never two. (Found by a search of such walks: the detector
# of 28c56f6 reported the person twice in one of the 30 frames.)
description: a tall person near the sensor, head out of the image
sensor: k1
size: [320, 240]
frames: 30
learn_frames: 5
scenario:
  layout: {sensors: {k1: {position: [0.0, 0.0, 1.0], orientation: [0, 0, 0]}}}
  room: {x: [0.5, 4.5], y: [-1.8, 1.8]}
  people:
    - {path: [[0.0, 1.363, 0.036], [1.0, 0.781, -0.204]], height: 1.94}
  seed: 1
expect: {count: 1}
