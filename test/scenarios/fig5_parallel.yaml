description: >
  Paper Fig. 5: the parallel pair id1, id2. p01, p02 (id1) and p03 (id2) are each in one
  view only; p09 stands in the overlap and is detected by both (as p09 by id1, p04 by id2).
  id1 is nearer, so its ROI is bigger and its detection is kept (eq. 3). 5 detections, 4 people.
layout: paper.yaml
sensor_offsets: {id2: [0.06, -0.04, 0.0]}
people:
  - {id: P1, floor: [2.0, 2.0], seen_by: [id1]}
  - {id: P2, floor: [3.2, 1.2], seen_by: [id1]}
  - {id: P3, floor: [2.5, -1.6], seen_by: [id2], names: {id2: p03}}
  - {id: P9, floor: [3.6, 0.3], seen_by: [id1, id2], names: {id1: p09, id2: p04}}
expected: {paper: 4, where: 4, distance: 4}
expected_kept: {P9: id1}
