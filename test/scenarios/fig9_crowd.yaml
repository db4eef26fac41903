description: >
  Paper Fig. 9: sixteen people in the four-unit PSN, twenty detections. Four people are
  seen twice (in the id1,id2 overlap, the id3,id4 overlap, and by the facing pairs id1,id3
  and id2,id4); the others once, the rest of their views blocked by the crowd. Two pairs
  of different people stand 0.42 m apart at the borders between parallel views (A, B
  between id1 and id2; G, H between id3 and id4), each person seen by one unit only:
  distance merging loses one of each pair (14 kept), the angle rule keeps all 16.
layout: paper_wide_layout.yaml
sensor_offsets: {id2: [0.06, -0.04, 0.0], id3: [-0.10, 0.08, 0.0], id4: [0.08, 0.10, 0.0]}
people:
  - {id: A, floor: [2.0, 0.22], seen_by: [id1]}
  - {id: B, floor: [2.0, -0.20], seen_by: [id2]}
  - {id: G, floor: [3.0, 0.22], seen_by: [id3]}
  - {id: H, floor: [3.0, -0.20], seen_by: [id4]}
  - {id: D1, floor: [3.9, 0.0], seen_by: [id1, id2]}
  - {id: D2, floor: [1.1, 0.0], seen_by: [id3, id4]}
  - {id: D3, floor: [1.6, 1.7], seen_by: [id1, id3]}
  - {id: D4, floor: [3.4, -1.7], seen_by: [id2, id4]}
  - {id: S1, floor: [2.5, 2.5], seen_by: [id1]}
  - {id: S2, floor: [2.5, -2.5], seen_by: [id2]}
  - {id: S3, floor: [3.4, 1.5], seen_by: [id3]}
  - {id: S4, floor: [1.6, -1.5], seen_by: [id4]}
  - {id: S5, floor: [2.5, 1.2], seen_by: [id1]}
  - {id: S6, floor: [2.5, -1.2], seen_by: [id2]}
  - {id: S7, floor: [4.0, 2.2], seen_by: [id1]}
  - {id: S8, floor: [1.0, -2.2], seen_by: [id4]}
expected: {paper: 16, where: 16, distance: 14}
