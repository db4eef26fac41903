# People walking into the view from either side and across it, one after the other (nobody
# hides anyone), at three depths: each is found within 3 frames of being 40 % in view and
# keeps one name while in view.
description: walking into view and across it
sensor: k1
size: [320, 240]
frames: 240
learn_frames: 5
scenario:
  layout: {sensors: {k1: {position: [0.0, 0.0, 1.0], orientation: [0, 0, 0]}}}
  room: {x: [0.8, 4.5], y: [-3.0, 3.0]}
  people:
    - {path: [[0.0, 1.5, 2.4], [3.5, 1.5, -2.4]], height: 1.75}
    - {path: [[2.0, 2.6, -2.6], [5.8, 2.6, 2.6]], height: 1.65}
    - {path: [[4.0, 3.8, 2.8], [8.0, 3.8, -2.8]], height: 1.85}
  duration: 8.0
  seed: 1
expect: {within_frames: 3, in_view: 0.4}
