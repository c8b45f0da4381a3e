# The kite against a third-party platform FMU: Spar3DOF.fmu, a linear surge/sway/heave
# platform written in C (tests/thirdparty/spar3dof.c) whose variables have other names
# and units (forces in kN, positions in mm, velocities in mm/s). Build it next to this
# file first:  python tests/thirdparty/build.py scenarios/examples
# Each port of the builtin platform interface is mapped onto an FMU variable with the
# unit scale "value in the receiving unit = scale x value in the sending unit"; the
# scales are checked against the FMU's declared units before the run.
name: thirdparty_platform
kind: coupled
description: builtin kite, third-party 3-DOF platform FMU (kN, mm) through a port map
simulation:
  duration_s: 700.0
  transient_s: 300.0
  figure_eights: 8
kite:
  tether_length_m: 900.0
planner:
  name: baseline
coupling:
  scheme: gauss_seidel
  step_s: 0.05
  extrapolation_order: 0
  sequence: [platform, kite]
  backend: inprocess      # kite in process, platform FMU through fmpy (fmu: kite FMU too)
units:
  kite: {fmu: builtin}
  platform:
    fmu: Spar3DOF.fmu     # relative to this file
    ports:
      tether_force.x: {variable: F_x_kN, scale: 0.001}     # N -> kN
      tether_force.y: {variable: F_y_kN, scale: 0.001}
      tether_force.z: {variable: F_z_kN, scale: 0.001}
      exit_point.x: {variable: pos_x_mm, scale: 0.001}     # mm -> m
      exit_point.y: {variable: pos_y_mm, scale: 0.001}
      exit_point.z: {variable: pos_z_mm, scale: 0.001}
      exit_point.vx: {variable: vel_x_mm_s, scale: 0.001}  # mm/s -> m/s
      exit_point.vy: {variable: vel_y_mm_s, scale: 0.001}
      exit_point.vz: {variable: vel_z_mm_s, scale: 0.001}
      # recorded only (platform motion columns and statistics of summary.json)
      platform.surge: {variable: surge_mm, scale: 0.001}
      platform.sway: {variable: sway_mm, scale: 0.001}
      platform.heave: {variable: heave_mm, scale: 0.001}
    parameters:
      fail_at_time: -1.0  # >= 0: the FMU fails at that time (tests the failure path)
output:
  interval_s: 0.1
