"""The pumping-cycle results of the README, measured.

Usage: ``python benchmarks/pumping_study.py [--skip-fmu]``

1. ``scenarios/pumping_onshore.yaml``, ``pumping_wave_a.yaml`` and ``pumping_wave_b.yaml``
   in process: cycle metrics; ``pumping_wave_a`` also through the FMUs (AWEKite, AWEWinch,
   SparPlatform), side by side; the mooring load per phase offshore.
2. The quasi-steady cross-check of ``pumping_wave_a``.
3. ``scenarios/wave_b_L900_winch_compensation.yaml`` with compensation gain 0, 0.5 and 1
   (fixed length), and ``pumping_wave_b`` with its force-controlled reel-out (the default)
   against a speed-controlled reel-out (``winch.reel_out_control: speed``) with gain 0 and 1
   (the compensation acts on the speed reference: it has nothing to act on while the drum
   holds a force).

Minutes of run time (the FMU run is the longest); prints Markdown tables.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import yaml

from orchestrator.analysis.cycle import PHASES
from orchestrator.studies.pumping import (
    compensation_comparison,
    fmu_comparison,
    quasi_steady_comparison,
    run,
)

ROOT = Path(__file__).resolve().parents[1]
CYCLE_KEYS = (
    "n_cycles",
    "cycle_power_mean_kW",
    "reel_out_duration_s",
    "reel_in_duration_s",
    "reel_out_force_mean_kN",
    "reel_out_force_std_kN",
    "reel_in_force_mean_kN",
    "reel_out_wave_band_force_variance_kN2",
    "reel_out_platform_sway_std_m",
    "wall_time_s",
)
MOORING_KEYS = (
    "force_mean_kN",
    "mooring_force_horizontal_mean_kN",
    "mooring_force_horizontal_std_kN",
    "mooring_force_horizontal_max_kN",
    "mooring_force_z_std_kN",
)
FIXED_KEYS = (
    "tether_force_peaks_std_kN",
    "wave_band_force_variance_kN2",
    "tether_force_mean_kN",
    "tether_power_mean_kW",
    "platform_sway_std_m",
    "f_traj_hz",
    "n_figure_eights",
)


def load(name: str) -> dict:
    return yaml.safe_load((ROOT / "scenarios" / name).read_text(encoding="utf-8"))


def table(rows: dict[str, dict], keys: tuple[str, ...]) -> str:
    lines = ["| | " + " | ".join(keys) + " |", "|---" * (len(keys) + 1) + "|"]
    for label, m in rows.items():
        cells = []
        for k in keys:
            v = m.get(k)
            cells.append("-" if v is None else (f"{v:.4g}" if isinstance(v, float) else str(v)))
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--skip-fmu", action="store_true", help="no FMU run")
    args = parser.parse_args()

    rows = {}
    for name in ("pumping_onshore.yaml", "pumping_wave_a.yaml", "pumping_wave_b.yaml"):
        rows[name] = run(load(name))[0]
    if not args.skip_fmu:
        from orchestrator.interop.fmu_build import ensure_fmus

        with tempfile.TemporaryDirectory() as tmp:
            fmus = ensure_fmus(Path(tmp), names=["AWEKite", "AWEWinch", "SparPlatform"])
            both = fmu_comparison(load("pumping_wave_a.yaml"), fmus)
        rows["pumping_wave_a.yaml (FMUs)"] = both["fmu"]
    print("## Cycles\n\n" + table(rows, CYCLE_KEYS) + "\n")
    print("## Mooring load per phase\n")
    for name in ("pumping_wave_a.yaml", "pumping_wave_b.yaml"):
        per_phase = {
            phase: {k: rows[name].get(f"{phase}_{k}") for k in MOORING_KEYS}
            for phase in PHASES.values()
        }
        print(f"{name}\n\n" + table(per_phase, MOORING_KEYS) + "\n")

    qs = quasi_steady_comparison(load("pumping_wave_a.yaml"))
    print("## Quasi-steady cross-check (pumping_wave_a)\n")
    for k, v in qs.items():
        print(f"- {k}: {v:.4g}")
    print()

    fixed = compensation_comparison(
        load("wave_b_L900_winch_compensation.yaml"), gains=(0.0, 0.5, 1.0)
    )
    print("## Wave compensation, fixed length (wave B, L = 900 m)\n")
    print(table({f"gain {g:g}": m for g, m in fixed.items()}, FIXED_KEYS) + "\n")
    speed = load("pumping_wave_b.yaml")
    speed["winch"]["reel_out_control"] = "speed"
    rows = {"force-controlled reel-out (default)": rows["pumping_wave_b.yaml"]}
    for g, m in compensation_comparison(speed).items():
        rows[f"speed-controlled reel-out, gain {g:g}"] = m
    print("## Wave compensation, pumping (wave B)\n")
    print(table(rows, CYCLE_KEYS) + "\n")


if __name__ == "__main__":
    main()
