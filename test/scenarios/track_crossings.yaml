# Two people crossing paths in the paper's PSN, one short run per crossing. Each crossing
# draws (seeded) where the paths cross (anywhere in the views), the angle between them,
# each walker's speed, and how far apart they are at their closest (bodies never overlap,
# but closer than the fusion threshold Td = 0.5 m they can be fused into one human). Each
# walks 3 m towards the crossing point and 3 m on. The test keeps the keys below the
# `crossings` block as the simulation scenario of every run.
crossings:
  count: 30
  seed: 11
  at: {x: [1.2, 3.8], y: [-1.8, 1.8]}   # the crossing point, psn metres
  angle: [30.0, 150.0]                  # degrees between the two paths
  speed: [0.7, 1.4]                     # m/s, each
  closest: [0.45, 1.0]                  # metres between them at their closest
  half_length: 3.0                      # metres walked before and after the crossing point
layout: paper.yaml
room: {x: [0.5, 4.5], y: [-2.5, 2.5]}
calibration_error: {translation: 0.05, rotation: 1.0}
miss_rate: 0.05
rate: 30.0
