# An empty room whose chair and table appear after the background was learned (they are
# rendered, the background is learned without them): no one is there, so nothing is found;
# the furniture is foreground until absorb_frames have passed, then background.
description: furniture moved into the room after the background was learned
sensor: k1
size: [320, 240]
frames: 110
learn_frames: 5
learn_without_furniture: true
detector: {absorb_frames: 40}
scenario:
  layout: {sensors: {k1: {position: [0.0, 0.0, 1.0], orientation: [0, 0, 0]}}}
  room: {x: [0.8, 4.5], y: [-1.8, 1.8]}
  people: []
  furniture:
    - {kind: chair, at: [2.0, 0.4], yaw: 30}
    - {kind: table, at: [3.2, -0.6]}
    - {kind: box, at: [1.6, -0.5], size: [0.5, 0.4, 0.9]}
  seed: 1
expect: {count: 0}
