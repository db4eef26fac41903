# Depth detector acceptance: random walkers 0.8-4.3 m in front of one Kinect at the paper's
# mounting (1.0 m high, level). Rendered at 320x240 with the Kinect v1 error model.
description: four walkers in front of a level sensor 1 m high
sensor: k1
size: [320, 240]
frames: 150
learn_frames: 10
scenario:
  layout: {sensors: {k1: {position: [0.0, 0.0, 1.0], orientation: [0, 0, 0]}}}
  room: {x: [0.8, 4.3], y: [-1.8, 1.8]}
  people: 4
  duration: 10.0
  seed: 2
# People 0.8-4 m away, inside the image sideways and at least this visible (not hidden
# behind someone nearer) must be found.
judged: {depth: [0.8, 4.0], visible: 0.7}
expect: {recall: 0.98, precision: 0.98, median_error: 0.10}
