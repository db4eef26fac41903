# Domain shift (make eval-shift = where_eval run shift): the fusion methods on data whose
# errors are not the ones they assume. Every case says `declare: false`, so the layouts
# state nothing about what the units measure and `where` runs on its own defaults;
# `where_oracle` is `where` told the scenario's true error model (evaluation/oracle.py).
# About 5 minutes on this project's 2-core machine when quiet, 9 under load.
description: >
  Three layouts: the paper's four Kinects (paper_crowd: 8 walkers, min_spacing 0.45 m),
  six tilted wall sensors (ring6_crowd: 8 walkers, 0.45 m) and a plaza of six cameras
  (plaza_crowd: 24 walkers, 0.6 m; foot points back-projected from 2 px noisy boxes, error
  growing with range). Sweeps of an isotropic floor-plane position noise (lateral noise
  off), of a near-surface offset in metres (surface_bias off), of outlier jumps, of misses
  and of spurious detections; independent snapshots (everyone placed afresh each frame, no
  unit names kept: 60 frames 10 s apart), also with position noise; streams of 2 frames a
  second (Wildtrack's rate), also with position noise; pairs 0.3-0.5 m apart straddling a
  unit's view border (the other people min_spacing apart). 10 s at 30 Hz per run.
methods: [where, where_oracle, paper, distance]
seeds: [1, 2]
gate: 0.5
set: {declare: false, duration: 10}
scenarios:
  paper: paper_crowd.yaml
  ring6: ring6_crowd.yaml
  plaza: plaza_crowd.yaml
  paper_snapshot:
    scenario: paper_crowd.yaml
    set: {snapshot: true, rate: 0.1, duration: 600}
  ring6_snapshot:
    scenario: ring6_crowd.yaml
    set: {snapshot: true, rate: 0.1, duration: 600}
  plaza_snapshot:
    scenario: plaza_crowd.yaml
    set: {snapshot: true, rate: 0.1, duration: 600}
  paper_2hz:
    scenario: paper_crowd.yaml
    set: {rate: 2.0, duration: 150}
  plaza_2hz:
    scenario: plaza_crowd.yaml
    set: {rate: 2.0, duration: 150}
  paper_straddling:
    scenario: paper_crowd.yaml
    set: {people: {walkers: 4, straddling: {pairs: 2, spacing: [0.3, 0.5]}}}
  ring6_straddling:
    scenario: ring6_crowd.yaml
    set: {people: {walkers: 4, straddling: {pairs: 2, spacing: [0.3, 0.5]}}}
  plaza_straddling:
    scenario: plaza_crowd.yaml
    set: {people: {walkers: 20, straddling: {pairs: 2, spacing: [0.3, 0.5]}}}
sweeps:
  - name: position_noise
    key: position_noise
    label: floor-plane position noise, sigma (m)
    description: >
      Every report moved by an isotropic Gaussian on the floor plane, on top of the
      depth noise (the lateral noise is off) or the cameras' pixel noise.
    set: {lateral_noise: 0.0}
    values: [0.02, 0.05, 0.1, 0.2, 0.3]
    scenarios: [paper, ring6, plaza]
  - name: snapshot_noise
    key: position_noise
    label: floor-plane position noise in independent snapshots, sigma (m)
    description: >
      The same noise on the snapshots (60 frames 10 s apart, no unit names kept): the
      error model has no tracks to learn from, only the pairs of each frame.
    set: {lateral_noise: 0.0}
    values: [0.1, 0.2]
    scenarios: [paper_snapshot, ring6_snapshot, plaza_snapshot]
  - name: low_rate_noise
    key: position_noise
    label: floor-plane position noise at 2 Hz, sigma (m)
    description: >
      The same noise on streams of 2 frames a second (Wildtrack's and MultiviewX's
      annotation rate; 300 frames, names kept): people move 0.5-0.7 m between frames.
    set: {lateral_noise: 0.0}
    values: [0.1, 0.2]
    scenarios: [paper_2hz, plaza_2hz]
  - name: surface_offset
    key: surface_offset
    label: near-surface offset along the ray (m)
    description: >
      Every depth report this far towards the sensor from the body centre (surface_bias
      off, so 0 is a centre-reporting detector). Cameras report foot points: not swept.
    set: {surface_bias: 0.0}
    values: [0.0, 0.1, 0.2]
    scenarios: [paper, ring6]
  - name: outliers
    key: outlier_rate
    label: share of reports that jump (0.5 m sigma)
    set: {outlier_noise: 0.5}
    values: [0.02, 0.05, 0.1]
    scenarios: [paper, ring6, plaza]
  - name: misses
    key: miss_rate
    label: miss rate per person and frame
    values: [0.1, 0.2, 0.3]
    scenarios: [paper, ring6, plaza]
  - name: spurious
    key: false_positive_rate
    label: spurious detections per unit and frame
    values: [0.1, 0.3]
    scenarios: [paper, ring6, plaza]
