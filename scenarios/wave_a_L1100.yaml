# Paper, section III: offshore, wave A (Hs 0.5 m, Tp 3.7 s, gamma 3.1), L = 1100 m, baseline
# planner; 100 figure-eights after the transient. The exit point is the paper's fixed P_OK.
name: wave_a_L1100
kind: coupled
description: kite FMU and platform FMU co-simulated, wave A
simulation:
  duration_s: null          # long enough for 100 figure-eights after the transient
  transient_s: 400.0
  figure_eights: 100
kite:
  tether_length_m: 1100.0
planner:
  name: baseline
platform:
  internal_step_s: 0.01     # divides every communication step of the coupling study
  exit_point_follows_rotation: false   # the paper keeps P_OK fixed
waves:
  significant_height_m: 0.5
  peak_period_s: 3.7
  gamma: 3.1
  seed: 1
coupling:
  scheme: gauss_seidel
  step_s: 0.05
  extrapolation_order: 0
  sequence: [platform, kite]
output:
  interval_s: 0.1
