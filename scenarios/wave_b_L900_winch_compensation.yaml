# Fixed-length wave B case (scenarios/wave_b_L900.yaml: Hs 2.0 m, Tp 7.5 s, L = 900 m,
# relative wind 8.5 m/s, baseline planner) with the winch on the deck holding the length
# (winch.pumping: false) and its wave-compensating option on: the reel speed reference is
# minus the exit point's velocity along the tether, so the drum pays out what the
# platform's motion would stretch. winch.compensation_gain: 0 is the same system without it.
# The summary adds the fixed-length metrics (tether_force_peaks_std_kN ...) over the first
# 100 figure-eights after 400 s, the window of wave_b_L900.yaml.
# Run: awe-cosim run scenarios/wave_b_L900_winch_compensation.yaml --out runs/wave_b_comp
name: wave_b_L900_winch_compensation
kind: system
description: wave B, L = 900 m, winch holding the length with wave compensation
simulation:
  duration_s: 4980.7   # = the run length wave_b_L900.yaml estimates: the same wave record
kite:
  tether_length_m: 900.0
planner:
  name: baseline
winch:
  pumping: false
  initial_length_m: 900.0
  compensation_gain: 1.0
platform:
  internal_step_s: 0.01
  exit_point_follows_rotation: false   # the paper keeps P_OK fixed
waves:
  significant_height_m: 2.0
  peak_period_s: 7.5
  gamma: 3.1
  seed: 1
units:
  - {name: platform, builtin: platform}
  - {name: winch, builtin: winch}
  - {name: kite, builtin: kite}
connections:
  # the kite integrates its exit point over a step: position at the step start
  - {from: platform.exit_point.x, to: kite.exit_point.x, mode: start}
  - {from: platform.exit_point.y, to: kite.exit_point.y, mode: start}
  - {from: platform.exit_point.z, to: kite.exit_point.z, mode: start}
  - {from: platform.exit_point.vx, to: kite.exit_point.vx}
  - {from: platform.exit_point.vy, to: kite.exit_point.vy}
  - {from: platform.exit_point.vz, to: kite.exit_point.vz}
  - {from: kite.tether_force.x, to: platform.tether_force.x}
  - {from: kite.tether_force.y, to: platform.tether_force.y}
  - {from: kite.tether_force.z, to: platform.tether_force.z}
  - {from: kite.tether_force.magnitude, to: winch.tether_force.magnitude}
  - {from: kite.tether_force.x, to: winch.tether_force.x}
  - {from: kite.tether_force.y, to: winch.tether_force.y}
  - {from: kite.tether_force.z, to: winch.tether_force.z}
  - {from: platform.exit_point.vx, to: winch.exit_point.vx}
  - {from: platform.exit_point.vy, to: winch.exit_point.vy}
  - {from: platform.exit_point.vz, to: winch.exit_point.vz}
  - {from: winch.winch.reel_speed, to: kite.tether.reel_speed}
  - {from: winch.winch.depower, to: kite.control.depower}
coupling:
  scheme: gauss_seidel
  step_s: 0.05
  extrapolation_order: 0
  sequence: [platform, winch, kite]
output:
  interval_s: 0.1
  record: [winch.winch.tether_length, winch.winch.reel_speed, winch.winch.phase,
           winch.winch.cycles, winch.winch.tether_power, winch.winch.depower,
           kite.tether_force.magnitude, kite.tether_force.x, kite.tether_force.y,
           kite.tether_force.z, kite.kite.theta, kite.kite.phi, kite.kite.speed,
           kite.kite.figure_eights, winch.winch.reel_speed_ref, platform.platform.surge, platform.platform.sway,
           platform.platform.heave, platform.platform.pitch, platform.wave.elevation,
           platform.mooring.force.x, platform.mooring.force.y, platform.mooring.force.z]
