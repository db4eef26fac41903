description: >
  Paper Fig. 7: three detections near the border of the parallel views of id1 and id2.
  A stands in the overlap and is seen by both; B stands 0.36 m from A, in id2's view only.
  Distance merging (Td = 0.5 m) fuses all three into one; the angle rule keeps two.
layout: paper.yaml
sensor_offsets: {id2: [0.06, -0.04, 0.0]}
people:
  - {id: A, floor: [3.0, 0.05], seen_by: [id1, id2]}
  - {id: B, floor: [2.9, -0.30], seen_by: [id2]}
expected: {paper: 2, where: 2, distance: 1}
