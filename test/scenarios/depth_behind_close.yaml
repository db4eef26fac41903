# Two people walking together 0.46 m apart, the taller one (1.87 m) behind the other
# (1.70 m) and to one side, seen by a level sensor 1 m high: the nearer head hides part of
# the farther one's, and their shoulders and swinging arms come within a cell or two of
# each other on the floor grid. Two detections in every frame, each at its own person. (A
# pair found by a search of such walks: the detector of 9b948c7 joined them in 10 of the
# 30 frames.)
description: two people walking 0.46 m apart, one diagonally behind the other
sensor: k1
size: [320, 240]
frames: 30
learn_frames: 5
scenario:
  layout: {sensors: {k1: {position: [0.0, 0.0, 1.0], orientation: [0, 0, 0]}}}
  room: {x: [0.8, 4.5], y: [-1.8, 1.8]}
  people:
    - {path: [[0.0, 3.114, 1.267], [1.0, 2.321, 0.669]], height: 1.7}
    - {path: [[0.0, 3.418, 0.922], [1.0, 2.625, 0.324]], height: 1.87}
  seed: 1
# visible: the least visible fraction of each person (they are all at least 60 % visible,
# the bar of issue 17); floor_error: metres, across and along the floor, of every person's
# own detection.
expect: {count: 2, visible: 0.6, floor_error: 0.2}
