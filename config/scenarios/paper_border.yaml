# Fig. 7-style border pair in the paper's layout: two people walk side by side, 0.4 m
# apart, up and down the border between the parallel views (y = 0: between id1 and id2,
# and between id3 and id4), while four others walk at random. Near the border each of
# the pair is often in one unit's view only: distance merging (Td 0.5 m) fuses them.
description: paper layout, a side-by-side pair along the parallel-view border
layout: paper.yaml
room: {x: [0.5, 4.5], y: [-2.5, 2.5]}
people:
  walkers: 6
  scripted:
    - path: [[0.0, 1.2, 0.2], [15.0, 4.2, 0.2], [30.0, 1.2, 0.2], [45.0, 4.2, 0.2], [60.0, 1.2, 0.2]]
    - path: [[0.0, 1.2, -0.2], [15.0, 4.2, -0.2], [30.0, 1.2, -0.2], [45.0, 4.2, -0.2], [60.0, 1.2, -0.2]]
min_spacing: 0.39
calibration_error: {translation: 0.05, rotation: 1.0}
miss_rate: 0.05
duration: 60.0
rate: 30.0
seed: 1
