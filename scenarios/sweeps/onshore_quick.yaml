# A sweep that finishes in seconds: three tether lengths, three figure-eights each, plus
# one explicit case. A template for your own sweeps.
# Run: awe-cosim sweep scenarios/sweeps/onshore_quick.yaml --out runs/onshore_quick
name: onshore_quick
description: short onshore runs over the tether length (a quick check of a setup)
base: ../onshore_L600.yaml
set:
  simulation.figure_eights: 3
  simulation.transient_s: 60.0
grid:
  kite.tether_length_m: [600, 800, 1000]
cases:
  - {kite.tether_length_m: 800, planner.name: frequency_targeting}
