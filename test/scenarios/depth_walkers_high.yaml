# Depth detector acceptance: random walkers seen by a Kinect mounted high and pitched down
# (the usual mounting of ground-based people trackers).
description: four walkers in front of a sensor 2.2 m high, pitched down 22 degrees
sensor: k1
size: [320, 240]
frames: 150
learn_frames: 10
scenario:
  layout: {sensors: {k1: {position: [0.0, 0.0, 2.2], orientation: [0, 22, 0]}}}
  room: {x: [1.0, 4.5], y: [-1.6, 1.6]}
  people: 4
  duration: 10.0
  seed: 5
judged: {depth: [0.8, 4.0], visible: 0.7}
expect: {recall: 0.98, precision: 0.98, median_error: 0.10}
