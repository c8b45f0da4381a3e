"""Convergence of the MoorDyn mooring unit in segments per line and internal step.

Run: ``python benchmarks/moordyn_convergence.py [--segments 4 8 16 32]`` (the ``mooring``
extra). For each discretisation: the still-water vertical load of the lines, the surge
stiffness at +-0.25 m (central difference of static solves), the fairlead tension at
rest, the static offset under a 200 kN horizontal pull at the exit point (with the
database's linear hydrostatics), the surge free-decay period of the platform (mass plus
added mass) from 0.5 m, and the speed of the decay run (simulated over wall-clock
seconds, coupling step 0.05 s). The internal step is the smaller of 5 ms and half the
axial wave-crossing time of a segment, unless ``--dt`` is given.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np


def main() -> None:
    from platform_unit.database import load_database
    from platform_unit.frf import interpolated_coefficients
    from platform_unit.moordyn_mooring import (
        MoorDynSettings,
        MooringDesign,
        segment_crossing_time,
        static_force,
        static_offset,
        surge_free_decay,
        upward_crossings,
    )

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--segments", type=int, nargs="+", default=[4, 8, 16, 32])
    ap.add_argument("--dt", type=float, nargs="+", default=None, help="internal steps [s]")
    ap.add_argument("--no-offset", action="store_true", help="skip the static offset")
    args = ap.parse_args()

    db = load_database()
    design = MooringDesign.from_database(db)
    k, m = db.mooring_stiffness[0, 0], db.mass_matrix[0, 0]
    w = math.sqrt(k / m)
    for _ in range(30):
        a = interpolated_coefficients(db, np.array([w]))[0][0, 0, 0]
        w = math.sqrt(k / (m + a))
    mass, t_lin = m + a, 2 * math.pi / w
    exit_point = np.asarray(db.settings["exit_point_m"], dtype=float)
    print(f"linear model: K_m[0,0] = {k:.1f} N/m, period {t_lin:.3f} s (mass {mass:.0f} kg)")
    print(
        "segments  dt [ms]  F_z [kN]  k_11 [kN/m]  T_1(+0.5 m) [kN]  offset [m]  pitch [deg]"
        "  period [s]  speed [x real time]"
    )
    for n in args.segments:
        for dt in args.dt or [min(0.005, 0.5 * segment_crossing_time(design, n))]:
            s = MoorDynSettings(segments=n, dt_s=dt)
            f0 = static_force(design, np.zeros(6), s)
            fp = static_force(design, np.array([0.25, 0, 0, 0, 0, 0]), s)
            fm = static_force(design, np.array([-0.25, 0, 0, 0, 0, 0]), s)
            k11 = -(fp[0] - fm[0]) / 0.5
            if args.no_offset:
                q = np.full(6, np.nan)
            else:
                q = static_offset(
                    lambda q, s=s, f0=f0: static_force(design, q, s) - f0,
                    db.hydrostatic_stiffness,
                    db.mooring_stiffness,
                    np.array([200e3, 0.0, 0.0]),
                    exit_point,
                    tol_m=1e-3,
                )
            t0 = time.perf_counter()
            t, x, tensions = surge_free_decay(design, mass, 0.5, 4.5 * t_lin, settings=s)
            wall = time.perf_counter() - t0
            period = float(np.diff(upward_crossings(t, x)).mean())
            print(
                f"{n:8d}  {dt * 1e3:7.3f}  {-f0[2] / 1e3:8.2f}  {k11 / 1e3:11.3f}"
                f"  {tensions[0, 0] / 1e3:11.2f}  {q[0]:10.3f}  {math.degrees(q[4]):11.3f}"
                f"  {period:10.3f}  {t[-1] / wall:19.0f}",
                flush=True,
            )


if __name__ == "__main__":
    main()
