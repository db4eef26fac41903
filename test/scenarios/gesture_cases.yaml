# Simulated people who do each built-in gesture and people who do not (test/test_gestures.py).
# Each case: the evaluators (config/gestures/default.yaml form), a scenario (where_pkg.sim scenario
# keys; people h01, h02, ... in order, scripted first), and `due`: per person the times their
# gestures are due (a raise or wave: when it starts; a dwell: when they have stood still in
# the zone for the set time). Each due gesture must be reported once, within `within` s
# after it is due; nobody else, and nothing at other times, may be reported.
within: 1.0
cases:
  raise_hand:
    evaluators: {raise_hand: {}}
    scenario:
      layout: paper.yaml
      room: {x: [0.5, 4.5], y: [-2.5, 2.5]}
      people:
        walkers: 3
        scripted:
          - {at: [3.3, 0.0], heading: 180, height: 1.75,          # raises twice
             gestures: [{arm: right, t: [2.0, 4.0]}, {arm: right, t: [6.0, 7.5]}]}
          - {path: [[0.0, 1.0, -2.0], [4.0, 1.0, 2.0], [8.0, 1.0, -2.0]], height: 1.6,
             gestures: [{arm: left, t: [3.0, 5.0]}]}                # while walking
          - {at: [2.5, 1.8], heading: 180}                         # standing, arms down
          - {at: [2.5, -1.8], heading: 0,                          # waving is no raise
             gestures: [{arm: right, t: [1.0, 7.0], kind: wave}]}
      duration: 9.0
      seed: 3
    due: {h01: [2.0, 6.0], h02: [3.0]}
  wave:
    evaluators: {wave: {}}
    scenario:
      layout: paper.yaml
      room: {x: [0.5, 4.5], y: [-2.5, 2.5]}
      people:
        walkers: 3
        scripted:
          - {at: [3.3, 0.0], heading: 180, height: 1.75,
             gestures: [{arm: right, t: [2.0, 4.5], kind: wave}]}
          - {at: [2.0, 1.8], heading: 0, height: 1.6,
             gestures: [{arm: left, t: [5.0, 8.0], kind: wave}]}
          - {at: [2.5, -1.8], heading: 90,                         # a raise is no wave
             gestures: [{arm: right, t: [1.0, 7.0]}]}
          - {path: [[0.0, 1.0, -2.0], [4.0, 1.0, 2.0], [8.0, 1.0, -2.0]],
             gestures: [{arm: left, t: [2.0, 6.0]}]}                # walking, arm up
      duration: 9.0
      seed: 4
    due: {h01: [2.0], h02: [5.0]}
  dwell:
    evaluators:
      dwell: {zone: {polygon: [[2.0, -0.75], [3.0, -0.75], [3.0, 0.75], [2.0, 0.75]]},
              seconds: 3.0}
    scenario:
      layout: paper.yaml
      room: {x: [0.5, 4.5], y: [-2.5, 2.5]}
      people:
        scripted:
          # walks in, stands 4 s (due 3 s after stopping), leaves
          - path: [[0.0, 1.0, -2.0], [1.5, 2.5, 0.0], [5.5, 2.5, 0.0], [7.0, 4.0, 2.0]]
          # walks through the zone without stopping
          - path: [[0.0, 2.5, -2.3], [5.0, 2.5, 2.3]]
          # stands in the zone for 2 s only
          - path: [[0.0, 4.0, -1.0], [1.5, 2.7, -0.5], [3.5, 2.7, -0.5], [5.0, 4.0, -2.0]]
          # stands still outside the zone
          - {at: [1.2, 1.8]}
      duration: 9.0
    due: {h01: [4.5]}
  approach:
    evaluators: {approach: {target: id1}}
    scenario:
      layout: paper.yaml
      room: {x: [0.5, 4.5], y: [-2.5, 2.5]}
      people:
        scripted:
          # stands, walks towards id1 at (0, 1.5) from t = 2 s, stops 1.1 m before it
          - path: [[0.0, 4.0, 0.5], [2.0, 4.0, 0.5], [5.0, 1.1, 1.4]]
          # walks away from id1
          - path: [[0.0, 1.0, 1.0], [2.0, 1.0, 1.0], [5.0, 4.0, -1.0]]
          # crosses id1's view 3.5 m out (never heading within 45 degrees of id1)
          - path: [[0.0, 3.5, 2.3], [4.0, 3.5, -2.3]]
          # stands still
          - {at: [2.0, -1.5]}
      duration: 7.0
    due: {h01: [2.0]}
