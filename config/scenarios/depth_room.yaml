# The paper's four-Kinect PSN (config/paper.yaml) in a furnished room, for simulated depth:
# six walkers keep out of a table with two chairs and a box; a scripted person walks in
# along the overlap of id1 and id2, stops, raises the right arm (4-7 s) and walks on.
description: paper layout, furnished room, 6 walkers and one person who waves, 20 s
layout: paper.yaml
room: {x: [0.5, 4.5], y: [-2.5, 2.5]}
people:
  walkers: 6
  scripted:
    - path: [[0.0, 1.0, -2.2], [3.0, 2.5, -0.3], [8.0, 2.5, -0.3], [12.0, 4.0, 2.0]]
      height: 1.8
      gestures:
        - {arm: right, t: [4.0, 7.0]}
furniture:
  - {kind: table, at: [2.5, 1.9], size: [1.2, 0.7, 0.75]}
  - {kind: chair, at: [2.1, 1.25], yaw: 90}
  - {kind: chair, at: [2.9, 1.25], yaw: 90}
  - {kind: box, at: [4.2, -2.2], yaw: 15, size: [0.5, 0.4, 0.45]}
walls: {x: [-0.5, 5.5], y: [-3.0, 3.0], height: 2.8}
min_spacing: 0.45
calibration_error: {translation: 0.05, rotation: 1.0}
miss_rate: 0.05
duration: 20.0
rate: 30.0
seed: 11
