# The whole pumping cycle offshore, wave B (Hs 2.0 m, Tp 7.5 s, gamma 3.1): kite, winch
# (ground station on the deck, with its pumping-cycle controller) and spar platform.
# Absolute wind 15 m/s, above rated: the reel-out holds the rated generator force
# 180 kN (winch.reel_out_control: force) and the reel speed follows the kite, 6.2 m/s
# on average, so the reel-out relative wind (absolute wind minus the reel-out speed) is
# 8.8 m/s, close to the traction-phase wind of the fixed-length study (8.5 m/s).
# Reel-out from 600 to 1300 m, reel-in at 10 m/s with the kite depowered; 900 s fly four
# complete cycles.
# Run: awe-cosim run scenarios/pumping_wave_b.yaml --out runs/pumping_wave_b
# (the same units as FMUs: fmu: AWEKite.fmu, AWEWinch.fmu, SparPlatform.fmu with these
# sections as parameters, see tests/test_pumping.py).
name: pumping_wave_b
kind: system
description: pumping cycle offshore, kite, winch and platform, wave B, absolute wind 15 m/s
simulation:
  duration_s: 900.0
kite:
  tether_length_m: 600.0        # = winch.min_length_m: the cycle starts at reel-out
  wind_speed_m_s: 15.0          # absolute wind; reel-out relative wind 15 - 6.2 = 8.8 m/s
planner:
  name: baseline
winch:
  min_length_m: 600.0
  max_length_m: 1300.0
  reel_out_control: force       # hold the rated generator force; the reel speed follows
  reel_out_force_n: 180000.0      # N
  reel_out_speed_m_s: 6.5       # start speed and in-out transition target (15 - 8.5 m/s)
  reel_in_speed_m_s: 10.0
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
           kite.kite.figure_eights, platform.platform.surge, platform.platform.sway,
           platform.platform.heave, platform.platform.pitch, platform.wave.elevation,
           platform.mooring.force.x, platform.mooring.force.y, platform.mooring.force.z]
