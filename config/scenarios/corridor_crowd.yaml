# The crowd of paper_crowd.yaml in the corridor (config/corridor.yaml):
# 8 people walking at random over the corridor, kept 0.45 m apart; each unit's calibration
# off by sigma 5 cm per axis and 1 degree of yaw.
description: corridor layout, 8 random walkers, rough calibration
layout: corridor.yaml
room: {x: [0.0, 8.0], y: [-1.2, 1.2]}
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
seed: 4
