# The scene the openni2 rostest plays (test_oni_psn.test): the paper's PSN, three people who
# stay in view of at least one unit all along (so /where should always hold three), walking
# so that the units' background models see the floor behind them. Everyone walks out and
# back, ending where they started: the units loop their recordings without a common clock,
# and a seamless loop keeps them agreeing on where people are. 4 s, recorded at 320x240.
description: paper layout, 3 scripted people always in view, out and back in 4 s
layout: paper.yaml
people:
  - path: [[0.0, 1.6, 0.9], [2.0, 3.2, 0.9], [4.0, 1.6, 0.9]]
    height: 1.80
  - path: [[0.0, 3.2, -1.2], [2.0, 2.0, -0.7], [4.0, 3.2, -1.2]]
    height: 1.65
  - path: [[0.0, 3.8, -0.1], [2.0, 3.6, 0.3], [4.0, 3.8, -0.1]]
    height: 1.72
calibration_error: {translation: 0.05, rotation: 1.0}
duration: 4.0
rate: 30.0
seed: 11
