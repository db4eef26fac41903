description: >
  Paper Fig. 8: all four units (parallel id1,id2 and id3,id4; facing id1,id3 and id2,id4).
  P1 is seen by id1 and id3, P3 by id2 and id4, P4 in the middle by all four, P2 by id1
  alone. 9 detections, 4 people.
layout: paper_wide_layout.yaml
sensor_offsets: {id2: [0.06, -0.04, 0.0], id3: [-0.10, 0.08, 0.0], id4: [0.08, 0.10, 0.0]}
people:
  - {id: P1, floor: [1.5, 1.6], seen_by: [id1, id3]}
  - {id: P2, floor: [3.0, 3.2], seen_by: [id1]}
  - {id: P3, floor: [1.5, -1.8], seen_by: [id2, id4]}
  - {id: P4, floor: [2.6, 0.1], seen_by: [id1, id2, id3, id4]}
expected: {paper: 4, where: 4, distance: 4}
