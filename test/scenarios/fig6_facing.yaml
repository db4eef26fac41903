description: >
  Paper Fig. 6: the facing pair id1, id3, 5 m apart. Three people, each detected by both
  units; id3's calibration is off by about 16 cm. 6 detections, 3 people.
layout: paper.yaml
sensor_offsets: {id3: [-0.12, 0.10, 0.03]}
people:
  - {id: P1, floor: [2.0, 1.2], seen_by: [id1, id3]}
  - {id: P2, floor: [2.8, 2.2], seen_by: [id1, id3]}
  - {id: P3, floor: [3.5, 1.0], seen_by: [id1, id3]}
expected: {paper: 3, where: 3, distance: 3}
