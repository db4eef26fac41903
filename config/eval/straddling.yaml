# Pairs straddling a view border (where_eval run straddling --jobs 2): the
# shift suite's straddling cases over six seeds, for the issue's >= 98 % on the one case
# the paper's angle rule exists for. `declare: false` as in the shift suite (where runs on
# its defaults; where_oracle is told the true error model). Under a minute on this
# project's 2-core machine with --jobs 2 (41 s).
description: >
  Two pairs of people 0.3-0.5 m apart walking side by side along a unit's view border (one
  inside, one just outside; paper Fig. 7), among walkers min_spacing apart, in three
  layouts: the paper's four Kinects (4 walkers), six tilted wall sensors (4 walkers) and a
  plaza of six cameras (20 walkers). 10 s at 30 Hz per run.
methods: [where, where_oracle, paper, distance]
seeds: [1, 2, 3, 4, 5, 6]
gate: 0.5
set: {declare: false, duration: 10}
scenarios:
  paper_straddling:
    scenario: paper_crowd.yaml
    set: {people: {walkers: 4, straddling: {pairs: 2, spacing: [0.3, 0.5]}}}
  ring6_straddling:
    scenario: ring6_crowd.yaml
    set: {people: {walkers: 4, straddling: {pairs: 2, spacing: [0.3, 0.5]}}}
  plaza_straddling:
    scenario: plaza_crowd.yaml
    set: {people: {walkers: 20, straddling: {pairs: 2, spacing: [0.3, 0.5]}}}
