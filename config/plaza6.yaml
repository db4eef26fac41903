# A plaza watched by six cameras (not depth sensors): a 20 m x 20 m square (x 0..20,
# y 0..20) with a camera on a 4 m pole at each corner, pitched 20 degrees down and turned
# towards the centre, and two on the middle of opposite walls, 3.5 m up, 2 m back from the
# square's edge, pitched 17 degrees down. Full-HD images, 70 x 43 degrees (16:9), people
# detected out to 30 m. The corner cameras see all of the middle 12 m x 12 m where people
# walk in plaza_crowd.yaml; the wall cameras' view borders cross its corners. Use it with
# `unit_kind: camera` in the scenario (config/scenarios/plaza_crowd.yaml): each camera
# reports the floor point under a person's box.
frame_id: psn
sensors:
  c1: {position: [0.0, 0.0, 4.0], orientation: [0, 20, 45.0], fov: [70.0, 43.0],
       range: [1.0, 30.0], image_size: [1920, 1080]}
  c2: {position: [20.0, 0.0, 4.0], orientation: [0, 20, 135.0], fov: [70.0, 43.0],
       range: [1.0, 30.0], image_size: [1920, 1080]}
  c3: {position: [20.0, 20.0, 4.0], orientation: [0, 20, -135.0], fov: [70.0, 43.0],
       range: [1.0, 30.0], image_size: [1920, 1080]}
  c4: {position: [0.0, 20.0, 4.0], orientation: [0, 20, -45.0], fov: [70.0, 43.0],
       range: [1.0, 30.0], image_size: [1920, 1080]}
  c5: {position: [10.0, -2.0, 3.5], orientation: [0, 17, 90.0], fov: [70.0, 43.0],
       range: [1.0, 30.0], image_size: [1920, 1080]}
  c6: {position: [10.0, 22.0, 3.5], orientation: [0, 17, -90.0], fov: [70.0, 43.0],
       range: [1.0, 30.0], image_size: [1920, 1080]}
fusion:
  method: where
  distance_threshold: 0.5
