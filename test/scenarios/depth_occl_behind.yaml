# Two pairs, each a person with someone 0.65-0.8 m behind them in depth and offset sideways,
# so that the nearer one hides about half of the farther one (on the image's left in one
# pair, its right in the other): four detections, every one at its own person's torso (the
# centre of a half-hidden body lies half a body from the edge that is seen, not at the mean
# of what is seen).
description: two people each half hidden behind a nearer one, 0.65-0.8 m apart in depth
sensor: k1
size: [320, 240]
frames: 12
learn_frames: 5
scenario:
  layout: {sensors: {k1: {position: [0.0, 0.0, 1.0], orientation: [0, 0, 0]}}}
  room: {x: [0.8, 4.5], y: [-1.8, 1.8]}
  people:
    - {at: [2.0, 0.55], heading: 180, height: 1.75}
    - {at: [2.65, 0.98], heading: 180, height: 1.8}
    - {at: [2.6, -0.5], heading: 180, height: 1.7}
    - {at: [3.4, -0.9], heading: 180, height: 1.75}
  seed: 1
# hidden: the people half hidden, with their visible fraction's range; floor_error: metres,
# across and along the floor (optical x and z), of every person's own detection.
expect: {count: 4, hidden: [1, 3], visible: [0.35, 0.65], floor_error: 0.1}
