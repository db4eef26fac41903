# Six wall-mounted sensors around a 6 m x 5 m room (x 0..6, y 0..5), 2.4 m up, tilted
# 15-20 degrees down, each turned towards the middle of the room.
frame_id: psn
sensors:
  w1: {position: [0.0, 0.0, 2.4], orientation: [0, 18, 39.8], range: [0.5, 5.0]}
  w2: {position: [3.0, 0.0, 2.4], orientation: [0, 15, 90.0], range: [0.5, 5.0]}
  w3: {position: [6.0, 0.0, 2.4], orientation: [0, 20, 140.2], range: [0.5, 5.0]}
  w4: {position: [6.0, 5.0, 2.4], orientation: [0, 17, -140.2], range: [0.5, 5.0]}
  w5: {position: [3.0, 5.0, 2.4], orientation: [0, 15, -90.0], range: [0.5, 5.0]}
  w6: {position: [0.0, 5.0, 2.4], orientation: [0, 19, -39.8], range: [0.5, 5.0]}
fusion:
  method: where
  distance_threshold: 0.5
