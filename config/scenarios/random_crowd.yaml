# The crowd of paper_crowd.yaml under four sensors mounted at random on the walls of a
# 6 m x 5 m room (where_pkg/sim/random_layout.py): each seed draws another layout, each
# sensor 2.0-2.8 m up, tilted 10-25 degrees down, looking at a random point of the room's
# middle, its view overlapping another's. Calibration off by sigma 5 cm and 1 degree of yaw.
description: random wall layout (4 sensors, drawn from the seed), 8 random walkers
layout: {random: {sensors: 4, room: [6.0, 5.0]}}
people: 8
min_spacing: 0.45
speed: [0.5, 1.4]
pause: [0.0, 2.0]
calibration_error: {translation: 0.05, rotation: 1.0}
depth_noise: 0.0015
lateral_noise: 0.03
miss_rate: 0.05
false_positive_rate: 0.0
duration: 60.0
rate: 30.0
seed: 1
