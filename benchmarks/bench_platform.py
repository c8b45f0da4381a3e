"""Real-time factor of the platform unit alone: 4000 s in wave A at the default internal step.

Usage: ``python benchmarks/bench_platform.py [--duration 4000] [--step H]``. The model is
built (database load, radiation fit, wave record) outside the timed loop; the loop is what
a co-simulation master does: one ``step(h, tether_force)`` per macro step with the force
held over the step. Target: at least 5000x.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from platform_unit.cummins import CumminsModel
from platform_unit.parameters import PlatformParameters, WaveParameters


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=4000.0, help="simulated time [s]")
    ap.add_argument(
        "--step", type=float, default=None, help="caller step h [s] (default: the internal step)"
    )
    ap.add_argument("--repeat", type=int, default=3, help="best of N runs")
    args = ap.parse_args()

    params = PlatformParameters()
    waves = WaveParameters(significant_height_m=0.5, peak_period_s=3.7, gamma=3.1, seed=1)
    t0 = time.perf_counter()
    model = CumminsModel(params, waves)
    setup = time.perf_counter() - t0
    h = args.step or params.internal_step_s
    n = round(args.duration / h)
    force = np.array([197e3, 0.0, 114e3])
    best = np.inf
    for _ in range(args.repeat):
        model.reset()
        step = model.step
        t0 = time.perf_counter()
        for _k in range(n):
            out = step(h, force)
        best = min(best, time.perf_counter() - t0)
    print(
        f"platform unit, wave A, {args.duration:g} s, internal step {params.internal_step_s} s, "
        f"caller step {h} s, {model.n_states} states"
    )
    print(f"set-up {setup:.2f} s (not timed); stepping {best:.3f} s (best of {args.repeat})")
    print(f"real-time factor: {args.duration / best:.0f}x  (target >= 5000x)")
    print(f"final surge {out.nu[0]:.4f} m, heave {out.nu[2]:.4f} m")


if __name__ == "__main__":
    main()
