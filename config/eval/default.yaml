# The default where_eval suite (where_eval run): every layout family with the crowd of
# paper_crowd.yaml, at the scenarios' rough calibration and at a calibration off by exactly
# 10 cm and 2 degrees, then one parameter swept at a time. See docs/results.md.
description: >
  Five layout families (the paper's PSN, a row of three parallel sensors, six tilted wall
  sensors in a ring, a corridor, random wall layouts drawn from the seed) and the paper's
  border pair, 8 walkers 0.45 m apart, 5 % misses. Calibration sweeps use the `fixed` error
  model: every sensor off by exactly that much, in a random direction.
methods: [where, paper, distance]
seeds: [1, 2]
duration: 15
gate: 0.5
scenarios:
  paper: paper_crowd.yaml
  row3: row3_crowd.yaml
  ring6: ring6_crowd.yaml
  corridor: corridor_crowd.yaml
  random: random_crowd.yaml
  border: paper_border.yaml
  paper_10cm_2deg:
    scenario: paper_crowd.yaml
    set: {calibration_error: {translation: 0.10, rotation: 2.0, model: fixed}}
  row3_10cm_2deg:
    scenario: row3_crowd.yaml
    set: {calibration_error: {translation: 0.10, rotation: 2.0, model: fixed}}
  ring6_10cm_2deg:
    scenario: ring6_crowd.yaml
    set: {calibration_error: {translation: 0.10, rotation: 2.0, model: fixed}}
  corridor_10cm_2deg:
    scenario: corridor_crowd.yaml
    set: {calibration_error: {translation: 0.10, rotation: 2.0, model: fixed}}
  random_10cm_2deg:
    scenario: random_crowd.yaml
    set: {calibration_error: {translation: 0.10, rotation: 2.0, model: fixed}}
sweeps:
  - name: translation
    key: calibration_error.translation
    label: calibration translation error (m)
    set: {calibration_error: {model: fixed, rotation: 0.0}}
    values: [0.0, 0.1, 0.2, 0.3]
    scenarios: [paper, row3, ring6, corridor, random]
  - name: yaw
    key: calibration_error.rotation
    label: calibration yaw error (deg)
    set: {calibration_error: {model: fixed, translation: 0.0}}
    values: [0.0, 2.0, 5.0]
    scenarios: [paper, row3, ring6, corridor, random]
  - name: crowd
    key: people
    label: people in the room
    values: [1, 5, 10, 15, 20]
    scenarios: [paper]
  - name: spacing
    key: min_spacing
    label: least spacing between people (m)
    values: [0.3, 0.45, 0.6, 0.9]
    scenarios: [paper]
  - name: noise
    key: lateral_noise
    label: detector position noise, sigma (m)
    values: [0.01, 0.03, 0.06, 0.1]
    scenarios: [paper]
  - name: misses
    key: miss_rate
    label: miss rate per person and frame
    values: [0.0, 0.1, 0.2, 0.3]
    scenarios: [paper]
  - name: skew
    key: clock_skew
    label: clock skew of every second unit (s)
    description: >
      Every second unit's clock runs ahead by this much: its frames are that much older than
      their stamps, so the fusion pairs its view of then with the others' view of now. Whole
      frames at 30 Hz (33 ms steps).
    values: [0.0, 0.033, 0.067, 0.1, 0.2]
    scenarios: [paper, ring6]
