# People facing the sensor raise an arm: the raised hand is reported (as the person's own
# side, for a person facing the sensor), above the head or out to the side.
description: raised arms at 3.5 m
sensor: k1
size: [320, 240]
frames: 40
learn_frames: 5
scenario:
  layout: {sensors: {k1: {position: [0.0, 0.0, 1.0], orientation: [0, 0, 0]}}}
  room: {x: [0.8, 4.5], y: [-1.8, 1.8]}
  people:
    - {at: [3.5, 0.7], heading: 180, height: 1.7, gestures: [{arm: left, t: [0.0, 10.0]}]}
    - {at: [3.5, -0.8], heading: 180, height: 1.75, gestures: [{arm: right, t: [0.0, 10.0]}]}
  duration: 10.0
  seed: 1
# From this frame on the arms are up (0.5 s ramps).
expect: {from_frame: 20, hand_error: 0.12}
