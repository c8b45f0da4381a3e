# The coupled kite and platform in wave A over the tether lengths: sway amplification eta
# against L (it grows as f_traj approaches the sway resonance).
# Run: awe-cosim sweep scenarios/sweeps/wave_a_lengths.yaml --out runs/wave_a_lengths \
#        --columns f_traj_hz,tether_force_mean_kN,sway_peak_m,eta_m_per_kN
name: wave_a_lengths
description: coupled runs in wave A, baseline planner, 600-1300 m
base: ../wave_a_L900.yaml
set:
  coupling.backend: inprocess   # the FMU backend gives the same results, slower
grid:
  kite.tether_length_m: [600, 700, 800, 900, 1000, 1100, 1200, 1300]
