# Seeded crossings of two people in front of one sensor: sideways (one passes in front of the
# other, hiding them for a moment) and in depth (passing each other side by side, one
# walking towards the sensor, one away). Each scene draws its geometry from the ranges.
description: seeded two-person crossings, sideways and in depth
sensor: k1
size: [320, 240]
learn_frames: 5
layout: {sensors: {k1: {position: [0.0, 0.0, 1.0], orientation: [0, 0, 0]}}}
room: {x: [0.8, 4.5], y: [-2.5, 2.5]}
seed: 0
duration: 3.0
sideways:
  count: 10
  depth: [1.5, 3.0]        # the nearer walker's depth, metres
  gap: [0.35, 1.5]         # how much farther the other walks
  speed: [0.6, 1.4]        # m/s, each
  cross_time: [1.2, 1.8]   # when both are straight ahead, seconds
in_depth:
  count: 10
  ends: [1.3, 4.2]         # depths they walk between, metres
  separation: [0.4, 1.0]   # sideways distance between their paths
  offset: [-0.4, 0.4]      # of the middle of the two paths
  speed: [0.8, 1.4]
expect: {kept: 0.95}
