# The onshore kite over the tether lengths of the study, with both planners.
# Run: awe-cosim sweep scenarios/sweeps/onshore_lengths.yaml --out runs/onshore_lengths
# 16 cases of 100 figure-eights; a few minutes each on one core.
name: onshore_lengths
description: onshore tether force and f_traj against the tether length, both planners
base: ../onshore_L900.yaml
grid:
  kite.tether_length_m: [600, 700, 800, 900, 1000, 1100, 1200, 1300]
  planner.name: [baseline, frequency_targeting]
