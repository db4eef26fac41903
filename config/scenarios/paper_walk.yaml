# A small demo in the paper's layout (config/paper.yaml): two people walking at random and
# one crossing the overlap of the parallel pair id1,id2 (y = 0) on a fixed path, 10 s.
description: paper layout, 2 random walkers and 1 scripted crossing, 10 s
layout: paper.yaml
room: {x: [0.5, 4.5], y: [-2.5, 2.5]}
people:
  walkers: 2
  scripted:
    - path: [[0.0, 2.5, -2.2], [5.0, 2.5, 2.2], [10.0, 2.5, -2.2]]
      height: 1.75
min_spacing: 0.45
calibration_error: {translation: 0.05, rotation: 1.0}
miss_rate: 0.05
duration: 10.0
rate: 30.0
seed: 7
