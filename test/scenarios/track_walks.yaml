# Global names across views: in the paper's PSN (config/paper.yaml, four Kinect v1 units),
# five people walk at random waypoints all over the room between the two facing pairs, so
# each walks in and out of all four views many times (and through the blind strips between
# them); walkers keep 0.5 m apart (bodies never overlap). Calibration off by 5 cm and 1 degree
# per unit, 5 % misses. Each unit names people on its own; the global tracker must keep one
# name per person.
description: paper layout, 5 random walkers through all four views, 60 s
layout: paper.yaml
room: {x: [0.5, 4.5], y: [-2.5, 2.5]}
people: 5
min_spacing: 0.5
speed: [0.5, 1.4]
pause: [0.0, 2.0]
calibration_error: {translation: 0.05, rotation: 1.0}
miss_rate: 0.05
duration: 60.0
rate: 30.0
seed: 3
