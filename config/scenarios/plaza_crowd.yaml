# A crowd on the plaza of config/plaza6.yaml seen by cameras: 24 people walking at random
# over the middle 12 m x 12 m of the square (x, y 4..16), 6-23 m from the cameras, kept
# 0.6 m apart. Each camera reports the floor point under a person's box (bottom-centre
# pixel, 2 px noise, back-projected through its calibration), so the error grows with range
# and the calibration error (5 cm, 0.5 degrees of yaw and 0.1 of pitch, one sigma) shows
# through the image: a tenth of a degree of pitch moves a point 20 m out by about 20 cm.
description: plaza of six cameras, 24 random walkers, foot points from boxes
layout: plaza6.yaml
room: {x: [4.0, 16.0], y: [4.0, 16.0]}
people: 24
min_spacing: 0.6
speed: [0.5, 1.4]
pause: [0.0, 2.0]
unit_kind: camera
pixel_noise: 2.0
calibration_error: {translation: 0.05, rotation: 0.5, pitch: 0.1}
miss_rate: 0.05
false_positive_rate: 0.0
duration: 60.0
rate: 30.0
seed: 1
