# A person standing half out of the image at its right border (the view's edge at 2.5 m is
# 1.36 m to the side): found, with the ROI clipped to the image.
description: a person half out of view at the image border
sensor: k1
size: [320, 240]
frames: 10
learn_frames: 5
scenario:
  layout: {sensors: {k1: {position: [0.0, 0.0, 1.0], orientation: [0, 0, 0]}}}
  room: {x: [0.8, 4.5], y: [-2.0, 2.0]}
  people:
    - {at: [2.5, -1.36], heading: 180, radius: 0.22}
  seed: 1
expect: {count: 1}
