# A corridor 8 m long (x 0..8) and 2.4 m wide (y -1.2..1.2): one sensor at each end
# looking along it (facing each other), one on the side wall looking across, tilted down.
frame_id: psn
sensors:
  c1: {position: [0.0, 0.0, 1.2], orientation: [0, 0, 0]}
  c2: {position: [8.0, 0.0, 1.2], orientation: [0, 0, 180]}
  c3: {position: [4.0, 1.2, 2.2], orientation: [0, 25, -90], range: [0.5, 4.0]}
fusion:
  method: where
  distance_threshold: 0.5
