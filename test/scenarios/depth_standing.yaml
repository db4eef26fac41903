# A person standing still in front of a learned background, far longer than the detector's
# absorb time (shortened here): tracked people are never absorbed into the background.
description: a person standing still for 10 absorb times
sensor: k1
size: [320, 240]
frames: 120
learn_frames: 5
detector: {absorb_frames: 12}
scenario:
  layout: {sensors: {k1: {position: [0.0, 0.0, 1.0], orientation: [0, 0, 0]}}}
  room: {x: [0.8, 4.5], y: [-1.8, 1.8]}
  people:
    - {at: [2.8, 0.3], heading: 180}
  seed: 1
expect: {count: 1}
