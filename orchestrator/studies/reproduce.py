"""The paper's study (docs/model.md, scenarios of the paper), end to end: ``awe-cosim reproduce``.

Cases: for every tether length, onshore, offshore wave A and wave B with the baseline
planner, and wave A and wave B with the frequency-targeting planner (f* = 0.0305 Hz).
They run as one cached sweep (:mod:`orchestrator.studies.sweep`), then the tables, figures and
``report.md`` are made from the recorded results only.

Coupled cases use the in-process units with Gauss-Seidel (platform first, zero-order
hold) at H = 0.05 s by default: the same physics and master as the FMUs, without the FMI
round trips (``--backend fmu`` runs them through the FMUs).
"""

from __future__ import annotations

import csv
import json
import logging
import platform as _platform
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from orchestrator import __version__
from orchestrator.analysis import plots
from orchestrator.analysis.metrics import spectrum
from orchestrator.analysis.results import atomic_path, completed, read_timeseries, write_text
from orchestrator.master.schemes import gauss_seidel
from orchestrator.scenario.model import Scenario, scenario_from_data
from orchestrator.studies.sweep import Case, case_key, run_cases

log = logging.getLogger(__name__)

FULL_LENGTHS = (600, 700, 800, 900, 1000, 1100, 1200, 1300)
QUICK_LENGTHS = (600, 700, 900, 1100)
WAVES = {
    "wave_a": {"significant_height_m": 0.5, "peak_period_s": 3.7, "gamma": 3.1},
    "wave_b": {"significant_height_m": 2.0, "peak_period_s": 7.5, "gamma": 3.1},
}
#: Cases whose time series are kept for the figures: (scenario, planner, L).
FIGURE_CASES = {
    ("onshore", "baseline", 900),
    ("wave_a", "baseline", 900),
    ("wave_b", "baseline", 900),
    ("wave_a", "baseline", 1100),
    ("wave_a", "frequency_targeting", 1100),
    ("wave_b", "baseline", 1100),
    ("wave_b", "frequency_targeting", 1100),
}


def study_cases(
    *,
    quick: bool,
    backend: str = "inprocess",
    step_s: float = 0.05,
    lengths: tuple[int, ...] | None = None,
    viscous_drag: bool = True,
) -> list[tuple[tuple[str, str, int], Case]]:
    """The study's cases: ((scenario, planner, L), Case); ``viscous_drag`` false runs the
    platform as the linear potential-flow model (``platform.viscous_drag``)."""
    lengths = lengths or (QUICK_LENGTHS if quick else FULL_LENGTHS)
    cycles, transient = (15, 300.0) if quick else (100, 400.0)
    out = []
    for L in lengths:
        for scen, planner in (
            ("onshore", "baseline"),
            ("wave_a", "baseline"),
            ("wave_b", "baseline"),
            ("wave_a", "frequency_targeting"),
            ("wave_b", "frequency_targeting"),
        ):
            tag = (scen, planner, L)
            data: dict[str, Any] = {
                "name": f"{scen}_{planner}_L{L}",
                "kind": "onshore" if scen == "onshore" else "coupled",
                "simulation": {
                    "duration_s": None,
                    "transient_s": transient,
                    "figure_eights": cycles,
                },
                "kite": {"tether_length_m": float(L)},
                "planner": {"name": planner},
                "output": {"plots": False, "timeseries": "npz" if tag in FIGURE_CASES else "none"},
            }
            if scen != "onshore":
                data["waves"] = {**WAVES[scen], "seed": 1}
                data["platform"] = {
                    "internal_step_s": 0.01,
                    "exit_point_follows_rotation": False,
                    "viscous_drag": viscous_drag,
                }
                data["coupling"] = {
                    "scheme": gauss_seidel.NAME,
                    "step_s": step_s,
                    "extrapolation_order": 0,
                    "backend": backend,
                }
            sc: Scenario = scenario_from_data(data, "reproduce")
            out.append(
                (
                    tag,
                    Case(
                        {"scenario": scen, "planner": planner, "tether_length_m": L},
                        sc,
                        case_key(sc),
                    ),
                )
            )
    return out


