# Three sensors side by side on one wall, 2 m apart, facing the same way (+x): two
# parallel overlaps, a panorama of three views.
frame_id: psn
sensors:
  r1: {position: [0.0, 2.0, 1.0], orientation: [0, 0, 0]}
  r2: {position: [0.0, 0.0, 1.0], orientation: [0, 0, 0]}
  r3: {position: [0.0, -2.0, 1.0], orientation: [0, 0, 0]}
fusion:
  method: where
  distance_threshold: 0.5
