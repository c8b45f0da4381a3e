# The pumping cycle offshore, wave A (scenarios/pumping_wave_a.yaml), with the mooring
# lines as a unit of their own: the four chains in MoorDyn (builtin: mooring, the
# `mooring` extra, docs/platform.md) instead of the platform's linear K_m, B_m, M_m.
# Run: awe-cosim run scenarios/examples/pumping_moordyn_wave_a.yaml --out runs/pumping_moordyn
name: pumping_moordyn_wave_a
kind: system
description: pumping cycle offshore, kite, winch, platform and MoorDyn mooring lines, wave A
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
  significant_height_m: 0.5
  peak_period_s: 3.7
  gamma: 3.1
  seed: 1
units:
  - {name: platform, builtin: platform}
  - {name: winch, builtin: winch}
  - {name: kite, builtin: kite}
  - {name: lines, builtin: mooring}    # the platform leaves out K_m, B_m, M_m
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
  # the lines: pose and velocity at the step start in, their load on the platform out
  - {from: platform.platform.surge, to: lines.platform.surge, mode: start}
  - {from: platform.platform.sway, to: lines.platform.sway, mode: start}
  - {from: platform.platform.heave, to: lines.platform.heave, mode: start}
  - {from: platform.platform.roll, to: lines.platform.roll, mode: start}
  - {from: platform.platform.pitch, to: lines.platform.pitch, mode: start}
  - {from: platform.platform.yaw, to: lines.platform.yaw, mode: start}
  - {from: platform.platform.surge_rate, to: lines.platform.surge_rate, mode: start}
  - {from: platform.platform.sway_rate, to: lines.platform.sway_rate, mode: start}
  - {from: platform.platform.heave_rate, to: lines.platform.heave_rate, mode: start}
  - {from: platform.platform.roll_rate, to: lines.platform.roll_rate, mode: start}
  - {from: platform.platform.pitch_rate, to: lines.platform.pitch_rate, mode: start}
  - {from: platform.platform.yaw_rate, to: lines.platform.yaw_rate, mode: start}
  - {from: lines.mooring.force.x, to: platform.mooring_load.surge}
  - {from: lines.mooring.force.y, to: platform.mooring_load.sway}
  - {from: lines.mooring.force.z, to: platform.mooring_load.heave}
  - {from: lines.mooring.moment.x, to: platform.mooring_load.roll}
  - {from: lines.mooring.moment.y, to: platform.mooring_load.pitch}
  - {from: lines.mooring.moment.z, to: platform.mooring_load.yaw}
coupling:
  scheme: gauss_seidel
  step_s: 0.05
  extrapolation_order: 0
  sequence: [platform, lines, winch, kite]
output:
  interval_s: 0.1
  record: [winch.winch.tether_length, winch.winch.reel_speed, winch.winch.phase,
           winch.winch.cycles, winch.winch.tether_power, winch.winch.depower,
           kite.tether_force.magnitude, kite.tether_force.x, kite.tether_force.y,
           kite.tether_force.z, kite.kite.theta, kite.kite.phi, kite.kite.speed,
           kite.kite.figure_eights, platform.platform.surge, platform.platform.sway,
           platform.platform.heave, platform.platform.pitch, platform.wave.elevation,
           lines.mooring.force.x, lines.mooring.force.y, lines.mooring.force.z,
           lines.mooring.tension.1, lines.mooring.tension.2, lines.mooring.tension.3,
           lines.mooring.tension.4]
