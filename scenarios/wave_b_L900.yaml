# Paper, section III: offshore, wave B (Hs 2.0 m, Tp 7.5 s, gamma 3.1), L = 900 m, baseline
# planner; 100 figure-eights after the transient. The exit point is the paper's fixed P_OK.
name: wave_b_L900
kind: coupled
description: kite FMU and platform FMU co-simulated, wave B
simulation:
  duration_s: null          # long enough for 100 figure-eights after the transient
  transient_s: 400.0
  figure_eights: 100
kite:
  tether_length_m: 900.0
planner:
  name: baseline
platform:
  internal_step_s: 0.01     # divides every communication step of the coupling study
  exit_point_follows_rotation: false   # the paper keeps P_OK fixed
waves:
  significant_height_m: 2.0
  peak_period_s: 7.5
  gamma: 3.1
  seed: 1
coupling:
  scheme: gauss_seidel
  step_s: 0.05
  extrapolation_order: 0
  sequence: [platform, kite]
output:
  interval_s: 0.1
