"""How closely the native FMUs in this master follow the in-process units over 600 s.

Run: ``python benchmarks/native_agreement.py [--duration 600]``. For wave A and wave B
(L = 900 m) and both planners: the largest difference of any recorded column (relative
to its largest magnitude) and of any summary metric (relative), the yaw columns aside
(zero by the hull's symmetry: rounding noise in both runs).
"""

from __future__ import annotations

import argparse
import logging
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ("wave_a_L900.yaml", "wave_b_L900.yaml")


def metrics(result, transient_s: float) -> dict[str, float]:
    from orchestrator.analysis import metrics as analysis
    from orchestrator.runs.coupled import platform_metrics

    cols = {c: result["data"][:, i] for i, c in enumerate(result["columns"])}
    t = cols["t_s"]
    out = analysis.tether_force_metrics(
        t,
        cols["tether_force_N"],
        cols["tether_force_y_N"],
        cols["phi_rad"],
        transient_s=transient_s,
    )
    window = analysis.steady_window(t, cols["phi_rad"], transient_s)
    out.update(platform_metrics(t, cols, window, out["tether_force_y_peak_kN"]))
    return {k: float(v) for k, v in out.items() if isinstance(v, float | int)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=600.0, help="simulated time [s]")
    args = ap.parse_args()
    logging.basicConfig(level=logging.WARNING)
    from orchestrator.interop.native_build import build_native_fmus
    from orchestrator.runs.coupled import simulate_coupled
    from orchestrator.scenario.model import load_scenario

    transient = min(200.0, args.duration / 3)
    for name in SCENARIOS:
        path = ROOT / "scenarios" / name
        with tempfile.TemporaryDirectory() as tmp:
            fmus = build_native_fmus(tmp, scenario=load_scenario(path))
            for planner in ("baseline", "frequency_targeting"):
                base = [f"planner.name={planner}", f"simulation.duration_s={args.duration}"]
                ref = simulate_coupled(load_scenario(path, [*base, "coupling.backend=inprocess"]))
                got = simulate_coupled(
                    load_scenario(path, [*base, "coupling.backend=fmu"]), fmu_paths=fmus
                )
                keep = [i for i, c in enumerate(ref["columns"]) if "yaw" not in c]
                r, g = ref["data"][:, keep], got["data"][:, keep]
                col = np.abs(g - r).max(axis=0) / np.maximum(np.abs(r).max(axis=0), 1e-300)
                mr, mg = metrics(ref, transient), metrics(got, transient)
                rel = {k: abs(mg[k] - v) / abs(v) for k, v in mr.items() if v and "yaw" not in k}
                worst = max(rel, key=rel.get)
                print(
                    f"{name} {planner}: columns {col.max():.2g} "
                    f"({ref['columns'][keep[int(col.argmax())]]}), metrics {rel[worst]:.2g} "
                    f"({worst}) over {len(mr)} metrics"
                )


if __name__ == "__main__":
    main()
