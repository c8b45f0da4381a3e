"""Pumping-cycle metrics and plots of a run with a winch unit.

A run records the winch's phase (0 reel-out, 1 transition out-in, 2 reel-in, 3 transition
in-out), tether length, reel speed and tether power, and the kite's tether force. A
*complete cycle* runs from one start of reel-out to the next (the run starts at a
reel-out start, so the first cycle counts from t = 0). The first complete cycle starts
from the ideal initial state (the tether pre-stretched to the quasi-steady force, the kite
on its pattern), so it is reported apart (``first_cycle_*``), and the metrics are over the
*periodic cycles*, the complete cycles after it (over the first one when it is the only
one: ``n_periodic_cycles`` is then 0): the mean cycle power (mechanical, at the drum: the
time integral of ``F v`` over the cycles divided by their duration), the net energy per
cycle, the duty cycle (the reel-out's share of the cycle time), the cycle efficiency (net
energy over reel-out energy), the mean duration and energy of each phase, and the tether
force statistics per phase (maxima over the periodic cycles); with a platform unit also the
platform motion per phase and, when the platform's ``mooring.force.x/y/z`` are recorded,
the mooring load per phase (the mean, std and maximum of the horizontal mooring force
magnitude and the std of its vertical component,
``<phase>_mooring_force_horizontal_mean_kN`` ...). Every pumping run has the same keys
(NaN where a phase never occurred).
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

#: Phase codes of the winch and their names in the summary keys.
PHASES: dict[int, str] = {
    0: "reel_out",
    1: "transition_out_in",
    2: "reel_in",
    3: "transition_in_out",
}

#: Variable names (after ``<unit>.``) the cycle analysis reads.
WINCH_VARIABLES = {
    "phase": "winch.phase",
    "length": "winch.tether_length",
    "speed": "winch.reel_speed",
    "power": "winch.tether_power",
}
FORCE_VARIABLE = "tether_force.magnitude"
PLATFORM_VARIABLES = ("platform.surge", "platform.sway", "platform.heave", "platform.pitch")
#: Optional platform variables of the mooring load: series key -> variable (the mooring
#: lines' force on the platform from the still-water equilibrium [N]).
MOORING_VARIABLES = {
    "mooring_x": "mooring.force.x",
    "mooring_y": "mooring.force.y",
    "mooring_z": "mooring.force.z",
}
#: Optional kite variables for the fixed-length metrics of a run without cycles.
KITE_VARIABLES = {"phi": "kite.phi", "theta": "kite.theta", "force_y": "tether_force.y"}
#: Start-up transient excluded from the fixed-length metrics of a winch run [s] (the
#: paper's scenarios' transient).
FIXED_LENGTH_TRANSIENT_S = 400.0
#: At most this many figure-eights after the transient enter them (the paper's 100).
FIXED_LENGTH_FIGURE_EIGHTS = 100
#: The wave band of the force variance [Hz]: around the wave B peak (1 / 7.5 s), above
#: the figure-eight frequency and its first harmonics.
WAVE_BAND_HZ = (0.1, 0.3)


#: Most columns :class:`CycleRecorder` keeps of every row (the time and the columns of
#: :func:`cycle_columns`).
CYCLE_HELD_COLUMNS = (
    2
    + len(WINCH_VARIABLES)
    + len(PLATFORM_VARIABLES)
    + len(KITE_VARIABLES)
    + len(MOORING_VARIABLES)
)


def cycle_columns(columns: list[str]) -> dict[str, str] | None:
    """The recorded columns the analysis needs (key -> column), or None if the run has no
    winch (no ``*.winch.phase`` column) or misses one of them."""
    found: dict[str, str] = {}
    for key, var in WINCH_VARIABLES.items():
        match = [c for c in columns if c.endswith("." + var)]
        if not match:
            return None
        found[key] = match[0]
    force = [c for c in columns if c.endswith("." + FORCE_VARIABLE)]
    if not force:
        return None
    found["force"] = force[0]
    for var in PLATFORM_VARIABLES:
        match = [c for c in columns if c.endswith("." + var)]
        if match:
            found[var.split(".")[1]] = match[0]
    for key, var in KITE_VARIABLES.items():
        match = [c for c in columns if c.endswith("." + var) and "winch." not in c]
        if match:
            found[key] = match[0]
    for key, var in MOORING_VARIABLES.items():
        match = [c for c in columns if c.endswith("." + var)]
        if match:
            found[key] = match[0]
    return found


def _mooring_metrics(
    series: Mapping[str, np.ndarray], mask: Any, prefix: str = ""
) -> dict[str, float]:
    """The mooring-load statistics (``metrics.mooring_force_metrics``) of the samples
    ``mask`` with the keys prefixed, or nothing without the horizontal mooring force."""
    from orchestrator.analysis.metrics import mooring_force_metrics

    if "mooring_x" not in series or "mooring_y" not in series:
        return {}
    z = series["mooring_z"][mask] if "mooring_z" in series else None
    stats = mooring_force_metrics(series["mooring_x"][mask], series["mooring_y"][mask], z)
    return {f"{prefix}{k}": v for k, v in stats.items()}


def fixed_length_metrics(t: np.ndarray, series: Mapping[str, np.ndarray]) -> dict[str, Any]:
    """A winch run without cycles (the length held, e.g. with wave compensation): the
    fixed-length tether-force metrics after :data:`FIXED_LENGTH_TRANSIENT_S` over at most
    :data:`FIXED_LENGTH_FIGURE_EIGHTS` figure-eights, the force
    variance in :data:`WAVE_BAND_HZ`, the mean tether power, the sway std and (when
    recorded) the mooring load."""
    from scipy import signal

    from orchestrator.analysis.metrics import tether_force_metrics

    if "phi" not in series or "force_y" not in series:
        return {}
    out: dict[str, Any] = dict(
        tether_force_metrics(
            t,
            series["force"],
            series["force_y"],
            series["phi"],
            transient_s=FIXED_LENGTH_TRANSIENT_S,
            max_cycles=FIXED_LENGTH_FIGURE_EIGHTS,
        )
    )
    m = (t >= out["window_start_s"]) & (t <= out["window_end_s"])
    dt = float(t[1] - t[0])
    f = series["force"][m] / 1e3
    freq, psd = signal.welch(f - f.mean(), fs=1.0 / dt, nperseg=min(f.size, round(200.0 / dt)))
    band = (freq >= WAVE_BAND_HZ[0]) & (freq <= WAVE_BAND_HZ[1])
    out["wave_band_force_variance_kN2"] = float(np.trapezoid(psd[band], freq[band]))
    out["tether_power_mean_kW"] = float(series["power"][m].mean()) / 1e3
    out["reel_speed_std_m_s"] = float(series["speed"][m].std())
    if "sway" in series:
        out["platform_sway_std_m"] = float(series["sway"][m].std())
    out.update(_mooring_metrics(series, m))
    return out


def cycle_bounds(phase: np.ndarray) -> np.ndarray:
    """Sample indices where reel-out starts (the first sample if the run starts in it)."""
    starts = np.flatnonzero((phase[1:] == 0) & (phase[:-1] != 0)) + 1
    if phase.size and phase[0] == 0:
        starts = np.concatenate(([0], starts))
    return starts


def cycle_metrics(t: np.ndarray, series: Mapping[str, np.ndarray]) -> dict[str, Any]:
    """Summary keys of the complete cycles (module docstring).

    Parameters
    ----------
    t : (n,) array
        Time [s].
    series : mapping
        ``phase``, ``length`` [m], ``speed`` [m/s], ``power`` [W], ``force`` [N] and
        optionally ``surge``, ``sway``, ``heave`` [m], ``pitch`` [rad] and the mooring
        force ``mooring_x``, ``mooring_y``, ``mooring_z`` [N], each (n,).
    """
    phase = np.rint(series["phase"]).astype(int)
    all_bounds = cycle_bounds(phase)
    n_cycles = max(0, len(all_bounds) - 1)
    out: dict[str, Any] = {"n_cycles": n_cycles, "n_periodic_cycles": max(0, n_cycles - 1)}
    if n_cycles == 0:
        return out
    a0, b0 = all_bounds[0], all_bounds[1]
    first = slice(a0, b0 + 1)
    first_energy = float(np.trapezoid(series["power"][first], t[first]))
    out["first_cycle_duration_s"] = float(t[b0] - t[a0])
    out["first_cycle_energy_MJ"] = first_energy / 1e6
    out["first_cycle_power_mean_kW"] = first_energy / float(t[b0] - t[a0]) / 1e3
    out["first_cycle_force_max_kN"] = float(series["force"][first].max()) / 1e3
    # the periodic cycles: after the first, unless it is the only one
    bounds = all_bounds[1:] if n_cycles >= 2 else all_bounds
    n_used = len(bounds) - 1
    i0, i1 = bounds[0], bounds[-1]
    sl = slice(i0, i1 + 1)
    tt, power = t[sl], series["power"][sl]
    duration = float(tt[-1] - tt[0])
    energy = float(np.trapezoid(power, tt))
    out["cycle_power_mean_kW"] = energy / duration / 1e3
    out["cycle_duration_s"] = duration / n_used
    out["cycle_energy_MJ"] = energy / n_used / 1e6
    dt = np.diff(t[sl], append=t[sl][-1])
    ph = phase[sl]
    force = series["force"][sl]
    mooring = {k: series[k][sl] for k in MOORING_VARIABLES if k in series}
    nan = float("nan")
    for code, name in PHASES.items():
        m = ph == code
        out[f"{name}_duration_s"] = float(dt[m].sum()) / n_used
        out[f"{name}_energy_MJ"] = float((power[m] * dt[m]).sum()) / n_used / 1e6
        f = force[m] / 1e3
        out[f"{name}_force_mean_kN"] = float(f.mean()) if m.any() else nan
        out[f"{name}_force_std_kN"] = float(f.std()) if m.any() else nan
        out[f"{name}_force_min_kN"] = float(f.min()) if m.any() else nan
        out[f"{name}_force_max_kN"] = float(f.max()) if m.any() else nan
        out[f"{name}_power_mean_kW"] = float(power[m].mean()) / 1e3 if m.any() else nan
        for key in ("surge", "sway", "heave", "pitch"):
            if key in series and m.any():
                x = series[key][sl][m]
                unit = "rad" if key == "pitch" else "m"
                out[f"{name}_platform_{key}_std_{unit}"] = float(x.std())
        if m.any():
            out.update(_mooring_metrics(mooring, m, f"{name}_"))
    out["duty_cycle"] = out["reel_out_duration_s"] / out["cycle_duration_s"]
    reel_out_energy = out["reel_out_energy_MJ"]
    out["cycle_efficiency"] = (
        out["cycle_energy_MJ"] / reel_out_energy if reel_out_energy > 0 else nan
    )
    out["reel_out_wave_band_force_variance_kN2"] = _phase_band_variance(t, series, bounds, 0)
    by_length = reel_out_by_length(t, series)
    if by_length:
        out["reel_out_by_length"] = by_length
    speed = series["speed"][sl]
    out["reel_out_speed_mean_m_s"] = float(speed[ph == 0].mean()) if (ph == 0).any() else nan
    out["reel_in_speed_mean_m_s"] = float(speed[ph == 2].mean()) if (ph == 2).any() else nan
    out["tether_length_min_m"] = float(series["length"][sl].min())
    out["tether_length_max_m"] = float(series["length"][sl].max())
    per = []  # every complete cycle, the first included
    for a, b in itertools.pairwise(all_bounds):
        s = slice(a, b + 1)
        d = float(t[b] - t[a])
        per.append(
            {
                "start_s": float(t[a]),
                "duration_s": d,
                "power_mean_kW": float(np.trapezoid(series["power"][s], t[s])) / d / 1e3,
            }
        )
    out["cycles"] = per
    return out


def reel_out_by_length(t: np.ndarray, series: Mapping[str, np.ndarray]) -> list[dict[str, float]]:
    """Per figure-eight flown entirely in reel-out: the mean tether length, f_traj (one over
    the time between azimuth zero up-crossings) and, with a platform, eta = y_P,peak [m] /
    F_y,peak [kN] (the sway's largest deviation from its reel-out mean over the lateral
    force's largest magnitude in that figure-eight). Needs the kite's azimuth."""
    if "phi" not in series:
        return []
    phi = series["phi"]
    phase = np.rint(series["phase"]).astype(int)
    up = np.flatnonzero((phi[:-1] < 0.0) & (phi[1:] >= 0.0)) + 1
    rows = []
    sway_mean = float(series["sway"][phase == 0].mean()) if "sway" in series else 0.0
    for a, b in itertools.pairwise(up):
        if np.any(phase[a:b] != 0):
            continue
        row = {
            "length_m": float(series["length"][a:b].mean()),
            "f_traj_hz": 1.0 / float(t[b] - t[a]),
        }
        if "sway" in series and "force_y" in series:
            fy = float(np.abs(series["force_y"][a:b]).max()) / 1e3
            y = float(np.abs(series["sway"][a:b] - sway_mean).max())
            row["eta_m_per_kN"] = y / fy if fy > 0 else float("nan")
        rows.append(row)
    return rows


def _phase_band_variance(
    t: np.ndarray, series: Mapping[str, np.ndarray], bounds: np.ndarray, code: int
) -> float:
    """Mean over the complete cycles of the force variance in :data:`WAVE_BAND_HZ` [kN^2]
    during phase ``code`` (Welch spectra of 50 s segments, linear trend removed)."""
    from scipy import signal

    phase = np.rint(series["phase"]).astype(int)
    dt = float(t[1] - t[0])
    values = []
    for a, b in itertools.pairwise(bounds):
        m = np.flatnonzero(phase[a:b] == code) + a
        if m.size < 16:
            continue
        f = series["force"][m] / 1e3
        freq, psd = signal.welch(
            f, fs=1.0 / dt, nperseg=min(f.size, round(50.0 / dt)), detrend="linear"
        )
        band = (freq >= WAVE_BAND_HZ[0]) & (freq <= WAVE_BAND_HZ[1])
        values.append(float(np.trapezoid(psd[band], freq[band])))
    return float(np.mean(values)) if values else float("nan")


def cycle_plots(
    out_dir: Path, t: np.ndarray, series: Mapping[str, np.ndarray], *, fmt: str = "png"
) -> list[str]:
    """Plots of the last complete cycle (L, reel speed, power, force over time) and the
    force-vs-reel-speed diagram of every complete cycle; returns the file names."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    phase = np.rint(series["phase"]).astype(int)
    bounds = cycle_bounds(phase)
    if len(bounds) < 2:
        return []
    a, b = bounds[-2], bounds[-1]
    s = slice(a, b + 1)
    tc = t[s] - t[a]
    colors = {0: "tab:green", 1: "tab:orange", 2: "tab:blue", 3: "tab:purple"}
    panels = (
        ("length", 1.0, "tether length L [m]"),
        ("speed", 1.0, "reel speed v [m/s]"),
        ("power", 1e-3, "power F v [kW]"),
        ("force", 1e-3, "tether force F [kN]"),
    )
    fig, axes = plt.subplots(len(panels), 1, sharex=True, figsize=(8, 8))
    for ax, (key, scale, label) in zip(axes, panels, strict=True):
        y = series[key][s] * scale
        ax.plot(tc, y, color="0.3", lw=0.8)
        for code, c in colors.items():
            m = phase[s] == code
            ax.scatter(tc[m], y[m], s=1.5, color=c, label=PHASES[code].replace("_", " "))
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper right", fontsize=7, markerscale=5)
    axes[-1].set_xlabel(f"time in the cycle [s] (cycle from t = {t[a]:.0f} s)")
    fig.tight_layout()
    names = [f"cycle_timeseries.{fmt}"]
    fig.savefig(out_dir / names[0], dpi=120)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(6, 5))
    s = slice(bounds[0], bounds[-1] + 1)
    for code, c in colors.items():
        m = phase[s] == code
        ax.scatter(
            series["speed"][s][m],
            series["force"][s][m] / 1e3,
            s=1.5,
            color=c,
            label=PHASES[code].replace("_", " "),
        )
    ax.set_xlabel("reel speed v [m/s] (+ = reel-out)")
    ax.set_ylabel("tether force F [kN]")
    ax.set_title("force vs reel speed, every complete cycle")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, markerscale=5)
    fig.tight_layout()
    names.append(f"cycle_force_speed.{fmt}")
    fig.savefig(out_dir / names[1], dpi=120)
    plt.close(fig)

    rows = reel_out_by_length(t, series)
    if rows:
        has_eta = "eta_m_per_kN" in rows[0]
        fig, axes = plt.subplots(2 if has_eta else 1, 1, sharex=True, figsize=(6, 5), squeeze=False)
        length = [r["length_m"] for r in rows]
        axes[0, 0].plot(length, [r["f_traj_hz"] for r in rows], "o", ms=3)
        axes[0, 0].set_ylabel("f_traj [Hz]")
        if has_eta:
            axes[1, 0].plot(length, [r["eta_m_per_kN"] for r in rows], "o", ms=3)
            axes[1, 0].set_ylabel("eta [m/kN]")
        axes[-1, 0].set_xlabel("tether length L [m] (figure-eights in reel-out)")
        for ax in axes[:, 0]:
            ax.grid(alpha=0.3)
        fig.tight_layout()
        names.append(f"cycle_reel_out_by_length.{fmt}")
        fig.savefig(out_dir / names[-1], dpi=120)
        plt.close(fig)
    return names


