# Onshore reference (paper, section III): L = 900 m, baseline planner, exit point fixed.
# Any other length is one flag away: --set kite.tether_length_m=1100
name: onshore_L900
kind: onshore
description: kite unit alone, exit point fixed at P_OK, 100 figure-eights after the transient
simulation:
  duration_s: null        # run until 100 figure-eights follow the transient
  transient_s: 400.0
  figure_eights: 100
kite:
  tether_length_m: 900.0
planner:
  name: baseline
output:
  interval_s: 0.1