def _write_csv(path: Path, rows: list[dict[str, Any]], cols: list[str]) -> None:
    with atomic_path(path) as tmp, open(tmp, "w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=cols, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})


def _md(rows: list[dict[str, Any]], cols: list[str]) -> str:
    def f(v: Any) -> str:
        return f"{v:.4g}" if isinstance(v, float) else str(v)

    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    lines += ["| " + " | ".join(f(r.get(c, "")) for c in cols) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def reproduce(
    out: Path,
    *,
    quick: bool,
    workers: int = 2,
    scheduler: str | None = None,
    backend: str = "inprocess",
    progress: Any = None,
    viscous_drag: bool = True,
) -> dict[str, Any]:
    """Run the study into ``out``; return what the report says (tables, paths)."""
    t0 = time.perf_counter()
    tagged = study_cases(quick=quick, backend=backend, viscous_drag=viscous_drag)
    cases = [c for _, c in tagged]
    summaries = run_cases(cases, out, workers=workers, scheduler=scheduler, on_done=progress)
    by_tag = {tag: s for (tag, _), s in zip(tagged, summaries, strict=True)}
    case_dir = {tag: out / "cases" / c.key for tag, c in tagged}
    failed = {
        f"{t[0]} {t[1]} L={t[2]}": s.get("error")
        for t, s in by_tag.items()
        if not completed(s) and s.get("status") != "interrupted"
    }
    interrupted = {
        f"{t[0]} {t[1]} L={t[2]}": s.get("error")
        for t, s in by_tag.items()
        if s.get("status") == "interrupted"
    }
    lengths = sorted({t[2] for t in by_tag})

    stats_cols = [
        "scenario",
        "tether_length_m",
        "tether_force_mean_kN",
        "tether_force_peaks_mean_kN",
        "tether_force_delta_kN",
        "tether_force_peaks_std_kN",
    ]
    stats = []
    for scen in ("onshore", "wave_a", "wave_b"):
        for L in lengths:
            s = by_tag[(scen, "baseline", L)]
            if not completed(s):
                continue
            stats.append(
                {
                    "scenario": scen,
                    "tether_length_m": L,
                    "tether_force_mean_kN": s["tether_force_mean_kN"],
                    "tether_force_peaks_mean_kN": s["tether_force_peaks_mean_kN"],
                    "tether_force_delta_kN": s["tether_force_delta_kN"],
                    "tether_force_peaks_std_kN": s["tether_force_peaks_std_kN"],
                }
            )
    _write_csv(out / "tether_force_stats.csv", stats, stats_cols)

    eta_cols = [
        "tether_length_m",
        "f_traj_hz",
        "tether_force_y_peak_kN",
        "sway_peak_m",
        "eta_m_per_kN",
    ]
    eta: dict[str, list[dict[str, Any]]] = {}
    for planner in ("baseline", "frequency_targeting"):
        for wave in ("wave_a", "wave_b"):
            rows = []
            for L in lengths:
                s = by_tag[(wave, planner, L)]
                if not completed(s):
                    continue
                rows.append(
                    {
                        "tether_length_m": L,
                        "f_traj_hz": s["f_traj_hz"],
                        "tether_force_y_peak_kN": s["tether_force_y_peak_kN"],
                        "sway_peak_m": s["sway_peak_m"],
                        "eta_m_per_kN": s["eta_m_per_kN"],
                    }
                )
            eta[f"{wave}_{planner}"] = rows
    _write_csv(out / "eta_baseline.csv", eta["wave_a_baseline"], eta_cols)
    _write_csv(out / "eta_frequency_targeting.csv", eta["wave_a_frequency_targeting"], eta_cols)
    _write_csv(out / "eta_baseline_wave_b.csv", eta["wave_b_baseline"], eta_cols)
    _write_csv(
        out / "eta_frequency_targeting_wave_b.csv", eta["wave_b_frequency_targeting"], eta_cols
    )

    validity_cols = [
        "scenario",
        "tether_length_m",
        "pitch_max_abs_deg",
        "heave_max_abs_m",
        "deck_wetting_fraction",
        "exit_under_water_fraction",
        "warnings",
    ]
    validity = []
    for scen in ("wave_a", "wave_b"):
        for L in lengths:
            s = by_tag[(scen, "baseline", L)]
            if not completed(s):
                continue
            validity.append(
                {
                    "scenario": scen,
                    "tether_length_m": L,
                    **{c: s.get(c) for c in validity_cols[2:-1]},
                    "warnings": len(s.get("validity_warnings", [])),
                }
            )
    _write_csv(out / "platform_validity.csv", validity, validity_cols)

    resonances = _resonances(out)
    figures = _figures(out, case_dir, by_tag, resonances)
    wall = time.perf_counter() - t0
    result = {
        "stats": stats,
        "eta": eta,
        "validity": validity,
        "validity_columns": validity_cols,
        "viscous_drag": viscous_drag,
        "resonances": resonances,
        "figures": figures,
        "failed": failed,
        "interrupted": interrupted,
        "wall_time_s": wall,
        "quick": quick,
        "backend": backend,
        "lengths": lengths,
    }
    _report(out, result, stats_cols, eta_cols)
    write_text(out / "study.json", json.dumps(result, indent=2, default=str) + "\n")
    result["summaries"] = summaries
    return result


def _resonances(out: Path) -> dict[str, Any]:
    from platform_unit.cummins import CumminsModel
    from platform_unit.frf import frequency_report
    from platform_unit.parameters import PlatformParameters, WaveParameters

    model = CumminsModel(PlatformParameters(), WaveParameters(enabled=False))
    rep = frequency_report(model)
    bode = rep.pop("bode")
    np.savez_compressed(
        out / "frf_bode.npz",
        frequency_hz=bode["frequency_hz"],
        bem=bode["bem"],
        state_space=bode["state_space"],
    )
    write_text(out / "resonances.json", json.dumps(rep, indent=2, default=float) + "\n")
    return {k: rep[k] for k in ("surge_hz", "sway_hz", "heave_hz", "roll_hz", "pitch_hz")}


def _series(case_dir: dict, by_tag: dict, tag: tuple) -> dict[str, np.ndarray] | None:
    """The time series of a completed case of the study (None: not kept, or the case
    failed or was interrupted: a partial record is not drawn)."""
    if tag not in case_dir or not completed(by_tag[tag]):
        return None
    f = case_dir[tag] / "timeseries.npz"
    return read_timeseries(f) if f.is_file() else None


def _figures(out: Path, case_dir: dict, by_tag: dict, res: dict[str, Any]) -> list[str]:
    figs: list[str] = []
    # tether force spectra at L = 900 m
    sig = {}
    for scen in ("onshore", "wave_a", "wave_b"):
        tag = (scen, "baseline", 900)
        ts = _series(case_dir, by_tag, tag)
        if ts is not None:
            sel = ts["t_s"] >= by_tag[tag]["window_start_s"]
            sig[scen] = (ts["t_s"][sel], ts["tether_force_N"][sel] / 1e3)
    if sig:
        fig = plots.new_figure(figsize=(8, 4))
        ax = fig.subplots()
        for scen, (t, f) in sig.items():
            fr, p = spectrum(t, f, segment_s=min(1000.0, (t[-1] - t[0]) / 2))
            m = (fr > 0) & (fr <= 0.5)
            ax.semilogy(fr[m], p[m], lw=0.9, label=scen)
        ax.set_xlabel("frequency [Hz]")
        ax.set_ylabel("PSD of |F| [kN^2/Hz]")
        ax.set_title("Tether force spectrum, L = 900 m")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
        plots.save_figure(fig, out / "fig_force_spectra_L900.png", dpi=120)
        figs.append("fig_force_spectra_L900.png")
    # Bode diagrams with the tether force spectrum overlaid (wave A, L = 900 m)
    tag = ("wave_a", "baseline", 900)
    ts = _series(case_dir, by_tag, tag)
    bode_file = out / "frf_bode.npz"
    if ts is not None and bode_file.is_file():
        z = np.load(bode_file)
        sel = ts["t_s"] >= by_tag[tag]["window_start_s"]
        for c, (name, comp) in enumerate(
            (
                ("x_P/F_x", "tether_force_x_N"),
                ("y_P/F_y", "tether_force_y_N"),
                ("z_P/F_z", "tether_force_z_N"),
            )
        ):
            t = ts["t_s"][sel]
            fr, p = spectrum(t, ts[comp][sel] / 1e3, segment_s=min(1000.0, (t[-1] - t[0]) / 2))
            fname = f"fig_bode_{comp.split('_')[2]}_waveA_L900.png"
            plots.plot_bode_with_spectrum(
                out / fname,
                z["frequency_hz"],
                np.abs(z["bem"][:, c]),
                name,
                fr,
                p,
                "F_" + comp.split("_")[2],
                title=f"Bode |{name}| and tether force spectrum, wave A, L = 900 m",
            )
            figs.append(fname)
    # kite paths baseline vs frequency targeting at L = 1100 m, waves A and B
    for wave in ("wave_a", "wave_b"):
        series, targets = [], []
        for planner in ("baseline", "frequency_targeting"):
            tag = (wave, planner, 1100)
            ts = _series(case_dir, by_tag, tag)
            if ts is None:
                continue
            sel = ts["t_s"] >= by_tag[tag]["window_start_s"]
            series.append((planner, ts["phi_rad"][sel], ts["theta_rad"][sel]))
            span = ts["span_rad"][-1]
            targets.append((f"targets ({planner})", np.array([[0.6, -span / 2], [0.6, span / 2]])))
        if series:
            name = f"fig_kite_paths_{wave}_L1100.png"
            plots.plot_kite_path(
                out / name, series, targets, title=f"Kite paths, {wave}, L = 1100 m"
            )
            figs.append(name)
    # platform motions baseline vs frequency targeting at L = 1100 m, wave A
    runs = {}
    for planner in ("baseline", "frequency_targeting"):
        tag = ("wave_a", planner, 1100)
        ts = _series(case_dir, by_tag, tag)
        if ts is not None:
            runs[planner] = ts
    if runs:
        fig = plots.new_figure(figsize=(9, 8))
        axes = fig.subplots(3, 1, sharex=True)
        for ax, dof in zip(axes, ("sway_m", "surge_m", "heave_m"), strict=True):
            for planner, ts in runs.items():
                ax.plot(ts["t_s"], ts[dof], lw=0.7, label=planner)
            ax.set_ylabel(dof.replace("_m", " [m]"))
            ax.grid(True, alpha=0.3)
        axes[0].legend(fontsize=8)
        axes[0].set_title("Platform motions, wave A, L = 1100 m")
        axes[-1].set_xlabel("time [s]")
        plots.save_figure(fig, out / "fig_platform_motions_waveA_L1100.png", dpi=120)
        figs.append("fig_platform_motions_waveA_L1100.png")
    return figs


def _report(out: Path, r: dict[str, Any], stats_cols: list[str], eta_cols: list[str]) -> None:
    import numpy as _np
    import scipy

    cmd = (
        "awe-cosim reproduce --out DIR"
        + (" --quick" if r["quick"] else "")
        + ("" if r["viscous_drag"] else " --no-viscous-drag")
    )
    lines = [
        "# Reproduction of the kite-platform study",
        "",
        f"Command: `{cmd}` (backend {r['backend']}); wall time {r['wall_time_s']:.0f} s.",
        f"offshore-awe-cosim {__version__}, Python {sys.version.split()[0]}, numpy "
        f"{_np.__version__}, scipy {scipy.__version__}, {_platform.platform()}.",
        "",
        "## Tether force statistics (baseline planner) [kN]",
        "",
        _md(r["stats"], stats_cols),
        "## eta = y_P,peak / F_y,peak, wave A, baseline planner",
        "",
        _md(r["eta"]["wave_a_baseline"], eta_cols),
        "## eta, wave A, frequency-targeting planner (f* = 0.0305 Hz)",
        "",
        _md(r["eta"]["wave_a_frequency_targeting"], eta_cols),
        "## eta, wave B (baseline and frequency targeting)",
        "",
        _md(r["eta"]["wave_b_baseline"], eta_cols),
        _md(r["eta"]["wave_b_frequency_targeting"], eta_cols),
        "## Platform validity (baseline planner, after the transient)",
        "",
        "Largest pitch and heave, share of the time with the deck awash and with the tether "
        "exit point under water, number of validity warnings (platform "
        + ("with" if r["viscous_drag"] else "without")
        + " viscous drag).",
        "",
        _md(r["validity"], r["validity_columns"]),
        "## Platform resonances (frequency response, resonances.json)",
        "",
        "\n".join(f"- {k}: {v:.4g} Hz" for k, v in r["resonances"].items()),
        "",
        "## Figures",
        "",
        *[f"- [{f}]({f})" for f in r["figures"]],
        "",
    ]
    if r["failed"]:
        lines += ["## Failed cases", "", *[f"- {k}: {v}" for k, v in r["failed"].items()], ""]
    if r["interrupted"]:
        lines += [
            "## Interrupted cases (run the same command again to resume them)",
            "",
            *[f"- {k}: {v}" for k, v in r["interrupted"].items()],
            "",
        ]
    write_text(out / "report.md", "\n".join(lines))