def cycle_series(
    columns: list[str], data: np.ndarray
) -> tuple[np.ndarray, dict[str, np.ndarray]] | None:
    """Time and the named series of a run's records (time first), or None without a winch."""
    found = cycle_columns(columns)
    if found is None:
        return None
    return data[:, 0], {k: data[:, columns.index(c)] for k, c in found.items()}


class CycleRecorder:
    """Keeps the columns the cycle analysis needs, block by block (a few per sample)."""

    def __init__(self, columns: list[str]):
        self.map = cycle_columns(columns)
        self._idx = (
            None if self.map is None else [0] + [columns.index(c) for c in self.map.values()]
        )
        self._blocks: list[np.ndarray] = []

    def add(self, block: np.ndarray) -> None:
        """One block of records (time first)."""
        if self._idx is not None:
            self._blocks.append(np.array(block[:, self._idx]))

    def series(self) -> tuple[np.ndarray, dict[str, np.ndarray]] | None:
        """Time and the named series, or None if the run has no winch."""
        if self.map is None or not self._blocks:
            return None
        data = np.concatenate(self._blocks)
        return data[:, 0], {k: data[:, j + 1] for j, k in enumerate(self.map)}


def quasi_steady_cycle(
    kite: Any,
    winch: Any,
    *,
    elevation_out_rad: float,
    elevation_in_rad: float,
    azimuth_out_rad: float = 0.0,
) -> dict[str, float]:
    """Quasi-steady pumping-cycle estimate with the same kite and winch parameters.

    The tether force law of the quasi-steady literature (massless kite in force
    equilibrium, straight tether, no gravity): with the reeling factor ``f = v / W``,
    ``F = 0.5 rho A C_R (1 + G^2) W^2 (cos(beta) cos(phi) - f)^2`` with
    ``C_R = sqrt(C_L^2 + C_D,eq^2)`` and ``G = C_L / C_D,eq``; the power ``F v``. Reel-out
    at ``v_out`` with the powered coefficients at the mean length, reel-in at ``-v_in``
    with the depowered ones, the transitions counted at zero power.

    With force-controlled reel-out (``winch.reel_out_control`` ``force``) the reel-out
    speed is the one at which that force equals the generator force plus the drum's loss,
    ``F(v) = F_set + b v`` (steady: no drum acceleration); ``qs_reel_out_speed_m_s`` says
    which speed was used.

    ``kite`` and ``winch`` are :class:`kite_unit.parameters.KiteParameters` and
    :class:`kite_unit.parameters.WinchParameters`; the elevations and the azimuth are the
    mean flight angles of the phases [rad].
    """
    import math

    from scipy.optimize import brentq

    length = 0.5 * (winch.min_length_m + winch.max_length_m)
    tether = kite.tether_drag_coefficient * kite.tether_diameter_m * length / (4.0 * kite.area_m2)
    w = kite.wind_speed_m_s
    q = 0.5 * kite.air_density_kg_m3 * kite.area_m2

    def force(cl: float, cd: float, beta: float, phi: float, v: float) -> float:
        cd_eq = cd + tether
        g = cl / cd_eq
        wind = w * math.cos(beta) * math.cos(phi) - v  # the wind across the reeling
        return q * math.hypot(cl, cd_eq) * (1.0 + g * g) * wind**2

    span = winch.max_length_m - winch.min_length_m
    v_out, v_in = winch.reel_out_speed_m_s, winch.reel_in_speed_m_s

    def f_out_at(v: float) -> float:
        return force(
            kite.lift_coefficient, kite.drag_coefficient, elevation_out_rad, azimuth_out_rad, v
        )

    if winch.reel_out_control == "force":
        # F(v) falls from F(0) to 0 at the wind across the reeling; the drum's load rises
        held = winch.reel_out_force_n

        def excess(v: float) -> float:
            return f_out_at(v) - (held + winch.friction_n_s_m * v)

        top = w * math.cos(elevation_out_rad) * math.cos(azimuth_out_rad)
        if excess(0.0) <= 0.0:
            raise ValueError(
                f"quasi-steady: the kite pulls {f_out_at(0.0) / 1e3:.1f} kN at zero reel "
                f"speed, less than the reel-out force {held / 1e3:.1f} kN: no reel-out"
            )
        v_out = brentq(excess, 0.0, top, xtol=1e-10)
    f_out = f_out_at(v_out)
    f_in = force(
        kite.depowered_lift_coefficient,
        kite.depowered_drag_coefficient,
        elevation_in_rad,
        0.0,
        -v_in,
    )
    t_out, t_in = span / v_out, span / v_in
    energy = f_out * v_out * t_out - f_in * v_in * t_in
    duration = t_out + t_in + 2.0 * winch.transition_time_s
    return {
        "qs_reel_out_speed_m_s": v_out,
        "qs_reel_out_force_kN": f_out / 1e3,
        "qs_reel_in_force_kN": f_in / 1e3,
        "qs_reel_out_duration_s": t_out,
        "qs_reel_in_duration_s": t_in,
        "qs_cycle_power_mean_kW": energy / duration / 1e3,
    }


__all__ = [
    "PHASES",
    "CycleRecorder",
    "cycle_bounds",
    "cycle_columns",
    "cycle_metrics",
    "cycle_plots",
    "cycle_series",
    "fixed_length_metrics",
    "quasi_steady_cycle",
    "reel_out_by_length",
]
