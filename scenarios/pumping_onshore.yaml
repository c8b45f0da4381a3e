# The whole pumping cycle onshore: the kite and the winch (ground station) with its
# pumping-cycle controller, the exit point fixed on the ground station.
# Absolute wind 15 m/s, above rated: the reel-out holds the rated generator force
# 180 kN (winch.reel_out_control: force) and the reel speed follows the kite, 6.2 m/s
# on average, so the reel-out relative wind (absolute wind minus the reel-out speed) is
# 8.8 m/s, close to the traction-phase wind of the fixed-length study (8.5 m/s).
# Reel-out from 600 to 1300 m, reel-in at 10 m/s with the kite depowered; 900 s fly four
# complete cycles.
# Run: awe-cosim run scenarios/pumping_onshore.yaml --out runs/pumping_onshore
name: pumping_onshore
kind: system
description: pumping cycle onshore, kite and winch, absolute wind 15 m/s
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
units:
  - {name: winch, builtin: winch}
  - {name: kite, builtin: kite}
connections:
  - {from: kite.tether_force.magnitude, to: winch.tether_force.magnitude}
  - {from: kite.tether_force.x, to: winch.tether_force.x}
  - {from: kite.tether_force.y, to: winch.tether_force.y}
  - {from: kite.tether_force.z, to: winch.tether_force.z}
  - {from: winch.winch.reel_speed, to: kite.tether.reel_speed}
  - {from: winch.winch.depower, to: kite.control.depower}
coupling:
  scheme: gauss_seidel
  step_s: 0.05
  extrapolation_order: 0
  sequence: [winch, kite]
output:
  interval_s: 0.1
  record: [winch.winch.tether_length, winch.winch.reel_speed, winch.winch.phase,
           winch.winch.cycles, winch.winch.tether_power, winch.winch.depower,
           kite.tether_force.magnitude, kite.kite.theta, kite.kite.phi, kite.kite.speed,
           kite.kite.figure_eights]
