# The wave-A system (scenarios/examples/system_wave_a.yaml) with the mooring lines as a
# unit of their own: the four chains in MoorDyn (builtin: mooring, the `mooring` extra)
# instead of the platform's linear K_m, B_m, M_m. The platform sends its pose and
# velocity to the lines, the lines their force and moment about the c.o.g. back.
# Run: awe-cosim run scenarios/examples/system_moordyn_wave_a.yaml --out runs/system_moordyn
name: system_moordyn_wave_a
kind: system
description: kite, platform and MoorDyn mooring lines, wave A
simulation:
  duration_s: 600.0
kite:
  tether_length_m: 900.0
planner:
  name: baseline
platform:
  internal_step_s: 0.01
  exit_point_follows_rotation: false
waves:
  significant_height_m: 0.5
  peak_period_s: 3.7
  gamma: 3.1
  seed: 1
units:
  - {name: kite, builtin: kite}            # feedthrough: the force follows the exit point
  - {name: platform, builtin: platform}    # without K_m, B_m, M_m: a mooring unit is here
  - {name: lines, builtin: mooring}
connections:
  - {from: platform.exit_point.x, to: kite.exit_point.x, mode: start}
  - {from: platform.exit_point.y, to: kite.exit_point.y, mode: start}
  - {from: platform.exit_point.z, to: kite.exit_point.z, mode: start}
  - {from: platform.exit_point.vx, to: kite.exit_point.vx}
  - {from: platform.exit_point.vy, to: kite.exit_point.vy}
  - {from: platform.exit_point.vz, to: kite.exit_point.vz}
  - {from: kite.tether_force.x, to: platform.tether_force.x}
  - {from: kite.tether_force.y, to: platform.tether_force.y}
  - {from: kite.tether_force.z, to: platform.tether_force.z}
  # MoorDyn moves the fairleads linearly from the state at the step start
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
  sequence: [platform, lines, kite]
output:
  interval_s: 0.1
  record: [kite.tether_force.x, kite.tether_force.y, kite.tether_force.z,
           platform.platform.surge, platform.platform.sway, platform.platform.heave,
           platform.platform.pitch, lines.mooring.force.x, lines.mooring.tension.1,
           lines.mooring.tension.2, lines.mooring.tension.3, lines.mooring.tension.4]
